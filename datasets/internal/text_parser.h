// Line-oriented parsing shared by the text readers (g2o/TORO, Victoria Park).
// Internal: not installed, not part of the public API.
//
// A record is one line: whitespace-separated tokens, '#' starts a comment that
// runs to the end of the line, blank lines are skipped. Every error names
// "source:line:" and the field that was wrong. Numbers are parsed with
// std::from_chars (locale-independent, no exceptions).
#pragma once

#include <cstdint>
#include <fstream>
#include <istream>
#include <string>
#include <string_view>
#include <vector>

#include "factors/status.h"

namespace splam {
namespace internal {

class LineReader {
 public:
  explicit LineReader(std::istream& in) : in_(in) {}

  /// Advances to the next line with at least one token. Returns false at the
  /// end of the input (or on a read error: check read_error()).
  bool Next();

  int line_number() const { return line_number_; }
  const std::vector<std::string_view>& tokens() const { return tokens_; }
  bool read_error() const { return in_.bad(); }

 private:
  std::istream& in_;
  std::string line_;
  std::vector<std::string_view> tokens_;
  int line_number_ = 0;
};

/// The token in single quotes, at most 40 characters, control and non-ASCII
/// bytes as \xNN, so that a message about binary garbage stays one line.
std::string Quote(std::string_view token);

/// "source:line".
std::string Where(const std::string& source, int line);

/// Parses the fields after the tag (tokens[0]). `names` names every expected
/// field; the first `num_ids` are integer ids, the rest finite doubles. Too
/// few tokens is a truncated line, too many is trailing garbage.
Status ParseFields(const std::string& where,
                   const std::vector<std::string_view>& tokens,
                   const std::vector<const char*>& names, int num_ids,
                   int64_t* ids, double* values);

/// Parses one or more integer ids after the tag (g2o's "FIX id...").
Status ParseIdList(const std::string& where,
                   const std::vector<std::string_view>& tokens,
                   std::vector<int64_t>* ids);

/// Opens `path` for reading; the error names the path and the reason.
Status OpenForReading(const std::string& path, std::ifstream* in);

/// Opens `path` for writing (truncating); the error names path and reason.
Status OpenForWriting(const std::string& path, std::ofstream* out);

/// Flushes and closes a written file, reporting a write failure.
Status FinishWriting(const std::string& path, std::ofstream* out);

}  // namespace internal
}  // namespace splam
