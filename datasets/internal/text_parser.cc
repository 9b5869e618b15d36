#include "datasets/internal/text_parser.h"

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <system_error>

namespace splam {
namespace internal {
namespace {

bool IsSpace(char c) {
  return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\v' ||
         c == '\f';
}

enum class NumberResult { kOk, kNotANumber, kNotFinite, kOutOfRange };

NumberResult ParseDouble(std::string_view token, double* value) {
  // from_chars rejects a leading '+', which some writers emit.
  if (token.size() > 1 && token[0] == '+' && token[1] != '-') {
    token.remove_prefix(1);
  }
  const char* end = token.data() + token.size();
  const auto [ptr, ec] = std::from_chars(token.data(), end, *value);
  if (ec == std::errc::result_out_of_range) return NumberResult::kOutOfRange;
  if (ec != std::errc() || ptr != end) return NumberResult::kNotANumber;
  if (!std::isfinite(*value)) return NumberResult::kNotFinite;
  return NumberResult::kOk;
}

bool ParseId(std::string_view token, int64_t* id) {
  const char* end = token.data() + token.size();
  const auto [ptr, ec] = std::from_chars(token.data(), end, *id);
  return ec == std::errc() && ptr == end;
}

std::string Join(const std::vector<const char*>& names) {
  std::string joined;
  for (const char* name : names) {
    if (!joined.empty()) joined += ' ';
    joined += name;
  }
  return joined;
}

}  // namespace

std::string Quote(std::string_view token) {
  constexpr size_t kMaxShown = 40;
  static const char kHex[] = "0123456789abcdef";
  std::string shown = "'";
  for (const char c : token.substr(0, kMaxShown)) {
    const auto byte = static_cast<unsigned char>(c);
    if (byte < 0x20 || byte >= 0x7f) {
      shown += "\\x";
      shown += kHex[byte >> 4];
      shown += kHex[byte & 0xf];
    } else {
      shown += c;
    }
  }
  if (token.size() > kMaxShown) shown += "...";
  return shown + "'";
}

bool LineReader::Next() {
  while (std::getline(in_, line_)) {
    ++line_number_;
    tokens_.clear();
    std::string_view rest(line_);
    const size_t hash = rest.find('#');
    if (hash != std::string_view::npos) rest = rest.substr(0, hash);
    size_t i = 0;
    while (i < rest.size()) {
      while (i < rest.size() && IsSpace(rest[i])) ++i;
      const size_t start = i;
      while (i < rest.size() && !IsSpace(rest[i])) ++i;
      if (i > start) tokens_.push_back(rest.substr(start, i - start));
    }
    if (!tokens_.empty()) return true;
  }
  return false;
}

std::string Where(const std::string& source, int line) {
  return source + ":" + std::to_string(line);
}

Status ParseFields(const std::string& where,
                   const std::vector<std::string_view>& tokens,
                   const std::vector<const char*>& names, int num_ids,
                   int64_t* ids, double* values) {
  const std::string tag(tokens.at(0));
  const size_t expected = names.size();
  const size_t got = tokens.size() - 1;
  if (got < expected) {
    return Status::Error(where + ": truncated " + tag + " line: expected " +
                         std::to_string(expected) + " fields (" + Join(names) +
                         "), got " + std::to_string(got));
  }
  if (got > expected) {
    return Status::Error(where + ": trailing garbage after the " +
                         std::to_string(expected) + " fields of " + tag + ": " +
                         Quote(tokens[expected + 1]));
  }
  for (size_t i = 0; i < expected; ++i) {
    const std::string_view token = tokens[i + 1];
    const std::string field = tag + " field " + names[i];
    if (static_cast<int>(i) < num_ids) {
      if (!ParseId(token, &ids[i])) {
        return Status::Error(where + ": " + field +
                             " is not an integer id: " + Quote(token));
      }
      continue;
    }
    switch (ParseDouble(token, &values[i - num_ids])) {
      case NumberResult::kOk:
        break;
      case NumberResult::kNotANumber:
        return Status::Error(where + ": " + field +
                             " is not a number: " + Quote(token));
      case NumberResult::kNotFinite:
        return Status::Error(where + ": " + field +
                             " is NaN or Inf: " + Quote(token));
      case NumberResult::kOutOfRange:
        return Status::Error(
            where + ": " + field +
            " is out of the range of a double: " + Quote(token));
    }
  }
  return Status::Ok();
}

Status ParseIdList(const std::string& where,
                   const std::vector<std::string_view>& tokens,
                   std::vector<int64_t>* ids) {
  const std::string tag(tokens.at(0));
  if (tokens.size() < 2) {
    return Status::Error(where + ": truncated " + tag +
                         " line: expected at least one id");
  }
  ids->clear();
  for (size_t i = 1; i < tokens.size(); ++i) {
    int64_t id = 0;
    if (!ParseId(tokens[i], &id)) {
      return Status::Error(where + ": " + tag + " field " + std::to_string(i) +
                           " is not an integer id: " + Quote(tokens[i]));
    }
    ids->push_back(id);
  }
  return Status::Ok();
}

Status OpenForReading(const std::string& path, std::ifstream* in) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    return Status::Error("cannot read '" + path + "': it is a directory");
  }
  errno = 0;
  in->open(path, std::ios::in | std::ios::binary);
  if (!in->is_open()) {
    const int error = errno;
    return Status::Error("cannot open '" + path + "' for reading: " +
                         (error != 0 ? std::strerror(error) : "unknown error"));
  }
  return Status::Ok();
}

Status OpenForWriting(const std::string& path, std::ofstream* out) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    return Status::Error("cannot write '" + path + "': it is a directory");
  }
  errno = 0;
  out->open(path, std::ios::out | std::ios::trunc | std::ios::binary);
  if (!out->is_open()) {
    const int error = errno;
    return Status::Error("cannot open '" + path + "' for writing: " +
                         (error != 0 ? std::strerror(error) : "unknown error"));
  }
  return Status::Ok();
}

Status FinishWriting(const std::string& path, std::ofstream* out) {
  out->flush();
  const bool flushed = !out->fail();
  out->close();
  if (!flushed || out->fail()) {
    return Status::Error("error while writing '" + path + "'");
  }
  return Status::Ok();
}

}  // namespace internal
}  // namespace splam
