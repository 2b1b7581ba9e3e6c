// The paper's stop-and-go acquisition on the real devices (or their
// emulators): step the tilt, wait for it to settle, read a scan line with
// its timestamp, read back the actual position; then the camera's shots at
// the pan-tilt poses. Crash-safe: every completed line is on disk (appended
// and fsync'ed) and committed by an atomic manifest replace before it is
// reported; a killed acquisition leaves a valid dataset up to its last
// committed line, and a resumed one continues from there.
#pragma once

#include <atomic>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>

#include "hw/drivers.h"
#include "recon/dataset.h"
#include "recon/image_io.h"
#include "recon/log.h"

namespace envrecon::hw {

// A camera behind one interface: a webcam through OpenCV's V4L2 backend, or
// the simulated one (hw_emu) that renders the scene where the unit points.
class CameraBackend {
 public:
  virtual ~CameraBackend() = default;
  // One frame with the pan-tilt unit at rest at (pan, tilt), the scanner at
  // `scanner_tilt_rad`; RGB, the rig's camera size.
  virtual Image8 Capture(double pan_rad, double tilt_rad, double scanner_tilt_rad) = 0;
  virtual std::string Name() const = 0;
};

// /dev/videoN (or an index) through OpenCV's V4L2 backend; DeviceError when it cannot open.
std::unique_ptr<CameraBackend> OpenV4l2Camera(const std::string& device, int width, int height);

struct SweepPlan {
  double start_rad = -45.0 * 3.14159265358979323846 / 180.0;
  int steps = 1000;
  int microsteps_per_step = 16;  // one tilt step (rig.tilt.step_rad) in stepper microsteps
  double reference_rad = 0.0;    // the tilt at microstep 0 (after the reference search)
  double settle_s = 0.05;        // after the stepper reports the position reached
  void Check(const TiltInfo& tilt) const;
};

struct ShotPlan {
  int pans = 0, tilts = 0;  // 0: no photographs
  double pan_start_rad = 0, pan_step_rad = 0, tilt_start_rad = 0, tilt_step_rad = 0;
  double scanner_tilt_rad = 0;  // the scanner's tilt while photographing
};

struct AcquireDevices {
  // One scan line as the dataset stores it: an LMS2xx word per beam
  // (recon/range_word.h; a CoLa scanner's ranges are quantised to them).
  std::function<std::vector<uint16_t>()> scan;
  TmclDriver* tilt = nullptr;
  PtuDriver* ptu = nullptr;          // with camera, or neither
  CameraBackend* camera = nullptr;
};

struct AcquireReport {
  long lines_before = 0, lines_written = 0, shots_written = 0;
  bool stopped = false;  // the stop flag ended it early (Ctrl-C); --resume continues
  double seconds = 0;
};

// Acquires station `station` of `ds` (already in it, with the rig) into the
// dataset at `dir`: continues after its committed lines and shots, writes
// each line and photograph durably, commits the manifest after each. On
// return the station is complete (acquiring = false) unless stopped.
AcquireReport AcquireStation(Dataset& ds, size_t station, const std::filesystem::path& dir, const SweepPlan& sweep,
                             const ShotPlan& shots, AcquireDevices devices, const std::atomic<bool>& stop,
                             const ProgressFn& progress = {});

// Appends `text` to `path` and forces it to disk (fdatasync); InputError naming the file.
void AppendDurably(const std::filesystem::path& path, const std::string& text);

}  // namespace envrecon::hw
