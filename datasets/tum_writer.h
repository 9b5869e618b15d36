// Writes a trajectory in the TUM RGB-D benchmark format, one pose per line:
//   timestamp x y z qx qy qz qw
// with z = 0 and the quaternion of the yaw rotation: qx = qy = 0,
// qz = sin(theta / 2), qw = cos(theta / 2), theta wrapped to (-pi, pi] so that
// qw >= 0. Poses are written in id order with 17 significant digits; the file
// starts with a '#' header line, which the TUM tools and evo skip.
#pragma once

#include <map>
#include <ostream>
#include <string>

#include "factors/graph.h"
#include "factors/status.h"

namespace splam {

/// Writes the poses of `estimate` to `path`. `timestamps` may be null: the
/// pose id is then the timestamp. Otherwise every pose needs a timestamp.
Status WriteTum(const std::string& path, const Estimate& estimate,
                const std::map<PoseId, double>* timestamps);

/// As WriteTum, to a stream; `name` is used in error messages.
Status WriteTum(std::ostream& out, const std::string& name,
                const Estimate& estimate,
                const std::map<PoseId, double>* timestamps);

}  // namespace splam
