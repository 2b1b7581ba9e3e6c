// The acquisition of one station on the devices of a rig file: the dataset
// opened (new, added to, resumed), the drivers connected, AcquireStation run.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <numbers>

#include "hw/acquire.h"
#include "hw/transport.h"
#include "recon/base/error.h"
#include "recon/data/range_word.h"

namespace envrecon::hw {
namespace fs = std::filesystem;

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

Millis Scaled(Millis m, double s) { return Millis(std::max<long long>(1, std::llround(static_cast<double>(m.count()) * s))); }

bool SameRig(const Rig& a, const Rig& b) {
  return a.scanner.Beams() == b.scanner.Beams() && std::abs(a.scanner.fov_rad - b.scanner.fov_rad) < 1e-12 &&
         a.scanner.units == b.scanner.units && std::abs(a.tilt.step_rad - b.tilt.step_rad) < 1e-15 &&
         a.tilt.robot_from_tilt.isApprox(b.tilt.robot_from_tilt, 1e-12) &&
         a.tilt.tilt_from_scanner.isApprox(b.tilt.tilt_from_scanner, 1e-12) && a.camera.has_value() == b.camera.has_value() &&
         a.scanner.range_correction.range_m == b.scanner.range_correction.range_m &&
         a.scanner.range_correction.bias_m == b.scanner.range_correction.bias_m;
}

// The dataset the acquisition writes into, with the station in it (new, or
// the interrupted one for a resume); its index.
size_t OpenDataset(Dataset& ds, const AcquisitionPlan& plan, const AcquisitionRequest& req, const RigStation& spec) {
  const fs::path& dir = req.dir;
  if (fs::exists(dir / "manifest.json")) {
    ds = ReadDataset(dir);
    if (!SameRig(ds.rig, plan.rig)) throw InputError(dir.string() + ": the dataset's rig differs from this acquisition's settings");
    ds.truth.reset();  // rewritten when the station is complete
  } else {
    if (req.resume) throw InputError(dir.string() + ": nothing to resume (no manifest.json)");
    if (fs::exists(dir) && !fs::is_empty(dir)) throw InputError(dir.string() + ": exists and is not a dataset; choose another -o");
    fs::create_directories(dir);
    ds.rig = plan.rig;
    ds.format_version = 2;
  }
  ds.created_by = req.created_by;
  auto it = std::find_if(ds.stations.begin(), ds.stations.end(), [&](const Station& s) { return s.name == spec.name; });
  if (it != ds.stations.end() && !req.resume)
    throw InputError(dir.string() + ": station " + spec.name + (it->acquiring ? " was interrupted: --resume continues it" : " is already acquired"));
  if (it == ds.stations.end()) {
    if (req.resume) throw InputError(dir.string() + ": station " + spec.name + " was never started; run without --resume");
    Station st;
    st.name = spec.name;
    st.world_from_robot = spec.world_from_robot;
    st.pose_source = PoseSource::kManual;
    st.acquiring = true;
    ds.stations.push_back(st);
    it = ds.stations.end() - 1;
  }
  return static_cast<size_t>(it - ds.stations.begin());
}

}  // namespace

