// Runs the real envrecon binary (ENVRECON_BINARY) for the end-to-end tests.
#pragma once

#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <string>

namespace envrecon::test {

struct CliResult {
  int code;
  std::string out;  // stdout and stderr together
};

// `envrecon ARGS`, waited for; its exit code and everything it printed.
inline CliResult RunCli(const std::string& args) {
  const std::string cmd = std::string(ENVRECON_BINARY) + " " + args + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return {-1, "popen failed"};
  std::string out;
  std::array<char, 4096> buf;
  size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) out.append(buf.data(), n);
  const int status = pclose(p);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

}  // namespace envrecon::test
