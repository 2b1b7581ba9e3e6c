// The spherical mosaic of one station (the paper's section III.B.5, eq. 15,
// Fig. 10 and Figs. 19-22): the photographs the pan-tilt unit took from one
// station are projected onto a sphere centred on the camera's optical
// centre and stitched on the (theta, phi) plane.
//
// theta is the horizontal sweep angle (about the station's vertical axis,
// 0 along the robot's forward axis, positive to its left) and phi the
// vertical one (elevation, 0 on the horizon, positive up). The (theta, phi)
// plane is sampled on a regular grid (an equirectangular image, which
// ordinary panorama viewers show): column i is theta_max - (i + 0.5) dtheta
// (so the image reads left to right as a viewer inside the sphere sees it)
// and row j is phi_max - (j + 0.5) dphi.
//
// The sphere's radius R and the grid's discretisation are the paper's
// settings ("the sphere radius and the image discretization largely affect
// results", section IV): R is given in pixels of the photographs' image
// plane (R = f, the focal length, puts one photograph pixel at the optical
// axis on one unit of the sphere) and the grid steps in units of the sphere
// (a step of s at radius R is s / R radians), so the mosaic's angular
// resolution is step / R. Eq. 15 maps a photograph's pixel to (theta, phi)
// through the pan-tilt angles; here every mosaic pixel's direction is taken
// back into each photograph through its calibrated camera model (lens
// distortion included) and its pose, which for an ideal pan-tilt unit is
// eq. 15's inverse, and for a real one also holds where the camera's centre
// is off the pan and tilt axes. The photographs' orientations are the ones
// the mosaic alignment refined (recon/texture/view_refine.h: the
// Levenberg-Marquardt luminance alignment of eq. 10-13 on neighbouring
// photographs, the one the plane mosaics use), their exposures are divided
// by the gains the plane textures' gain compensation estimated, and
// overlapping photographs are blended with eq. 14's pyramidal weight.
#pragma once

#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "recon/io/image_io.h"
#include "recon/texture/texture.h"

namespace envrecon {

struct SphereMosaicOptions {
  // R, in photograph pixels (0: the camera's focal length fx).
  double radius_px = 0;
  // The grid's steps on the sphere of radius R, in its units (1: one
  // photograph pixel at the optical axis when R = f).
  double theta_step = 1.0, phi_step = 1.0;
  double border_px = 2.0;        // photograph pixels this close to the border are not used
  int max_side_px = 8192;        // the panorama's longest side (the steps grow to fit)
  int threads = 0;               // 0: all cores
  void Check() const;            // throws OptionError
};

struct SphereMosaic {
  std::string station;           // the station's name
  std::vector<int> views;        // the photographs stitched (indices into the views given)
  // The sphere's frame: centre at the mean optical centre of the views,
  // axes x forward, y left, z up (the station's robot frame turned about
  // the world's vertical only).
  Eigen::Isometry3d world_from_sphere = Eigen::Isometry3d::Identity();
  double radius_px = 0;
  double theta_max = 0, phi_max = 0;  // the top left corner of the grid, rad
  double dtheta = 0, dphi = 0;        // rad per column and per row
  ImageF rgb;                         // 3 channels, linear, gain-compensated
  Image8 mask;                        // 255 where a photograph saw the direction
  // The scan's least range from the centre in cells of depth_factor x
  // depth_factor grid pixels (about half a degree), infinity where no
  // point fell; empty without scene points.
  ImageF depth;
  int depth_factor = 1;
  double seconds = 0;

  // The unit direction (world frame) of grid coordinates (i, j) (pixel
  // centres at .5), and the grid coordinates of a world point's direction.
  Eigen::Vector3d Direction(double i, double j) const;
  Eigen::Vector2d GridOf(const Eigen::Vector3d& world_point) const;
  // Texture coordinates of a world point: s across, t down, in [0, 1]
  // (s wraps around where the mosaic spans the whole circle).
  Eigen::Vector2d St(const Eigen::Vector3d& world_point) const;
  bool FullCircle() const { return rgb.width * dtheta > 2 * 3.14159265358979 - 1e-9; }
  Image8 Rgba() const;                // the mosaic with its mask as alpha
  // The mosaic's colour in a world direction (bilinear; across the seam
  // where it closes the circle); false where a photograph did not see it.
  bool Sample(const Eigen::Vector3d& world_direction, Eigen::Vector3f& out) const;
  // Whether the photographs cannot see a world point: a scan point in its
  // depth cell lies more than `tolerance_m` nearer
  // the centre (an occluder between the camera and it). False without depth.
  bool Occluded(const Eigen::Vector3d& world_point, double tolerance_m) const;
  // Whether a world point's direction is inside the grid and a photograph saw it.
  bool Seen(const Eigen::Vector3d& world_point) const;
};

// (theta, phi) of a direction in the sphere's frame (x forward, y left, z up).
Eigen::Vector2d SphereAngles(const Eigen::Vector3d& direction);
Eigen::Vector3d SphereDirection(double theta, double phi);

// The mosaic of `views` (one station's photographs, with their refined
// poses) on the sphere centred on their optical centre; `gains` per view
// (empty: 1), `up` the world's vertical, `forward` the station's forward
// axis (made horizontal). `scene_points` (the scan's points, any frame
// order) give each direction its depth: the point a mosaic pixel shows is
// taken at that depth into each photograph, so photographs whose optical
// centres are apart (a pan-tilt unit whose camera is off its axes) agree
// without parallax; empty, every direction is taken at infinity.
// OptionError for no views or bad options.
SphereMosaic StitchSphere(const std::vector<TextureView>& views, const std::vector<int>& station_views,
                          const std::vector<double>& gains, const Eigen::Vector3d& forward,
                          const SphereMosaicOptions& options, const std::vector<Eigen::Vector3d>& scene_points = {},
                          const std::string& station = "");

}  // namespace envrecon
