#include "recon/base/json_io.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>

namespace envrecon {

JsonIn JsonIn::operator[](const std::string& key) const {
  if (!v_->is_object()) Fail("expected an object");
  auto it = v_->find(key);
  std::string child = path_.empty() ? key : path_ + "." + key;
  if (it == v_->end()) throw InputError::AtField(file_, child, "missing");
  return JsonIn(*it, file_, child);
}

bool JsonIn::Has(const std::string& key) const { return v_->is_object() && v_->contains(key); }

JsonIn JsonIn::At(size_t index) const {
  if (!v_->is_array()) Fail("expected an array");
  if (index >= v_->size()) Fail("index " + std::to_string(index) + " out of range");
  return JsonIn((*v_)[index], file_, path_ + "[" + std::to_string(index) + "]");
}

size_t JsonIn::Size() const {
  if (!v_->is_array()) Fail("expected an array");
  return v_->size();
}

double JsonIn::Num() const {
  if (!v_->is_number()) Fail("expected a number");
  double d = v_->get<double>();
  if (!std::isfinite(d)) Fail("expected a finite number");
  return d;
}

long long JsonIn::Int(long long min, long long max) const {
  if (!v_->is_number_integer()) Fail("expected an integer");
  long long i = v_->get<long long>();
  if (i < min || i > max)
    Fail("value " + std::to_string(i) + " outside [" + std::to_string(min) + ", " + std::to_string(max) + "]");
  return i;
}

std::string JsonIn::Str() const {
  if (!v_->is_string()) Fail("expected a string");
  return v_->get<std::string>();
}

bool JsonIn::Bool() const {
  if (!v_->is_boolean()) Fail("expected true or false");
  return v_->get<bool>();
}

Eigen::Vector3d JsonIn::Vec3() const {
  if (Size() != 3) Fail("expected 3 numbers");
  return {At(0).Num(), At(1).Num(), At(2).Num()};
}

Eigen::Isometry3d JsonIn::Pose() const {
  Eigen::Vector3d t = (*this)["translation_m"].Vec3();
  JsonIn q = (*this)["rotation_xyzw"];
  if (q.Size() != 4) q.Fail("expected 4 numbers (x, y, z, w)");
  Eigen::Quaterniond quat(q.At(3).Num(), q.At(0).Num(), q.At(1).Num(), q.At(2).Num());
  if (std::abs(quat.norm() - 1.0) > 1e-6) q.Fail("quaternion is not of unit length");
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = quat.normalized().toRotationMatrix();
  pose.translation() = t;
  return pose;
}

void JsonIn::Fail(const std::string& message) const {
  throw InputError::AtField(file_, path_.empty() ? "(document)" : path_, message);
}

nlohmann::ordered_json Vec3ToJson(const Eigen::Vector3d& v) { return nlohmann::ordered_json::array({v.x(), v.y(), v.z()}); }

nlohmann::ordered_json PoseToJson(const Eigen::Isometry3d& pose) {
  Eigen::Quaterniond q(pose.linear());
  q.normalize();
  if (q.w() < 0) q.coeffs() = -q.coeffs();
  return {{"translation_m", Vec3ToJson(pose.translation())},
          {"rotation_xyzw", nlohmann::ordered_json::array({q.x(), q.y(), q.z(), q.w()})}};
}

std::string ReadWholeFile(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path.string() + ": cannot open: " + std::strerror(errno));
  // A regular file in one read of its size; anything else (a pipe) as it streams.
  std::error_code ec;
  const auto size = std::filesystem::is_regular_file(path, ec) ? std::filesystem::file_size(path, ec) : 0;
  if (!ec && size > 0) {
    std::string s(static_cast<size_t>(size), '\0');
    in.read(s.data(), static_cast<std::streamsize>(size));
    s.resize(static_cast<size_t>(in.gcount()));
    if (in.bad()) throw InputError(path.string() + ": read error");
    if (in.gcount() == static_cast<std::streamsize>(size) && in.peek() == std::char_traits<char>::eof()) return s;
    std::ostringstream rest;  // it grew while read: the rest as it streams
    in.clear();
    rest << in.rdbuf();
    return s + rest.str();
  }
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw InputError(path.string() + ": read error");
  return ss.str();
}

nlohmann::json ReadJsonFile(const std::filesystem::path& path) {
  const std::string text = ReadWholeFile(path);
  return ParseJson(text, path.string());
}

nlohmann::json ParseJson(const std::string& text, const std::string& file) {
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    throw InputError::AtByte(file, static_cast<long long>(e.byte), std::string("invalid JSON: ") + e.what());
  } catch (const nlohmann::json::exception& e) {
    // e.g. out_of_range 406: a number too large for a double.
    throw InputError(file + ": invalid JSON: " + e.what());
  }
}

AtomicFileWriter::AtomicFileWriter(const std::filesystem::path& path) : path_(path), tmp_(path.string() + ".tmp") {
  fd_ = ::open(tmp_.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd_ < 0) throw InputError(tmp_.string() + ": cannot create: " + std::strerror(errno));
}

AtomicFileWriter::~AtomicFileWriter() {
  if (fd_ < 0) return;  // committed (or never opened)
  ::close(fd_);
  std::error_code ec;
  std::filesystem::remove(tmp_, ec);  // nothing left behind on any failure
}

void AtomicFileWriter::Write(const char* data, size_t bytes) {
  if (fd_ < 0) throw InputError(tmp_.string() + ": written after it was committed");
  size_t done = 0;
  while (done < bytes) {
    const ssize_t n = ::write(fd_, data + done, bytes - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      throw InputError(tmp_.string() + ": write failed: " + std::strerror(errno));
    }
    done += static_cast<size_t>(n);
  }
}

void AtomicFileWriter::Commit() {
  if (fd_ < 0) throw InputError(tmp_.string() + ": committed twice");
  const bool synced = ::fsync(fd_) == 0;
  const int sync_err = errno;
  const bool closed = ::close(fd_) == 0;
  const int err = synced ? errno : sync_err;
  fd_ = -1;
  std::error_code ec;
  if (!synced || !closed) {
    std::filesystem::remove(tmp_, ec);
    throw InputError(tmp_.string() + ": fsync/close failed: " + std::strerror(err));
  }
  std::filesystem::rename(tmp_, path_, ec);
  if (ec) {
    const std::string why = ec.message();
    std::filesystem::remove(tmp_, ec);
    throw InputError(path_.string() + ": cannot replace: " + why);
  }
}

void WriteFileAtomic(const std::filesystem::path& path, const std::string& contents) {
  AtomicFileWriter w(path);
  w.Write(contents);
  w.Commit();
}

}  // namespace envrecon
