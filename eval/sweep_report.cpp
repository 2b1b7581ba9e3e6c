// A sweep's aggregation (eval/sweep.h AggregateSweep): summary.csv and
// summary.json, one row a cell; report.md and report.html with, for each
// axis, each chosen metric against the axis's value (mean and spread over
// the seeds, one line for each combination of the other axes) as SVG plots.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <set>

#include "eval/sweep.h"
#include "recon/base/error.h"
#include "recon/base/json_io.h"
#include "recon/base/text_io.h"

namespace envrecon::eval {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

std::string Short(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4g", v);
  return buf;
}

std::string CsvField(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

std::string Html(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '<') o += "&lt;";
    else if (c == '>') o += "&gt;";
    else if (c == '&') o += "&amp;";
    else if (c == '"') o += "&quot;";
    else o += c;
  }
  return o;
}

std::string FileSafe(const std::string& s) {
  std::string o;
  for (char c : s) o += std::isalnum(static_cast<unsigned char>(c)) ? c : '_';
  return o;
}

struct Row {
  const SweepCell* cell = nullptr;
  std::string status;  // done, failed, missing
  std::string error;
  std::map<std::string, json> values;  // metric path -> scalar
};

// One line of a plot: the mean and spread over seeds at each axis value.
struct Series {
  std::string label;
  std::map<size_t, std::vector<double>> at;  // axis value index -> the seeds' values
};

double Mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return s / double(v.size());
}
double Sd(const std::vector<double>& v) {
  if (v.size() < 2) return 0;
  const double m = Mean(v);
  double s = 0;
  for (double x : v) s += (x - m) * (x - m);
  return std::sqrt(s / double(v.size() - 1));
}

// A plot as SVG: x the axis's values (spaced by value when all are numbers),
// y the metric; a point and bar (mean +- one standard deviation) per series.
std::string Plot(const std::string& axis, const std::vector<std::string>& xs, const std::string& metric,
                 const std::vector<Series>& series) {
  const double W = 560, H = 340, L = 70, R = 20, T = 30, B = 50;
  bool numeric = true;
  std::vector<double> xv;
  for (const std::string& x : xs) {
    char* end = nullptr;
    const double v = std::strtod(x.c_str(), &end);
    numeric = numeric && !x.empty() && *end == '\0' && std::isfinite(v);
    xv.push_back(v);
  }
  if (!numeric)
    for (size_t i = 0; i < xs.size(); ++i) xv[i] = double(i);
  double x0 = *std::min_element(xv.begin(), xv.end()), x1 = *std::max_element(xv.begin(), xv.end());
  if (x1 == x0) x0 -= 1, x1 += 1;
  double y0 = INFINITY, y1 = -INFINITY;
  for (const Series& s : series)
    for (const auto& [i, v] : s.at) y0 = std::min(y0, Mean(v) - Sd(v)), y1 = std::max(y1, Mean(v) + Sd(v));
  if (!std::isfinite(y0)) y0 = 0, y1 = 1;
  if (y1 - y0 < 1e-12 * std::max(1.0, std::abs(y1))) y0 -= 0.5 * std::max(1e-9, std::abs(y0)), y1 += 0.5 * std::max(1e-9, std::abs(y1));
  const double pad = 0.08 * (y1 - y0);
  y0 -= pad, y1 += pad;
  auto px = [&](double x) { return L + (x - x0) / (x1 - x0) * (W - L - R); };
  auto py = [&](double y) { return H - B - (y - y0) / (y1 - y0) * (H - T - B); };
  static const char* const kColours[] = {"#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf"};
  std::string s = "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" + FormatDouble(W) + "\" height=\"" + FormatDouble(H) +
                  "\" font-family=\"sans-serif\" font-size=\"11\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
  s += "<text x=\"" + FormatDouble(W / 2) + "\" y=\"18\" text-anchor=\"middle\" font-size=\"13\">" + Html(metric) + " against " + Html(axis) + "</text>\n";
  s += "<line x1=\"" + FormatDouble(L) + "\" y1=\"" + FormatDouble(H - B) + "\" x2=\"" + FormatDouble(W - R) + "\" y2=\"" + FormatDouble(H - B) + "\" stroke=\"black\"/>\n";
  s += "<line x1=\"" + FormatDouble(L) + "\" y1=\"" + FormatDouble(T) + "\" x2=\"" + FormatDouble(L) + "\" y2=\"" + FormatDouble(H - B) + "\" stroke=\"black\"/>\n";
  for (size_t i = 0; i < xs.size(); ++i)
    s += "<text x=\"" + FormatDouble(px(xv[i])) + "\" y=\"" + FormatDouble(H - B + 16) + "\" text-anchor=\"middle\">" + Html(xs[i]) + "</text>\n";
  for (int k = 0; k <= 4; ++k) {
    const double y = y0 + (y1 - y0) * k / 4;
    s += "<text x=\"" + FormatDouble(L - 6) + "\" y=\"" + FormatDouble(py(y) + 4) + "\" text-anchor=\"end\">" + Short(y) + "</text>\n";
    s += "<line x1=\"" + FormatDouble(L) + "\" y1=\"" + FormatDouble(py(y)) + "\" x2=\"" + FormatDouble(W - R) + "\" y2=\"" + FormatDouble(py(y)) + "\" stroke=\"#ddd\"/>\n";
  }
  s += "<text x=\"" + FormatDouble((L + W - R) / 2) + "\" y=\"" + FormatDouble(H - 12) + "\" text-anchor=\"middle\">" + Html(axis) + "</text>\n";
  for (size_t si = 0; si < series.size(); ++si) {
    const std::string c = kColours[si % 8];
    std::string path;
    for (const auto& [i, v] : series[si].at) {
      const double m = Mean(v), d = Sd(v);
      path += (path.empty() ? "M" : " L") + FormatDouble(px(xv[i])) + " " + FormatDouble(py(m));
      s += "<line x1=\"" + FormatDouble(px(xv[i])) + "\" y1=\"" + FormatDouble(py(m - d)) + "\" x2=\"" + FormatDouble(px(xv[i])) + "\" y2=\"" + FormatDouble(py(m + d)) +
           "\" stroke=\"" + c + "\"/>\n";
      s += "<circle cx=\"" + FormatDouble(px(xv[i])) + "\" cy=\"" + FormatDouble(py(m)) + "\" r=\"3.5\" fill=\"" + c + "\"/>\n";
    }
    s += "<path d=\"" + path + "\" fill=\"none\" stroke=\"" + c + "\"/>\n";
    if (series.size() > 1 || !series[si].label.empty())
      s += "<text x=\"" + FormatDouble(L + 10) + "\" y=\"" + FormatDouble(T + 12 + 13 * double(si)) + "\" fill=\"" + c + "\">" + Html(series[si].label) + "</text>\n";
  }
  return s + "</svg>\n";
}

}  // namespace

