// FixedString: a NUL-terminated string with inline capacity N (bytes, excluding the
// NUL). Never allocates; text that does not fit is truncated (at a UTF-8 character
// boundary) and the truncation reported, so prompt phrases and names can cross threads
// as plain bytes.
#pragma once

#include <algorithm>
#include <cstdarg>
#include <cstdio>
#include <cstring>
#include <string_view>

namespace ahead::rt {

// The longest prefix of text of at most max_bytes that does not split a UTF-8 sequence.
constexpr std::string_view utf8_prefix(std::string_view text, size_t max_bytes) noexcept {
  if (text.size() <= max_bytes) return text;
  size_t n = max_bytes;
  while (n > 0 && (static_cast<unsigned char>(text[n]) & 0xC0) == 0x80) --n;  // text[n]: a continuation byte
  return text.substr(0, n);
}

template <size_t N>
class FixedString {
 public:
  static constexpr size_t kCapacity = N;

  constexpr FixedString() noexcept { chars_[0] = '\0'; }
  explicit FixedString(std::string_view text) noexcept { assign(text); }

  // Returns false when text was truncated to fit.
  bool assign(std::string_view text) noexcept {
    size_ = 0;
    chars_[0] = '\0';
    return append(text);
  }
  bool append(std::string_view text) noexcept {
    const size_t n = utf8_prefix(text, N - size_).size();
    if (n > 0) std::memcpy(chars_ + size_, text.data(), n);  // an empty view's data() may be null (UB for memcpy)
    size_ += n;
    chars_[size_] = '\0';
    return n == text.size();
  }
  // printf-style append; false when truncated or the format failed.
  bool appendf(const char* format, ...) noexcept __attribute__((format(printf, 2, 3))) {
    const size_t room = N - size_;
    va_list args;
    va_start(args, format);
    const int written = std::vsnprintf(chars_ + size_, room + 1, format, args);
    va_end(args);
    if (written < 0) {
      chars_[size_] = '\0';
      return false;
    }
    size_ += std::min(static_cast<size_t>(written), room);
    return static_cast<size_t>(written) <= room;
  }
  void clear() noexcept { assign({}); }

  size_t size() const noexcept { return size_; }
  bool empty() const noexcept { return size_ == 0; }
  static constexpr size_t capacity() noexcept { return N; }
  const char* c_str() const noexcept { return chars_; }
  std::string_view view() const noexcept { return {chars_, size_}; }
  operator std::string_view() const noexcept { return view(); }
  bool operator==(std::string_view other) const noexcept { return view() == other; }

 private:
  char chars_[N + 1];
  size_t size_ = 0;
};

}  // namespace ahead::rt
