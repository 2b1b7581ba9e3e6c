// The C interface of envrecon's image module (recon/io/image_module.cpp, built
// as a shared module linked to OpenImageIO and loaded on first use by
// recon/io/image_io.cpp): plain types only across the boundary.
#pragma once

#include <cstddef>

extern "C" {

// Returns the buffer to fill with width x height x channels values of the
// kind asked for (interleaved, top row first), or null to give up.
typedef void* (*EnvreconImageAlloc)(void* context, int width, int height, int channels);

// kind 0: 8-bit values; 1: floats in [0, 1]. Returns 0 on success; else
// nonzero with the reason (naming the file) in message[0..size).
int envrecon_image_read(const char* path, int kind, EnvreconImageAlloc alloc, void* context, char* message,
                        size_t size);

// Writes 8-bit values to `temporary` in the format `path`'s extension
// names (the caller renames it). Returns 0 on success, as above.
int envrecon_image_write8(const char* path, const char* temporary, int width, int height, int channels,
                          const unsigned char* data, char* message, size_t size);
}
