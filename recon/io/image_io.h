// Images: 8-bit frames and float textures, read and written through
// OpenImageIO (PNG, JPEG, TIFF, EXR, ... whatever it was built with), in a
// module loaded on first use (recon/io/image_module.h).
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

namespace envrecon {

// Interleaved, row-major, top row first.
template <typename T>
struct Image {
  int width = 0, height = 0, channels = 0;
  std::vector<T> data;
  Image() = default;
  Image(int w, int h, int c, T fill = T{}) : width(w), height(h), channels(c), data(size_t(w) * h * c, fill) {}
  T& at(int x, int y, int c = 0) { return data[(size_t(y) * width + x) * channels + c]; }
  const T& at(int x, int y, int c = 0) const { return data[(size_t(y) * width + x) * channels + c]; }
  bool empty() const { return data.empty(); }
};
using Image8 = Image<uint8_t>;
using ImageF = Image<float>;  // values in [0, 1] for colour

// InputError naming the file when it is missing, unreadable or not an image.
Image8 ReadImage8(const std::filesystem::path& path);
ImageF ReadImageF(const std::filesystem::path& path);  // 8- or 16-bit files scaled to [0, 1]
// Writes atomically (a temporary beside it, then rename); InputError on failure.
void WriteImage(const std::filesystem::path& path, const Image8& image);

// Photographs by their file names (a dataset's images/NAME.png): read from
// a folder, or from memory (a simulation that has them still).
using ImageSource = std::function<Image8(const std::string& file)>;

// Float [0, 1] to 8 bits, rounded and clamped; and back.
Image8 ToImage8(const ImageF& image);
ImageF ToImageF(const Image8& image);
// Three float [0, 1] channels and an 8-bit mask as one RGBA image (alpha the mask).
Image8 ToRgba8(const ImageF& rgb, const Image8& alpha);

}  // namespace envrecon
