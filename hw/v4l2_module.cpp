// envrecon's webcam module: V4L2 webcams through OpenCV's videoio. See
// hw/v4l2_module.h.
#include "hw/v4l2_module.h"

#include <algorithm>
#include <cstring>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <string>

namespace {

struct Camera {
  cv::VideoCapture cap;
  int width = 0, height = 0;
};

void Say(const std::string& text, char* message, size_t size) {
  if (size == 0) return;
  const size_t n = std::min(size - 1, text.size());
  std::memcpy(message, text.data(), n);
  message[n] = '\0';
}

}  // namespace

extern "C" void* envrecon_v4l2_open(const char* device, int width, int height, char* message, size_t size) {
  try {
    const std::string name = device;
    auto cam = new Camera;
    cam->width = width, cam->height = height;
    const bool index = !name.empty() && name.find_first_not_of("0123456789") == std::string::npos;
    const bool ok = index ? cam->cap.open(std::stoi(name), cv::CAP_V4L2) : cam->cap.open(name, cv::CAP_V4L2);
    if (ok && cam->cap.isOpened()) {
      cam->cap.set(cv::CAP_PROP_FRAME_WIDTH, width);
      cam->cap.set(cv::CAP_PROP_FRAME_HEIGHT, height);
      return cam;
    }
    delete cam;
    Say(name + ": cannot open the webcam through V4L2", message, size);
  } catch (const std::exception& e) {
    Say(std::string(device) + ": cannot open the webcam through V4L2 (" + e.what() + ")", message, size);
  }
  return nullptr;
}

extern "C" int envrecon_v4l2_grab(void* camera, unsigned char* rgb, int* got_width, int* got_height) {
  try {
    Camera& cam = *static_cast<Camera*>(camera);
    cv::Mat frame;
    for (int i = 0; i < 3 && frame.empty(); ++i) cam.cap.read(frame);  // a stale buffered frame first, then a fresh one
    cam.cap.read(frame);
    if (frame.empty()) return 1;
    *got_width = frame.cols, *got_height = frame.rows;
    if (frame.cols != cam.width || frame.rows != cam.height) return 2;
    cv::Mat out;
    cv::cvtColor(frame, out, cv::COLOR_BGR2RGB);
    for (int y = 0; y < out.rows; ++y) std::memcpy(rgb + size_t(y) * out.cols * 3, out.ptr(y), size_t(out.cols) * 3);
    return 0;
  } catch (const std::exception&) {
    return 1;
  }
}

extern "C" void envrecon_v4l2_close(void* camera) { delete static_cast<Camera*>(camera); }
