// Writes a whole text file; the error names the path and the errno text.
#pragma once

#include <cerrno>
#include <cstring>
#include <fstream>
#include <string>

#include "factors/status.h"

namespace splam {

inline Status WriteTextFile(const std::string& path, const std::string& text,
                            const char* what) {
  std::ofstream file(path, std::ios::binary | std::ios::trunc);
  if (!file) {
    return Status::Error("cannot open '" + path +
                         "' for writing: " + std::strerror(errno));
  }
  file << text;
  file.close();
  if (!file)
    return Status::Error(std::string("failed writing ") + what + " to '" +
                         path + "'");
  return Status::Ok();
}

}  // namespace splam
