// envrecon's image module: image files through OpenImageIO (PNG, JPEG,
// TIFF, EXR, ... whatever it was built with). See recon/io/image_module.h.
#include "recon/io/image_module.h"

#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <cstring>
#include <string>

#include "recon/base/module.h"

namespace {

int Fail(const std::string& text, char* message, size_t size) { return envrecon::ModuleFail(text, message, size); }

}  // namespace

extern "C" int envrecon_image_read(const char* path, int kind, EnvreconImageAlloc alloc, void* context, char* message,
                                   size_t size) {
  try {
    const std::string name = path;
    auto in = OIIO::ImageInput::open(name);
    if (!in) return Fail(name + ": cannot read as an image (" + OIIO::geterror() + ")", message, size);
    const OIIO::ImageSpec& spec = in->spec();
    if (spec.width <= 0 || spec.height <= 0 || spec.nchannels <= 0 || spec.width > 65536 || spec.height > 65536 ||
        spec.nchannels > 4)
      return Fail(name + ": image of " + std::to_string(spec.width) + " x " + std::to_string(spec.height) + " x " +
                      std::to_string(spec.nchannels) + " is not supported (1 to 4 channels, up to 65536 px a side)",
                  message, size);
    void* data = alloc(context, spec.width, spec.height, spec.nchannels);
    if (!data) return Fail(name + ": no memory for the image", message, size);
    const OIIO::TypeDesc type = kind == 1 ? OIIO::TypeDesc::FLOAT : OIIO::TypeDesc::UINT8;
    if (!in->read_image(0, 0, 0, spec.nchannels, type, data))
      return Fail(name + ": truncated or corrupt image (" + in->geterror() + ")", message, size);
    in->close();
    return 0;
  } catch (const std::exception& e) {
    return Fail(std::string(path) + ": cannot read as an image (" + e.what() + ")", message, size);
  }
}

extern "C" int envrecon_image_write8(const char* path, const char* temporary, int width, int height, int channels,
                                     const unsigned char* data, char* message, size_t size) {
  try {
    const std::string name = path;
    auto out = OIIO::ImageOutput::create(name);
    if (!out) return Fail(name + ": no image writer for this extension (" + OIIO::geterror() + ")", message, size);
    OIIO::ImageSpec spec(width, height, channels, OIIO::TypeDesc::UINT8);
    spec.attribute("png:compressionLevel", 3);  // zlib level 3: the corridor's 72 frames 3% larger, written 5 s sooner than at 6
    if (!out->open(temporary, spec) || !out->write_image(OIIO::TypeDesc::UINT8, data) || !out->close())
      return Fail(name + ": cannot write (" + out->geterror() + ")", message, size);
    return 0;
  } catch (const std::exception& e) {
    return Fail(std::string(path) + ": cannot write (" + e.what() + ")", message, size);
  }
}
