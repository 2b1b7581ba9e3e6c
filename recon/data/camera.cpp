#include "recon/data/camera.h"

#include <cmath>

#include "recon/base/error.h"

namespace envrecon {

bool PinholeCamera::Project(const Eigen::Vector3d& p, Eigen::Vector2d& pixel) const {
  if (!(p.z() > 0)) return false;
  const Eigen::Vector2d d = Distort({p.x() / p.z(), p.y() / p.z()});
  pixel = {fx * d.x() + cx, fy * d.y() + cy};
  return true;
}

Eigen::Vector2d PinholeCamera::Distort(const Eigen::Vector2d& u) const {
  const double r2 = u.squaredNorm();
  return u * (1 + k1 * r2 + k2 * r2 * r2);
}

Eigen::Vector2d PinholeCamera::Undistort(const Eigen::Vector2d& d) const {
  // x = x' / (1 + k1 r^2 + k2 r^4) with r from the current x (OpenCV's
  // undistortPoints does the same), a contraction for moderate distortion.
  Eigen::Vector2d u = d;
  for (int it = 0; it < 50; ++it) {
    const double r2 = u.squaredNorm();
    const Eigen::Vector2d next = d / (1 + k1 * r2 + k2 * r2 * r2);
    if ((next - u).squaredNorm() < 1e-26) return next;
    u = next;
  }
  return u;
}

Eigen::Vector3d PinholeCamera::Ray(const Eigen::Vector2d& pixel) const {
  const Eigen::Vector2d u = Undistort({(pixel.x() - cx) / fx, (pixel.y() - cy) / fy});
  return {u.x(), u.y(), 1.0};
}

void PinholeCamera::Check() const {
  if (!(fx > 0) || !(fy > 0) || !std::isfinite(fx) || !std::isfinite(fy))
    throw OptionError("camera: fx and fy must be positive");
  if (!std::isfinite(cx) || !std::isfinite(cy) || !std::isfinite(k1) || !std::isfinite(k2))
    throw OptionError("camera: cx, cy, k1, k2 must be finite");
  if (width <= 0 || height <= 0 || width > 16384 || height > 16384)
    throw OptionError("camera: the image size must be in [1, 16384]");
  // The distortion must stay monotonic over the image: d(r (1 + k1 r^2 + k2 r^4))/dr > 0.
  const double xs = std::max(cx, width - cx) / fx, ys = std::max(cy, height - cy) / fy;
  const double r2 = xs * xs + ys * ys;
  if (!(1 + 3 * k1 * r2 + 5 * k2 * r2 * r2 > 0.1))
    throw OptionError("camera: k1, k2 fold the image over (the distortion is not monotonic within it)");
}

Eigen::Isometry3d PanTiltInfo::DefaultHeadFromCamera() {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear().col(0) = -Eigen::Vector3d::UnitY();  // camera x (right) = head -y
  t.linear().col(1) = -Eigen::Vector3d::UnitZ();  // camera y (down) = head -z
  t.linear().col(2) = Eigen::Vector3d::UnitX();   // camera z (forward) = head x
  return t;
}

void PanTiltInfo::Check() const {
  camera.Check();
  for (const Eigen::Isometry3d* t : {&scanner_from_ptu, &head_from_camera}) {
    if (!t->matrix().allFinite()) throw OptionError("pan-tilt: transforms must be finite");
    if (!((t->linear().transpose() * t->linear() - Eigen::Matrix3d::Identity()).norm() < 1e-6))
      throw OptionError("pan-tilt: rotations must be orthonormal");
  }
}

Eigen::Isometry3d ScannerFromCamera(const PanTiltInfo& ptu, double pan, double tilt) {
  Eigen::Isometry3d head = Eigen::Isometry3d::Identity();
  head.linear() = (Eigen::AngleAxisd(pan, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(-tilt, Eigen::Vector3d::UnitY()))
                      .toRotationMatrix();
  return ptu.scanner_from_ptu * head * ptu.head_from_camera;
}

}  // namespace envrecon
