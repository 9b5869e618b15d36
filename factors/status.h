// Status: the result of an operation that can fail on bad input or numerics.
//
// splam's error policy (one per layer, STYLE.md rule 10): CHECK is for broken
// programmer contracts; Status is for bad input (malformed files, NaN/Inf,
// non-positive-definite covariances, unknown ids) and numerical failure. No
// exception escapes the library's core.
#pragma once

#include <string>
#include <utility>

namespace splam {

class Status {
 public:
  Status() = default;
  static Status Ok() { return Status(); }
  static Status Error(std::string message) {
    Status s;
    s.ok_ = false;
    s.message_ = std::move(message);
    return s;
  }

  bool ok() const { return ok_; }
  const std::string& message() const { return message_; }

 private:
  bool ok_ = true;
  std::string message_;
};

}  // namespace splam
