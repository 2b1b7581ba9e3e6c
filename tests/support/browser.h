// Debian's Chromium, headless, as the tests' real browser (scripts/install-deps
// installs it): a page loaded and its DOM dumped after the load event, and a
// screenshot of it.
#pragma once

#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <string>

namespace envrecon::test {

inline const char* kChromium = "/usr/bin/chromium";

// `chromium --headless ARGS URL`, its stdout; each run with its own profile folder.
inline std::string Chromium(const std::string& args, const std::filesystem::path& html, const std::filesystem::path& profile, int* code) {
  const std::string cmd = std::string(kChromium) + " --headless --no-sandbox --disable-gpu --no-first-run --user-data-dir=" + profile.string() +
                          " " + args + " file://" + std::filesystem::absolute(html).string() + " 2>/dev/null";
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return *code = -1, "";
  std::string out;
  std::array<char, 4096> buf;
  size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) out.append(buf.data(), n);
  const int st = pclose(p);
  *code = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return out;
}

// The page's DOM once loaded (scripts run, with up to 10 s of virtual time).
inline std::string LoadedDom(const std::filesystem::path& html, const std::filesystem::path& profile) {
  int code = 0;
  std::string dom = Chromium("--virtual-time-budget=10000 --dump-dom", html, profile, &code);
  EXPECT_EQ(code, 0) << "chromium --dump-dom " << html;
  return dom;
}

// A screenshot of the page's first `height` pixels, `width` wide.
inline void Screenshot(const std::filesystem::path& html, const std::filesystem::path& png, const std::filesystem::path& profile, int width,
                       int height) {
  int code = 0;
  Chromium("--hide-scrollbars --virtual-time-budget=10000 --window-size=" + std::to_string(width) + "," + std::to_string(height) +
               " --screenshot=" + png.string(),
           html, profile, &code);
  EXPECT_EQ(code, 0) << "chromium --screenshot " << html;
}

}  // namespace envrecon::test
