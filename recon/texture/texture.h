// Textures of the plane regions from the webcam's photographs (the paper's
// section III.B): perspective removed by a virtual camera on each plane's
// normal (every texel of the plane is a point of the plane, looked up in the
// photographs through the calibrated camera model), occlusion by the rest
// of the model tested with a depth buffer per photograph, exposure
// differences removed by gain compensation (Brown and Lowe, "Automatic
// panoramic image stitching using invariant features", IJCV 74(1), 2007,
// section 6), and the photographs blended with eq. 14's pyramidal weight.
#pragma once

#include <Eigen/Geometry>
#include <numbers>
#include <string>
#include <vector>

#include "recon/data/camera.h"
#include "recon/io/image_io.h"
#include "recon/geometry/plane.h"
#include "recon/geometry/regions.h"

namespace envrecon {

struct TextureOptions {
  double pixels_per_m = 100.0;       // texel density of the rectified textures
  int max_side_px = 4096;            // a texture's longest side (the density drops to fit)
  double max_view_incidence_rad = 72.5 * std::numbers::pi / 180.0;  // more oblique views are not used
  double border_px = 2.0;            // pixels this close to the image border are not used
  double depth_tolerance_m = 0.05;   // a texel is occluded when the model is this much nearer
  int depth_buffer_divisor = 4;      // the occlusion buffer is this many times coarser than the image
  // Points on no plane (free-form objects the model leaves out, such as a
  // fire extinguisher on a wall) occlude too: each a disc of this radius.
  double occluder_radius_m = 0.03;
  // The texture plane is swept this far along the normal either side of
  // the laser's plane, in these steps, for the offset where the photographs
  // agree best (0: the laser's plane).
  double offset_search_m = 0.02;  // the LMS200's systematic range error is within 15 mm (datasheet)
  double offset_step_m = 0.002;
  bool gain_compensation = true;
  // Brown and Lowe's sigma_g (they use 0.1): how far gains may stray from 1. Weak here: the
  // absolute exposure is not observable anyway, only the gains' ratios matter.
  double gain_prior_sigma = 1.0;
  double intensity_sigma = 10.0 / 255.0;  // ... and sigma_N, the intensity error expected in overlaps
  int threads = 0;                   // 0: all cores
  void Check() const;                // throws OptionError
};

// One photograph: its pixels, the camera model and the camera's pose.
struct TextureView {
  const Image8* image = nullptr;     // RGB (or grey), camera.width x camera.height
  PinholeCamera camera;
  Eigen::Isometry3d world_from_camera = Eigen::Isometry3d::Identity();
  std::string name;                  // for messages
};

// A plane's texture: texel (i, j) is the plane point
// origin + (i + 0.5) / pixels_per_m * u + (j + 0.5) / pixels_per_m * v
// (i along the columns, j down the rows); mask 255 where the texel lies in
// one of the plane's regions and a photograph saw it, 0 elsewhere.
struct PlaneTexture {
  int plane = -1;
  Eigen::Vector3d origin = Eigen::Vector3d::Zero(), u = Eigen::Vector3d::UnitX(), v = Eigen::Vector3d::UnitY();
  double pixels_per_m = 0;
  ImageF rgb;                        // 3 channels, linear, gain-compensated
  Image8 mask;
  long long texels_in_regions = 0, texels_seen = 0;
  double offset_m = 0;               // of the texture plane from the laser's, along the normal (photometric)
  Eigen::Vector3d Texel(double i, double j) const {  // plane point at texel coordinates (centres at .5)
    return origin + (i / pixels_per_m) * u + (j / pixels_per_m) * v;
  }
  // Texture coordinates of a plane point: s across, t down the image, in [0, 1].
  Eigen::Vector2d St(const Eigen::Vector3d& x) const {
    const Eigen::Vector3d q = x - origin;
    return {q.dot(u) * pixels_per_m / rgb.width, q.dot(v) * pixels_per_m / rgb.height};
  }
  // RGBA, 8 bits: the texture with its mask as alpha.
  Image8 Rgba() const;
};

struct TextureResult {
  std::vector<PlaneTexture> planes;  // one per plane with regions
  std::vector<double> gains;         // per view: its estimated exposure gain (1 without compensation)
  long long overlap_pairs = 0;       // view pairs that share texels (gain compensation's equations)
  double seconds = 0;
};

// `occluders`: points of the scan on no plane (they hide what lies behind
// them in a photograph as the model's regions do).
TextureResult TexturePlanes(const std::vector<Plane>& planes, const std::vector<PlaneRegions>& regions,
                            const std::vector<TextureView>& views, const TextureOptions& options,
                            const std::vector<Eigen::Vector3d>& occluders = {});

}  // namespace envrecon
