#include "emu/acquisition.h"

#include <cmath>

#include "emu/emulators.h"
#include "recon/base/error.h"
#include "sim/scene_io.h"

namespace envrecon::emu {
namespace fs = std::filesystem;

hw::AcquisitionPlan AcquisitionPlanFor(const sim::SimOptions& o, const hw::RigFile& rig) {
  o.Check();
  hw::AcquisitionPlan p;
  p.rig.scanner = o.laser.Scanner();
  p.rig.scanner.range_correction = rig.range_correction;
  p.rig.tilt = o.mount.Tilt(o.tilt.step_rad);
  const bool camera = !rig.camera_device.empty() && o.camera.enabled;
  if (camera) p.rig.camera = o.camera.PanTilt();
  p.sweep.start_rad = o.tilt.start_rad;
  p.sweep.steps = o.tilt.steps;
  p.sweep.microsteps_per_step = rig.microsteps_per_step;
  p.sweep.reference_rad = rig.reference_rad;
  p.sweep.settle_s = o.tilt.settle_s;
  if (camera) {
    const sim::CameraOptions& c = o.camera;
    p.shots = {c.pans, c.tilts, c.pan_start_rad, c.pan_step_rad, c.tilt_start_rad, c.tilt_step_rad, c.scanner_tilt_rad};
  }
  return p;
}

hw::EmulatedCameraFactory EmulatedCamera(const hw::RigFile& rig, const sim::CameraOptions& camera) {
  return [rig, camera](const std::string& station, const TiltInfo& tilt) {
    const sim::Scene scene = sim::LoadSceneOrEmbedded(rig.emulated_scene);
    size_t si = 0;
    while (si < scene.stations.size() && scene.stations[si].name != station) ++si;
    if (si == scene.stations.size()) throw InputError(rig.file + ": station " + station + " is not in the emulated scene");
    SimulatedCameraOptions co;
    co.camera = camera;
    co.tilt = tilt;
    co.world_from_robot = scene.stations[si].world_from_robot;
    co.seed = rig.emulation_seed;
    co.station_index = si;
    return MakeSimulatedCamera(scene, co);
  };
}

void AnnotateTruth(Dataset& ds, const sim::Scene& scene, const sim::SimOptions& o, uint64_t seed, const fs::path& dir) {
  GroundTruth gt = sim::SceneGroundTruth(scene);
  gt.scene_file = sim::CopySceneInto(scene, dir);
  gt.camera = ds.rig.camera;
  for (Station& st : ds.stations) {
    size_t si = 0;
    while (si < scene.stations.size() && scene.stations[si].name != st.name) ++si;
    if (si == scene.stations.size()) throw InputError(dir.string() + ": station " + st.name + " is not in the emulated scene");
    const Eigen::Isometry3d& pose = scene.stations[si].world_from_robot;
    // The emulated scanner stands exactly where the scene puts it: a rig
    // pose equal to that is the true one (not registered by default).
    if (st.world_from_robot.isApprox(pose, 1e-12)) st.pose_source = PoseSource::kGroundTruth;
    StationTruth t = sim::TruthOfLines(scene, ds.rig, o.laser, pose, st.lines);
    for (const CameraShot& c : st.shots) {
      const int pi = static_cast<int>(std::lround((c.pan_rad - o.camera.pan_start_rad) / o.camera.pan_step_rad));
      const int ti = static_cast<int>(std::lround((c.tilt_rad - o.camera.tilt_start_rad) / o.camera.tilt_step_rad));
      t.shots.push_back({pose * RobotFromScanner(ds.rig.tilt, c.scanner_tilt_rad) * ScannerFromCamera(*ds.rig.camera, c.pan_rad, c.tilt_rad),
                         sim::ShotGain(o.camera, seed, si, ti, pi)});
    }
    gt.stations.push_back(std::move(t));
  }
  ds.truth = std::move(gt);
  fs::create_directories(dir / "ground_truth");
  WriteDataset(ds, dir);
}

}  // namespace envrecon::emu
