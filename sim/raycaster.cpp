#include "sim/raycaster.h"

#include <embree3/rtcore.h>

#include <algorithm>
#include <stdexcept>
#include <string>
#include <variant>

#include "sim/analytic.h"

namespace envrecon::sim {
namespace {

struct AnalyticPrim {
  std::variant<SphereShape, CylinderShape, CapsuleShape, ConeShape> shape;
  int surface = -1;
};

std::optional<AnalyticHit> IntersectPrim(const AnalyticPrim& p, const Eigen::Vector3d& o, const Eigen::Vector3d& d,
                                         double t0, double t1) {
  return std::visit(
      [&](const auto& s) -> std::optional<AnalyticHit> {
        using T = std::decay_t<decltype(s)>;
        if constexpr (std::is_same_v<T, SphereShape>) return IntersectSphere(s, o, d, t0, t1);
        else if constexpr (std::is_same_v<T, CylinderShape>) return IntersectCylinder(s, o, d, t0, t1);
        else if constexpr (std::is_same_v<T, ConeShape>) return IntersectCone(s, o, d, t0, t1);
        else return IntersectCapsule(s, o, d, t0, t1);
      },
      p.shape);
}

Eigen::AlignedBox3d PrimBounds(const AnalyticPrim& p) {
  Scene tmp;
  Object o;
  std::visit([&](const auto& s) { o.shape = s; }, p.shape);
  tmp.objects.push_back(o);
  return SceneBounds(tmp);
}

void BoundsFn(const RTCBoundsFunctionArguments* args) {
  const auto* prims = static_cast<const std::vector<AnalyticPrim>*>(args->geometryUserPtr);
  const Eigen::AlignedBox3d b = PrimBounds((*prims)[args->primID]);
  // Pad by a float ulp-scale margin so the exact double test is never culled.
  const double pad = 1e-5 * (1.0 + b.max().cwiseAbs().maxCoeff());
  args->bounds_o->lower_x = static_cast<float>(b.min().x() - pad);
  args->bounds_o->lower_y = static_cast<float>(b.min().y() - pad);
  args->bounds_o->lower_z = static_cast<float>(b.min().z() - pad);
  args->bounds_o->upper_x = static_cast<float>(b.max().x() + pad);
  args->bounds_o->upper_y = static_cast<float>(b.max().y() + pad);
  args->bounds_o->upper_z = static_cast<float>(b.max().z() + pad);
}

void IntersectFn(const RTCIntersectFunctionNArguments* args) {
  const auto* prims = static_cast<const std::vector<AnalyticPrim>*>(args->geometryUserPtr);
  const AnalyticPrim& prim = (*prims)[args->primID];
  RTCRayN* rays = RTCRayHitN_RayN(args->rayhit, args->N);
  RTCHitN* hits = RTCRayHitN_HitN(args->rayhit, args->N);
  for (unsigned i = 0; i < args->N; ++i) {
    if (args->valid[i] != -1) continue;
    const Eigen::Vector3d o(RTCRayN_org_x(rays, args->N, i), RTCRayN_org_y(rays, args->N, i),
                            RTCRayN_org_z(rays, args->N, i));
    Eigen::Vector3d d(RTCRayN_dir_x(rays, args->N, i), RTCRayN_dir_y(rays, args->N, i), RTCRayN_dir_z(rays, args->N, i));
    const double len = d.norm();
    d /= len;
    const double t0 = RTCRayN_tnear(rays, args->N, i) * len, t1 = RTCRayN_tfar(rays, args->N, i) * len;
    auto h = IntersectPrim(prim, o, d, t0, t1);
    if (!h) continue;
    RTCRayN_tfar(rays, args->N, i) = static_cast<float>(h->t / len);
    RTCHitN_Ng_x(hits, args->N, i) = static_cast<float>(h->normal.x());
    RTCHitN_Ng_y(hits, args->N, i) = static_cast<float>(h->normal.y());
    RTCHitN_Ng_z(hits, args->N, i) = static_cast<float>(h->normal.z());
    RTCHitN_u(hits, args->N, i) = 0;
    RTCHitN_v(hits, args->N, i) = 0;
    RTCHitN_primID(hits, args->N, i) = args->primID;
    RTCHitN_geomID(hits, args->N, i) = args->geomID;
    RTCHitN_instID(hits, args->N, i, 0) = args->context->instID[0];
  }
}

void OccludedFn(const RTCOccludedFunctionNArguments* args) {
  const auto* prims = static_cast<const std::vector<AnalyticPrim>*>(args->geometryUserPtr);
  const AnalyticPrim& prim = (*prims)[args->primID];
  for (unsigned i = 0; i < args->N; ++i) {
    if (args->valid[i] != -1) continue;
    const Eigen::Vector3d o(RTCRayN_org_x(args->ray, args->N, i), RTCRayN_org_y(args->ray, args->N, i),
                            RTCRayN_org_z(args->ray, args->N, i));
    Eigen::Vector3d d(RTCRayN_dir_x(args->ray, args->N, i), RTCRayN_dir_y(args->ray, args->N, i),
                      RTCRayN_dir_z(args->ray, args->N, i));
    const double len = d.norm();
    if (IntersectPrim(prim, o, d / len, RTCRayN_tnear(args->ray, args->N, i) * len,
                      RTCRayN_tfar(args->ray, args->N, i) * len))
      RTCRayN_tfar(args->ray, args->N, i) = -std::numeric_limits<float>::infinity();
  }
}

void CheckDevice(RTCDevice device, const char* what) {
  const RTCError err = rtcGetDeviceError(device);
  if (err != RTC_ERROR_NONE) throw std::runtime_error(std::string("Embree error ") + std::to_string(err) + " in " + what);
}

}  // namespace

struct RayCaster::Impl {
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  unsigned tri_geom = RTC_INVALID_GEOMETRY_ID, user_geom = RTC_INVALID_GEOMETRY_ID;
  std::vector<int> tri_surface;          // triangle primID -> surface id
  std::vector<AnalyticPrim> prims;       // user primID -> shape and surface
  ~Impl() {
    if (scene) rtcReleaseScene(scene);
    if (device) rtcReleaseDevice(device);
  }
};

RayCaster::RayCaster(const Scene& scene) : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.device = rtcNewDevice("threads=1");
  if (!m.device) throw std::runtime_error("Embree: cannot create a device");
  m.scene = rtcNewScene(m.device);
  rtcSetSceneBuildQuality(m.scene, RTC_BUILD_QUALITY_HIGH);
  // Robust (watertight) triangle tests: without it a ray exactly through an
  // edge shared by two triangles (a quad's diagonal, met by a depth camera's
  // pixel grid) can slip between them and return nothing.
  rtcSetSceneFlags(m.scene, RTC_SCENE_FLAG_ROBUST);

