// Modules of our own loaded on first use (dlopen): the code that needs a
// dependency with a long start-up (OpenImageIO maps 262 shared libraries,
// OpenCV's videoio ffmpeg and GStreamer) lives in a shared module, so a
// command that never reads an image or opens a webcam does not pay for it.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstring>
#include <string>

namespace envrecon {

// The module's handle (kept loaded for the life of the process) and its
// symbol `symbol`. The module `file_name` is looked for in the folder the
// environment's ENVRECON_MODULE_DIR names, at `built_path` (where the build
// put it), where `cmake --install` puts it, then beside the directory of
// the running executable (../subdir/, ../lib/envrecon/). std::runtime_error
// naming every place tried and why it failed.
void* ModuleSymbol(const std::string& built_path, const std::string& subdir, const std::string& file_name,
                   const std::string& symbol);

// For a module's entry points, which return 0 or 1 with a message (no
// exception crosses the module's edge): `text` into message[size], cut to
// fit and terminated; returns 1.
inline int ModuleFail(const std::string& text, char* message, size_t size) {
  if (size > 0) {
    const size_t n = std::min(size - 1, text.size());
    std::memcpy(message, text.data(), n);
    message[n] = '\0';
  }
  return 1;
}

}  // namespace envrecon
