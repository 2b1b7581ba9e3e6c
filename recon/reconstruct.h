// The reconstruction pipeline over a cloud: normals, plane grouping, then
// the plane regions with their contours.
#pragma once

#include "recon/cloud.h"
#include "recon/error.h"
#include "recon/normals.h"
#include "recon/registration.h"
#include "recon/regions.h"
#include "recon/segment.h"
#include "recon/texture.h"
#include "recon/view_refine.h"

namespace envrecon {

struct ReconOptions {
  NormalOptions normals;
  SegmentOptions segment;
  RegionOptions regions;
  TextureOptions texture;  // used where the input has photographs (a dataset with images)
  ViewRefineOptions view_refine;  // ... whose orientations the mosaic alignment refines first (recon/view_refine.h)
  RegistrationOptions registration;  // a dataset's stations (recon/registration.h)
  int threads = 0;  // 0: all cores (normals are computed in parallel)
  void Check() const {
    normals.Check();
    segment.Check();
    regions.Check();
    texture.Check();
    view_refine.Check();
    registration.Check();
    if (threads < 0 || threads > 256) throw OptionError("recon threads must be in [0, 256]");
  }
};

struct ReconResult {
  Normals normals;
  Segmentation segmentation;
  std::vector<PlaneRegions> regions;  // per plane
  double normals_s = 0, segment_s = 0, regions_s = 0;
};

// `normals`: the cloud's normals when already computed (the registration
// computes them), else computed here.
ReconResult Reconstruct(const Cloud& cloud, const ReconOptions& options, const Normals* normals = nullptr);

}  // namespace envrecon