  std::vector<Eigen::Vector3f> verts;
  std::vector<Eigen::Vector3i> tris;
  auto add_triangles = [&](const std::vector<Eigen::Vector3d>& v, const std::vector<Eigen::Vector3i>& t, int surface) {
    const int base = static_cast<int>(verts.size());
    for (const auto& p : v) verts.push_back(p.cast<float>());
    for (const auto& tri : t) {
      tris.push_back(tri + Eigen::Vector3i::Constant(base));
      m.tri_surface.push_back(surface);
    }
  };
  const std::vector<Surface> surfaces = SceneSurfaces(scene);
  for (const Surface& s : surfaces) {
    const Object& obj = scene.objects[s.object];
    surface_reflectivity_.push_back(static_cast<float>(scene.materials.at(obj.material).reflectivity));
    if (s.planar) {
      add_triangles(s.polygon, TriangulatePolygon(s.polygon), s.id);
    } else if (auto* mesh = std::get_if<MeshShape>(&obj.shape)) {
      add_triangles(mesh->vertices, mesh->triangles, s.id);
    } else if (auto* sp = std::get_if<SphereShape>(&obj.shape)) {
      m.prims.push_back({*sp, s.id});
    } else if (auto* cy = std::get_if<CylinderShape>(&obj.shape)) {
      m.prims.push_back({*cy, s.id});
    } else if (auto* ca = std::get_if<CapsuleShape>(&obj.shape)) {
      m.prims.push_back({*ca, s.id});
    } else if (auto* co = std::get_if<ConeShape>(&obj.shape)) {
      m.prims.push_back({*co, s.id});
    }
  }
  if (!tris.empty()) {
    RTCGeometry g = rtcNewGeometry(m.device, RTC_GEOMETRY_TYPE_TRIANGLE);
    auto* vb = static_cast<float*>(
        rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), verts.size()));
    for (size_t i = 0; i < verts.size(); ++i)
      for (int k = 0; k < 3; ++k) vb[3 * i + k] = verts[i][k];
    auto* ib = static_cast<unsigned*>(
        rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned), tris.size()));
    for (size_t i = 0; i < tris.size(); ++i)
      for (int k = 0; k < 3; ++k) ib[3 * i + k] = static_cast<unsigned>(tris[i][k]);
    rtcCommitGeometry(g);
    m.tri_geom = rtcAttachGeometry(m.scene, g);
    rtcReleaseGeometry(g);
  }
  if (!m.prims.empty()) {
    RTCGeometry g = rtcNewGeometry(m.device, RTC_GEOMETRY_TYPE_USER);
    rtcSetGeometryUserPrimitiveCount(g, static_cast<unsigned>(m.prims.size()));
    rtcSetGeometryUserData(g, &m.prims);
    rtcSetGeometryBoundsFunction(g, BoundsFn, nullptr);
    rtcSetGeometryIntersectFunction(g, IntersectFn);
    rtcSetGeometryOccludedFunction(g, OccludedFn);
    rtcCommitGeometry(g);
    m.user_geom = rtcAttachGeometry(m.scene, g);
    rtcReleaseGeometry(g);
  }
  rtcCommitScene(m.scene);
  CheckDevice(m.device, "scene build");
}

