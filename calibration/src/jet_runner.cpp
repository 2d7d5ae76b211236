#include "jet_runner.h"

#include <ceres/jet.h>

namespace respira::calibration {

using Jet = ceres::Jet<double, kJetStride>;

struct JetRunner::Impl {
  sim::Model<Jet> initial;
};

JetRunner::JetRunner(const sim::Model<double>& base) : impl_(new Impl{sim::CastModel<Jet>(base)}) {}
JetRunner::~JetRunner() = default;

bool JetRunner::Run(const ParameterMap& map, const RunPlan& plan, const std::vector<ParameterSpec>& specs,
                    const std::vector<double>& u, const std::vector<int>& chunk, Eigen::VectorXd* residuals,
                    Eigen::MatrixXd* jacobian, std::string* why) const {
  std::vector<Jet> p(u.size());
  for (size_t j = 0; j < u.size(); ++j) p[j] = Jet(FromInternal(specs[j], u[j]));
  for (size_t s = 0; s < chunk.size(); ++s)
    p[chunk[s]] = FromInternal(specs[chunk[s]], Jet(u[chunk[s]], int(s)));
  std::vector<Jet> r;
  if (!AllResiduals(impl_->initial, map, plan, p, &r, nullptr, why)) return false;
  residuals->resize(static_cast<Eigen::Index>(r.size()));
  for (size_t i = 0; i < r.size(); ++i) {
    (*residuals)(i) = r[i].a;
    for (size_t s = 0; s < chunk.size(); ++s) (*jacobian)(i, chunk[s]) = r[i].v[s];
  }
  return true;
}

}  // namespace respira::calibration
