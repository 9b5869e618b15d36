#include "factors/gaussian_prior_factor.h"

#include <sstream>
#include <utility>

#include "factors/angle.h"

namespace splam {

std::unique_ptr<GaussianPriorFactor> GaussianPriorFactor::Create(
    std::vector<PriorBlock> blocks, Eigen::VectorXd linearisation_point,
    Eigen::MatrixXd sqrt_information, Status* status) {
  int total = 0;
  for (size_t i = 0; i < blocks.size(); ++i) {
    const PriorBlock& b = blocks[i];
    if (b.size <= 0 || b.angle_index >= b.size || b.angle_index < -1) {
      std::ostringstream os;
      os << "GaussianPriorFactor: block " << i << " has size " << b.size
         << " and angle index " << b.angle_index;
      *status = Status::Error(os.str());
      return nullptr;
    }
    total += b.size;
  }
  if (blocks.empty() || linearisation_point.size() != total ||
      sqrt_information.rows() < 1 || sqrt_information.rows() > total ||
      sqrt_information.cols() != total) {
    std::ostringstream os;
    os << "GaussianPriorFactor: blocks sum to " << total
       << " coordinates but the linearisation point has "
       << linearisation_point.size() << " and the square-root information is "
       << sqrt_information.rows() << "x" << sqrt_information.cols();
    *status = Status::Error(os.str());
    return nullptr;
  }
  if (!linearisation_point.allFinite() || !sqrt_information.allFinite()) {
    *status = Status::Error(
        "GaussianPriorFactor: NaN or Inf in the linearisation point or the "
        "square-root information");
    return nullptr;
  }
  *status = Status::Ok();
  return std::unique_ptr<GaussianPriorFactor>(
      new GaussianPriorFactor(std::move(blocks), std::move(linearisation_point),
                              std::move(sqrt_information)));
}

GaussianPriorFactor::GaussianPriorFactor(std::vector<PriorBlock> blocks,
                                         Eigen::VectorXd x0,
                                         Eigen::MatrixXd sqrt_information)
    : blocks_(std::move(blocks)),
      x0_(std::move(x0)),
      sqrt_information_(std::move(sqrt_information)) {
  int offset = 0;
  for (const PriorBlock& b : blocks_) {
    offsets_.push_back(offset);
    mutable_parameter_block_sizes()->push_back(b.size);
    offset += b.size;
  }
  set_num_residuals(static_cast<int>(sqrt_information_.rows()));
}

bool GaussianPriorFactor::Evaluate(double const* const* parameters,
                                   double* residuals,
                                   double** jacobians) const {
  const int n = static_cast<int>(x0_.size());
  Eigen::VectorXd delta(n);
  for (size_t k = 0; k < blocks_.size(); ++k) {
    const PriorBlock& b = blocks_[k];
    for (int i = 0; i < b.size; ++i) {
      delta(offsets_[k] + i) = parameters[k][i] - x0_(offsets_[k] + i);
    }
    if (b.angle_index >= 0) {
      double& a = delta(offsets_[k] + b.angle_index);
      a = WrapAngle(a);
    }
  }
  const int m = static_cast<int>(sqrt_information_.rows());
  Eigen::Map<Eigen::VectorXd>(residuals, m) = sqrt_information_ * delta;
  if (jacobians != nullptr) {
    for (size_t k = 0; k < blocks_.size(); ++k) {
      if (jacobians[k] == nullptr) continue;
      Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic,
                               Eigen::RowMajor>>(jacobians[k], m,
                                                 blocks_[k].size) =
          sqrt_information_.middleCols(offsets_[k], blocks_[k].size);
    }
  }
  return true;
}

}  // namespace splam
