#include "hw/acquire.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <thread>

#include "hw/v4l2_module.h"
#include "recon/base/error.h"
#include "recon/base/json_io.h"
#include "recon/base/module.h"

#ifndef ENVRECON_V4L2_MODULE
#error "ENVRECON_V4L2_MODULE (the built webcam module's path) must be defined by the build"
#endif

namespace envrecon::hw {
namespace fs = std::filesystem;
namespace {

using Clock = std::chrono::steady_clock;

// OpenCV's videoio lives in a module loaded when a webcam is opened
// (recon/base/module.h): linked into every executable, its ffmpeg and GStreamer
// made each start take 0.2 s more.
template <typename F>
F V4l2Function(const char* symbol) {
  return reinterpret_cast<F>(ModuleSymbol(ENVRECON_V4L2_MODULE, "hw", "libenvrecon_v4l2.so", symbol));
}

class V4l2Camera : public CameraBackend {
 public:
  V4l2Camera(const std::string& device, int width, int height) : name_(device), width_(width), height_(height) {
    static const auto open = V4l2Function<decltype(&envrecon_v4l2_open)>("envrecon_v4l2_open");
    grab_ = V4l2Function<decltype(&envrecon_v4l2_grab)>("envrecon_v4l2_grab");
    close_ = V4l2Function<decltype(&envrecon_v4l2_close)>("envrecon_v4l2_close");
    char message[512];
    camera_ = open(device.c_str(), width, height, message, sizeof message);
    if (!camera_) throw DeviceError(message);
  }
  ~V4l2Camera() override { close_(camera_); }
  V4l2Camera(const V4l2Camera&) = delete;
  V4l2Camera& operator=(const V4l2Camera&) = delete;
  Image8 Capture(double, double, double) override {
    Image8 img(width_, height_, 3);
    int w = 0, h = 0;
    const int got = grab_(camera_, img.data.data(), &w, &h);
    if (got == 1) throw DeviceError(name_ + ": the webcam gave no frame");
    if (got == 2)
      throw DeviceError(name_ + ": the webcam gives " + std::to_string(w) + " x " + std::to_string(h) +
                        " frames, the rig's camera is " + std::to_string(width_) + " x " + std::to_string(height_));
    return img;
  }
  std::string Name() const override { return name_; }

 private:
  decltype(&envrecon_v4l2_grab) grab_ = nullptr;
  decltype(&envrecon_v4l2_close) close_ = nullptr;
  void* camera_ = nullptr;
  std::string name_;
  int width_, height_;
};

}  // namespace

std::unique_ptr<CameraBackend> OpenV4l2Camera(const std::string& device, int width, int height) {
  return std::make_unique<V4l2Camera>(device, width, height);
}

void SweepPlan::Check(const TiltInfo& tilt) const {
  if (steps < 1 || steps > 100000) throw OptionError("tilt.steps must be in [1, 100000]");
  if (microsteps_per_step < 1 || microsteps_per_step > 256) throw OptionError("tilt.microsteps_per_step must be in [1, 256]");
  if (!std::isfinite(start_rad) || !std::isfinite(reference_rad)) throw OptionError("tilt.start_deg and reference_deg must be finite");
  if (!(settle_s >= 0 && settle_s < 10)) throw OptionError("tilt.settle_s must be in [0, 10)");
  const double end = start_rad + (steps - 1) * tilt.step_rad;
  if (std::abs(start_rad) > 3.2 || std::abs(end) > 3.2) throw OptionError("the sweep goes beyond +-180 deg of tilt");
}

void AppendDurably(const fs::path& path, const std::string& text) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_APPEND | O_CREAT | O_CLOEXEC, 0644);
  if (fd < 0) throw InputError(path.string() + ": cannot open for appending: " + std::strerror(errno));
  size_t done = 0;
  while (done < text.size()) {
    const ssize_t n = ::write(fd, text.data() + done, text.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const int err = errno;
      ::close(fd);
      throw InputError(path.string() + ": append failed: " + std::strerror(err));
    }
    done += static_cast<size_t>(n);
  }
  const bool synced = ::fdatasync(fd) == 0;
  if (::close(fd) != 0 || !synced) throw InputError(path.string() + ": fdatasync failed: " + std::strerror(errno));
}