RayCaster::~RayCaster() = default;

namespace {
void FillHit(const RTCRayHit& rh, const RayCaster::Impl& m, const std::vector<float>& refl, RayHit& out) {
  out = RayHit{};
  if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return;
  out.hit = true;
  out.t = rh.ray.tfar;
  out.surface = rh.hit.geomID == m.tri_geom ? m.tri_surface[rh.hit.primID] : m.prims[rh.hit.primID].surface;
  Eigen::Vector3d n(rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z);
  n.normalize();
  const Eigen::Vector3d dir(rh.ray.dir_x, rh.ray.dir_y, rh.ray.dir_z);
  if (n.dot(dir) > 0) n = -n;
  out.normal = n;
  out.reflectivity = refl[out.surface];
}
}  // namespace

RayHit RayCaster::Cast(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir, double t_max, double t_min) const {
  RayHit out;
  const float o[3] = {static_cast<float>(origin.x()), static_cast<float>(origin.y()), static_cast<float>(origin.z())};
  const float d[3] = {static_cast<float>(dir.x()), static_cast<float>(dir.y()), static_cast<float>(dir.z())};
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  RTCRayHit rh{};
  rh.ray.org_x = o[0]; rh.ray.org_y = o[1]; rh.ray.org_z = o[2];
  rh.ray.dir_x = d[0]; rh.ray.dir_y = d[1]; rh.ray.dir_z = d[2];
  rh.ray.tnear = static_cast<float>(t_min);
  rh.ray.tfar = static_cast<float>(t_max);
  rh.ray.mask = 0xFFFFFFFFu;
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(impl_->scene, &ctx, &rh);
  FillHit(rh, *impl_, surface_reflectivity_, out);
  return out;
}

void RayCaster::CastMany(const float* origins, const float* dirs, size_t n, double t_max, RayHit* out) const {
  // Packets of 16: the sub-rays of neighbouring beams are coherent, and
  // Embree traverses them together (rtcIntersect16).
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  alignas(64) RTCRayHit16 rh;
  alignas(64) int valid[16];
  for (size_t base = 0; base < n; base += 16) {
    const size_t m = std::min<size_t>(16, n - base);
    for (size_t k = 0; k < 16; ++k) {
      const size_t i = base + std::min(k, m - 1);  // pad with a copy of the last ray
      valid[k] = k < m ? -1 : 0;
      rh.ray.org_x[k] = origins[3 * i];
      rh.ray.org_y[k] = origins[3 * i + 1];
      rh.ray.org_z[k] = origins[3 * i + 2];
      rh.ray.dir_x[k] = dirs[3 * i];
      rh.ray.dir_y[k] = dirs[3 * i + 1];
      rh.ray.dir_z[k] = dirs[3 * i + 2];
      rh.ray.tnear[k] = 1e-6f;
      rh.ray.tfar[k] = static_cast<float>(t_max);
      rh.ray.time[k] = 0.0f;
      rh.ray.mask[k] = 0xFFFFFFFFu;
      rh.ray.id[k] = static_cast<unsigned>(k);
      rh.ray.flags[k] = 0;
      rh.hit.geomID[k] = RTC_INVALID_GEOMETRY_ID;
      rh.hit.instID[0][k] = RTC_INVALID_GEOMETRY_ID;
    }
    rtcIntersect16(valid, impl_->scene, &ctx, &rh);
    for (size_t k = 0; k < m; ++k) {
      RTCRayHit one{};
      one.ray.dir_x = rh.ray.dir_x[k];
      one.ray.dir_y = rh.ray.dir_y[k];
      one.ray.dir_z = rh.ray.dir_z[k];
      one.ray.tfar = rh.ray.tfar[k];
      one.hit.geomID = rh.hit.geomID[k];
      one.hit.primID = rh.hit.primID[k];
      one.hit.Ng_x = rh.hit.Ng_x[k];
      one.hit.Ng_y = rh.hit.Ng_y[k];
      one.hit.Ng_z = rh.hit.Ng_z[k];
      FillHit(one, *impl_, surface_reflectivity_, out[base + k]);
    }
  }
}

}  // namespace envrecon::sim
