// Camera files in OpenCV's FileStorage YAML (camera_matrix,
// distortion_coefficients, image_width, image_height: what OpenCV's own
// tools and ROS camera_calibration read), with what the calibration reports
// beside them: the views' extrinsics and errors, and for Tsai's method his
// own f, kappa1, sx, R, T and the paper's eq. 9 matrix. The only place that
// writes or reads them.
#pragma once

#include <Eigen/Geometry>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "recon/calib/planar_calib.h"
#include "recon/calib/tsai.h"
#include "recon/data/camera.h"

namespace envrecon {

// OpenCV's (k1, k2) closest to a Tsai camera's kappa1 over the image (the
// two radial models differ): least squares over 200 radii up to the image's
// corner; the largest deviation in pixels if asked.
Eigen::Vector2d FitOpenCvRadial(const TsaiCamera& camera, int width, int height, double* max_error_px = nullptr);

// A Tsai calibration of one view (`points_file`, `points` control points).
std::string TsaiCameraFile(const TsaiResult& result, int width, int height, const std::string& points_file, size_t points,
                           bool willson);

// A planar calibration of views named by `names` (under `name_key`:
// points_file or image) with their point counts; against the true camera
// where there is one.
std::string PlanarCameraFile(const PlanarCalibration& result, int width, int height, const std::vector<std::string>& names,
                             const std::vector<size_t>& points, const std::string& name_key,
                             const std::optional<PinholeCamera>& truth = std::nullopt);

// The true camera of rendered target photographs (`envrecon target`): the
// camera, the board, and each photograph's pose (camera_from_target, metres).
struct TargetPhotograph {
  std::string image;
  Eigen::Isometry3d camera_from_target = Eigen::Isometry3d::Identity();
};
std::string TrueCameraFile(const PinholeCamera& camera, int cols, int rows, double square_mm, uint64_t seed,
                           const std::vector<TargetPhotograph>& photographs);

// A camera file's pinhole camera (camera_matrix, the first two distortion
// coefficients, the image size); InputError naming the file when it is not
// one. nullopt when the file does not exist.
std::optional<PinholeCamera> ReadCameraFile(const std::filesystem::path& file);

}  // namespace envrecon
