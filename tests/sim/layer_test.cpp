// Layer regions: binding to a followed surface and placement at a signed
// offset along its smooth normal.
#include "respira/sim/layer.h"

#include <ceres/jet.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>

#include "respira/sim/geometry.h"
#include "sim_test_util.h"

namespace respira::sim {
namespace {

// Followed icosphere (elements 0..nv-1) and a layer made of the same
// icosphere scaled to radius R + offset (elements nv..2nv-1).
struct Scene {
  Matrix3X<double> x;
  Triangles followed;
  std::vector<Index> layer;
  Index nv = 0;
};

Scene SphereScene(double R, double layer_offset_m, int subdivisions = 3) {
  Eigen::MatrixX3d V;
  MatrixX3i F;
  MakeIcosphere(subdivisions, R, Eigen::Vector3d::Zero(), &V, &F);
  Scene s;
  s.nv = static_cast<Index>(V.rows());
  s.x.resize(3, 2 * s.nv);
  s.x.leftCols(s.nv) = V.transpose();
  s.x.rightCols(s.nv) = ((R + layer_offset_m) / R) * V.transpose();
  s.followed = F.cast<Index>();
  for (Index i = 0; i < s.nv; ++i) s.layer.push_back(s.nv + i);
  return s;
}

double MeanEdge(const Matrix3X<double>& x, const Triangles& F) {
  double sum = 0;
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k) sum += (x.col(F(f, k)) - x.col(F(f, (k + 1) % 3))).norm();
  return sum / (3.0 * F.rows());
}

// Maps the followed elements (the first nv columns) by g.
template <typename Map>
void MoveFollowed(Scene* s, Map g) {
  for (Index i = 0; i < s->nv; ++i) s->x.col(i) = g(Eigen::Vector3d(s->x.col(i)));
}

// Asserts the criterion: each layer node's distance to the followed
// surface is |offset| within max(1% of the offset, 5% of the mean edge), on
// the right side. Returns the largest error (m).
double CheckLayerDistance(const Scene& s, const LayerBinding& b) {
  SurfaceSearch search;
  search.Build(s.x, s.followed);
  EXPECT_TRUE(search.closed_oriented());
  const double edge = MeanEdge(s.x, s.followed);
  double worst = 0;
  for (size_t i = 0; i < b.size(); ++i) {
    const double off = b.offset_m[i];
    const double tol = std::max(0.01 * std::abs(off), 0.05 * edge);
    const double d = search.SignedDistance(s.x.col(b.nodes[i]));
    EXPECT_NEAR(std::abs(d), std::abs(off), tol) << "node " << i;
    EXPECT_EQ(d > 0, off > 0) << "node " << i << " on the wrong side";
    worst = std::max(worst, std::abs(std::abs(d) - std::abs(off)));
  }
  return worst;
}

TEST(LayerBind, MeasuredOffsetsAtRest) {
  const double R = 0.05;
  for (double off : {0.005, -0.005}) {
    Scene s = SphereScene(R, off);
    ASSERT_EQ(s.nv, 642);
    const LayerBinding b = BindLayer(s.x, s.layer, s.followed, std::nullopt);
    ASSERT_EQ(b.size(), 642u);
    for (size_t i = 0; i < b.size(); ++i) {
      // Offsets along the smooth normal agree with the true distances up to
      // the normal's tilt.
      EXPECT_NEAR(b.offset_m[i], b.rest_distance_m[i], 0.1 * std::abs(off));
      EXPECT_EQ(b.offset_m[i] > 0, off > 0);
      if (off > 0) {
        // Radially above a followed vertex of the convex mesh: that vertex is
        // the closest point, at exactly the offset.
        EXPECT_NEAR(b.rest_distance_m[i], off, 1e-15);
      } else {
        // Below a vertex the nearest faces are a little closer than 5 mm.
        EXPECT_LT(b.rest_distance_m[i], 0.0);
        EXPECT_GT(b.rest_distance_m[i], off);
        EXPECT_LT(b.rest_distance_m[i], 0.9 * off);
      }
      EXPECT_NEAR(b.barycentric[i].sum(), 1.0, 1e-15);
      EXPECT_GE(b.barycentric[i].minCoeff(), 0.0);
      for (int k = 0; k < 3; ++k) {
        EXPECT_EQ(b.corners[i][k], b.followed(b.triangle[i], k));
        EXPECT_EQ(b.followed_vertices[b.corner_local[i][k]], b.corners[i][k]);
      }
    }
    // Placing at rest reproduces the layer: the foot is where the smooth
    // normal line through the node meets the surface.
    Matrix3X<double> y = s.x;
    PlaceLayer(s.x, b, s.layer, &y);
    for (Index i : s.layer) EXPECT_LT((y.col(i) - s.x.col(i)).norm(), 1e-15);
    EXPECT_EQ(std::memcmp(y.data(), s.x.data(), sizeof(double) * 3 * s.nv), 0) << "followed untouched";
  }
}

TEST(LayerPlace, RigidMotionKeepsOffset) {
  const double R = 0.05;
  std::mt19937 rng(17);
  for (double off : {0.005, -0.005}) {
    Scene s = SphereScene(R, off);
    const LayerBinding b = BindLayer(s.x, s.layer, s.followed, off);
    for (double o : b.offset_m) ASSERT_EQ(o, off);
    Matrix3X<double> at_rest = s.x;
    PlaceLayer(s.x, b, s.layer, &at_rest);
    const Eigen::Matrix3d Rm = testing::RandomRotation(&rng);
    const Eigen::Vector3d t(0.3, -0.1, 0.7);
    MoveFollowed(&s, [&](const Eigen::Vector3d& p) { Eigen::Vector3d q = Rm * p + t; return q; });
    PlaceLayer(s.x, b, s.layer, &s.x);  // in place: source and destination the same matrix
    // Stricter than the criterion: within 1% of the offset.
    EXPECT_LT(CheckLayerDistance(s, b), 0.01 * std::abs(off));
    // The layer moved with the surface, rigidly.
    for (Index i : s.layer) EXPECT_LT((s.x.col(i) - (Rm * at_rest.col(i) + t)).norm(), 1e-14);
  }
}

TEST(LayerPlace, EllipsoidalStretchKeepsOffset) {
  const double R = 0.05;
  for (double off : {0.005, -0.005}) {
    Scene s = SphereScene(R, off);
    const LayerBinding b = BindLayer(s.x, s.layer, s.followed, off);
    // Smallest curvature radius of the ellipsoid (60, 45, 50 mm): 45^2 / 60 =
    // 33.75 mm > 2 |offset|, so the criterion applies everywhere.
    MoveFollowed(&s, [](const Eigen::Vector3d& p) { return Eigen::Vector3d(1.2 * p.x(), 0.9 * p.y(), p.z()); });
    PlaceLayer(s.x, b, s.layer, &s.x);
    EXPECT_LT(CheckLayerDistance(s, b), 0.01 * std::abs(off));
  }
}

TEST(LayerPlace, JetDerivativesMatchFiniteDifferences) {
  using Jet = ceres::Jet<double, 3>;
  const double off = 0.005;
  Scene s = SphereScene(0.05, off, 2);
  const LayerBinding b = BindLayer(s.x, s.layer, s.followed, std::nullopt);
  // A generic (non-symmetric) state of the followed surface.
  std::mt19937 rng(3);
  const Eigen::Matrix3d Rm = testing::RandomRotation(&rng);
  MoveFollowed(&s, [&](const Eigen::Vector3d& p) {
    return Eigen::Vector3d(Rm * Eigen::Vector3d(1.2 * p.x(), 0.9 * p.y() + 0.1 * p.x(), p.z()));
  });
  const Index moved = 0;  // derivatives with respect to followed vertex 0
  Matrix3X<Jet> xj = s.x.cast<Jet>();
  for (int k = 0; k < 3; ++k) xj(k, moved).v[k] = 1.0;
  LayerScratch<Jet> scratch;
  PlaceLayer(xj, b, s.layer, &xj, &scratch);
  auto place = [&](const Matrix3X<double>& x) {
    Matrix3X<double> y = x;
    PlaceLayer(x, b, s.layer, &y);
    return y;
  };
  const double h = 1e-7;
  int nonzero = 0;
  for (int k = 0; k < 3; ++k) {
    Matrix3X<double> xp = s.x, xm = s.x;
    xp(k, moved) += h;
    xm(k, moved) -= h;
    const Matrix3X<double> fd = (place(xp) - place(xm)) / (2 * h);
    for (Index i : s.layer)
      for (int c = 0; c < 3; ++c) {
        ASSERT_NEAR(xj(c, i).v[k], fd(c, i), 1e-7) << "node " << i << " axis " << c << " wrt " << k;
        if (std::abs(fd(c, i)) > 1e-3) ++nonzero;
      }
  }
  EXPECT_GT(nonzero, 10);  // the foot (nodes on vertex 0's faces) and the normal of neighbours
  const Matrix3X<double> y = place(s.x);
  for (Index i : s.layer)
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(xj(c, i).a, y(c, i), 1e-17);
}

TEST(LayerBind, TwoFollowedRegionsPicksTheNearest) {
  // Two spheres (R = 30 mm) 100 mm apart; one layer around each, 5 mm out.
  const double R = 0.03, off = 0.005;
  Eigen::MatrixX3d V;
  MatrixX3i F;
  MakeIcosphere(3, R, Eigen::Vector3d::Zero(), &V, &F);
  const Index nv = static_cast<Index>(V.rows());
  const Eigen::Vector3d ca(-0.05, 0, 0), cb(0.05, 0, 0);
  Scene s;
  s.nv = 2 * nv;
  s.x.resize(3, 4 * nv);
  for (Index i = 0; i < nv; ++i) {
    const Eigen::Vector3d p = V.row(i).transpose();
    s.x.col(i) = ca + p;
    s.x.col(nv + i) = cb + p;
    s.x.col(2 * nv + i) = ca + ((R + off) / R) * p;
    s.x.col(3 * nv + i) = cb + ((R + off) / R) * p;
  }
  s.followed.resize(2 * F.rows(), 3);
  s.followed.topRows(F.rows()) = F.cast<Index>();
  s.followed.bottomRows(F.rows()) = F.cast<Index>().array() + nv;
  for (Index i = 2 * nv; i < 4 * nv; ++i) s.layer.push_back(i);
  const LayerBinding b = BindLayer(s.x, s.layer, s.followed, std::nullopt);
  for (size_t i = 0; i < b.size(); ++i) {
    const bool on_a = b.nodes[i] < 3 * nv;
    for (int k = 0; k < 3; ++k) EXPECT_EQ(b.corners[i][k] < nv, on_a) << "node " << b.nodes[i];
    EXPECT_NEAR(b.rest_distance_m[i], off, 1e-15);
    EXPECT_NEAR(b.offset_m[i], off, 1e-3 * off);
  }
  // Move the spheres apart differently: each layer follows its own sphere.
  MoveFollowed(&s, [&](const Eigen::Vector3d& p) {
    return p.x() < 0 ? Eigen::Vector3d(p + Eigen::Vector3d(-0.02, 0.01, 0)) : Eigen::Vector3d(1.1 * (p - cb) + cb);
  });
  PlaceLayer(s.x, b, s.layer, &s.x);
  CheckLayerDistance(s, b);
  for (Index i = 2 * nv; i < 4 * nv; ++i) {
    const Eigen::Vector3d centre = i < 3 * nv ? Eigen::Vector3d(ca + Eigen::Vector3d(-0.02, 0.01, 0)) : cb;
    const double radius = i < 3 * nv ? R : 1.1 * R;
    EXPECT_NEAR((s.x.col(i) - centre).norm(), radius + off, 0.05 * MeanEdge(s.x, s.followed));
  }
}

TEST(LayerBind, RejectsBadInput) {
  Scene s = SphereScene(0.05, 0.005, 1);
  EXPECT_THROW(BindLayer(s.x, {0}, s.followed, std::nullopt), std::invalid_argument);  // a followed vertex
  EXPECT_THROW(BindLayer(s.x, {2 * s.nv}, s.followed, std::nullopt), std::invalid_argument);
  EXPECT_THROW(BindLayer(s.x, s.layer, Triangles(), std::nullopt), std::invalid_argument);
  EXPECT_THROW(BindLayer(s.x, s.layer, s.followed, std::nan("")), std::invalid_argument);
  const LayerBinding b = BindLayer(s.x, s.layer, s.followed, 0.002);
  Matrix3X<double> y = s.x;
  EXPECT_THROW(PlaceLayer(s.x, b, std::vector<Index>{s.nv}, &y), std::invalid_argument);
}

// Issue 8 item 4: a node that no followed point's smooth normal reaches (here
// beside a flat square, beyond its edge) cannot keep its rest position; with
// measured offsets that is an error naming the node, not a silent move to
// the closest point's normal. With a given offset the node is placed at that
// offset by definition, so the same node is accepted.
TEST(LayerBind, NodeBesideTheFollowedSurfaceIsAnError) {
  Matrix3X<double> x(3, 6);
  x.col(0) << 0, 0, 0;
  x.col(1) << 0.1, 0, 0;
  x.col(2) << 0.1, 0.1, 0;
  x.col(3) << 0, 0.1, 0;
  x.col(4) << 0.05, 0.05, 0.01;  // above the square: bound exactly
  x.col(5) << 0.2, 0.05, 0.01;   // 0.1 m beyond the edge x = 0.1
  Triangles followed(2, 3);
  followed << 0, 1, 2, 0, 2, 3;
  const LayerBinding above = BindLayer(x, {4}, followed, std::nullopt);
  Matrix3X<double> y = x;
  PlaceLayer(x, above, {4}, &y);
  EXPECT_LT((y.col(4) - x.col(4)).norm(), 1e-15);
  try {
    BindLayer(x, {4, 5}, followed, std::nullopt);
    ADD_FAILURE() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("layer node 1 (element 5)"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("1 such nodes"), std::string::npos) << e.what();
  }
  EXPECT_NO_THROW(BindLayer(x, {4, 5}, followed, 0.01));
}

TEST(LayerPlace, DeterministicAcrossThreads) {
  Scene s = SphereScene(0.05, -0.005, 4);  // 2562 nodes: above min_items
  const LayerBinding b = BindLayer(s.x, s.layer, s.followed, -0.005);
  MoveFollowed(&s, [](const Eigen::Vector3d& p) { return Eigen::Vector3d(1.2 * p.x(), 0.9 * p.y(), p.z()); });
  Matrix3X<double> one = s.x, two = s.x;
  internal::ThreadPool pool(2);
  ParallelOptions par;
  par.threads = 2;
  par.min_items = 1;
  par.pool = &pool;
  PlaceLayer(s.x, b, s.layer, &one);
  LayerScratch<double> scratch;
  PlaceLayer(s.x, b, s.layer, &two, &scratch, par);
  EXPECT_EQ(std::memcmp(one.data(), two.data(), sizeof(double) * one.size()), 0);
}

}  // namespace
}  // namespace respira::sim
