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
#include <numbers>
#include <optional>
#include <string>

#include "hw/drivers.h"
#include "hw/rig_file.h"
#include "recon/data/dataset.h"
#include "recon/io/image_io.h"
#include "recon/base/log.h"

namespace envrecon::hw {

// A camera behind one interface: a webcam through OpenCV's V4L2 backend, or
// the simulated one (emu/emulators.h) that renders the scene where the unit points.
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
  double start_rad = -45.0 * std::numbers::pi / 180.0;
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
  // (recon/data/range_word.h; a CoLa scanner's ranges are quantised to them).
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

// The acquisition of one station on the devices a rig file names (hw/rig_file.h).
struct AcquisitionPlan {
  Rig rig;         // the dataset's: scanner (with the rig file's range correction), tilt, camera when photographing
  SweepPlan sweep;
  ShotPlan shots;  // pans == 0: no photographs
};
struct AcquisitionRequest {
  std::string station;  // the rig file's station (empty: its first)
  bool resume = false;  // continue an interrupted acquisition of the station
  std::filesystem::path dir;  // the dataset: created, added to, or resumed
  std::string created_by;
};
struct AcquisitionOutcome {
  Dataset dataset;      // as on disk at the end
  size_t station = 0;   // its index in dataset.stations
  AcquireReport report;
  bool complete = false;
  DriverCounters scanner, tilt;
  std::optional<DriverCounters> ptu;
  // Why it ended early, where a device failed (DeviceError or TransportError,
  // naming the device and the command); empty otherwise. The dataset is
  // valid up to its last committed line.
  std::string error;
};
// The camera of a rig file whose camera.device is "emulated" (emu/acquisition.h).
using EmulatedCameraFactory = std::function<std::unique_ptr<CameraBackend>(const std::string& station, const TiltInfo& tilt)>;

// Opens the dataset (new, added to, or resumed: InputError where the rig
// differs from the plan's, the station is done already, or there is nothing
// to resume), connects the devices through their drivers, and runs
// AcquireStation. A device that stops answering ends it with the outcome's
// `error` (not an exception), the drivers' counters and the lines reached;
// what was acquired up to then stays valid (--resume continues it).
AcquisitionOutcome AcquireWithRig(const RigFile& rig, const AcquisitionPlan& plan, const AcquisitionRequest& request,
                                  const EmulatedCameraFactory& emulated_camera, const std::atomic<bool>& stop,
                                  const ProgressFn& progress = {}, const DriverLog& log = {});

// Appends `text` to `path` and forces it to disk (fdatasync); InputError naming the file.
void AppendDurably(const std::filesystem::path& path, const std::string& text);

}  // namespace envrecon::hw
