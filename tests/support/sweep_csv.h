// A sweep's summary.csv without its timing columns (times_s.*): what two runs
// of the same sweep (resumed, or on another backend) must give alike.
#pragma once

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace envrecon::test {

// The header, then each row; fields past the header are kept.
inline std::vector<std::string> CsvWithoutTimes(const std::filesystem::path& csv) {
  std::ifstream in(csv);
  std::string header, line;
  std::getline(in, header);
  std::vector<bool> keep;
  std::stringstream hs(header);
  std::string col;
  std::vector<std::string> out = {""};
  while (std::getline(hs, col, ',')) keep.push_back(col.rfind("times_s.", 0) != 0), out[0] += keep.back() ? col + "," : "";
  while (std::getline(in, line)) {
    std::stringstream ls(line);
    std::string row, f;
    for (size_t i = 0; std::getline(ls, f, ','); ++i)
      if (i >= keep.size() || keep[i]) row += f + ",";
    out.push_back(row);
  }
  return out;
}

}  // namespace envrecon::test
