// ENVRECON_ASAN: defined where the tests are built under AddressSanitizer
// (GCC's __SANITIZE_ADDRESS__, clang's __has_feature(address_sanitizer)).
#pragma once

#if defined(__SANITIZE_ADDRESS__)
#define ENVRECON_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define ENVRECON_ASAN 1
#endif
#endif
