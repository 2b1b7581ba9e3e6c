// The model in VRML 2.0 (as the paper codes it): plane regions as
// IndexedFaceSet, their contours as IndexedLineSet.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "recon/regions.h"

namespace envrecon {

std::string ModelToVrml(const std::vector<PlaneRegions>& planes);
void WriteVrml(const std::filesystem::path& path, const std::vector<PlaneRegions>& planes);

}  // namespace envrecon
