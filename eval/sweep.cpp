#include "eval/sweep.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <thread>

#include "eval/evaluate.h"
#include "eval/sweep_detail.h"
#include "eval/settings.h"
#include "recon/base/error.h"
#include "recon/base/json_io.h"
#include "recon/base/text_io.h"
#include "recon/base/version.h"
#include "recon/io/recon_files.h"
#include "recon/pipeline.h"
#include "sim/scene_generate.h"
#include "sim/scene_io.h"
#include "sim/simulate_dataset.h"

namespace envrecon::eval {
namespace fs = std::filesystem;
using nlohmann::json;
using Clock = std::chrono::steady_clock;

namespace {

constexpr unsigned kAll = kSimulation | kReconstruction;

std::string ReadText(const fs::path& p) { return ReadWholeFile(p); }

// FNV-1a, 64 bits, as 16 hex digits: a key stable across runs and machines.
std::string Hash(const json& what) {
  uint64_t h = 0xcbf29ce484222325ull;
  for (const unsigned char c : what.dump()) h = (h ^ c) * 0x100000001b3ull;
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

// A YAML node with the spec's name for "file:line: message" errors.
struct SpecNode {
  YAML::Node n;
  const std::string* file;
  std::string path;
  long Line() const { return n.Mark().line >= 0 ? n.Mark().line + 1 : 0; }
  [[noreturn]] void Fail(const std::string& m) const { throw InputError::AtLine(*file, Line(), (path.empty() ? "" : path + ": ") + m); }
  SpecNode At(const YAML::Node& child, const std::string& key) const { return {child, file, path.empty() ? key : path + "." + key}; }
  std::string Str() const {
    if (!n.IsScalar()) Fail("expected a value");
    if (!IsValidUtf8(n.Scalar())) Fail("is not UTF-8 text");
    return n.Scalar();
  }
  double Num() const {
    const std::string s = Str();
    char* end = nullptr;
    const double v = std::strtod(s.c_str(), &end);
    if (s.empty() || *end != '\0' || !std::isfinite(v)) Fail("expected a number, found '" + Printable(s) + "'");
    return v;
  }
  long long Int(long long lo, long long hi) const {
    const double v = Num();
    if (v != std::floor(v) || v < double(lo) || v > double(hi))
      Fail("expected an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], found '" + Printable(Str()) + "'");
    return static_cast<long long>(v);
  }
  std::vector<std::pair<std::string, SpecNode>> Map(std::initializer_list<const char*> allowed = {}) const {
    if (!n.IsMap()) Fail("expected a mapping");
    std::vector<std::pair<std::string, SpecNode>> out;
    for (auto it = n.begin(); it != n.end(); ++it) {
      const SpecNode k{it->first, file, path};
      const std::string key = k.Str();
      if (allowed.size() > 0) {
        bool ok = false;
        std::string list;
        for (const char* a : allowed) ok = ok || key == a, list += std::string(list.empty() ? "" : ", ") + a;
        if (!ok) k.Fail("unknown key '" + Printable(key) + "' (expected one of: " + list + ")");
      }
      out.emplace_back(key, At(it->second, key));
    }
    return out;
  }
  std::vector<SpecNode> List() const {
    if (!n.IsSequence()) Fail("expected a list");
    std::vector<SpecNode> out;
    for (size_t i = 0; i < n.size(); ++i) out.push_back({n[i], file, path + "[" + std::to_string(i) + "]"});
    return out;
  }
};

// A range's value as a person writes it: 12 significant digits, so steps of
// 0.1 give 0.3, not 0.30000000000000004.
std::string RangeValue(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.12g", v);
  return buf;
}

// An axis's values: a list, or a range {from, to, step | count} (both ends included).
std::vector<std::string> AxisValues(const SpecNode& v) {
  std::vector<std::string> out;
  if (v.n.IsSequence()) {
    for (const SpecNode& x : v.List()) out.push_back(x.Str());
  } else if (v.n.IsMap()) {
    double from = 0, to = 0, step = 0;
    long long count = 0;
    bool has_from = false, has_to = false;
    for (const auto& [k, x] : v.Map({"from", "to", "step", "count"})) {
      if (k == "from") from = x.Num(), has_from = true;
      if (k == "to") to = x.Num(), has_to = true;
      if (k == "step") step = x.Num();
      if (k == "count") count = x.Int(1, 100000);
    }
    if (!has_from || !has_to || (step == 0) == (count == 0)) v.Fail("a range needs from, to, and one of step or count");
    if (count > 0) {
      for (long long i = 0; i < count; ++i) out.push_back(RangeValue(count == 1 ? from : from + (to - from) * double(i) / double(count - 1)));
    } else {
      if ((to - from) / step < 0) v.Fail("the step goes away from 'to'");
      const long long n = static_cast<long long>(std::floor((to - from) / step + 1e-9)) + 1;
      if (n > 100000) v.Fail("a range of more than 100000 values");
      for (long long i = 0; i < n; ++i) out.push_back(RangeValue(from + double(i) * step));
    }
  } else {
    v.Fail("an axis is a list of values or a range {from, to, step | count}");
  }
  if (out.empty()) v.Fail("an axis needs at least one value");
  return out;
}

// Checks one setting as its command would take it, at the spec's line.
void CheckSetting(const SpecNode& at, const std::string& key, const std::string& value) {
  Options o;
  try {
    ApplySetting(o, key + "=" + value, kAll);
  } catch (const OptionError& e) {
    at.Fail(e.what());
  }
}

std::vector<uint64_t> Seeds(const SpecNode& s) {
  std::vector<uint64_t> out;
  if (s.n.IsScalar()) {
    const long long n = s.Int(1, 100000);
    for (long long i = 1; i <= n; ++i) out.push_back(static_cast<uint64_t>(i));
  } else if (s.n.IsMap()) {
    long long from = -1, to = -1;
    for (const auto& [k, x] : s.Map({"from", "to"})) (k == "from" ? from : to) = x.Int(0, (1LL << 53));
    if (from < 0 || to < from) s.Fail("seeds {from, to} needs 0 <= from <= to");
    if (to - from >= 100000) s.Fail("more than 100000 seeds");
    for (long long i = from; i <= to; ++i) out.push_back(static_cast<uint64_t>(i));
  } else {
    for (const SpecNode& x : s.List()) out.push_back(static_cast<uint64_t>(x.Int(0, (1LL << 53))));
  }
  if (out.empty()) s.Fail("at least one seed");
  std::set<uint64_t> seen;
  for (uint64_t v : out)
    if (!seen.insert(v).second) s.Fail("seed " + std::to_string(v) + " is listed twice");
  return out;
}

sim::CorridorSpec CorridorFrom(const json& g) {
  sim::CorridorSpec c;
  auto num = [&](const char* k, double& v) { if (g.contains(k)) v = g[k].get<double>(); };
  auto integer = [&](const char* k, int& v) { if (g.contains(k)) v = g[k].get<int>(); };
  num("length_m", c.length_m), num("width_m", c.width_m), num("height_m", c.height_m);
  integer("doors", c.doors), integer("pillars", c.pillars), integer("clutter", c.clutter);
  num("door_width_m", c.door_width_m), num("door_height_m", c.door_height_m), num("recess_depth_m", c.recess_depth_m);
  num("station_spacing_m", c.station_spacing_m);
  return c;
}

std::vector<SweepScene> Scenes(const SpecNode& list, const fs::path& base) {
  std::vector<SweepScene> out;
  for (const SpecNode& s : list.List()) {
    if (s.n.IsScalar()) {
      SweepScene sc;
      const std::string name = s.Str();
      if (name == "embedded" || name == "corridor") {
        sc.label = "corridor";
        sc.identity = "embedded:" + std::string(sim::EmbeddedCartifCorridor());
      } else {
        sc.file = fs::absolute(base / name);
        if (!fs::is_regular_file(sc.file)) s.Fail("scene file " + sc.file.string() + " does not exist");
        try {
          sim::LoadScene(sc.file);
        } catch (const InputError& e) {
          s.Fail(e.what());
        }
        sc.label = sc.file.stem().string();
        sc.identity = "file:" + ReadText(sc.file);
      }
      out.push_back(sc);
      continue;
    }
    json params = json::object();
    std::vector<uint64_t> seeds = {1};
    bool generate = false;
    for (const auto& [k, v] : s.Map({"generate", "seeds"})) {
      if (k == "seeds") seeds = Seeds(v);
      if (k != "generate") continue;
      generate = true;
      for (const auto& [gk, gv] : v.Map({"length_m", "width_m", "height_m", "doors", "pillars", "clutter", "door_width_m",
                                         "door_height_m", "recess_depth_m", "station_spacing_m"})) {
        if (gk == "doors" || gk == "pillars" || gk == "clutter") params[gk] = gv.Int(0, 1000);
        else params[gk] = gv.Num();
      }
      try {
        CorridorFrom(params).Check();
      } catch (const OptionError& e) {
        v.Fail(e.what());
      }
    }
    if (!generate) s.Fail("a scene is a file name, 'embedded', or {generate: {...}, seeds: ...}");
    for (uint64_t seed : seeds) {
      SweepScene sc;
      sc.label = "generated-" + std::to_string(seed);
      sc.generate = params;
      sc.generate_seed = seed;
      sc.identity = "generate:" + params.dump() + ":" + std::to_string(seed);
      out.push_back(sc);
    }
  }
  if (out.empty()) list.Fail("at least one scene");
  return out;
}

sim::Scene LoadSweepScene(const SweepScene& s) {
  if (s.generate) return sim::GenerateCorridor(CorridorFrom(*s.generate), s.generate_seed);
  return sim::LoadSceneOrEmbedded(s.file);
}

Options CellOptions(const SweepSpec& spec, const SweepCell& cell) {
  Options o;
  if (!spec.config_file.empty()) ApplyConfigFile(o, spec.config_file, kAll);
  for (const auto& [k, v] : cell.settings) ApplySetting(o, k + "=" + v, kAll);
  return o;
}

// Made under a temporary name and renamed: a folder there is complete.
template <typename F>
void Atomically(const fs::path& target, F make) {
  fs::path tmp = target.parent_path() / ("." + target.filename().string() + ".tmp");
  fs::remove_all(tmp);
  fs::create_directories(tmp);
  make(tmp);
  fs::rename(tmp, target);
}

json CellIdentity(const SweepSpec& spec, const SweepCell& c) {
  json axes = json::object();
  for (const auto& [k, v] : c.axis_values) axes[k] = v;
  return {{"key", c.key}, {"sim_key", c.sim_key}, {"scene", spec.scenes[c.scene].label}, {"seed", c.seed}, {"axes", axes}};
}

}  // namespace

SweepSpec ReadSweepSpec(const fs::path& file) { return ParseSweepSpec(ReadText(file), file); }

SweepSpec ParseSweepSpec(const std::string& text, const fs::path& file) {
  SweepSpec spec;
  spec.file = fs::absolute(file);
  spec.text = text;
  const std::string name = spec.file.string();
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw InputError::AtLine(name, e.mark.line + 1, std::string("invalid YAML: ") + e.msg);
  }
  const SpecNode top{root, &name, ""};
  const fs::path base = spec.file.parent_path();
  bool versioned = false, has_scenes = false, has_seeds = false;
  for (const auto& [k, v] : top.Map({"envrecon_sweep", "name", "scenes", "config", "set", "axes", "zip", "seeds", "stages",
                                     "metrics", "time_limit_s", "slurm"})) {
    if (k == "envrecon_sweep") {
      if (v.Int(0, 1000) != 1) v.Fail("sweep format version must be 1");
      versioned = true;
    } else if (k == "name") {
      spec.name = v.Str();
    } else if (k == "scenes") {
      spec.scenes = Scenes(v, base), has_scenes = true;
    } else if (k == "config") {
      spec.config_file = fs::absolute(base / v.Str());
      Options o;
      try {
        ApplyConfigFile(o, spec.config_file, kAll);
      } catch (const std::exception& e) {
        v.Fail(e.what());
      }
    } else if (k == "set") {
      for (const auto& [sk, sv] : v.Map()) {
        CheckSetting(sv, sk, sv.Str());
        spec.settings.emplace_back(sk, sv.Str());
        spec.lines[sk] = sv.Line();
      }
    } else if (k == "axes") {
      for (const auto& [ak, av] : v.Map()) {
        SweepAxis a{ak, AxisValues(av)};
        for (const std::string& x : a.values) CheckSetting(av, ak, x);
        spec.axes.push_back(a);
        spec.lines[ak] = av.Line();
      }
    } else if (k == "zip") {
      for (const SpecNode& group : v.List()) {
        std::vector<SweepAxis> g;
        for (const auto& [ak, av] : group.Map()) {
          SweepAxis a{ak, AxisValues(av)};
          for (const std::string& x : a.values) CheckSetting(av, ak, x);
          spec.lines[ak] = av.Line();
          if (!g.empty() && a.values.size() != g.front().values.size())
            av.Fail("the axes of a zip vary together: " + std::to_string(a.values.size()) + " values here, " +
                    std::to_string(g.front().values.size()) + " for " + g.front().key);
          g.push_back(a);
        }
        if (g.empty()) group.Fail("an empty zip");
        spec.zips.push_back(g);
      }
    } else if (k == "seeds") {
      spec.seeds = Seeds(v), has_seeds = true;
    } else if (k == "stages") {
      std::set<std::string> st;
      for (const SpecNode& x : v.List()) {
        const std::string s = x.Str();
        if (s != "simulate" && s != "reconstruct" && s != "evaluate") x.Fail("unknown stage '" + Printable(s) + "' (simulate, reconstruct, evaluate)");
        st.insert(s);
      }
      if (!st.count("simulate")) v.Fail("every sweep simulates: list simulate");
      spec.reconstruct = st.count("reconstruct") > 0, spec.evaluate = st.count("evaluate") > 0;
      if (spec.evaluate && !spec.reconstruct) v.Fail("evaluate needs reconstruct");
    } else if (k == "metrics") {
      for (const SpecNode& x : v.List()) spec.metrics.push_back(x.Str());
      if (spec.metrics.empty()) v.Fail("an empty list of metrics (leave the key out for the default ones)");
    } else if (k == "time_limit_s") {
      spec.time_limit_s = v.Num();
      if (!(spec.time_limit_s > 0 && spec.time_limit_s <= 7 * 86400)) v.Fail("a time limit in (0, 604800] s");
    } else if (k == "slurm") {
      for (const auto& [sk, sv] : v.Map({"max_tasks"})) spec.slurm_max_tasks = static_cast<int>(sv.Int(1, 100000));
    }
  }
  if (!versioned) top.Fail("not a sweep spec (no 'envrecon_sweep: 1')");
  if (!has_scenes) spec.scenes = {SweepScene{"corridor", {}, std::nullopt, 0, "embedded:" + std::string(sim::EmbeddedCartifCorridor())}};
  if (!has_seeds) spec.seeds = {1};
  if (spec.name.empty()) spec.name = spec.file.stem().string();
  if (spec.metrics.empty())
    spec.metrics = {"planes.correct", "planes.mean_dimension_error_m", "planes.mean_normal_error_deg", "planes.discarded_fraction",
                    "times_s.cell"};
  // An axis named twice would make two cells of one configuration.
  std::set<std::string> keys;
  for (const auto& [k, v] : spec.settings) keys.insert(k);
  auto axis_key = [&](const std::string& k) {
    if (!keys.insert(k).second) top.Fail("'" + k + "' is set twice (in set, axes or zip)");
  };
  for (const SweepAxis& a : spec.axes) axis_key(a.key);
  for (const auto& g : spec.zips)
    for (const SweepAxis& a : g) axis_key(a.key);
  // Counted before they are made: a sweep beyond 100000 cells is a slip (or two sweeps).
  double count = double(spec.scenes.size()) * double(spec.seeds.size());
  for (const SweepAxis& a : spec.axes) count *= double(a.values.size());
  for (const auto& g : spec.zips) count *= double(g.front().values.size());
  if (count > 100000) top.Fail("a sweep of " + FormatDouble(count) + " cells (at most 100000: split it)");
  // Every cell's options checked together (a combination its command refuses), before anything runs.
  ExpandSweep(spec);
  return spec;
}

std::vector<SweepCell> ExpandSweep(const SweepSpec& spec) {
  // The grid's and the zips' combinations, as an odometer (the last turns fastest).
  std::vector<size_t> sizes;
  for (const SweepAxis& a : spec.axes) sizes.push_back(a.values.size());
  for (const auto& g : spec.zips) sizes.push_back(g.front().values.size());
  std::vector<std::vector<Setting>> combos;
  std::vector<size_t> at(sizes.size(), 0);
  for (;;) {
    std::vector<Setting> c;
    for (size_t i = 0; i < spec.axes.size(); ++i) c.emplace_back(spec.axes[i].key, spec.axes[i].values[at[i]]);
    for (size_t z = 0; z < spec.zips.size(); ++z)
      for (const SweepAxis& a : spec.zips[z]) c.emplace_back(a.key, a.values[at[spec.axes.size() + z]]);
    combos.push_back(c);
    size_t i = sizes.size();
    while (i > 0 && ++at[i - 1] == sizes[i - 1]) at[--i] = 0;
    if (i == 0) break;
  }
  std::vector<SweepCell> cells;
  for (size_t s = 0; s < spec.scenes.size(); ++s)
    for (const auto& combo : combos)
      for (uint64_t seed : spec.seeds) {
        SweepCell c;
        c.scene = s, c.seed = seed, c.axis_values = combo;
        c.settings = spec.settings;
        c.settings.insert(c.settings.end(), combo.begin(), combo.end());
        Options o;
        try {
          o = CellOptions(spec, c);
          CheckOptions(o, kAll);
        } catch (const OptionError& e) {
          std::string where;
          for (const auto& [k, v] : combo) where += (where.empty() ? "" : ", ") + k + "=" + v;
          // At the line of the setting the message names (the checks name the keys users type).
          long line = 0;
          for (const auto& [k, l] : spec.lines)
            if (std::string(e.what()).find(k) != std::string::npos) line = l;
          const std::string m = "the cell " + (where.empty() ? std::string("of the base settings") : where) + ": " + e.what();
          throw line > 0 ? InputError::AtLine(spec.file.string(), line, m) : InputError(spec.file.string() + ": " + m);
        }
        c.sim_config = EffectiveConfig(o, kSimulation);
        c.recon_config = EffectiveConfig(o, kReconstruction);
        c.sim_key = Hash({{"scene", spec.scenes[s].identity}, {"seed", seed}, {"config", c.sim_config}});
        c.key = Hash({{"sim", c.sim_key}, {"recon", c.recon_config}, {"reconstruct", spec.reconstruct}, {"evaluate", spec.evaluate}});
        cells.push_back(std::move(c));
      }
  return cells;
}

void RunSweepSimulation(const SweepSpec& spec, const SweepCell& cell, const fs::path& dir, int threads) {
  const fs::path target = dir / "sims" / cell.sim_key;
  if (fs::exists(target)) return;
  fs::create_directories(target.parent_path());
  Options o = CellOptions(spec, cell);
  if (o.sim.threads == 0) o.sim.threads = threads;
  const sim::Scene scene = LoadSweepScene(spec.scenes[cell.scene]);
  Atomically(target, [&](const fs::path& tmp) {
    const auto t0 = Clock::now();
    const sim::SimulationRun run = sim::SimulateDataset(scene, o.sim, cell.seed, tmp, std::string("envrecon ") + Version() + " sweep");
    const double seconds = std::chrono::duration<double>(Clock::now() - t0).count();
    json j = {{"command", "sweep simulate"}, {"utc", UtcNow()}, {"sim_key", cell.sim_key}, {"scene", spec.scenes[cell.scene].label},
              {"seed", cell.seed}, {"config", cell.sim_config}, {"versions", sim::Versions()},
              {"simulation", sim::ToJson(run.result.stats)}, {"times_s", {{"simulate", seconds}}}};
    if (spec.scenes[cell.scene].generate) j["generate"] = *spec.scenes[cell.scene].generate, j["generate_seed"] = spec.scenes[cell.scene].generate_seed;
    WriteFileAtomic(tmp / "sim_run.json", j.dump(2) + "\n");
  });
}

void RunSweepCell(const SweepSpec& spec, const SweepCell& cell, const fs::path& dir, int threads) {
  const fs::path dataset = dir / "sims" / cell.sim_key, target = dir / "cells" / cell.key;
  if (!fs::exists(dataset)) throw InputError(dataset.string() + ": the cell's simulation is not there");
  fs::create_directories(target.parent_path());
  Options o = CellOptions(spec, cell);
  if (o.recon.threads == 0) o.recon.threads = threads;
  const json sim_run = ReadJsonFile(dataset / "sim_run.json");
  Atomically(target, [&](const fs::path& tmp) {
    json times = {{"simulate", sim_run["times_s"]["simulate"]}};
    const auto t0 = Clock::now();
    if (spec.reconstruct) {
      const Reconstruction r = Reconstruct(dataset, o.recon);
      if (!r.success) throw InputError("reconstruction failed: " + r.message);
      fs::create_directories(tmp / "recon");
      WriteReconstruction(r, tmp / "recon");
      times["reconstruct"] = std::chrono::duration<double>(Clock::now() - t0).count();
    }
    if (spec.evaluate) {
      const auto t1 = Clock::now();
      WriteFileAtomic(tmp / "metrics.json", ToJson(EvaluateFolders(dataset, tmp / "recon")).dump(2) + "\n");
      times["evaluate"] = std::chrono::duration<double>(Clock::now() - t1).count();
    }
    times["cell"] = std::chrono::duration<double>(Clock::now() - t0).count() + sim_run["times_s"]["simulate"].get<double>();
    json run = CellIdentity(spec, cell);
    run["command"] = "sweep cell", run["utc"] = UtcNow(), run["dataset"] = fs::relative(dataset, target.parent_path()).string();
    json settings = json::object();
    for (const auto& [k, v] : cell.settings) settings[k] = v;
    run["settings"] = settings, run["config_file"] = spec.config_file.string();
    run["config"] = cell.recon_config, run["versions"] = sim::Versions(), run["times_s"] = times;
    run["threads"] = o.recon.threads;  // as run (0: all cores); the key leaves it out
    WriteFileAtomic(tmp / "run.json", run.dump(2) + "\n");
    // The cell's own page: what it was, and what it measured.
    std::string md = "# Sweep cell " + cell.key + "\n\nScene " + spec.scenes[cell.scene].label + ", seed " + std::to_string(cell.seed) +
                     "; dataset `../" + run["dataset"].get<std::string>() + "`.\n\n| setting | value |\n| --- | --- |\n";
    for (const auto& [k, v] : cell.settings) md += "| " + k + " | " + v + " |\n";
    if (spec.evaluate) {
      md += "\n| metric | value |\n| --- | --- |\n";
      for (const auto& [k, v] : FlattenScalars(ReadJsonFile(tmp / "metrics.json"))) md += "| " + k + " | " + v.dump() + " |\n";
    }
    md += "\n| time | s |\n| --- | --- |\n";
    for (const auto& [k, v] : times.items()) md += "| " + k + " | " + FormatDouble(v.get<double>()) + " |\n";
    WriteFileAtomic(tmp / "report.md", md);
  });
}

namespace detail {

void CheckSweepDir(const fs::path& dir, bool resume) {
  if (!resume) {
    if (fs::exists(dir) && !fs::is_empty(dir))
      throw InputError(dir.string() + ": exists and is not empty (--resume continues a sweep there)");
  } else if (!fs::exists(dir / "spec.yaml")) {
    throw InputError(dir.string() + ": no sweep to resume there (no spec.yaml)");
  }
}

}  // namespace detail

void PrepareSweepDir(const SweepSpec& spec, const fs::path& dir, bool resume) {
  detail::CheckSweepDir(dir, resume);
  fs::create_directories(dir / "cells");
  fs::create_directories(dir / "sims");
  fs::create_directories(dir / "failed");
  WriteFileAtomic(dir / "spec.yaml", spec.text);
  WriteFileAtomic(dir / "sweep.json", json{{"spec", spec.file.empty() ? std::string() : fs::absolute(spec.file).lexically_normal().string()}, {"versions", sim::Versions()}, {"utc", UtcNow()}}.dump(2) + "\n");
}

fs::path SweepSpecOf(const fs::path& dir) {
  if (!fs::exists(dir / "sweep.json")) throw InputError(dir.string() + ": not a sweep folder (no sweep.json)");
  const fs::path own = ReadJsonFile(dir / "sweep.json").value("spec", std::string());
  return !own.empty() && fs::is_regular_file(own) ? own : dir / "spec.yaml";
}

namespace detail {

pid_t Spawn(const fs::path& log, const fs::path& error_file, const std::function<void()>& work) {
  std::fflush(stdout), std::fflush(stderr);
  const pid_t parent = ::getpid();
  const pid_t pid = ::fork();
  if (pid < 0) throw InputError(std::string("fork failed: ") + std::strerror(errno));
  if (pid > 0) return pid;
  // A sweep killed (even by SIGKILL) takes its cells with it: none finishes
  // behind a resumed sweep's back.
  ::prctl(PR_SET_PDEATHSIG, SIGKILL);
  if (::getppid() != parent) ::_exit(1);
  const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd >= 0) ::dup2(fd, 1), ::dup2(fd, 2);
  int code = 0;
  try {
    work();
  } catch (const std::exception& e) {
    std::ofstream(error_file) << e.what();
    code = dynamic_cast<const OptionError*>(&e) ? 2 : 1;
  }
  std::fflush(stdout), std::fflush(stderr);
  ::_exit(code);
}

std::string Describe(int status) {
  if (WIFEXITED(status)) return "exit status " + std::to_string(WEXITSTATUS(status));
  if (WIFSIGNALED(status)) return std::string("killed by signal ") + std::to_string(WTERMSIG(status)) + " (" + strsignal(WTERMSIG(status)) + ")";
  return "status " + std::to_string(status);
}

std::string WhyEnded(const SweepSpec& spec, int status, double seconds, const fs::path& error_file) {
  const bool timed_out = spec.time_limit_s > 0 && seconds > spec.time_limit_s && WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL;
  std::string why = fs::exists(error_file) ? ReadText(error_file) : "";
  if (timed_out) why = "passed the time limit of " + FormatDouble(spec.time_limit_s) + " s";
  if (why.empty() && !(WIFEXITED(status) && WEXITSTATUS(status) == 0)) why = "crashed (" + Describe(status) + ")";
  fs::remove(error_file);
  return why;
}

void RecordFailure(const SweepSpec& spec, const fs::path& dir, const SweepCell& cell, const std::string& why, const std::string& status,
                   double seconds) {
  json f = CellIdentity(spec, cell);
  f["error"] = why, f["status"] = status, f["seconds"] = seconds;
  WriteFileAtomic(dir / "failed" / (cell.key + ".json"), f.dump(2) + "\n");
}

SweepWork PendingWork(const SweepSpec& spec, const fs::path& dir, bool tidy) {
  SweepWork w;
  w.cells = ExpandSweep(spec);
  // What was left half-made is made again.
  if (tidy)
    for (const auto& sub : {"cells", "sims"})
      for (const auto& e : fs::directory_iterator(dir / sub))
        if (e.path().filename().string().front() == '.') fs::remove_all(e.path());
  for (size_t i = 0; i < w.cells.size(); ++i) {
    if (fs::exists(dir / "cells" / w.cells[i].key)) {
      ++w.skipped;
      continue;
    }
    if (tidy) fs::remove(dir / "failed" / (w.cells[i].key + ".json"));
    if (!w.by_sim.count(w.cells[i].sim_key)) w.sim_order.push_back(w.cells[i].sim_key);
    w.by_sim[w.cells[i].sim_key].push_back(i);
  }
  for (const std::string& k : w.sim_order) {
    if (fs::exists(dir / "sims" / k)) w.ready.insert(w.ready.end(), w.by_sim[k].begin(), w.by_sim[k].end());
    else w.sims_to_run.push_back(k);
  }
  return w;
}

}  // namespace detail

