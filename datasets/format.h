// Dataset formats, detected from the content, and one entry point that reads
// any of them.
//
// Detection looks at the first tag of the file (the first token that is not
// in a comment): VERTEX_SE2, VERTEX2, VERTEX_XY, EDGE_SE2, EDGE2, EDGE_SE2_XY,
// EDGE_SE2_PRIOR, FIX or EQUIV mean g2o/TORO; ODOMETRY or LANDMARK mean
// Victoria Park. The file extension is not used (w100.graph and
// victoria_park.txt say nothing about their content).
#pragma once

#include <string>

#include "factors/graph.h"
#include "factors/status.h"

namespace splam {

enum class DatasetFormat { kG2o, kVictoriaPark };

/// "g2o" or "victoria".
const char* FormatName(DatasetFormat format);

/// "g2o" and "toro" -> kG2o, "victoria" -> kVictoriaPark.
Status ParseFormatName(const std::string& name, DatasetFormat* format);

/// Detects the format of `path` from its first tag.
Status DetectFormat(const std::string& path, DatasetFormat* format);

/// Detects the format and reads `path` with the matching reader.
/// `format_used` may be null; it is set once detection succeeded.
Status ReadDataset(const std::string& path, DatasetFormat* format_used,
                   Graph* graph);

}  // namespace splam
