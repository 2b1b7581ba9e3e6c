// The reference experiment's report: report.md beside the dataset, with our
// numbers next to the paper's Table I and claims, and each recovered texture
// beside the true one (report/plane_K.png).
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "eval/experiment.h"

namespace envrecon::eval {

// The report's cells: a number with `digits` decimals; a floor and whether
// it is met ("at most 10 mm (met)", "... (**NOT MET**)"); a value marked in
// place where it is under its floor.
std::string Fixed(double v, int digits);
// The free-form objects' mesh scores as report.md's table.
std::string ObjectScoreMarkdown(const std::vector<ObjectMeshScore>& scores);
std::string Floor(bool met, const std::string& floor);
std::string Under(const std::string& value, bool under, const std::string& floor);
// The textured planes' PSNR and SSIM against their floors (28 dB, 0.85) as a
// table with this `column`; where no textured true plane lies under the
// model's textures (a scene of plain colours) it says there is nothing to score.
std::string TextureFloorMarkdown(const TextureScore& score, const std::string& column);

// The paper's Table I beside this reconstruction's (a section of report.md).
std::string TableIMarkdown(const SegmentStats& stats);
// The planes against the ground truth (Hoover et al.), each floor marked met
// or not, and each plane's errors (true planes named from `gt`, where given).
std::string PlaneScoreMarkdown(const HooverScore& score, const GroundTruth* gt = nullptr);

// report.md's text; `utc` the time of the run as it should be printed.
std::string ExperimentReport(const sim::Scene& scene, const ExperimentOptions& options, const ExperimentResult& result,
                             const std::string& utc);

// Each scored texture beside the true one, as `dir`/plane_K.png.
void WriteTexturePictures(const TextureScore& score, const std::vector<PlaneTexture>& textures, const std::filesystem::path& dir);

}  // namespace envrecon::eval