namespace {

struct Job {
  bool sim = false;
  size_t cell = 0;  // a cell of that simulation, or the cell
  Clock::time_point start;
};

}  // namespace

SweepOutcome RunSweepLocal(const SweepSpec& spec, const fs::path& dir, const SweepRunOptions& ro) {
  const auto t0 = Clock::now();
  const int cores = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  const int jobs = ro.jobs > 0 ? ro.jobs : cores;
  const int threads = std::max(1, cores / jobs);  // jobs x threads within the cores: no two cells fight for one
  PrepareSweepDir(spec, dir, ro.resume);
  detail::SweepWork w = detail::PendingWork(spec, dir);
  const std::vector<SweepCell>& cells = w.cells;
  auto& by_sim = w.by_sim;
  auto& ready = w.ready;
  const auto& sims_to_run = w.sims_to_run;
  SweepOutcome out;
  out.cells = cells.size(), out.skipped = w.skipped;
  SweepProgress p;
  p.cells = cells.size(), p.done = out.skipped, p.sims = w.sim_order.size(), p.sims_done = w.sim_order.size() - sims_to_run.size();
  std::map<pid_t, Job> running;
  size_t next_sim = 0, next_cell = 0;
  double work_s = 0;  // summed wall time of what finished, for the estimate
  size_t finished = 0;
  auto fail = [&](size_t i, const std::string& why, const std::string& status, double seconds) {
    detail::RecordFailure(spec, dir, cells[i], why, status, seconds);
    out.failed.emplace_back(cells[i].key, why);
    ++p.failed;
  };
  auto report = [&] {
    p.running = running.size();
    p.elapsed_s = std::chrono::duration<double>(Clock::now() - t0).count();
    const size_t left = p.cells - p.done - p.failed;
    p.eta_s = finished > 0 ? work_s / double(finished) * double(left + (sims_to_run.size() - next_sim)) / jobs : -1;
    if (ro.progress) ro.progress(p);
  };
  report();
  while (next_sim < sims_to_run.size() || next_cell < ready.size() || !running.empty()) {
    if (ro.stop && *ro.stop) {
      for (const auto& [pid, job] : running) ::kill(pid, SIGKILL);
      for (const auto& [pid, job] : running) ::waitpid(pid, nullptr, 0);
      out.interrupted = true;
      out.wall_s = std::chrono::duration<double>(Clock::now() - t0).count();
      return out;  // what is done stays done: --resume runs the rest
    }
    // Start what can start: a ready cell before another simulation (results sooner).
    while (static_cast<int>(running.size()) < jobs && (next_cell < ready.size() || next_sim < sims_to_run.size())) {
      Job job;
      job.start = Clock::now();
      if (next_cell < ready.size()) {
        job.cell = ready[next_cell++];
        const SweepCell& c = cells[job.cell];
        const fs::path err = dir / "cells" / ("." + c.key + ".error");
        fs::remove(err);
        running[detail::Spawn(dir / "cells" / ("." + c.key + ".log"), err, [&] { RunSweepCell(spec, c, dir, threads); })] = job;
      } else {
        job.sim = true;
        job.cell = by_sim[sims_to_run[next_sim++]].front();
        const SweepCell& c = cells[job.cell];
        const fs::path err = dir / "sims" / ("." + c.sim_key + ".error");
        fs::remove(err);
        running[detail::Spawn(dir / "sims" / ("." + c.sim_key + ".log"), err, [&] { RunSweepSimulation(spec, c, dir, threads); })] = job;
      }
    }
    report();
    // Wait for a child to end, or a time limit to pass.
    int status = 0;
    pid_t pid = 0;
    for (;;) {
      pid = ::waitpid(-1, &status, WNOHANG);
      if (pid > 0 && running.count(pid)) break;
      if (ro.stop && *ro.stop) break;
      if (spec.time_limit_s > 0)
        for (auto& [q, job] : running)
          if (std::chrono::duration<double>(Clock::now() - job.start).count() > spec.time_limit_s) ::kill(q, SIGKILL);
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    if (pid <= 0) continue;
    const Job job = running[pid];
    running.erase(pid);
    const double seconds = std::chrono::duration<double>(Clock::now() - job.start).count();
    work_s += seconds, ++finished;
    const SweepCell& c = cells[job.cell];
    const std::string why = detail::WhyEnded(spec, status, seconds, dir / (job.sim ? "sims" : "cells") / ("." + (job.sim ? c.sim_key : c.key) + ".error"));
    if (job.sim) {
      ++p.sims_done;
      const std::vector<size_t>& mine = by_sim[c.sim_key];
      if (why.empty() && fs::exists(dir / "sims" / c.sim_key)) {
        fs::remove(dir / "sims" / ("." + c.sim_key + ".log"));
        ready.insert(ready.end(), mine.begin(), mine.end());
      } else {
        for (size_t i : mine) fail(i, "its simulation " + c.sim_key + " failed: " + why, detail::Describe(status), seconds);
      }
    } else if (why.empty() && fs::exists(dir / "cells" / c.key)) {
      fs::remove(dir / "cells" / ("." + c.key + ".log"));
      ++p.done, ++out.ran;
    } else {
      fail(job.cell, why, detail::Describe(status), seconds);
      ++out.ran;
    }
  }
  report();
  AggregateSweep(spec, dir);
  out.wall_s = std::chrono::duration<double>(Clock::now() - t0).count();
  return out;
}

std::vector<std::pair<std::string, json>> FlattenScalars(const json& doc, const std::string& prefix) {
  std::vector<std::pair<std::string, json>> out;
  if (!doc.is_object()) return out;
  for (const auto& [k, v] : doc.items()) {
    const std::string path = prefix.empty() ? k : prefix + "." + k;
    if (v.is_object()) {
      for (auto& x : FlattenScalars(v, path)) out.push_back(std::move(x));
    } else if (v.is_number() || v.is_boolean()) {
      out.emplace_back(path, v);
    }
  }
  return out;
}

}  // namespace envrecon::eval