AcquisitionOutcome AcquireWithRig(const RigFile& rig, const AcquisitionPlan& plan, const AcquisitionRequest& req,
                                  const EmulatedCameraFactory& emulated_camera, const std::atomic<bool>& stop,
                                  const ProgressFn& progress, const DriverLog& say) {
  const RigStation* spec = rig.Station(req.station);
  if (!spec) throw OptionError("acquire: no station '" + req.station + "' in " + rig.file);
  const bool camera = plan.rig.camera.has_value();
  if (camera && (rig.camera_device.empty() || rig.ptu_port.empty()))
    throw OptionError("acquire: photographs need the rig file's camera.device and ptu.port (" + rig.file + ")");
  AcquisitionOutcome out;
  out.station = OpenDataset(out.dataset, plan, req, *spec);
  Dataset& ds = out.dataset;

  const long lines_before = static_cast<long>(ds.stations[out.station].lines.size());
  std::unique_ptr<ByteLink> scan_link;
  std::unique_ptr<Lms2xxDriver> lms;
  std::unique_ptr<ColaDriver> cola;
  std::function<std::vector<uint16_t>()> scan;
  std::unique_ptr<SerialPort> tilt_port, ptu_port;
  std::unique_ptr<TmclDriver> tmcl;
  std::unique_ptr<PtuDriver> ptu;
  std::unique_ptr<CameraBackend> cam;
  const auto t0 = std::chrono::steady_clock::now();
  try {
    // The scanner: LMS2xx telegrams on a serial port, or CoLa over TCP (its
    // ranges quantised to LMS2xx words, the dataset's one range format).
    const double ts = rig.timeout_scale;
    if (rig.scanner_protocol == "lms2xx") {
      scan_link = std::make_unique<SerialPort>(rig.scanner_port, 9600);
      Lms2xxDriverOptions lo;
      lo.baud = rig.scanner_baud;
      lo.fov_deg = static_cast<int>(std::lround(plan.rig.scanner.fov_rad / kDeg));
      lo.resolution_deg = plan.rig.scanner.resolution_rad / kDeg;
      lo.reply_timeout = Scaled(lo.reply_timeout, ts), lo.mode_timeout = Scaled(lo.mode_timeout, ts);
      lo.config_timeout = Scaled(lo.config_timeout, ts), lo.ack_timeout = Scaled(lo.ack_timeout, ts);
      lo.find_timeout = Scaled(lo.find_timeout, ts), lo.patience = Scaled(lo.patience, ts);
      lo.gap_timeout = Scaled(lo.gap_timeout, ts);
      lms = std::make_unique<Lms2xxDriver>(*scan_link, lo, say);
      lms->Connect();
      scan = [&] { return lms->RequestScan().raw; };
    } else {
      scan_link = std::make_unique<TcpLink>(rig.scanner_host, rig.scanner_tcp_port, Scaled(Millis(3000), ts));
      ColaDriverOptions co;
      co.flavour = rig.scanner_protocol == "cola-a" ? ColaFlavour::kA : ColaFlavour::kB;
      co.reply_timeout = Scaled(co.reply_timeout, ts), co.patience = Scaled(co.patience, ts);
      cola = std::make_unique<ColaDriver>(*scan_link, co, say);
      const RangeUnits units = plan.rig.scanner.units;
      const int beams = plan.rig.scanner.Beams();
      scan = [&cola, units, beams] {
        const ColaScanData d = cola->RequestScan();
        if (static_cast<int>(d.scan.ranges_m.size()) != beams)
          throw DeviceError("CoLa scanner sent " + std::to_string(d.scan.ranges_m.size()) + " values, the rig has " +
                            std::to_string(beams) + " beams");
        std::vector<uint16_t> w(d.scan.ranges_m.size());
        for (size_t j = 0; j < w.size(); ++j)
          w[j] = std::isfinite(d.scan.ranges_m[j]) ? QuantiseRange(d.scan.ranges_m[j], units) : kCodeNoEcho;
        return w;
      };
    }
    // The tilt's stepper (Trinamic TMCL).
    tilt_port = std::make_unique<SerialPort>(rig.tilt_port, rig.tilt_baud);
    TmclDriverOptions to;
    to.address = static_cast<uint8_t>(rig.tilt_address);
    to.max_speed = rig.max_speed, to.max_accel = rig.max_accel;
    to.reply_timeout = Scaled(to.reply_timeout, ts), to.patience = Scaled(to.patience, ts);
    to.gap_timeout = Scaled(to.gap_timeout, ts);
    tmcl = std::make_unique<TmclDriver>(*tilt_port, to, say);
    tmcl->Configure();
    if (rig.reference_search) tmcl->ReferenceSearch();
    // The pan-tilt unit and the webcam.
    if (camera) {
      ptu_port = std::make_unique<SerialPort>(rig.ptu_port, rig.ptu_baud);
      PtuDriverOptions po;
      po.reply_timeout = Scaled(po.reply_timeout, ts), po.patience = Scaled(po.patience, ts);
      po.gap_timeout = Scaled(po.gap_timeout, ts);
      ptu = std::make_unique<PtuDriver>(*ptu_port, po, say);
      ptu->Connect();
      if (rig.camera_device == "emulated") {
        if (!emulated_camera) throw OptionError(rig.file + ": an emulated camera, and no emulator to render it");
        cam = emulated_camera(spec->name, ds.rig.tilt);
      } else {
        cam = OpenV4l2Camera(rig.camera_device, plan.rig.camera->camera.width, plan.rig.camera->camera.height);
      }
    }
    out.report = AcquireStation(ds, out.station, req.dir, plan.sweep, camera ? plan.shots : ShotPlan{},
                                {scan, tmcl.get(), ptu.get(), cam.get()}, stop, progress);
    out.complete = !out.report.stopped;
  } catch (const DeviceError& e) {
    out.error = e.what();
  } catch (const TransportError& e) {
    out.error = e.what();
  }
  if (!out.error.empty()) {
    // A device that stopped answering: what was committed stays valid.
    out.complete = false;
    out.report.lines_before = lines_before;
    out.report.lines_written = static_cast<long>(ds.stations[out.station].lines.size()) - lines_before;
    out.report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  if (lms) out.scanner = lms->counters();
  if (cola) out.scanner = cola->counters();
  if (tmcl) out.tilt = tmcl->counters();
  if (ptu) out.ptu = ptu->counters();
  return out;
}

}  // namespace envrecon::hw
