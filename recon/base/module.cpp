#include "recon/base/module.h"

#include <dlfcn.h>

#include <filesystem>
#include <map>
#include <mutex>
#include <stdexcept>
#include <system_error>
#include <vector>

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
  std::vector<std::string> candidates = {built_path};
  std::error_code ec;
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (!ec) candidates.push_back((exe.parent_path().parent_path() / subdir / file_name).string());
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
