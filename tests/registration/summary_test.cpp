// Options checks and residual statistics (summary.cpp).
#include <gtest/gtest.h>

#include "respira/registration/registration.h"

namespace respira::registration {
namespace {

TEST(ResidualStats, KnownValues) {
  std::vector<double> d;
  for (int i = 1; i <= 20; ++i) d.push_back(1e-3 * i);  // 1..20 mm
  const ResidualStats s = ComputeResidualStats(d);
  EXPECT_EQ(s.count, 20);
  EXPECT_NEAR(s.mean_m, 10.5e-3, 1e-15);
  EXPECT_NEAR(s.rms_m, std::sqrt(2870.0 / 20.0) * 1e-3, 1e-15);  // sum i^2 = 2870
  EXPECT_DOUBLE_EQ(s.max_m, 20e-3);
  EXPECT_DOUBLE_EQ(s.p95_m, 19e-3);  // nearest rank: ceil(0.95 * 20) = 19th
  EXPECT_EQ(ComputeResidualStats({}).count, 0);
}

TEST(RegistrationOptions, DefaultsValidAndBadValuesNamed) {
  RegistrationOptions o;
  std::string error;
  EXPECT_TRUE(o.IsValid(&error)) << error;
  o.marker_sigma_m = std::nan("");
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_NE(error.find("marker_sigma_m"), std::string::npos);
  o = RegistrationOptions();
  o.min_scale = 3;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_NE(error.find("min_scale"), std::string::npos);
}

TEST(Register, RefusesMissingModel) {
  RegistrationProblem p;
  RegistrationResult r;
  const RegistrationSummary s = Register(p, RegistrationOptions(), &r);
  EXPECT_EQ(s.termination_type, "failure");
  EXPECT_FALSE(s.IsSolutionUsable());
}

}  // namespace
}  // namespace respira::registration
