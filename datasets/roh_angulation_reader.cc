#include "datasets/roh_angulation_reader.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "datasets/internal/text_parser.h"
#include "factors/angle.h"

namespace splam {
namespace {

// Comma-separated finite numbers; false with a message on anything else.
Status ParseRow(const std::string& where, std::string line,
                std::vector<double>* values) {
  values->clear();
  if (!line.empty() && line.back() == '\r') line.pop_back();
  std::stringstream ss(line);
  std::string field;
  while (std::getline(ss, field, ',')) {
    const size_t b = field.find_first_not_of(" \t");
    const size_t e = field.find_last_not_of(" \t");
    if (b == std::string::npos) {
      return Status::Error(where + ": empty field, expected a number");
    }
    const std::string token = field.substr(b, e - b + 1);
    char* end = nullptr;
    errno = 0;
    const double v = std::strtod(token.c_str(), &end);
    if (end != token.c_str() + token.size() || errno == ERANGE ||
        !std::isfinite(v)) {
      return Status::Error(where + ": " + internal::Quote(token) +
                           " is not a finite number");
    }
    values->push_back(v);
  }
  return Status::Ok();
}

Status ReadRows(const std::string& path, size_t expected_columns,
                std::vector<std::vector<double>>* rows) {
  std::ifstream in;
  Status s = internal::OpenForReading(path, &in);
  if (!s.ok()) return s;
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    std::vector<double> values;
    const std::string where = internal::Where(path, number);
    s = ParseRow(where, line, &values);
    if (!s.ok()) return s;
    if (expected_columns != 0 && values.size() != expected_columns) {
      return Status::Error(where + ": " + std::to_string(values.size()) +
                           " fields, expected " +
                           std::to_string(expected_columns));
    }
    rows->push_back(values);
  }
  if (in.bad()) return Status::Error(path + ": read error");
  if (rows->empty()) return Status::Error(path + ": no data rows");
  return Status::Ok();
}

}  // namespace

Status ReadRohAngulation(const std::string& directory,
                         RohAngulationDataset* dataset) {
  RohAngulationDataset out;
  std::vector<std::vector<double>> rows;
  const std::string landmarks = directory + "/landmark.csv";
  Status s = ReadRows(landmarks, 2, &rows);
  if (!s.ok()) return s;
  for (const auto& r : rows) out.beacons.emplace_back(r[0], r[1]);
  std::error_code ec;
  std::vector<std::string> files;
  for (const auto& entry : std::filesystem::directory_iterator(directory, ec)) {
    const std::string name = entry.path().filename().string();
    if (name.size() > 5 && name.front() == '(' &&
        name.substr(name.size() - 4) == ".csv") {
      files.push_back(name);
    }
  }
  if (ec) return Status::Error(directory + ": " + ec.message());
  std::sort(files.begin(), files.end());
  if (files.empty()) {
    return Status::Error(directory + ": no (Xx,Yy).csv position files");
  }
  for (const std::string& name : files) {
    RohAngulationPosition p;
    p.file = directory + "/" + name;
    double x, y;
    char tail[8] = "";
    if (std::sscanf(name.c_str(), "(X%lf,Y%lf%7s", &x, &y, tail) != 3 ||
        std::string(tail) != ").csv" || !std::isfinite(x) ||
        !std::isfinite(y)) {
      return Status::Error(p.file +
                           ": file name is not (X<x>,Y<y>).csv with the "
                           "sensor position");
    }
    p.sensor_pose = Eigen::Vector3d(x, y, kPi / 2.0);
    rows.clear();
    s = ReadRows(p.file, out.beacons.size(), &rows);
    if (!s.ok()) return s;
    for (const auto& r : rows) {
      std::vector<double> rad;
      for (double deg : r) rad.push_back(WrapAngle(deg * kPi / 180.0));
      p.bearings_rad.push_back(rad);
    }
    out.positions.push_back(std::move(p));
  }
  *dataset = std::move(out);
  return Status::Ok();
}

}  // namespace splam
