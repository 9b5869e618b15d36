// JsonObject: a flat JSON object for run summaries ({"key": value, ...}).
//
// Keys keep their first insertion order; setting an existing key replaces its
// value in place. Doubles are written with the fewest significant digits (15,
// 16 or 17) that parse back to the same double; NaN and +-Inf, which JSON
// cannot represent, are written as null. Strings (keys and values) are
// escaped per RFC 8259; bytes >= 0x80 pass through (UTF-8 in, UTF-8 out).
#pragma once

#include <cstdint>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "factors/status.h"

namespace splam {

/// `text` as a quoted, escaped JSON string.
std::string JsonQuote(const std::string& text);
/// `value` as a JSON number that round-trips, or null when not finite.
std::string JsonNumber(double value);

class JsonObject {
 public:
  void Set(const std::string& key, double value);
  void Set(const std::string& key, bool value);
  void Set(const std::string& key, const std::string& value);
  void Set(const std::string& key, const char* value);
  /// Any integer type (int, int64_t, size_t, ...), printed exactly.
  template <typename T,
            typename std::enable_if_t<
                std::is_integral_v<T> && !std::is_same_v<T, bool>, int> = 0>
  void Set(const std::string& key, T value) {
    if constexpr (std::is_signed_v<T>) {
      SetRaw(key, std::to_string(static_cast<long long>(value)));
    } else {
      SetRaw(key, std::to_string(static_cast<unsigned long long>(value)));
    }
  }
  void SetNull(const std::string& key);

  bool empty() const { return entries_.empty(); }
  size_t size() const { return entries_.size(); }

  /// Pretty-printed, one key per line, ending in a newline.
  std::string ToString() const;
  /// Error naming `path` if it cannot be written.
  Status Write(const std::string& path) const;

 private:
  void SetRaw(const std::string& key, std::string json_value);

  std::vector<std::pair<std::string, std::string>> entries_;  // key, JSON text
};

}  // namespace splam
