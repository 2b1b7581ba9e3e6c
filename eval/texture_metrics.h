// The recovered textures against the scene's true textures: PSNR and SSIM
// (Wang et al., IEEE TIP 13(4), 2004, through OpenCV's quality module) per
// plane over the texels both know, after one global least-squares
// brightness scale for the whole model (a camera's absolute exposure is not
// observable from its images; gain compensation fixes the gains only up to
// a common factor).
#pragma once

#include <vector>

#include "eval/segmentation_metrics.h"
#include "recon/io/image_io.h"
#include "recon/texture/texture.h"
#include "sim/scene.h"

namespace envrecon::eval {

struct PlaneTextureScore {
  int plane = -1, true_plane = -1;
  bool true_textured = false;   // the true plane's material has a texture (not a flat colour)
  long long texels = 0;         // compared: seen, in a true piece of the matched plane
  double psnr_db = 0, ssim = 0;
  ImageF truth;                 // the true texture on the recovered texture's grid (for reports)
};

struct TextureScore {
  double scale = 1;             // true ~ scale x recovered, over every compared texel
  std::vector<PlaneTextureScore> planes;
  // Over the planes whose true material is textured (the corridor's walls,
  // floor and ceiling): PSNR of the pooled squared error, SSIM weighted by texels.
  long long texels = 0;
  double psnr_db = 0, ssim = 0;
};

// `textures` from recon (TexturePlanes); each scored against the true plane
// the segmentation score matched its plane to (unmatched planes are left out).
TextureScore ScoreTextures(const sim::Scene& scene, const GroundTruth& gt, const HooverScore& planes,
                           const std::vector<PlaneTexture>& textures);

}  // namespace envrecon::eval
