#include "recon/base/module.h"

#include <dlfcn.h>

#include <cstdlib>
#include <filesystem>
#include <map>
#include <mutex>
#include <stdexcept>
#include <system_error>
#include <vector>

#if !defined(ENVRECON_MODULE_INSTALL_DIR) || !defined(ENVRECON_MODULE_RELATIVE_DIR)
#error "ENVRECON_MODULE_INSTALL_DIR and ENVRECON_MODULE_RELATIVE_DIR (where modules are installed) must be defined by the build"
#endif

namespace envrecon {
namespace {

std::mutex& ModulesMutex() {
  static std::mutex m;
  return m;
}

void* Open(const std::string& built_path, const std::string& subdir, const std::string& file_name) {
  static std::map<std::string, void*> opened;  // by built path; never closed
  std::lock_guard<std::mutex> lock(ModulesMutex());
  if (auto it = opened.find(built_path); it != opened.end()) return it->second;
  std::string tried;
  // ENVRECON_MODULE_DIR first (a user's override), then where the build
  // put it, then where `cmake --install` puts it, then beside the running
  // executable: ../recon/ or ../hw/ in a build tree, ../lib/envrecon/ installed.
  std::vector<std::string> candidates;
  if (const char* dir = std::getenv("ENVRECON_MODULE_DIR"); dir && *dir)
    candidates.push_back((std::filesystem::path(dir) / file_name).string());
  candidates.push_back(built_path);
  candidates.push_back((std::filesystem::path(ENVRECON_MODULE_INSTALL_DIR) / file_name).string());
  std::error_code ec;
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    candidates.push_back((exe.parent_path().parent_path() / subdir / file_name).string());
    candidates.push_back((exe.parent_path().parent_path() / ENVRECON_MODULE_RELATIVE_DIR / file_name).string());
  }
  for (const std::string& path : candidates) {
    if (void* h = ::dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL)) {
      opened[built_path] = h;
      return h;
    }
    const char* why = ::dlerror();
    tried += "\n  " + path + ": " + (why ? why : "cannot load");
  }
  throw std::runtime_error("cannot load envrecon's module " + file_name + " (rebuild with scripts/build); tried:" + tried);
}

}  // namespace

void* ModuleSymbol(const std::string& built_path, const std::string& subdir, const std::string& file_name,
                   const std::string& symbol) {
  void* h = Open(built_path, subdir, file_name);
  std::lock_guard<std::mutex> lock(ModulesMutex());
  ::dlerror();
  void* s = ::dlsym(h, symbol.c_str());
  if (!s) {
    const char* why = ::dlerror();
    throw std::runtime_error("envrecon's module " + file_name + " has no " + symbol + ": " + (why ? why : "not found"));
  }
  return s;
}

}  // namespace envrecon
