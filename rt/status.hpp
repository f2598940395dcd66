// Status: what run-time operations that can fail return (asserts are for invariants).
// Trivially copyable and allocation-free so the real-time path can use it too.
// [[nodiscard]]: every result is handled (an error reported, counted or acted on); where
// ignoring one is provably right, a comment says why.
#pragma once

#include <cstdint>

namespace ahead::rt {

enum class StatusCode : uint8_t {
  kOk = 0,
  kInvalidArgument,  // caller error: a value out of range, a wrong lifecycle state
  kUnavailable,      // nothing there yet / try again (e.g. no frame, no answer)
  kCapacity,         // a fixed capacity was exceeded
  kIoError,          // the OS or a device refused (errno in detail)
  kTimeout,
  kDataError,  // malformed input (file, frame, answer)
};

class [[nodiscard]] Status {
 public:
  constexpr Status() = default;
  // message must have static storage duration (a string literal).
  constexpr Status(StatusCode code, const char* message) : code_(code), message_(message) {}

  static constexpr Status ok() { return {}; }
  constexpr bool is_ok() const { return code_ == StatusCode::kOk; }
  constexpr explicit operator bool() const { return is_ok(); }
  constexpr StatusCode code() const { return code_; }
  constexpr const char* message() const { return message_; }

 private:
  StatusCode code_ = StatusCode::kOk;
  const char* message_ = "ok";
};

}  // namespace ahead::rt
