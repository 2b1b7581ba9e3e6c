// One scan line as a scanner sent it, whatever its protocol: what the LMS2xx
// 0xB0 reply and the CoLa LMDscandata reply both decode to.
#pragma once

#include <cstdint>
#include <optional>
#include <vector>

namespace envrecon::hw {

struct DeviceScan {
  uint32_t counter = 0;                 // the device's scan counter (LMS2xx: the stream position, it sends none)
  std::optional<double> device_time_s;  // CoLa: time since power-on when the scan started; LMS2xx: none
  double start_angle_rad = 0.0;         // angle of the first value, scanner frame, counter-clockwise from x
  double step_rad = 0.0;                // angle between values
  double frequency_hz = 0.0;            // scan frequency when the device says it (CoLa), else 0
  std::vector<double> ranges_m;         // one per beam; NaN where the device gave no range (error code, no echo)
  std::vector<uint16_t> raw;            // the values as sent (LMS2xx: with their flag bits)
  uint8_t status = 0;                   // LMS2xx status byte; CoLa: the device status word's second byte
};

}  // namespace envrecon::hw
