// Reading JSON documents with errors that name the file and the field path.
#pragma once

#include <Eigen/Geometry>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "recon/base/error.h"

namespace envrecon {

// A view of one JSON value with its path ("rig.scanner.fov_rad") for messages.
class JsonIn {
 public:
  JsonIn(const nlohmann::json& value, std::string file, std::string path = "")
      : v_(&value), file_(std::move(file)), path_(std::move(path)) {}

  JsonIn operator[](const std::string& key) const;   // required member
  bool Has(const std::string& key) const;
  JsonIn At(size_t index) const;                     // array element
  size_t Size() const;                               // array length (fails if not an array)

  double Num() const;                 // finite number
  long long Int(long long min, long long max) const;
  std::string Str() const;
  bool Bool() const;
  Eigen::Vector3d Vec3() const;
  Eigen::Isometry3d Pose() const;     // {"translation_m": [3], "rotation_xyzw": [4]}

  const nlohmann::json& raw() const { return *v_; }
  const std::string& path() const { return path_; }
  [[noreturn]] void Fail(const std::string& message) const;

 private:
  const nlohmann::json* v_;
  std::string file_;
  std::string path_;
};

// Writers keep keys in the order given (manifests read top-down).
nlohmann::ordered_json PoseToJson(const Eigen::Isometry3d& pose);
nlohmann::ordered_json Vec3ToJson(const Eigen::Vector3d& v);

// Parses a JSON file or text; every parse failure is an InputError naming the
// file (and the byte, for syntax errors).
nlohmann::json ReadJsonFile(const std::filesystem::path& path);
nlohmann::json ParseJson(const std::string& text, const std::string& file);
// Reads a whole file; a missing or unreadable file is an InputError naming it.
std::string ReadWholeFile(const std::filesystem::path& path);
// Writes a file atomically: a temporary beside it, fsync, rename.
void WriteFileAtomic(const std::filesystem::path& path, const std::string& contents);

// The same for a file written piece by piece (a large one need not be held
// in memory whole): Write appends to the temporary PATH.tmp, Commit syncs it
// and renames it into place. Destroyed without Commit (an exception on the
// way), the temporary is removed and the file as it was is left alone.
class AtomicFileWriter {
 public:
  explicit AtomicFileWriter(const std::filesystem::path& path);
  ~AtomicFileWriter();
  AtomicFileWriter(const AtomicFileWriter&) = delete;
  AtomicFileWriter& operator=(const AtomicFileWriter&) = delete;
  void Write(const char* data, size_t bytes);
  void Write(const std::string& s) { Write(s.data(), s.size()); }
  void Commit();

 private:
  std::filesystem::path path_, tmp_;
  int fd_ = -1;
};

}  // namespace envrecon
