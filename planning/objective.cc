#include "planning/objective.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>

namespace splam {

Status ParseObjective(const std::string& name, ObjectiveKind* kind) {
  if (name == "min_eig") {
    *kind = ObjectiveKind::kMinEigenvalue;
  } else if (name == "trace") {
    *kind = ObjectiveKind::kTrace;
  } else if (name == "logdet") {
    *kind = ObjectiveKind::kLogDet;
  } else {
    return Status::Error("unknown objective '" + name +
                         "' (expected min_eig, trace or logdet)");
  }
  return Status::Ok();
}

const char* ObjectiveName(ObjectiveKind kind) {
  switch (kind) {
    case ObjectiveKind::kMinEigenvalue:
      return "min_eig";
    case ObjectiveKind::kTrace:
      return "trace";
    case ObjectiveKind::kLogDet:
      return "logdet";
  }
  return "?";
}

double SymmetricMinEigenvalue(const Eigen::Ref<const Eigen::MatrixXd>& m) {
  if (m.rows() == 2 && m.cols() == 2) {
    return SymmetricMinEigenvalue2(m(0, 0), m(0, 1), m(1, 1));
  }
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(m, Eigen::EigenvaluesOnly);
  return eig.eigenvalues()(0);
}

double ObjectiveTerm(ObjectiveKind kind,
                     const Eigen::Ref<const Eigen::MatrixXd>& information) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  switch (kind) {
    case ObjectiveKind::kMinEigenvalue:
      return SymmetricMinEigenvalue(information);
    case ObjectiveKind::kTrace: {
      Eigen::LLT<Eigen::MatrixXd> llt(
          information.selfadjointView<Eigen::Upper>());
      if (llt.info() != Eigen::Success) return -kInf;
      const Eigen::MatrixXd covariance = llt.solve(
          Eigen::MatrixXd::Identity(information.rows(), information.cols()));
      return -covariance.trace();
    }
    case ObjectiveKind::kLogDet: {
      Eigen::LLT<Eigen::MatrixXd> llt(
          information.selfadjointView<Eigen::Upper>());
      if (llt.info() != Eigen::Success) return -kInf;
      return 2.0 * llt.matrixL().toDenseMatrix().diagonal().array().log().sum();
    }
  }
  return -kInf;
}

double CombineObjectiveTerms(ObjectiveKind kind, double accumulated,
                             double term) {
  return kind == ObjectiveKind::kMinEigenvalue ? std::min(accumulated, term)
                                               : accumulated + term;
}

double ObjectiveIdentity(ObjectiveKind kind) {
  return kind == ObjectiveKind::kMinEigenvalue
             ? std::numeric_limits<double>::infinity()
             : 0.0;
}

double EvaluateObjective(ObjectiveKind kind,
                         const std::vector<Eigen::MatrixXd>& information) {
  double value = ObjectiveIdentity(kind);
  for (const Eigen::MatrixXd& m : information) {
    value = CombineObjectiveTerms(kind, value, ObjectiveTerm(kind, m));
  }
  return value;
}

}  // namespace splam
