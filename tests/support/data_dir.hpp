// The shared data folder for tests that read the real files: $AHEAD_DATA or the folder
// beside the checkout. Tests call AHEAD_REQUIRE_DATA() and are skipped, saying so, when
// it is absent.
#pragma once

#include <cstdlib>
#include <filesystem>
#include <string>

#include <gtest/gtest.h>

namespace ahead::test {

inline std::string data_dir() {
  const char* env = std::getenv("AHEAD_DATA");
  return env && *env ? env : AHEAD_TEST_DATA_DIR;
}

inline bool data_available() {
  return std::filesystem::exists(data_dir() + "/Matterport3DSimulator/connectivity") &&
         std::filesystem::exists(data_dir() + "/HA-VLN/HA-R2R-DE/HA_val_seen.json");
}

}  // namespace ahead::test

#define AHEAD_REQUIRE_DATA()                                                                 \
  do {                                                                                       \
    if (!::ahead::test::data_available())                                                    \
      GTEST_SKIP() << "needs the shared data folder (" << ::ahead::test::data_dir()          \
                   << " with Matterport3DSimulator/ and HA-VLN/); set AHEAD_DATA to run it"; \
  } while (0)
