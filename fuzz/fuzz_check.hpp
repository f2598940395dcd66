// The fuzz targets' contract checks: a broken contract aborts with the condition and a
// note, which libFuzzer reports as a crash (and saves the input) and which fails the
// corpus replay that ctest runs. Not assert(): it must hold in release builds too.
#pragma once

#include <cstdio>
#include <cstdlib>
#include <string>

#define FUZZ_CHECK(condition, note)                                                             \
  do {                                                                                          \
    if (!(condition)) {                                                                         \
      std::fprintf(stderr, "%s:%d: contract broken: %s (%s)\n", __FILE__, __LINE__, #condition, \
                   std::string(note).c_str());                                                  \
      std::abort();                                                                             \
    }                                                                                           \
  } while (0)

// One line: no control characters (errors are logged and shown on one line).
inline bool one_line(const std::string& text) {
  for (char c : text) {
    if (static_cast<unsigned char>(c) < 0x20) return false;
  }
  return true;
}
