#pragma once
// Exact Jacobians: the forward model run on ceres::Jet<double, kJetStride>,
// kJetStride parameters at a time (a fixed stride, as Ceres's
// DynamicAutoDiffCostFunction does). The Jet code is compiled only in
// jet_runner.cpp. Private to calibration.
#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "forward_model.h"

namespace respira::calibration {

constexpr int kJetStride = 4;

class JetRunner {
 public:
  explicit JetRunner(const sim::Model<double>& base);  // casts once
  ~JetRunner();
  // Residuals r(u) and the columns dr/du_j for j in `chunk` (at most
  // kJetStride indices) into (*jacobian).col(j). Returns false when unstable.
  bool Run(const ParameterMap& map, const RunPlan& plan, const std::vector<ParameterSpec>& specs,
           const std::vector<double>& u, const std::vector<int>& chunk, Eigen::VectorXd* residuals,
           Eigen::MatrixXd* jacobian, std::string* why) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace respira::calibration