void AggregateSweep(const SweepSpec& spec, const fs::path& dir) {
  const std::vector<SweepCell> cells = ExpandSweep(spec);
  std::vector<Row> rows;
  std::vector<std::string> columns;  // metric paths in first-seen order
  std::set<std::string> seen;
  auto add = [&](Row& r, const std::string& path, const json& v) {
    r.values[path] = v;
    if (seen.insert(path).second) columns.push_back(path);
  };
  for (const SweepCell& c : cells) {
    Row r;
    r.cell = &c;
    const fs::path cd = dir / "cells" / c.key, failed = dir / "failed" / (c.key + ".json");
    if (fs::exists(cd / "run.json")) {
      r.status = "done";
      if (fs::exists(cd / "metrics.json"))
        for (const auto& [k, v] : FlattenScalars(ReadJsonFile(cd / "metrics.json"))) add(r, k, v);
      // The reconstruction's Table I (the paper's stages), then the stage timings.
      if (fs::exists(cd / "recon" / "stats.json"))
        for (const auto& [k, v] : FlattenScalars(ReadJsonFile(cd / "recon" / "stats.json")["table_i"], "table_i")) add(r, k, v);
      for (const auto& [k, v] : FlattenScalars(ReadJsonFile(cd / "run.json")["times_s"], "times_s")) add(r, k, v);
    } else if (fs::exists(failed)) {
      r.status = "failed";
      const json f = ReadJsonFile(failed);
      r.error = f.value("error", std::string()) + " (" + f.value("status", std::string()) + ")";
    } else {
      r.status = "missing";
    }
    rows.push_back(std::move(r));
  }
  std::vector<std::string> axes;
  std::map<std::string, std::vector<std::string>> axis_values;
  for (const SweepAxis& a : spec.axes) axes.push_back(a.key), axis_values[a.key] = a.values;
  for (const auto& g : spec.zips)
    for (const SweepAxis& a : g) axes.push_back(a.key), axis_values[a.key] = a.values;

  // summary.csv and summary.json
  std::string csv = "key,status,scene,seed";
  for (const std::string& a : axes) csv += "," + CsvField(a);
  for (const std::string& m : columns) csv += "," + CsvField(m);
  csv += ",error\n";
  json summary = {{"sweep", spec.name}, {"spec", spec.file.filename().string()}, {"axes", axes}, {"cells", json::array()}};
  size_t done = 0, failed = 0;
  for (const Row& r : rows) {
    const SweepCell& c = *r.cell;
    done += r.status == "done", failed += r.status == "failed";
    csv += c.key + "," + r.status + "," + CsvField(spec.scenes[c.scene].label) + "," + std::to_string(c.seed);
    json cell = {{"key", c.key}, {"status", r.status}, {"scene", spec.scenes[c.scene].label}, {"seed", c.seed}};
    json av = json::object();
    for (const auto& [k, v] : c.axis_values) csv += "," + CsvField(v), av[k] = v;
    json mv = json::object();
    for (const std::string& m : columns) {
      const auto it = r.values.find(m);
      csv += ",";
      if (it == r.values.end()) continue;
      csv += it->second.is_boolean() ? (it->second.get<bool>() ? "true" : "false") : FormatDouble(it->second.get<double>());
      mv[m] = it->second;
    }
    csv += "," + CsvField(r.error) + "\n";
    cell["axes"] = av, cell["metrics"] = mv;
    if (!r.error.empty()) cell["error"] = r.error;
    summary["cells"].push_back(cell);
  }
  summary["done"] = done, summary["failed"] = failed, summary["total"] = rows.size();
  WriteFileAtomic(dir / "summary.csv", csv);
  WriteFileAtomic(dir / "summary.json", summary.dump(2) + "\n");

  // The plots: for each axis and metric, one series per combination of the
  // other axes (and the scene), each point the mean over seeds.
  fs::create_directories(dir / "plots");
  std::string md = "# Sweep " + spec.name + "\n\n" + std::to_string(rows.size()) + " cells: " + std::to_string(done) + " done, " +
                   std::to_string(failed) + " failed, " + std::to_string(rows.size() - done - failed) + " not run. Spec: `spec.yaml`; " +
                   "every cell in `summary.csv` and `summary.json`.\n";
  std::string html = "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>Sweep " + Html(spec.name) +
                     "</title>\n<style>body{font-family:sans-serif;max-width:1100px;margin:2em auto}table{border-collapse:collapse}"
                     "td,th{border:1px solid #ccc;padding:2px 6px;text-align:right}th{background:#f3f3f3}.failed{color:#b00}</style>"
                     "</head><body>\n<h1>Sweep " + Html(spec.name) + "</h1>\n<p>" + std::to_string(rows.size()) + " cells: " +
                     std::to_string(done) + " done, " + std::to_string(failed) + " failed, " + std::to_string(rows.size() - done - failed) +
                     " not run. <a href=\"spec.yaml\">spec.yaml</a>, <a href=\"summary.csv\">summary.csv</a>, "
                     "<a href=\"summary.json\">summary.json</a>.</p>\n";
  for (const std::string& axis : axes) {
    const std::vector<std::string>& xs = axis_values[axis];
    md += "\n## Against " + axis + "\n";
    html += "<h2>Against " + Html(axis) + "</h2>\n";
    for (const std::string& metric : spec.metrics) {
      std::map<std::string, Series> groups;
      std::vector<std::string> order;  // the series in the spec's order of values
      for (const Row& r : rows) {
        const auto it = r.values.find(metric);
        if (r.status != "done" || it == r.values.end() || !it->second.is_number()) continue;
        std::string label = spec.scenes.size() > 1 ? spec.scenes[r.cell->scene].label : "";
        size_t xi = 0;
        for (const auto& [k, v] : r.cell->axis_values) {
          if (k == axis) xi = static_cast<size_t>(std::find(xs.begin(), xs.end(), v) - xs.begin());
          else label += (label.empty() ? "" : ", ") + k + "=" + v;
        }
        if (!groups.count(label)) order.push_back(label);
        groups[label].label = label;
        groups[label].at[xi].push_back(it->second.get<double>());
      }
      if (groups.empty()) continue;
      std::vector<Series> series;
      if (groups.size() <= 8) {
        for (const std::string& l : order) series.push_back(groups[l]);
      } else {  // too many lines to read: over everything else
        Series all{"over every other axis and the seeds", {}};
        for (auto& [l, s] : groups)
          for (auto& [i, v] : s.at) all.at[i].insert(all.at[i].end(), v.begin(), v.end());
        series.push_back(all);
      }
      const std::string file = "plots/" + FileSafe(metric) + "__" + FileSafe(axis) + ".svg";
      WriteFileAtomic(dir / file, Plot(axis, xs, metric, series));
      md += "\n### " + metric + "\n\n![" + metric + " against " + axis + "](" + file + ")\n\n| " + axis + " |";
      html += "<h3>" + Html(metric) + "</h3>\n<img src=\"" + file + "\" alt=\"" + Html(metric + " against " + axis) + "\">\n<table><tr><th>" +
              Html(axis) + "</th>";
      for (const Series& s : series) md += " " + (s.label.empty() ? "mean +- sd (n)" : s.label) + " |", html += "<th>" + Html(s.label.empty() ? "mean ± sd (n)" : s.label) + "</th>";
      md += "\n| --- |";
      for (size_t i = 0; i < series.size(); ++i) md += " --- |";
      md += "\n";
      html += "</tr>\n";
      for (size_t xi = 0; xi < xs.size(); ++xi) {
        md += "| " + xs[xi] + " |";
        html += "<tr><td>" + Html(xs[xi]) + "</td>";
        for (const Series& s : series) {
          const auto it = s.at.find(xi);
          const std::string v = it == s.at.end() ? "" : Short(Mean(it->second)) + " +- " + Short(Sd(it->second)) + " (" + std::to_string(it->second.size()) + ")";
          md += " " + v + " |";
          html += "<td>" + Html(v) + "</td>";
        }
        md += "\n";
        html += "</tr>\n";
      }
      html += "</table>\n";
    }
  }
  // The cells, each linked to its own page; the failed ones with their error.
  md += "\n## Cells\n\n| cell | scene | seed |";
  html += "<h2>Cells</h2>\n<table><tr><th>cell</th><th>scene</th><th>seed</th>";
  for (const std::string& a : axes) md += " " + a + " |", html += "<th>" + Html(a) + "</th>";
  for (const std::string& m : spec.metrics) md += " " + m + " |", html += "<th>" + Html(m) + "</th>";
  md += "\n| --- | --- | --- |";
  for (size_t i = 0; i < axes.size() + spec.metrics.size(); ++i) md += " --- |";
  md += "\n";
  html += "</tr>\n";
  for (const Row& r : rows) {
    const SweepCell& c = *r.cell;
    const std::string link = r.status == "done" ? "[" + c.key + "](cells/" + c.key + "/report.md)" : c.key + " (" + r.status + ")";
    md += "| " + link + " | " + spec.scenes[c.scene].label + " | " + std::to_string(c.seed) + " |";
    html += std::string("<tr") + (r.status == "done" ? "" : " class=\"failed\"") + "><td>" +
            (r.status == "done" ? "<a href=\"cells/" + c.key + "/report.md\">" + c.key + "</a>" : c.key + " (" + r.status + ")") + "</td><td>" +
            Html(spec.scenes[c.scene].label) + "</td><td>" + std::to_string(c.seed) + "</td>";
    for (const auto& [k, v] : c.axis_values) md += " " + v + " |", html += "<td>" + Html(v) + "</td>";
    for (const std::string& m : spec.metrics) {
      const auto it = r.values.find(m);
      const std::string v = it == r.values.end() ? "" : it->second.is_boolean() ? it->second.dump() : Short(it->second.get<double>());
      md += " " + v + " |", html += "<td>" + Html(v) + "</td>";
    }
    md += "\n";
    html += "</tr>\n";
  }
  html += "</table>\n";
  if (failed > 0) {
    md += "\n## Failed cells\n\n";
    html += "<h2 class=\"failed\">Failed cells</h2>\n<ul>\n";
    for (const Row& r : rows)
      if (r.status == "failed") {
        std::string where;
        for (const auto& [k, v] : r.cell->axis_values) where += (where.empty() ? "" : ", ") + k + "=" + v;
        md += "- " + r.cell->key + " (" + spec.scenes[r.cell->scene].label + ", seed " + std::to_string(r.cell->seed) +
              (where.empty() ? "" : ", " + where) + "): " + r.error + "\n";
        html += "<li class=\"failed\">" + Html(r.cell->key + " (" + where + "): " + r.error) + "</li>\n";
      }
    html += "</ul>\n";
  }
  WriteFileAtomic(dir / "report.md", md);
  WriteFileAtomic(dir / "report.html", html + "</body></html>\n");
}

}  // namespace envrecon::eval
