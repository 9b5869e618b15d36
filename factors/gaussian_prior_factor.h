// Dense Gaussian prior over several parameter blocks (the marginalisation
// prior, thesis Appendix C; ARCHITECTURE rule 4).
//
//   r = U * ( x (-) x0 ),   U^T U = Omega (information over the stacked blocks)
// U is m x n with m <= n: a prior that carries only relative information (its
// Omega has a gauge null space) keeps just the m informative directions.
// where (-) is each block's manifold Minus (Euclidean, with that block's angle
// coordinate wrapped; see factors/manifold.h) and x0 is the fixed
// linearisation point. Because every Minus Jacobian is the identity in ambient
// coordinates, d r / d x_k = U[:, columns of block k].
#pragma once

#include <ceres/cost_function.h>

#include <Eigen/Core>
#include <memory>
#include <vector>

#include "factors/status.h"

namespace splam {

struct PriorBlock {
  int size = 0;
  int angle_index = -1;  ///< coordinate that wraps, or -1 for none.
};

class GaussianPriorFactor final : public ceres::CostFunction {
 public:
  /// Validates block sizes, that x0 matches them and U has as many columns
  /// (and at most as many rows), and that both are finite. Returns nullptr and
  /// sets `status` on bad input.
  static std::unique_ptr<GaussianPriorFactor> Create(
      std::vector<PriorBlock> blocks, Eigen::VectorXd linearisation_point,
      Eigen::MatrixXd sqrt_information, Status* status);

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

  const std::vector<PriorBlock>& blocks() const { return blocks_; }
  const Eigen::VectorXd& linearisation_point() const { return x0_; }
  const Eigen::MatrixXd& sqrt_information() const { return sqrt_information_; }

 private:
  GaussianPriorFactor(std::vector<PriorBlock> blocks, Eigen::VectorXd x0,
                      Eigen::MatrixXd sqrt_information);

  std::vector<PriorBlock> blocks_;
  std::vector<int> offsets_;
  Eigen::VectorXd x0_;
  Eigen::MatrixXd sqrt_information_;
};

}  // namespace splam
