#include "recon/io/image_io.h"

#include <algorithm>
#include <cmath>
#include <system_error>

#include "recon/base/error.h"
#include "recon/io/image_module.h"
#include "recon/base/module.h"

#ifndef ENVRECON_IMAGE_MODULE
#error "ENVRECON_IMAGE_MODULE (the built image module's path) must be defined by the build"
#endif

namespace envrecon {
namespace {

// OpenImageIO lives in a module loaded on the first image read or written
// (recon/base/module.h): linked into every executable it made each start take
// 0.4 s more.
template <typename F>
F Function(const char* symbol) {
  return reinterpret_cast<F>(ModuleSymbol(ENVRECON_IMAGE_MODULE, "recon", "libenvrecon_image.so", symbol));
}

template <typename T>
Image<T> Read(const std::filesystem::path& path, int kind) {
  static const auto read = Function<decltype(&envrecon_image_read)>("envrecon_image_read");
  Image<T> img;
  auto alloc = [](void* context, int w, int h, int c) -> void* {
    Image<T>& out = *static_cast<Image<T>*>(context);
    out = Image<T>(w, h, c);
    return out.data.data();
  };
  char message[1024];
  if (read(path.string().c_str(), kind, alloc, &img, message, sizeof message) != 0) throw InputError(message);
  return img;
}

}  // namespace

Image8 ReadImage8(const std::filesystem::path& path) { return Read<uint8_t>(path, 0); }
ImageF ReadImageF(const std::filesystem::path& path) { return Read<float>(path, 1); }

void WriteImage(const std::filesystem::path& path, const Image8& img) {
  if (img.empty() || img.data.size() != size_t(img.width) * img.height * img.channels)
    throw InputError(path.string() + ": refusing to write an empty or inconsistent image");
  static const auto write = Function<decltype(&envrecon_image_write8)>("envrecon_image_write8");
  // The temporary keeps the extension: OpenImageIO picks the format from it.
  const std::filesystem::path tmp = path.parent_path() / (".tmp." + path.filename().string());
  char message[1024];
  if (write(path.string().c_str(), tmp.string().c_str(), img.width, img.height, img.channels, img.data.data(), message,
            sizeof message) != 0)
    throw InputError(message);
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) throw InputError(path.string() + ": cannot write (" + ec.message() + ")");
}

Image8 ToImage8(const ImageF& f) {
  Image8 out(f.width, f.height, f.channels);
  for (size_t i = 0; i < f.data.size(); ++i)
    out.data[i] = static_cast<uint8_t>(std::lround(std::clamp(f.data[i], 0.0f, 1.0f) * 255.0f));
  return out;
}

Image8 ToRgba8(const ImageF& rgb, const Image8& alpha) {
  Image8 out(rgb.width, rgb.height, 4);
  for (int y = 0; y < rgb.height; ++y)
    for (int x = 0; x < rgb.width; ++x) {
      for (int k = 0; k < 3; ++k)
        out.at(x, y, k) = static_cast<uint8_t>(std::lround(std::clamp(rgb.at(x, y, std::min(k, rgb.channels - 1)), 0.0f, 1.0f) * 255.0f));
      out.at(x, y, 3) = alpha.at(x, y);
    }
  return out;
}

ImageF ToImageF(const Image8& b) {
  ImageF out(b.width, b.height, b.channels);
  for (size_t i = 0; i < b.data.size(); ++i) out.data[i] = b.data[i] / 255.0f;
  return out;
}

}  // namespace envrecon
