// DDS domain ids of the tests, one per test (ctest runs tests in parallel; a test on its
// own domain sees no other test's participants). All in one place so none is used twice.
#pragma once

#include <cstdint>

namespace ahead::test::dds_domain {

inline constexpr uint32_t kTelemetryFields = 41;
inline constexpr uint32_t kCommandBeforeStart = 42;
inline constexpr uint32_t kMalformedCommands = 43;
inline constexpr uint32_t kTwoWriters = 44;
inline constexpr uint32_t kLoopEstop = 45;
inline constexpr uint32_t kMonitorAndEstop = 46;
inline constexpr uint32_t kNoController = 47;
inline constexpr uint32_t kCommandBeforeControllerProcess = 48;
inline constexpr uint32_t kBadDocuments = 51;
inline constexpr uint32_t kSecureProcesses = 52;
inline constexpr uint32_t kRobotProcesses = 61;

}  // namespace ahead::test::dds_domain
