#include "datasets/format.h"

#include <glog/logging.h>

#include <algorithm>
#include <fstream>
#include <string_view>

#include "datasets/g2o_reader.h"
#include "datasets/internal/text_parser.h"
#include "datasets/victoria_park_reader.h"

namespace splam {

const char* FormatName(DatasetFormat format) {
  switch (format) {
    case DatasetFormat::kG2o:
      return "g2o";
    case DatasetFormat::kVictoriaPark:
      return "victoria";
  }
  return "unknown";
}

Status ParseFormatName(const std::string& name, DatasetFormat* format) {
  CHECK(format != nullptr);
  if (name == "g2o" || name == "toro") {
    *format = DatasetFormat::kG2o;
    return Status::Ok();
  }
  if (name == "victoria") {
    *format = DatasetFormat::kVictoriaPark;
    return Status::Ok();
  }
  return Status::Error("unknown dataset format '" + name +
                       "' (expected g2o, toro or victoria)");
}

Status DetectFormat(const std::string& path, DatasetFormat* format) {
  CHECK(format != nullptr);
  std::ifstream in;
  const Status s = internal::OpenForReading(path, &in);
  if (!s.ok()) return s;
  internal::LineReader reader(in);
  if (!reader.Next()) {
    return Status::Error(
        internal::Where(path, std::max(1, reader.line_number())) +
        (reader.read_error() ? ": read error"
                             : ": no record to detect the format from "
                               "(empty file?)"));
  }
  const std::string_view tag = reader.tokens()[0];
  if (tag == "VERTEX_SE2" || tag == "VERTEX2" || tag == "VERTEX_XY" ||
      tag == "EDGE_SE2" || tag == "EDGE2" || tag == "EDGE_SE2_XY" ||
      tag == "EDGE_SE2_PRIOR" || tag == "FIX" || tag == "EQUIV") {
    *format = DatasetFormat::kG2o;
    return Status::Ok();
  }
  if (tag == "ODOMETRY" || tag == "LANDMARK") {
    *format = DatasetFormat::kVictoriaPark;
    return Status::Ok();
  }
  return Status::Error(
      internal::Where(path, reader.line_number()) +
      ": cannot detect the dataset format from the first tag " +
      internal::Quote(tag) +
      " (expected a g2o/TORO tag such as VERTEX_SE2 or "
      "EDGE2, or a Victoria Park tag ODOMETRY/LANDMARK)");
}

Status ReadDataset(const std::string& path, DatasetFormat* format_used,
                   Graph* graph) {
  CHECK(graph != nullptr);
  DatasetFormat format = DatasetFormat::kG2o;
  const Status s = DetectFormat(path, &format);
  if (!s.ok()) return s;
  if (format_used != nullptr) *format_used = format;
  switch (format) {
    case DatasetFormat::kG2o:
      return ReadG2o(path, graph);
    case DatasetFormat::kVictoriaPark:
      return ReadVictoriaPark(path, graph);
  }
  return Status::Error("unhandled dataset format");
}

}  // namespace splam
