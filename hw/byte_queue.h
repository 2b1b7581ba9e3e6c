// A byte queue for the stream decoders: bytes are appended at the back and
// consumed from the front, and what is held stays contiguous, so a candidate
// frame's checksum is computed where it lies instead of on a copy.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

namespace envrecon::hw {

class ByteQueue {
 public:
  void Append(std::span<const uint8_t> bytes) {
    if (head_ > 0 && head_ * 2 >= buf_.size()) {  // compact: amortised O(1) a byte
      buf_.erase(buf_.begin(), buf_.begin() + static_cast<std::ptrdiff_t>(head_));
      head_ = 0;
    }
    buf_.insert(buf_.end(), bytes.begin(), bytes.end());
  }
  // Drops the first n (at most size()) bytes.
  void Consume(size_t n) {
    head_ += n;
    if (head_ >= buf_.size()) {
      buf_.clear();
      head_ = 0;
    }
  }
  size_t size() const { return buf_.size() - head_; }
  bool empty() const { return size() == 0; }
  const uint8_t* data() const { return buf_.data() + head_; }
  uint8_t operator[](size_t i) const { return buf_[head_ + i]; }
  std::span<const uint8_t> first(size_t n) const { return {data(), n}; }

 private:
  std::vector<uint8_t> buf_;
  size_t head_ = 0;
};

}  // namespace envrecon::hw
