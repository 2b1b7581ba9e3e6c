// The C interface of envrecon's webcam module (hw/v4l2_module.cpp, built as
// a shared module linked to OpenCV's videoio and loaded on first use by
// hw/acquire.cpp): plain types only across the boundary.
#pragma once

#include <cstddef>

extern "C" {

// A V4L2 webcam (`device`: a path or an index) asked for width x height
// frames; null on failure, with the reason in message[0..size).
void* envrecon_v4l2_open(const char* device, int width, int height, char* message, size_t size);

// A fresh frame as RGB into rgb (width x height x 3 bytes, the size asked
// for at open). Returns 0; 1 when the webcam gave no frame; 2 when its
// frames are another size (given in *got_width, *got_height).
int envrecon_v4l2_grab(void* camera, unsigned char* rgb, int* got_width, int* got_height);

void envrecon_v4l2_close(void* camera);
}
