// The acquisition's settings and its simulated parts. The settings an
// acquisition takes are the simulator's (laser.*, tilt.*, mount.*,
// camera.*: one set of keys describes the rig, simulated or real); a rig
// file's emulated devices get a simulated camera, and a dataset acquired
// from them gets the ground truth the simulator knows.
#pragma once

#include <cstdint>
#include <filesystem>

#include "hw/acquire.h"
#include "hw/rig_file.h"
#include "sim/scene.h"
#include "sim/simulate.h"

namespace envrecon::emu {

// The dataset's rig, the stop-and-go sweep and the photographs' grid from
// the settings and the rig file (its range correction, microsteps, the tilt
// at microstep 0); photographs when the rig file has a camera and
// camera.enabled.
hw::AcquisitionPlan AcquisitionPlanFor(const sim::SimOptions& options, const hw::RigFile& rig);

// The camera of a rig file's emulated devices: the simulator's webcam in the
// emulated scene at the station's pose, with the batch simulator's gains and
// noise for each shot.
hw::EmulatedCameraFactory EmulatedCamera(const hw::RigFile& rig, const sim::CameraOptions& camera);

// The ground truth of a dataset acquired from emulated devices: the scene's
// planes and, per station, what the noise-free beams hit at the measured
// tilts and where each photograph really was; the scene copied into `dir`
// and the dataset rewritten there. InputError for a station not in the scene.
void AnnotateTruth(Dataset& dataset, const sim::Scene& scene, const sim::SimOptions& options, uint64_t seed,
                   const std::filesystem::path& dir);

}  // namespace envrecon::emu
