// Umeyama and the point-to-plane step against known transforms (transform_estimation.cpp),
// and point-to-plane ICP on a sampled surface (icp.cpp).
#include "respira/registration/transform_estimation.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "respira/registration/correspondence.h"
#include "respira/registration/icp.h"

namespace respira::registration {
namespace {

Similarity Known() {
  Similarity S;
  S.scale = 1.3;
  S.R = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  S.t = Eigen::Vector3d(0.1, -0.2, 0.05);
  return S;
}

TEST(Umeyama, RecoversAKnownSimilarityExactly) {
  std::mt19937 rng(3);
  std::normal_distribution<double> g(0, 0.1);
  Eigen::Matrix3Xd P(3, 20), Q(3, 20);
  const Similarity S = Known();
  for (int i = 0; i < 20; ++i) {
    P.col(i) = Eigen::Vector3d(g(rng), g(rng), g(rng));
    Q.col(i) = S.Apply(P.col(i));
  }
  bool ok = false;
  const Similarity E = EstimateSimilarityUmeyama(P, Q, Eigen::VectorXd(), true, &ok);
  ASSERT_TRUE(ok);
  EXPECT_NEAR(E.scale, 1.3, 1e-12);
  EXPECT_LT((E.R - S.R).norm(), 1e-12);
  EXPECT_LT((E.t - S.t).norm(), 1e-12);
  // Rigid only: the scale stays 1, a reflection is never returned.
  const Similarity Rg = EstimateSimilarityUmeyama(P, Q, Eigen::VectorXd(), false, &ok);
  EXPECT_EQ(Rg.scale, 1.0);
  EXPECT_NEAR(Rg.R.determinant(), 1.0, 1e-12);
  // Zero weights ignore corrupted pairs.
  Eigen::VectorXd w = Eigen::VectorXd::Ones(20);
  Q.col(3) += Eigen::Vector3d(1, 1, 1);
  w(3) = 0;
  const Similarity W = EstimateSimilarityUmeyama(P, Q, w, true, &ok);
  EXPECT_NEAR(W.scale, 1.3, 1e-12);
}

TEST(Umeyama, CollinearPointsRefused) {
  Eigen::Matrix3Xd P(3, 4);
  P << 0, 1, 2, 3, 0, 0, 0, 0, 0, 0, 0, 0;
  bool ok = true;
  EstimateSimilarityUmeyama(P, P, Eigen::VectorXd(), true, &ok);
  EXPECT_FALSE(ok);
}

// A sphere of radius 0.1 m sampled twice independently; ICP recovers 10 deg and 20 mm.
TEST(PointToPlaneIcp, RecoversARigidMotionOnIndependentSamples) {
  std::mt19937 rng(5);
  std::normal_distribution<double> g(0, 1);
  auto sample = [&](int n) {
    Eigen::Matrix3Xd P(3, n);
    for (int i = 0; i < n; ++i) {
      Eigen::Vector3d d(g(rng), 0.6 * g(rng), 0.4 * g(rng));  // an ellipsoid: no rotational symmetry
      d.normalize();
      P.col(i) = Eigen::Vector3d(0.1 * d.x(), 0.06 * d.y(), 0.04 * d.z());
    }
    return P;
  };
  const Eigen::Matrix3Xd target = sample(4000);
  Similarity truth;
  truth.R = Eigen::AngleAxisd(10 * M_PI / 180, Eigen::Vector3d(0, 0.6, 0.8)).toRotationMatrix();
  truth.t = Eigen::Vector3d(0.02, 0, 0);
  // source = truth^-1 (fresh samples), so aligning source to target must give truth.
  const Eigen::Matrix3Xd fresh = sample(2000);
  Eigen::Matrix3Xd source(3, fresh.cols());
  for (Eigen::Index i = 0; i < fresh.cols(); ++i)
    source.col(i) = truth.R.transpose() * (fresh.col(i) - truth.t);
  PointIndex index(target);
  const Eigen::Matrix3Xd normals = EstimateNormals(index, 10, Eigen::Vector3d::Zero());
  Similarity T;
  IcpOptions o;
  o.max_iterations = 100;
  const IcpSummary s = AlignPointToPlane(source, index, normals, o, &T);
  EXPECT_EQ(s.termination_type, "converged") << s.message;
  EXPECT_LT(RotationAngle(T.R.transpose() * truth.R) * 180 / M_PI, 0.1);
  EXPECT_LT((T.t - truth.t).norm(), 0.5e-3);
}

}  // namespace
}  // namespace respira::registration