AcquireReport AcquireStation(Dataset& ds, size_t si, const fs::path& dir, const SweepPlan& sweep, const ShotPlan& shots,
                             AcquireDevices dev, const std::atomic<bool>& stop, const ProgressFn& progress) {
  sweep.Check(ds.rig.tilt);
  if (!dev.scan || !dev.tilt) throw OptionError("acquisition needs the scanner and the tilt");
  if (shots.pans * shots.tilts > 0 && (!dev.ptu || !dev.camera || !ds.rig.camera))
    throw OptionError("photographs need the pan-tilt unit, a camera and rig.camera");
  const auto t0 = Clock::now();
  Station& st = ds.stations.at(si);
  AcquireReport rep;
  rep.lines_before = static_cast<long>(st.lines.size());
  const fs::path scan_path = dir / "scans" / (st.name + ".scan");
  fs::create_directories(scan_path.parent_path());
  // The scan file holds exactly the committed lines before we append: cut
  // what a killed run appended after its last commit.
  {
    std::string text = ScanFileHeader();
    for (const ScanLine& l : st.lines) text += FormatScanLine(l);
    if (!fs::exists(scan_path) || fs::file_size(scan_path) != text.size()) WriteFileAtomic(scan_path, text);
  }
  st.acquiring = true;
  WriteManifest(ds, dir);
  const double step = ds.rig.tilt.step_rad;
  const double rad_per_microstep = step / sweep.microsteps_per_step;
  // Time continues from the last committed line (a resumed sweep keeps its clock monotonic).
  const double t_base = st.lines.empty() ? 0.0 : st.lines.back().t_s + ds.rig.scanner.LineDuration();
  const auto clock0 = Clock::now();
  auto now_s = [&] { return t_base + std::chrono::duration<double>(Clock::now() - clock0).count(); };
  for (int k = static_cast<int>(st.lines.size()); k < sweep.steps && !stop; ++k) {
    ScanLine line;
    line.index = static_cast<uint32_t>(k);
    line.tilt_commanded_rad = sweep.start_rad + k * step;
    const int32_t target =
        static_cast<int32_t>(std::lround((line.tilt_commanded_rad - sweep.reference_rad) / rad_per_microstep));
    const int32_t reached = dev.tilt->MoveAndWait(target);
    std::this_thread::sleep_for(std::chrono::duration<double>(sweep.settle_s));
    line.tilt_measured_start_rad = sweep.reference_rad + reached * rad_per_microstep;
    line.t_s = now_s();
    line.raw = dev.scan();
    if (static_cast<int>(line.raw.size()) != ds.rig.scanner.Beams())
      throw DeviceError("scanner sent " + std::to_string(line.raw.size()) + " values, the rig has " +
                        std::to_string(ds.rig.scanner.Beams()) + " beams");
    line.tilt_measured_end_rad = sweep.reference_rad + dev.tilt->ActualPosition() * rad_per_microstep;
    if (!st.lines.empty() && line.t_s < st.lines.back().t_s) line.t_s = st.lines.back().t_s;
    // Durable, then committed, then reported.
    AppendDurably(scan_path, FormatScanLine(line));
    st.lines.push_back(std::move(line));
    WriteManifest(ds, dir);
    ++rep.lines_written;
    if (progress) progress("sweep " + st.name, k + 1, sweep.steps);
  }
  const bool swept = static_cast<int>(st.lines.size()) >= sweep.steps;
  if (swept && shots.pans * shots.tilts > 0) {
    double t = st.lines.empty() ? 0.0 : st.lines.back().t_s + 1.0;
    if (!st.shots.empty()) t = std::max(t, st.shots.back().t_s);
    const int32_t rest = static_cast<int32_t>(std::lround((shots.scanner_tilt_rad - sweep.reference_rad) / rad_per_microstep));
    const double scanner_tilt = sweep.reference_rad + dev.tilt->MoveAndWait(rest) * rad_per_microstep;
    fs::create_directories(dir / "images");
    const int total = shots.pans * shots.tilts;
    for (int n = static_cast<int>(st.shots.size()); n < total && !stop; ++n) {
      const int ti = n / shots.pans, pi = n % shots.pans;
      CameraShot shot;
      char name[96];
      std::snprintf(name, sizeof name, "images/%s_%02d_%02d.png", st.name.c_str(), ti, pi);
      shot.file = name;
      const double pan = shots.pan_start_rad + pi * shots.pan_step_rad, tilt = shots.tilt_start_rad + ti * shots.tilt_step_rad;
      dev.ptu->MoveTo(pan, tilt);
      // The angles the unit reached (whole positions), as the pose uses them.
      shot.pan_rad = dev.ptu->Position(PtuAxis::kPan) * dev.ptu->pan_rad_per_position();
      shot.tilt_rad = dev.ptu->Position(PtuAxis::kTilt) * dev.ptu->tilt_rad_per_position();
      shot.scanner_tilt_rad = scanner_tilt;
      shot.t_s = t = std::max(t, now_s());
      const Image8 img = dev.camera->Capture(shot.pan_rad, shot.tilt_rad, scanner_tilt);
      WriteImage(dir / shot.file, img);  // written to a temporary and renamed
      st.shots.push_back(shot);
      WriteManifest(ds, dir);
      ++rep.shots_written;
      if (progress) progress("photograph " + st.name, n + 1, total);
    }
  }
  const bool done = swept && static_cast<int>(st.shots.size()) >= shots.pans * shots.tilts;
  rep.stopped = !done;
  if (done) {
    st.acquiring = false;
    WriteManifest(ds, dir);
  }
  rep.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  return rep;
}

}  // namespace envrecon::hw
