// CheckFlagSyntax: the flag errors gflags would report (and exit 1 on),
// found first so that every command refuses bad flags the same way.
#include <gflags/gflags.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "bin/commands.h"

namespace splam {

namespace {

std::string Lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  return s;
}

// gflags' spellings of a boolean value.
bool IsBoolValue(const std::string& value) {
  const std::string v = Lower(value);
  return v == "true" || v == "false" || v == "t" || v == "f" || v == "yes" ||
         v == "no" || v == "y" || v == "n" || v == "1" || v == "0";
}

// Whether `value` parses as a whole as the gflags type `type`.
bool ParsesAs(const std::string& type, const std::string& value) {
  if (type == "string") return true;
  if (type == "bool") return IsBoolValue(value);
  if (value.empty()) return false;
  char* end = nullptr;
  errno = 0;
  if (type == "double") {
    std::strtod(value.c_str(), &end);
    return errno == 0 && *end == '\0';
  }
  // As gflags: hexadecimal after a leading 0x, else decimal (so 08 is 8,
  // and -0x10 is not a number); leading blanks are skipped.
  const int base = value.size() > 1 && value[0] == '0' &&
                           (value[1] == 'x' || value[1] == 'X')
                       ? 16
                       : 10;
  const size_t first = value.find_first_not_of(" \t");
  if (type[0] == 'u' && first != std::string::npos && value[first] == '-') {
    return false;
  }
  const long long x = std::strtoll(value.c_str(), &end, base);
  if (errno != 0 || *end != '\0') {
    // uint64 values above INT64_MAX.
    if (type != "uint64") return false;
    errno = 0;
    std::strtoull(value.c_str(), &end, base);
    return errno == 0 && *end == '\0';
  }
  if (type == "int32") {
    return x >= std::numeric_limits<int32_t>::min() &&
           x <= std::numeric_limits<int32_t>::max();
  }
  if (type == "uint32") return x <= std::numeric_limits<uint32_t>::max();
  return true;  // int64, uint64
}

std::string Article(const std::string& type) {
  if (type == "double") return "a number";
  if (type == "bool") return "true or false";
  if (type == "string") return "a value";
  if (type == "int32") return "a 32-bit integer";
  if (type == "uint32") return "a non-negative 32-bit integer";
  return type[0] == 'u' ? "a non-negative integer" : "an integer";
}

}  // namespace

Status CheckFlagSyntax(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--") break;                         // gflags stops here too
    if (arg.size() < 2 || arg[0] != '-') continue;  // an argument, not a flag
    const size_t dashes = arg[1] == '-' ? 2 : 1;
    const size_t eq = arg.find('=');
    std::string name = arg.substr(
        dashes, eq == std::string::npos ? std::string::npos : eq - dashes);
    const bool has_value = eq != std::string::npos;
    const std::string value = has_value ? arg.substr(eq + 1) : "";
    gflags::CommandLineFlagInfo info;
    if (!gflags::GetCommandLineFlagInfo(name.c_str(), &info)) {
      // --noNAME sets a boolean NAME to false.
      if (!has_value && name.rfind("no", 0) == 0 &&
          gflags::GetCommandLineFlagInfo(name.substr(2).c_str(), &info) &&
          info.type == "bool") {
        continue;
      }
      return Status::Error("unknown flag --" + name + " (see --help)");
    }
    if (info.type == "bool") {
      if (has_value) {
        if (!IsBoolValue(value)) {
          return Status::Error("--" + name + "=" + value +
                               ": expected true or false");
        }
      } else if (i + 1 < argc && IsBoolValue(argv[i + 1])) {
        return Status::Error("--" + name + " " + argv[i + 1] +
                             ": a boolean flag takes its value after '=' (--" +
                             name + "=" + argv[i + 1] + ")");
      }
      continue;
    }
    std::string given = value;
    if (!has_value) {
      if (i + 1 >= argc) {
        return Status::Error("--" + name + " needs a value (" +
                             Article(info.type) + ")");
      }
      given = argv[++i];
    }
    if (!ParsesAs(info.type, given)) {
      return Status::Error("--" + name + " " + given + ": expected " +
                           Article(info.type));
    }
  }
  return Status::Ok();
}

Status SplitFlagList(const std::string& flag, const std::string& list,
                     std::vector<std::string>* items) {
  items->clear();
  if (list.empty()) return Status::Ok();
  for (size_t start = 0; start <= list.size();) {
    const size_t comma = std::min(list.find(',', start), list.size());
    std::string item = list.substr(start, comma - start);
    start = comma + 1;
    if (item.empty())
      return Status::Error(flag + " " + list + ": an empty item");
    if (std::find(items->begin(), items->end(), item) != items->end()) {
      return Status::Error(flag + " " + list + ": '" + item +
                           "' is given twice");
    }
    items->push_back(std::move(item));
  }
  return Status::Ok();
}

}  // namespace splam
