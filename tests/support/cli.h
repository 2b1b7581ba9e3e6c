// Runs the real envrecon binary (ENVRECON_BINARY) for the end-to-end tests.
#pragma once

#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <string>
#include <vector>

extern char** environ;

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

// A command running beside the test until it ends or is killed.
class Background {
 public:
  explicit Background(const std::vector<std::string>& args, const std::string& log) {
    std::vector<std::string> a = {"/bin/sh", "-c", std::string(ENVRECON_BINARY)};
    for (const auto& s : args) a[2] += " " + s;
    a[2] = "exec " + a[2] + " > " + log + " 2>&1";
    std::vector<char*> argv;
    for (auto& s : a) argv.push_back(s.data());
    argv.push_back(nullptr);
    if (posix_spawn(&pid_, "/bin/sh", nullptr, nullptr, argv.data(), environ) != 0) pid_ = -1;
  }
  ~Background() { Kill(SIGTERM); }
  // Sends `sig` and waits; the exit code (128 + signal when killed by one).
  int Kill(int sig) {
    if (pid_ <= 0) return -1;
    ::kill(pid_, sig);
    int st = 0;
    ::waitpid(pid_, &st, 0);
    pid_ = -1;
    return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
  }
  // Waits for it to end by itself; its exit code.
  int Wait() {
    if (pid_ <= 0) return -1;
    int st = 0;
    ::waitpid(pid_, &st, 0);
    pid_ = -1;
    return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
  }
  bool running() const { return pid_ > 0; }
  pid_t pid() const { return pid_; }

 private:
  pid_t pid_ = -1;
};

}  // namespace envrecon::test
