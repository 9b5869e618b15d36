#include "datasets/tum_writer.h"

#include <cmath>
#include <fstream>
#include <locale>
#include <sstream>

#include "datasets/internal/text_parser.h"
#include "factors/angle.h"

namespace splam {
namespace {

Status Validate(const std::string& name, const Estimate& estimate,
                const std::map<PoseId, double>* timestamps) {
  for (const auto& [id, pose] : estimate.poses) {
    if (!pose.allFinite()) {
      return Status::Error(name + ": the estimate of pose " +
                           std::to_string(id) + " is not finite");
    }
    if (timestamps == nullptr) continue;
    const auto it = timestamps->find(id);
    if (it == timestamps->end()) {
      return Status::Error(name + ": no timestamp for pose " +
                           std::to_string(id));
    }
    if (!std::isfinite(it->second)) {
      return Status::Error(name + ": the timestamp of pose " +
                           std::to_string(id) + " is not finite");
    }
  }
  return Status::Ok();
}

}  // namespace

Status WriteTum(std::ostream& out, const std::string& name,
                const Estimate& estimate,
                const std::map<PoseId, double>* timestamps) {
  const Status valid = Validate(name, estimate, timestamps);
  if (!valid.ok()) return valid;
  std::ostringstream text;
  text.imbue(std::locale::classic());
  text.precision(17);
  text << "# timestamp x y z qx qy qz qw\n";
  for (const auto& [id, pose] : estimate.poses) {
    const double half_yaw = 0.5 * WrapAngle(pose(2));
    if (timestamps != nullptr) {
      text << timestamps->at(id);
    } else {
      text << id;
    }
    text << ' ' << pose(0) << ' ' << pose(1) << " 0 0 0 " << std::sin(half_yaw)
         << ' ' << std::cos(half_yaw) << '\n';
  }
  out << text.str();
  if (!out) return Status::Error(name + ": write error");
  return Status::Ok();
}

Status WriteTum(const std::string& path, const Estimate& estimate,
                const std::map<PoseId, double>* timestamps) {
  // Validated before the file is opened, so a bad input leaves no file.
  Status s = Validate(path, estimate, timestamps);
  if (!s.ok()) return s;
  std::ofstream out;
  s = internal::OpenForWriting(path, &out);
  if (!s.ok()) return s;
  s = WriteTum(out, path, estimate, timestamps);
  const Status finished = internal::FinishWriting(path, &out);
  return s.ok() ? finished : s;
}

}  // namespace splam
