#include "viz/json.h"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>

#include "viz/text_file.h"

namespace splam {

std::string JsonQuote(const std::string& text) {
  std::string out;
  out.reserve(text.size() + 2);
  out += '"';
  for (char c : text) {
    switch (c) {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\b':
        out += "\\b";
        break;
      case '\f':
        out += "\\f";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\r':
        out += "\\r";
        break;
      case '\t':
        out += "\\t";
        break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof(buf), "\\u%04x",
                        static_cast<unsigned>(static_cast<unsigned char>(c)));
          out += buf;
        } else {
          out += c;
        }
    }
  }
  out += '"';
  return out;
}

std::string JsonNumber(double value) {
  if (!std::isfinite(value)) return "null";
  char buf[40];
  for (int digits = 15; digits <= 17; ++digits) {
    std::snprintf(buf, sizeof(buf), "%.*g", digits, value);
    if (std::strtod(buf, nullptr) == value) break;
  }
  return buf;
}

void JsonObject::SetRaw(const std::string& key, std::string json_value) {
  for (auto& entry : entries_) {
    if (entry.first == key) {
      entry.second = std::move(json_value);
      return;
    }
  }
  entries_.emplace_back(key, std::move(json_value));
}

void JsonObject::Set(const std::string& key, double value) {
  SetRaw(key, JsonNumber(value));
}

void JsonObject::Set(const std::string& key, bool value) {
  SetRaw(key, value ? "true" : "false");
}

void JsonObject::Set(const std::string& key, const std::string& value) {
  SetRaw(key, JsonQuote(value));
}

void JsonObject::Set(const std::string& key, const char* value) {
  if (value == nullptr) {
    SetNull(key);
  } else {
    SetRaw(key, JsonQuote(value));
  }
}

void JsonObject::SetNull(const std::string& key) { SetRaw(key, "null"); }

std::string JsonObject::ToString() const {
  if (entries_.empty()) return "{}\n";
  std::string out = "{\n";
  for (size_t i = 0; i < entries_.size(); ++i) {
    out += "  " + JsonQuote(entries_[i].first) + ": " + entries_[i].second;
    out += i + 1 < entries_.size() ? ",\n" : "\n";
  }
  out += "}\n";
  return out;
}

Status JsonObject::Write(const std::string& path) const {
  return WriteTextFile(path, ToString(), "JSON");
}

}  // namespace splam
