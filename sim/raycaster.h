// Ray queries against a scene (Embree 3): a pure query of constant geometry,
// as MuJoCo's mj_ray is. Thread-safe for concurrent Cast calls.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <vector>

#include "sim/scene.h"

namespace envrecon::sim {

struct RayHit {
  bool hit = false;
  double t = 0;                 // distance along the unit direction, metres
  int surface = -1;             // ground-truth surface id (SceneSurfaces order)
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();  // unit geometric normal, facing the ray origin
  float reflectivity = 0;       // of the surface's material
};

class RayCaster {
 public:
  explicit RayCaster(const Scene& scene);
  ~RayCaster();
  RayCaster(const RayCaster&) = delete;
  RayCaster& operator=(const RayCaster&) = delete;

  // First hit of origin + t * dir for t in (t_min, t_max); dir must be unit.
  RayHit Cast(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir, double t_max, double t_min = 1e-6) const;

  // Casts n rays at once (origins and unit directions, float xyz triples);
  // coherent bundles (the sub-rays of one beam) go faster this way.
  void CastMany(const float* origins, const float* dirs, size_t n, double t_max, RayHit* out) const;

  int surface_count() const { return static_cast<int>(surface_reflectivity_.size()); }

  struct Impl;  // opaque: the Embree handles

 private:
  std::unique_ptr<Impl> impl_;
  std::vector<float> surface_reflectivity_;
};

}  // namespace envrecon::sim
