// Helpers for the viz tests: a small XML well-formedness check (balanced,
// properly nested tags, quoted attributes, known entities), file reading and
// external tool detection.
#pragma once

#include <cctype>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace splam {
namespace testing_util {

inline bool IsNameChar(char c) {
  return std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' ||
         c == ':' || c == '.';
}

// Checks the entity references in text or an attribute value.
inline bool EntitiesOk(const std::string& s, std::string* error) {
  for (size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '<') {
      *error = "raw '<' in text or attribute";
      return false;
    }
    if (s[i] != '&') continue;
    const size_t semi = s.find(';', i);
    if (semi == std::string::npos) {
      *error = "unterminated entity";
      return false;
    }
    const std::string name = s.substr(i + 1, semi - i - 1);
    if (name != "amp" && name != "lt" && name != "gt" && name != "quot" &&
        name != "apos" && !(name.size() > 1 && name[0] == '#')) {
      *error = "unknown entity &" + name + ";";
      return false;
    }
  }
  return true;
}

inline bool IsWellFormedXml(const std::string& xml, std::string* error) {
  std::vector<std::string> stack;
  size_t i = 0;
  bool seen_root = false;
  while (i < xml.size()) {
    const size_t lt = xml.find('<', i);
    const std::string text =
        xml.substr(i, lt == std::string::npos ? std::string::npos : lt - i);
    if (!EntitiesOk(text, error)) return false;
    if (stack.empty() &&
        text.find_first_not_of(" \t\r\n") != std::string::npos) {
      *error = "text outside the root element";
      return false;
    }
    if (lt == std::string::npos) break;
    if (xml.compare(lt, 5, "<?xml") == 0) {
      const size_t end = xml.find("?>", lt);
      if (end == std::string::npos || lt != 0) {
        *error = "bad XML declaration";
        return false;
      }
      i = end + 2;
      continue;
    }
    if (xml.compare(lt, 4, "<!--") == 0) {
      const size_t end = xml.find("-->", lt);
      if (end == std::string::npos) {
        *error = "unterminated comment";
        return false;
      }
      i = end + 3;
      continue;
    }
    size_t j = lt + 1;
    const bool closing = j < xml.size() && xml[j] == '/';
    if (closing) ++j;
    const size_t name_begin = j;
    while (j < xml.size() && IsNameChar(xml[j])) ++j;
    const std::string name = xml.substr(name_begin, j - name_begin);
    if (name.empty()) {
      *error = "empty tag name at offset " + std::to_string(lt);
      return false;
    }
    if (closing) {
      while (j < xml.size() && std::isspace(static_cast<unsigned char>(xml[j])))
        ++j;
      if (j >= xml.size() || xml[j] != '>' || stack.empty() ||
          stack.back() != name) {
        *error = "mismatched </" + name + ">";
        return false;
      }
      stack.pop_back();
      i = j + 1;
      continue;
    }
    // Attributes: name="value" separated by whitespace.
    bool self_closing = false;
    while (true) {
      while (j < xml.size() && std::isspace(static_cast<unsigned char>(xml[j])))
        ++j;
      if (j >= xml.size()) {
        *error = "unterminated tag <" + name;
        return false;
      }
      if (xml[j] == '>') {
        ++j;
        break;
      }
      if (xml.compare(j, 2, "/>") == 0) {
        self_closing = true;
        j += 2;
        break;
      }
      const size_t attr_begin = j;
      while (j < xml.size() && IsNameChar(xml[j])) ++j;
      if (j == attr_begin || j + 1 >= xml.size() || xml[j] != '=' ||
          (xml[j + 1] != '"' && xml[j + 1] != '\'')) {
        *error =
            "bad attribute in <" + name + "> at offset " + std::to_string(j);
        return false;
      }
      const char quote = xml[j + 1];
      const size_t value_end = xml.find(quote, j + 2);
      if (value_end == std::string::npos) {
        *error = "unterminated attribute value in <" + name + ">";
        return false;
      }
      if (!EntitiesOk(xml.substr(j + 2, value_end - j - 2), error)) {
        return false;
      }
      j = value_end + 1;
    }
    if (stack.empty()) {
      if (seen_root) {
        *error = "second root element <" + name + ">";
        return false;
      }
      seen_root = true;
    }
    if (!self_closing) stack.push_back(name);
    i = j;
  }
  if (!stack.empty()) {
    *error = "unclosed <" + stack.back() + ">";
    return false;
  }
  if (!seen_root) {
    *error = "no root element";
    return false;
  }
  return true;
}

inline std::string ReadFile(const std::string& path) {
  std::ifstream file(path, std::ios::binary);
  std::ostringstream ss;
  ss << file.rdbuf();
  return ss.str();
}

inline bool HaveTool(const std::string& name) {
  return std::system(("command -v " + name + " >/dev/null 2>&1").c_str()) == 0;
}

inline size_t CountOf(const std::string& haystack, const std::string& needle) {
  size_t n = 0;
  for (size_t p = haystack.find(needle); p != std::string::npos;
       p = haystack.find(needle, p + needle.size())) {
    ++n;
  }
  return n;
}

}  // namespace testing_util
}  // namespace splam
