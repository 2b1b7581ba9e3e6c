#include "sim/webcam.h"

#include <GL/osmesa.h>
#include <GL/gl.h>
#include <GL/glext.h>
#include <dlfcn.h>

#include <cmath>
#include <numbers>
#include <random>
#include <stdexcept>

#include "recon/base/error.h"
#include "sim/analytic.h"
#include "sim/texture.h"

// The OSMesa and OpenGL 1.x functions the webcam calls.
#define ENVRECON_MESA_FUNCTIONS(X) \
  X(OSMesaCreateContextAttribs) X(OSMesaMakeCurrent) X(OSMesaDestroyContext) \
  X(OSMesaGetProcAddress) X(glGenTextures) X(glBindTexture) X(glTexParameteri) \
  X(glTexImage2D) X(glViewport) X(glClearColor) X(glClear) X(glEnable) \
  X(glDisable) X(glCullFace) X(glFrontFace) X(glTexEnvi) X(glMatrixMode) X(glLoadIdentity) X(glFrustum) \
  X(glLoadMatrixd) X(glColor3d) X(glBegin) X(glTexCoord2f) X(glVertex3f) X(glEnd) \
  X(glFinish) X(glReadPixels)

namespace envrecon::sim {
namespace {

// OSMesa (and through it LLVM) is loaded when the first webcam is made,
// not linked: linked, it added 0.06 s to the start of every command.
struct MesaApi {
#define ENVRECON_MESA_FUNCTION(name) decltype(&::name) name = nullptr;
  ENVRECON_MESA_FUNCTIONS(ENVRECON_MESA_FUNCTION)
#undef ENVRECON_MESA_FUNCTION
};

const MesaApi& Mesa() {
  static const MesaApi api = [] {
    // The soname Debian 12's libosmesa6 installs (libOSMesa.so.8).
    void* h = ::dlopen("libOSMesa.so.8", RTLD_NOW | RTLD_LOCAL);
    if (!h) {
      const char* why = ::dlerror();
      throw std::runtime_error(std::string("OSMesa: cannot load libOSMesa.so.8 (") + (why ? why : "not found") +
                               "); scripts/install-deps installs it");
    }
    MesaApi a;
#define ENVRECON_MESA_FUNCTION(name)                                                              \
  a.name = reinterpret_cast<decltype(&::name)>(::dlsym(h, #name));                                \
  if (!a.name) throw std::runtime_error("OSMesa: libOSMesa.so.8 has no " #name);
    ENVRECON_MESA_FUNCTIONS(ENVRECON_MESA_FUNCTION)
#undef ENVRECON_MESA_FUNCTION
    return a;
  }();
  return api;
}


struct Vertex {
  Eigen::Vector3f p;
  Eigen::Vector2f st;
};
struct Batch {  // triangles of one material
  int material = 0;
  std::vector<Vertex> vertices;  // 3 per triangle
};

// Free-form shapes as triangle fans and strips (their texture coordinates
// from the material's world map like any surface).
void Tessellate(const Shape& shape, std::vector<Eigen::Vector3d>& out) {
  constexpr int kSeg = 48, kRings = 24;
  constexpr double kPi = std::numbers::pi;
  auto quad = [&](const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c, const Eigen::Vector3d& d) {
    out.insert(out.end(), {a, b, c, a, c, d});
  };
  auto frame = [](const Eigen::Vector3d& axis, Eigen::Vector3d& u, Eigen::Vector3d& v) {
    u = axis.unitOrthogonal();
    v = axis.cross(u);
  };
  // A surface of revolution about `axis` through `base`: radius r(s), height h(s), s in [0, 1].
  auto revolve = [&](const Eigen::Vector3d& base, const Eigen::Vector3d& axis, auto profile) {
    Eigen::Vector3d u, v;
    frame(axis, u, v);
    for (int i = 0; i < kRings; ++i)
      for (int j = 0; j < kSeg; ++j) {
        auto at = [&](int ii, int jj) {
          const auto [r, h] = profile(static_cast<double>(ii) / kRings);
          const double a = 2 * kPi * jj / kSeg;
          return Eigen::Vector3d(base + h * axis + r * (std::cos(a) * u + std::sin(a) * v));
        };
        quad(at(i, j), at(i, j + 1), at(i + 1, j + 1), at(i + 1, j));
      }
  };
  if (auto* s = std::get_if<SphereShape>(&shape)) {
    revolve(s->center, Eigen::Vector3d::UnitZ(), [&](double t) {
      const double a = kPi * (t - 0.5);
      return std::pair{s->radius * std::cos(a), s->radius * std::sin(a)};
    });
  } else if (auto* c = std::get_if<CylinderShape>(&shape)) {
    revolve(c->base, c->axis, [&](double t) {
      // Cap, wall, cap: the profile runs in from the rim on both ends.
      if (t < 0.1) return std::pair{c->radius * t / 0.1, 0.0};
      if (t > 0.9) return std::pair{c->radius * (1 - t) / 0.1, c->height};
      return std::pair{c->radius, c->height * (t - 0.1) / 0.8};
    });
  } else if (auto* co = std::get_if<ConeShape>(&shape)) {
    revolve(co->base, co->axis, [&](double t) {
      if (t < 0.1) return std::pair{co->radius * t / 0.1, 0.0};
      if (t > 0.9) return std::pair{co->top_radius * (1 - t) / 0.1, co->height};
      const double u = (t - 0.1) / 0.8;
      return std::pair{co->radius + (co->top_radius - co->radius) * u, co->height * u};
    });
  } else if (auto* k = std::get_if<CapsuleShape>(&shape)) {
    const Eigen::Vector3d axis = (k->p1 - k->p0).normalized();
    const double len = (k->p1 - k->p0).norm();
    revolve(k->p0, axis, [&](double t) {
      if (t < 0.4) {
        const double a = kPi / 2 * (t / 0.4 - 1);
        return std::pair{k->radius * std::cos(a), k->radius * std::sin(a)};
      }
      if (t > 0.6) {
        const double a = kPi / 2 * ((t - 0.6) / 0.4);
        return std::pair{k->radius * std::cos(a), len + k->radius * std::sin(a)};
      }
      return std::pair{k->radius, len * (t - 0.4) / 0.2};
    });
  }
}

}  // namespace

void WebcamNoise::Check() const {
  if (!(sigma >= 0 && sigma < 1)) throw OptionError("camera.noise_sigma must be in [0, 1)");
}

struct Webcam::Impl {
  OSMesaContext ctx = nullptr;
  int canvas_w = 0, canvas_h = 0, ss = 1;
  double x0 = 0, y0 = 0, step = 0;            // canvas: normalised undistorted x0 + (col + 0.5) step, likewise y
  mutable std::vector<float> buffer;          // RGBA float, bottom row first
  std::vector<Batch> batches;
  std::vector<GLuint> textures;               // per material, 0 if none
  std::vector<Eigen::Vector3d> colours;
  std::vector<bool> front_only;               // per material
  std::vector<Eigen::Vector2f> map;           // per image pixel: its canvas position (pixels, 1x)
  ~Impl() {
    if (ctx) Mesa().OSMesaDestroyContext(ctx);
  }
  void MakeCurrent() const {
    if (!Mesa().OSMesaMakeCurrent(ctx, buffer.data(), GL_FLOAT, canvas_w * ss, canvas_h * ss))
      throw std::runtime_error("OSMesa: cannot make the context current");
  }
};

Webcam::Webcam(const Scene& scene, const PinholeCamera& camera, int supersample) : camera_(camera), impl_(std::make_unique<Impl>()) {
  camera_.Check();
  if (supersample < 1 || supersample > 4) throw OptionError("camera.supersample must be in [1, 4]");
  Impl& m = *impl_;
  m.ss = supersample;
  // The undistorted canvas covers every image pixel's ray, one canvas pixel
  // per image pixel at the centre.
  double xmin = 1e9, xmax = -1e9, ymin = 1e9, ymax = -1e9;
  auto extend = [&](double px, double py) {
    const Eigen::Vector2d u = camera_.Undistort({(px - camera_.cx) / camera_.fx, (py - camera_.cy) / camera_.fy});
    xmin = std::min(xmin, u.x()), xmax = std::max(xmax, u.x()), ymin = std::min(ymin, u.y()), ymax = std::max(ymax, u.y());
  };
  for (int x = 0; x <= camera_.width; x += 4) extend(x - 0.5, -0.5), extend(x - 0.5, camera_.height - 0.5);
  for (int y = 0; y <= camera_.height; y += 4) extend(-0.5, y - 0.5), extend(camera_.width - 0.5, y - 0.5);
  m.step = 1.0 / camera_.fx;
  m.x0 = xmin - 2 * m.step, m.y0 = ymin - 2 * m.step;
  m.canvas_w = static_cast<int>(std::ceil((xmax - xmin) / m.step)) + 4;
  m.canvas_h = static_cast<int>(std::ceil((ymax - ymin) / m.step)) + 4;
  m.map.resize(static_cast<size_t>(camera_.width) * camera_.height);
  for (int y = 0; y < camera_.height; ++y)
    for (int x = 0; x < camera_.width; ++x) {
      const Eigen::Vector2d u = camera_.Undistort({(x - camera_.cx) / camera_.fx, (y - camera_.cy) / camera_.fy});
      m.map[static_cast<size_t>(y) * camera_.width + x] =
          Eigen::Vector2f(static_cast<float>((u.x() - m.x0) / m.step - 0.5), static_cast<float>((u.y() - m.y0) / m.step - 0.5));
    }
  m.buffer.assign(static_cast<size_t>(m.canvas_w) * m.ss * m.canvas_h * m.ss * 4, 0.0f);
  const int attribs[] = {OSMESA_FORMAT, OSMESA_RGBA, OSMESA_DEPTH_BITS, 24, OSMESA_PROFILE, OSMESA_COMPAT_PROFILE,
                         OSMESA_CONTEXT_MAJOR_VERSION, 3, OSMESA_CONTEXT_MINOR_VERSION, 0, 0};
  m.ctx = Mesa().OSMesaCreateContextAttribs(attribs, nullptr);
  if (!m.ctx) throw std::runtime_error("OSMesa: cannot create an OpenGL 3.0 compatibility context");
  m.MakeCurrent();

  const SceneTextures textures(scene);
  m.textures.assign(scene.materials.size(), 0);
  m.colours.resize(scene.materials.size());
  m.front_only.resize(scene.materials.size());
  for (size_t k = 0; k < scene.materials.size(); ++k) {
    m.colours[k] = scene.materials[k].color;
    m.front_only[k] = scene.materials[k].front_only;
    const ImageF& img = textures.Image(static_cast<int>(k));
    if (img.empty()) continue;
    std::vector<float> rgb(static_cast<size_t>(img.width) * img.height * 3);
    for (int y = 0; y < img.height; ++y)
      for (int x = 0; x < img.width; ++x)
        for (int c = 0; c < 3; ++c) rgb[(static_cast<size_t>(y) * img.width + x) * 3 + c] = img.at(x, y, std::min(c, img.channels - 1));
    Mesa().glGenTextures(1, &m.textures[k]);
    Mesa().glBindTexture(GL_TEXTURE_2D, m.textures[k]);
    Mesa().glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_REPEAT);
    Mesa().glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_REPEAT);
    Mesa().glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR_MIPMAP_LINEAR);
    Mesa().glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
    Mesa().glTexImage2D(GL_TEXTURE_2D, 0, GL_RGB32F, img.width, img.height, 0, GL_RGB, GL_FLOAT, rgb.data());
    auto generate = reinterpret_cast<void (*)(GLenum)>(Mesa().OSMesaGetProcAddress("glGenerateMipmap"));
    if (!generate) throw std::runtime_error("OSMesa: no glGenerateMipmap");
    generate(GL_TEXTURE_2D);
  }
  // Geometry by material; texture coordinates from the world map (affine on
  // each planar face, so OpenGL's perspective-correct interpolation is exact).
  std::vector<int> batch_of(scene.materials.size(), -1);
  auto add = [&](int material, const std::vector<Eigen::Vector3d>& tri_vertices) {
    if (batch_of[material] < 0) batch_of[material] = static_cast<int>(m.batches.size()), m.batches.push_back({material, {}});
    Batch& b = m.batches[batch_of[material]];
    for (const auto& p : tri_vertices) {
      Eigen::Vector2f st = Eigen::Vector2f::Zero();
      if (scene.materials[material].texture) st = textures.Coordinates(material, p).cast<float>();
      b.vertices.push_back({p.cast<float>(), st});
    }
  };
  for (const Surface& s : SceneSurfaces(scene)) {
    const Object& obj = scene.objects[s.object];
    std::vector<Eigen::Vector3d> tv;
    if (s.planar) {
      for (const auto& t : TriangulatePolygon(s.polygon)) tv.insert(tv.end(), {s.polygon[t[0]], s.polygon[t[1]], s.polygon[t[2]]});
    } else if (auto* mesh = std::get_if<MeshShape>(&obj.shape)) {
      if (scene.materials[obj.material].texture && mesh->corner_uv.size() == 3 * mesh->triangles.size() && !mesh->triangles.empty()) {
        // Mapped by its own texture coordinates.
        const int material = obj.material;
        if (batch_of[material] < 0) batch_of[material] = static_cast<int>(m.batches.size()), m.batches.push_back({material, {}});
        Batch& b = m.batches[batch_of[material]];
        for (size_t t = 0; t < mesh->triangles.size(); ++t)
          for (int c = 0; c < 3; ++c)
            b.vertices.push_back({mesh->vertices[mesh->triangles[t][c]].cast<float>(), mesh->corner_uv[3 * t + c].cast<float>()});
        continue;
      }
      for (const auto& t : mesh->triangles) tv.insert(tv.end(), {mesh->vertices[t[0]], mesh->vertices[t[1]], mesh->vertices[t[2]]});
    } else {
      Tessellate(obj.shape, tv);
    }
    add(obj.material, tv);
  }
}

Webcam::~Webcam() = default;

void Webcam::Draw(const Eigen::Isometry3d& world_from_camera) const {
  const Impl& m = *impl_;
  m.MakeCurrent();
  const MesaApi& gl = Mesa();  // once, not per vertex
  const int W = m.canvas_w * m.ss, H = m.canvas_h * m.ss;
  gl.glViewport(0, 0, W, H);
  gl.glClearColor(0, 0, 0, 1);
  gl.glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
  gl.glEnable(GL_DEPTH_TEST);
  gl.glDisable(GL_LIGHTING);
  // The view below is a rotation of the optical frame (y and z both
  // flipped), so counter-clockwise seen from the camera stays
  // counter-clockwise in the window: OpenGL's front faces.
  gl.glFrontFace(GL_CCW);
  gl.glCullFace(GL_BACK);
  gl.glTexEnvi(GL_TEXTURE_ENV, GL_TEXTURE_ENV_MODE, GL_MODULATE);
  // OpenGL's eye looks down -z with y up: x_gl = x, y_gl = -y, z_gl = -z of
  // the optical frame. The frustum spans the canvas; its bottom row is y_cv max.
  const double near = kNear, far = kFar;
  const double x1 = m.x0 + m.canvas_w * m.step, y1 = m.y0 + m.canvas_h * m.step;
  gl.glMatrixMode(GL_PROJECTION);
  gl.glLoadIdentity();
  gl.glFrustum(m.x0 * near, x1 * near, -y1 * near, -m.y0 * near, near, far);
  Eigen::Matrix4d view = world_from_camera.inverse().matrix();
  view.row(1) *= -1.0;
  view.row(2) *= -1.0;
  gl.glMatrixMode(GL_MODELVIEW);
  gl.glLoadMatrixd(view.data());  // column-major, as Eigen stores it
  for (const Batch& b : m.batches) {
    const GLuint tex = m.textures[b.material];
    if (tex) gl.glEnable(GL_TEXTURE_2D), gl.glBindTexture(GL_TEXTURE_2D, tex);
    else gl.glDisable(GL_TEXTURE_2D);
    if (m.front_only[b.material]) gl.glEnable(GL_CULL_FACE);
    else gl.glDisable(GL_CULL_FACE);
    const Eigen::Vector3d& c = m.colours[b.material];
    gl.glColor3d(c.x(), c.y(), c.z());
    gl.glBegin(GL_TRIANGLES);
    for (const Vertex& v : b.vertices) {
      gl.glTexCoord2f(v.st.x(), v.st.y());
      gl.glVertex3f(v.p.x(), v.p.y(), v.p.z());
    }
    gl.glEnd();
  }
  gl.glFinish();
}

ImageF Webcam::Render(const Eigen::Isometry3d& world_from_camera, double gain, ImageF* depth) const {
  Draw(world_from_camera);
  if (depth) *depth = ReadDepth();
  const Impl& m = *impl_;
  const int W = m.canvas_w * m.ss, H = m.canvas_h * m.ss;
  // Average the supersampled canvas down (rows top first), then resample
  // through the distortion.
  std::vector<float> canvas(static_cast<size_t>(m.canvas_w) * m.canvas_h * 3, 0.0f);
  const float inv = 1.0f / static_cast<float>(m.ss * m.ss);
  for (int r = 0; r < m.canvas_h; ++r)
    for (int c = 0; c < m.canvas_w; ++c)
      for (int k = 0; k < 3; ++k) {
        float sum = 0;
        for (int i = 0; i < m.ss; ++i)
          for (int j = 0; j < m.ss; ++j) sum += m.buffer[(static_cast<size_t>(H - 1 - (r * m.ss + i)) * W + c * m.ss + j) * 4 + k];
        canvas[(static_cast<size_t>(r) * m.canvas_w + c) * 3 + k] = sum * inv;
      }
  ImageF out(camera_.width, camera_.height, 3);
  const float g = static_cast<float>(gain);
  for (int y = 0; y < camera_.height; ++y)
    for (int x = 0; x < camera_.width; ++x) {
      const Eigen::Vector2f q = m.map[static_cast<size_t>(y) * camera_.width + x];
      const int qx = static_cast<int>(std::floor(q.x())), qy = static_cast<int>(std::floor(q.y()));
      const float ax = q.x() - static_cast<float>(qx), ay = q.y() - static_cast<float>(qy);
      for (int k = 0; k < 3; ++k) {
        auto at = [&](int cx, int cy) {
          cx = std::clamp(cx, 0, m.canvas_w - 1), cy = std::clamp(cy, 0, m.canvas_h - 1);
          return canvas[(static_cast<size_t>(cy) * m.canvas_w + cx) * 3 + k];
        };
        const float a = at(qx, qy) + ax * (at(qx + 1, qy) - at(qx, qy));
        const float b = at(qx, qy + 1) + ax * (at(qx + 1, qy + 1) - at(qx, qy + 1));
        out.at(x, y, k) = g * (a + ay * (b - a));
      }
    }
  return out;
}

ImageF Webcam::RenderDepth(const Eigen::Isometry3d& world_from_camera) const {
  Draw(world_from_camera);
  return ReadDepth();
}

ImageF Webcam::ReadDepth() const {
  const Impl& m = *impl_;
  const MesaApi& gl = Mesa();
  const int W = m.canvas_w * m.ss, H = m.canvas_h * m.ss;
  std::vector<float> window(static_cast<size_t>(W) * H);
  gl.glReadPixels(0, 0, W, H, GL_DEPTH_COMPONENT, GL_FLOAT, window.data());
  // Per canvas pixel the nearest surface among its samples, as the depth
  // along the optical axis: glFrustum's window depth w in [0, 1] is
  // 2 f n / ((f + n) - (2 w - 1)(f - n)); 1 is the cleared background.
  std::vector<float> canvas(static_cast<size_t>(m.canvas_w) * m.canvas_h, 0.0f);
  for (int r = 0; r < m.canvas_h; ++r)
    for (int c = 0; c < m.canvas_w; ++c) {
      float w = 1.0f;
      for (int i = 0; i < m.ss; ++i)
        for (int j = 0; j < m.ss; ++j) w = std::min(w, window[static_cast<size_t>(H - 1 - (r * m.ss + i)) * W + c * m.ss + j]);
      if (w >= 1.0f) continue;
      canvas[static_cast<size_t>(r) * m.canvas_w + c] =
          static_cast<float>(2 * kFar * kNear / ((kFar + kNear) - (2.0 * w - 1.0) * (kFar - kNear)));
    }
  // Through the distortion: the nearest canvas pixel (depths do not blend).
  ImageF out(camera_.width, camera_.height, 1);
  for (int y = 0; y < camera_.height; ++y)
    for (int x = 0; x < camera_.width; ++x) {
      const Eigen::Vector2f q = m.map[static_cast<size_t>(y) * camera_.width + x];
      const int cx = std::clamp(static_cast<int>(std::lround(q.x())), 0, m.canvas_w - 1);
      const int cy = std::clamp(static_cast<int>(std::lround(q.y())), 0, m.canvas_h - 1);
      out.at(x, y, 0) = canvas[static_cast<size_t>(cy) * m.canvas_w + cx];
    }
  return out;
}

Image8 Expose(const ImageF& image, const WebcamNoise& noise, uint64_t seed) {
  noise.Check();
  // Gaussian noise as the Irwin-Hall sum of four uniforms (mean 2, variance
  // 1/3), from the four 16-bit quarters of one SplitMix64 draw per pixel
  // value: the exact variance, within 1% of the normal density over +-2
  // sigma, and a tenth of std::normal_distribution's time.
  Image8 out(image.width, image.height, image.channels);
  const float scale = static_cast<float>(noise.sigma * std::sqrt(3.0)) / 65535.0f;
  uint64_t state = seed;
  for (size_t i = 0; i < image.data.size(); ++i) {
    float v = image.data[i];
    if (noise.sigma > 0) {
      uint64_t z = (state += 0x9E3779B97F4A7C15ull);
      z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
      z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
      z ^= z >> 31;
      const float sum = static_cast<float>((z & 0xFFFF) + ((z >> 16) & 0xFFFF) + ((z >> 32) & 0xFFFF) + (z >> 48));
      v += (sum - 2.0f * 65535.0f) * scale;
    }
    out.data[i] = static_cast<uint8_t>(std::lround(std::clamp(v, 0.0f, 1.0f) * 255.0f));
  }
  return out;
}

}  // namespace envrecon::sim
