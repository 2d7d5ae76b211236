#include "respira/sim/time_function.h"

#include <cmath>

#include <gtest/gtest.h>

namespace respira::sim {

TEST(PiecewiseLinear, FollowsLmlConvention) {
  PiecewiseLinear f({{1.0, 2.0}, {3.0, 6.0}, {4.0, 0.0}});
  EXPECT_EQ(f(0.5), 0.0);          // zero before the first event
  EXPECT_DOUBLE_EQ(f(1.0), 2.0);
  EXPECT_DOUBLE_EQ(f(2.0), 4.0);   // linear between events
  EXPECT_DOUBLE_EQ(f(3.5), 3.0);
  EXPECT_DOUBLE_EQ(f(10.0), 0.0);  // last value held
  PiecewiseLinear g({{0.0, 1.5}});
  EXPECT_DOUBLE_EQ(g(100.0), 1.5);
  EXPECT_EQ(PiecewiseLinear()(1.0), 0.0);
}

TEST(PiecewiseLinear, RejectsUnsortedOrNonFiniteEvents) {
  std::string error;
  EXPECT_FALSE(PiecewiseLinear({{1.0, 0.0}, {0.5, 1.0}}).IsValid(&error));
  EXPECT_NE(error.find("event 1"), std::string::npos);
  EXPECT_FALSE(PiecewiseLinear({{0.0, std::nan("")}}).IsValid(&error));
  EXPECT_TRUE(PiecewiseLinear({{0.0, 0.0}, {0.0, 1.0}}).IsValid(&error));  // a step is allowed
}

}  // namespace respira::sim
