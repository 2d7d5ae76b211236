// Non-penetration kernels: BVH closest points, pseudo-normal inside test,
// projection out of a closed surface.
#include "respira/sim/contact.h"

#include <ceres/jet.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <map>
#include <random>

#include "respira/sim/geometry.h"

namespace respira::sim {
namespace {

struct Surface {
  Matrix3X<double> x;  // 3 by #V
  Triangles F;
};

Surface FromMesh(const Eigen::MatrixX3d& V, const MatrixX3i& F) {
  Surface s;
  s.x = V.transpose();
  s.F = F.cast<Index>();
  return s;
}

Surface Icosphere(int subdivisions, double radius_m) {
  Eigen::MatrixX3d V;
  MatrixX3i F;
  MakeIcosphere(subdivisions, radius_m, Eigen::Vector3d::Zero(), &V, &F);
  return FromMesh(V, F);
}

// A star-shaped, non-convex closed surface: the icosphere with radial bumps.
Surface BumpySphere(int subdivisions, double radius_m) {
  Surface s = Icosphere(subdivisions, 1.0);
  for (Eigen::Index i = 0; i < s.x.cols(); ++i) {
    const Eigen::Vector3d d = s.x.col(i);
    s.x.col(i) = radius_m * (1.0 + 0.3 * std::sin(3 * d.x()) * std::cos(3 * d.y())) * d;
  }
  return s;
}

// Axis-aligned cube [-h, h]^3, each face an n by n grid of quads split in
// two triangles, counter-clockwise from outside.
Surface Cube(double h, int n) {
  std::map<std::array<int, 3>, Index> id;
  std::vector<Eigen::Vector3d> pts;
  auto vertex = [&](std::array<int, 3> g) {
    auto it = id.find(g);
    if (it != id.end()) return it->second;
    const Index k = static_cast<Index>(pts.size());
    pts.push_back(Eigen::Vector3d(-h + 2 * h * g[0] / n, -h + 2 * h * g[1] / n, -h + 2 * h * g[2] / n));
    id.emplace(g, k);
    return k;
  };
  std::vector<std::array<Index, 3>> tris;
  for (int a = 0; a < 3; ++a)
    for (int s : {-1, 1}) {
      int u = (a + 1) % 3, v = (a + 2) % 3;  // e_u x e_v = e_a
      if (s < 0) std::swap(u, v);
      for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) {
          auto at = [&](int di, int dj) {
            std::array<int, 3> g;
            g[a] = s > 0 ? n : 0;
            g[u] = i + di;
            g[v] = j + dj;
            return vertex(g);
          };
          tris.push_back({at(0, 0), at(1, 0), at(1, 1)});
          tris.push_back({at(0, 0), at(1, 1), at(0, 1)});
        }
    }
  Surface c;
  c.x.resize(3, static_cast<Eigen::Index>(pts.size()));
  for (size_t k = 0; k < pts.size(); ++k) c.x.col(k) = pts[k];
  c.F.resize(static_cast<Eigen::Index>(tris.size()), 3);
  for (size_t f = 0; f < tris.size(); ++f)
    for (int k = 0; k < 3; ++k) c.F(f, k) = tris[f][k];
  return c;
}

// Generalised winding number (Van Oosterom & Strackee solid angles): 1 inside
// a closed oriented surface, 0 outside. An independent inside test.
double WindingNumber(const Surface& s, const Eigen::Vector3d& p) {
  double w = 0;
  for (Eigen::Index f = 0; f < s.F.rows(); ++f) {
    const Eigen::Vector3d a = s.x.col(s.F(f, 0)) - p, b = s.x.col(s.F(f, 1)) - p, c = s.x.col(s.F(f, 2)) - p;
    const double la = a.norm(), lb = b.norm(), lc = c.norm();
    w += 2 * std::atan2(a.dot(b.cross(c)), la * lb * lc + a.dot(b) * lc + a.dot(c) * lb + b.dot(c) * la);
  }
  return w / (4 * M_PI);
}

double BruteForceDistance(const Surface& s, const Eigen::Vector3d& p) {
  double best = std::numeric_limits<double>::infinity();
  for (Eigen::Index f = 0; f < s.F.rows(); ++f)
    best = std::min(best, ClosestPointOnTriangle(p, s.x.col(s.F(f, 0)), s.x.col(s.F(f, 1)), s.x.col(s.F(f, 2))).distance_m);
  return best;
}

// The surface's elements followed by `points` as extra elements.
Matrix3X<double> WithPoints(const Surface& s, const std::vector<Eigen::Vector3d>& points) {
  Matrix3X<double> x(3, s.x.cols() + static_cast<Eigen::Index>(points.size()));
  x.leftCols(s.x.cols()) = s.x;
  for (size_t k = 0; k < points.size(); ++k) x.col(s.x.cols() + k) = points[k];
  return x;
}

std::vector<Eigen::Vector3d> RandomPoints(int n, double half_width_m, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-half_width_m, half_width_m);
  std::vector<Eigen::Vector3d> p(n);
  for (auto& q : p) q = Eigen::Vector3d(u(rng), u(rng), u(rng));
  return p;
}

TEST(ContactSearch, TopologyOfClosedAndOpenSurfaces) {
  const Surface s = Icosphere(2, 0.05);
  SurfaceSearch search;
  search.Build(s.x, s.F);
  EXPECT_TRUE(search.closed_oriented());
  EXPECT_EQ(search.vertices().size(), 162u);
  for (Eigen::Index f = 0; f < s.F.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      const int32_t g = search.OppositeFace(f, k);
      ASSERT_GE(g, 0);
      EXPECT_NE(g, f);
    }
  Triangles flipped = s.F;
  flipped.row(7) = Eigen::Matrix<Index, 1, 3>(s.F(7, 0), s.F(7, 2), s.F(7, 1));
  search.Build(s.x, flipped);
  EXPECT_FALSE(search.closed_oriented());
  search.Build(s.x, Triangles(s.F.topRows(s.F.rows() - 1)));
  EXPECT_FALSE(search.closed_oriented());
  Triangles bad = s.F;
  bad(3, 1) = 162;
  EXPECT_THROW(search.Build(s.x, bad), std::invalid_argument);
}

TEST(ContactSearch, ClosestMatchesBruteForceBeforeAndAfterRefit) {
  Surface s = BumpySphere(4, 0.05);  // 2562 vertices, 5120 faces, non-convex
  SurfaceSearch search;
  search.Build(s.x, s.F);
  const auto pts = RandomPoints(300, 0.09, 7);
  for (const auto& p : pts) ASSERT_EQ(search.Closest(p).distance_m, BruteForceDistance(s, p));
  // Deform (the tree keeps its structure; boxes are refitted).
  for (Eigen::Index i = 0; i < s.x.cols(); ++i) {
    const Eigen::Vector3d q = s.x.col(i);
    s.x.col(i) = Eigen::Vector3d(1.3 * q.x() + 0.2 * q.y(), 0.8 * q.y(), q.z() + 4 * q.x() * q.x());
  }
  search.Update(s.x, s.F);
  for (const auto& p : pts) {
    const ClosestFeature f = search.Closest(p);
    ASSERT_EQ(f.distance_m, BruteForceDistance(s, p));
    // The reported point is on the reported triangle at its barycentrics.
    const Eigen::Vector3d q = f.barycentric(0) * s.x.col(s.F(f.triangle, 0)) +
                              f.barycentric(1) * s.x.col(s.F(f.triangle, 1)) +
                              f.barycentric(2) * s.x.col(s.F(f.triangle, 2));
    EXPECT_LT((q - f.point).norm(), 1e-15);
    EXPECT_NEAR(f.barycentric.sum(), 1.0, 1e-15);
    EXPECT_GE(f.barycentric.minCoeff(), 0.0);
  }
}

TEST(ContactSignedDistance, CubeFacesEdgesAndVertices) {
  const double h = 0.05;
  const Surface c = Cube(h, 4);
  SurfaceSearch s;
  s.Build(c.x, c.F);
  ASSERT_TRUE(s.closed_oriented());
  for (double e : {1e-3, 1e-6, 1e-9}) {
    struct Case {
      Eigen::Vector3d p;
      double d;  // analytic signed distance to the cube
    };
    const double r2 = std::sqrt(2.0) * e, r3 = std::sqrt(3.0) * e;
    const std::vector<Case> cases = {
        // outside: face, edge (incl. a mesh vertex on the edge), corner
        {{h + e, 0.01, -0.02}, e},
        {{h + e, h + e, 0.013}, r2},
        {{h + e, h + e, 0.025}, r2},   // over a mesh vertex on the cube edge
        {{0.0, -h - e, h + e}, r2},
        {{h + e, h + e, h + e}, r3},
        {{-h - e, h + e, -h - e}, r3},
        {{h + e, h + 0.5 * e, h + 0.25 * e}, std::sqrt(1 + 0.25 + 0.0625) * e},
        // outside next to an edge but in a face's region
        {{h + e, h - 0.5 * e, 0.0}, e},
        // inside: near a face, an edge, a corner (closest point on a face)
        {{h - e, 0.01, 0.02}, -e},
        {{h - e, h - 2 * e, 0.0}, -e},
        {{h - e, h - e, 0.0}, -e},
        {{h - e, h - e, h - e}, -e},
        {{-h + e, -h + 2 * e, -h + 3 * e}, -e},
        {{0.0, 0.0, 0.0}, -h},
    };
    for (const Case& k : cases) {
      ClosestFeature f;
      const double d = s.SignedDistance(k.p, &f);
      EXPECT_NEAR(d, k.d, 1e-15) << "p = " << k.p.transpose() << " e = " << e;
      EXPECT_EQ(d < 0, k.d < 0);
      EXPECT_EQ(WindingNumber(c, k.p) > 0.5, k.d < 0);
      EXPECT_EQ(SignedDistance(c.x, c.F, k.p), d);
    }
  }
  // The features met: an outside corner point's closest feature is a vertex,
  // an outside edge point's an edge (or a mesh vertex on it).
  ClosestFeature f;
  s.SignedDistance(Eigen::Vector3d(h + 1e-3, h + 1e-3, h + 1e-3), &f);
  EXPECT_EQ(f.kind, FeatureKind::kVertex);
  s.SignedDistance(Eigen::Vector3d(h + 1e-3, h + 1e-3, 0.013), &f);
  EXPECT_EQ(f.kind, FeatureKind::kEdge);
  EXPECT_LT((s.PseudoNormal(f) - Eigen::Vector3d(1, 1, 0).normalized()).norm(), 1e-15);
  // Angle weighting: the corners are triangulated unevenly (one 90 degree
  // triangle on some faces, two 45 degree ones on others), yet the
  // pseudo-normal is the diagonal at every corner.
  for (int corner = 0; corner < 8; ++corner) {
    const Eigen::Vector3d sgn(corner & 1 ? 1 : -1, corner & 2 ? 1 : -1, corner & 4 ? 1 : -1);
    s.SignedDistance(h * sgn + 1e-3 * sgn, &f);
    ASSERT_EQ(f.kind, FeatureKind::kVertex);
    EXPECT_LT((s.PseudoNormal(f) - sgn.normalized()).norm(), 1e-15) << "corner " << corner;
  }
}

TEST(ContactSignedDistance, RandomPointsMatchAnalyticSphereAndWindingNumber) {
  const double R = 0.05;
  const Surface c = Icosphere(3, R);  // 642 vertices
  SurfaceSearch s;
  s.Build(c.x, c.F);
  // Inscribed radius of the polyhedron: below it a point is inside both the
  // sphere and the mesh; above R outside both.
  double r_in = R;
  for (Eigen::Index f = 0; f < c.F.rows(); ++f) {
    const Eigen::Vector3d a = c.x.col(c.F(f, 0)), b = c.x.col(c.F(f, 1)), d = c.x.col(c.F(f, 2));
    r_in = std::min(r_in, std::abs(a.dot((b - a).cross(d - a).normalized())));
  }
  ASSERT_GT(r_in, 0.99 * R);
  std::vector<Eigen::Vector3d> pts = RandomPoints(1500, 1.5 * R, 11);
  // and points within 2% of the surface, where the sign is delicate
  std::mt19937 rng(5);
  std::normal_distribution<double> g(0, 1);
  std::uniform_real_distribution<double> u(0.98, 1.02);
  for (int k = 0; k < 1500; ++k) pts.push_back(R * u(rng) * Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized());
  int checked_analytic = 0, band = 0;
  for (const auto& p : pts) {
    const double d = s.SignedDistance(p);
    const bool inside = d < 0;
    ASSERT_EQ(inside, WindingNumber(c, p) > 0.5) << p.transpose();
    if (p.norm() < r_in || p.norm() > R) {
      ASSERT_EQ(inside, p.norm() < R) << p.transpose();
      ++checked_analytic;
    } else {
      ++band;
    }
    ASSERT_NEAR(std::abs(d), BruteForceDistance(c, p), 0.0);
  }
  EXPECT_GT(checked_analytic, 2500);
  EXPECT_GT(band, 20);  // the band between the polyhedron and the sphere is exercised too
}

TEST(ContactSignedDistance, NonConvexSurfaceMatchesWindingNumber) {
  const Surface c = BumpySphere(3, 0.05);
  SurfaceSearch s;
  s.Build(c.x, c.F);
  ASSERT_TRUE(s.closed_oriented());
  int inside = 0;
  for (const auto& p : RandomPoints(2000, 0.07, 3)) {
    const bool in = s.SignedDistance(p) < 0;
    ASSERT_EQ(in, WindingNumber(c, p) > 0.5) << p.transpose();
    inside += in;
  }
  EXPECT_GT(inside, 200);
  // Points just off the vertices (vertex features), both sides.
  for (Eigen::Index i = 0; i < c.x.cols(); ++i) {
    const Eigen::Vector3d v = c.x.col(i);
    for (double scale : {1 - 1e-7, 1 + 1e-7}) {
      const Eigen::Vector3d p = scale * v;
      ASSERT_EQ(s.SignedDistance(p) < 0, WindingNumber(c, p) > 0.5) << i << " " << scale;
    }
  }
}

// Projection check shared by the sphere and the cube.
void CheckProjection(const Surface& c, const std::vector<Eigen::Vector3d>& pts, double margin) {
  const Index nv = static_cast<Index>(c.x.cols());
  Matrix3X<double> x = WithPoints(c, pts);
  const Matrix3X<double> x0 = x;
  std::vector<Index> elements;
  for (Index k = 0; k < static_cast<Index>(pts.size()); ++k) elements.push_back(nv + k);
  elements.push_back(3);  // an element of the surface itself: skipped
  std::vector<uint8_t> pinned(x.cols(), 0);
  // Pin one inside point: it stays.
  Index pinned_inside = -1;
  for (Index k = 0; k < static_cast<Index>(pts.size()) && pinned_inside < 0; ++k)
    if (SignedDistance(c.x, c.F, pts[k]) < -1e-4) pinned_inside = nv + k;
  ASSERT_GE(pinned_inside, 0);
  pinned[pinned_inside] = 1;

  SurfaceSearch s0;
  s0.Build(c.x, c.F);
  int inside = 0;
  double depth = 0;
  for (Index e : elements) {
    if (e < nv || pinned[e]) continue;
    const double d = s0.SignedDistance(x0.col(e));
    if (d < 0) {
      ++inside;
      depth = std::max(depth, -d);
    }
  }
  ASSERT_GT(inside, 50);

  const ContactResult r = ProjectOutOfSurface(&x, pinned, elements, c.F, margin);
  EXPECT_EQ(r.tested, static_cast<int>(pts.size()) - 1);
  EXPECT_EQ(r.projected, inside);
  EXPECT_EQ(r.max_depth_m, depth);
  EXPECT_EQ(std::memcmp(x.data(), x0.data(), sizeof(double) * 3 * nv), 0) << "the surface does not move";
  EXPECT_EQ(x.col(pinned_inside), x0.col(pinned_inside));
  for (Index e : elements) {
    if (e < nv || e == pinned_inside) continue;
    const double before = s0.SignedDistance(x0.col(e));
    const double after = s0.SignedDistance(x.col(e));
    if (before >= 0) {
      EXPECT_EQ(std::memcmp(x.col(e).data(), x0.col(e).data(), 3 * sizeof(double)), 0) << "outside: untouched";
    } else {
      EXPECT_GE(after, margin - 1e-12) << "element " << e << " was at " << before;
      EXPECT_LT(after, margin + 1e-12) << "moved to the nearest outside point at the margin";
      if (margin > 0) {
        EXPECT_LT(WindingNumber(c, x.col(e)), 0.5);
      }
    }
  }
}

TEST(ContactProjection, SpherePointsProjectedOut) {
  const Surface c = Icosphere(3, 0.05);
  CheckProjection(c, RandomPoints(600, 0.07, 21), 1e-3);
  CheckProjection(c, RandomPoints(300, 0.07, 22), 0.0);
}

TEST(ContactProjection, CubePointsProjectedOutIncludingEdgesAndCorners) {
  const double h = 0.05;
  const Surface c = Cube(h, 3);
  std::vector<Eigen::Vector3d> pts = RandomPoints(500, 0.07, 31);
  for (double e : {1e-3, 1e-7}) {
    pts.push_back({h - e, h - e, h - e});
    pts.push_back({h - e, h - 2 * e, 0.001});
    pts.push_back({-h + e, 0.0, -h + e});
    pts.push_back({h + e, h + e, h + e});
  }
  CheckProjection(c, pts, 2e-3);
  // A corner point moves along one face normal only (to the nearest face).
  Matrix3X<double> x = WithPoints(c, {Eigen::Vector3d(h - 1e-3, h - 2e-3, h - 3e-3)});
  const Index e = static_cast<Index>(c.x.cols());
  ProjectOutOfSurface(&x, {}, {e}, c.F, 1e-3);
  EXPECT_NEAR((x.col(e) - Eigen::Vector3d(h + 1e-3, h - 2e-3, h - 3e-3)).norm(), 0.0, 1e-16);
}

TEST(ContactProjection, NonConvexSurfaceAllOutsideAfterProjection) {
  const Surface c = BumpySphere(3, 0.05);
  const Index nv = static_cast<Index>(c.x.cols());
  const auto pts = RandomPoints(800, 0.07, 41);
  Matrix3X<double> x = WithPoints(c, pts);
  std::vector<Index> elements;
  for (Index k = 0; k < static_cast<Index>(pts.size()); ++k) elements.push_back(nv + k);
  const double margin = 1e-3;
  const ContactResult r = ProjectOutOfSurface(&x, {}, elements, c.F, margin);
  EXPECT_GT(r.projected, 100);
  SurfaceSearch s;
  s.Build(c.x, c.F);
  const Matrix3X<double> x0 = WithPoints(c, pts);
  int checked = 0;
  for (Index e : elements) {
    ASSERT_LT(WindingNumber(c, x.col(e)), 0.5);
    if (s.SignedDistance(x0.col(e)) < 0) {
      ASSERT_GE(s.SignedDistance(x.col(e)), margin * (1 - 1e-6));
      ++checked;
    } else {
      ASSERT_EQ(std::memcmp(x.col(e).data(), x0.col(e).data(), 3 * sizeof(double)), 0);
    }
  }
  EXPECT_EQ(checked, r.projected);
}

TEST(ContactProjection, DeterministicAndCacheEqualsFreshSearch) {
  Surface c = BumpySphere(3, 0.05);
  const Index nv = static_cast<Index>(c.x.cols());
  const auto pts = RandomPoints(3000, 0.07, 51);
  std::vector<Index> elements;
  for (Index k = 0; k < static_cast<Index>(pts.size()); ++k) elements.push_back(nv + k);
  Matrix3X<double> a = WithPoints(c, pts), b = a, d = a;
  internal::ThreadPool pool(2);
  ParallelOptions two;
  two.threads = 2;
  two.min_items = 1;
  two.pool = &pool;
  SurfaceSearch cache;
  // First with a surface moved elsewhere, so that the cache has to refit.
  Matrix3X<double> shifted = a;
  shifted.leftCols(nv).colwise() += Eigen::Vector3d(0.3, 0, 0);
  ProjectOutOfSurface(&shifted, {}, elements, c.F, 1e-3, &cache);
  const ContactResult ra = ProjectOutOfSurface(&a, {}, elements, c.F, 1e-3);
  const ContactResult rb = ProjectOutOfSurface(&b, {}, elements, c.F, 1e-3, &cache, two);
  const ContactResult rd = ProjectOutOfSurface(&d, {}, elements, c.F, 1e-3, nullptr, two);
  EXPECT_EQ(ra.projected, rb.projected);
  EXPECT_EQ(ra.tested, rd.tested);
  EXPECT_EQ(ra.max_depth_m, rb.max_depth_m);
  EXPECT_EQ(std::memcmp(a.data(), b.data(), sizeof(double) * a.size()), 0);
  EXPECT_EQ(std::memcmp(a.data(), d.data(), sizeof(double) * a.size()), 0);
}

TEST(ContactProjection, JetDerivativesMatchFiniteDifferences) {
  using Jet = ceres::Jet<double, 6>;
  const Surface c = Icosphere(2, 0.05);
  const Index nv = static_cast<Index>(c.x.cols());
  // A point 4 mm below the centroid of face 10: its closest feature is that face.
  const Eigen::Index f = 10;
  const Eigen::Vector3d centroid = (c.x.col(c.F(f, 0)) + c.x.col(c.F(f, 1)) + c.x.col(c.F(f, 2))) / 3.0;
  const Eigen::Vector3d p0 = centroid - 0.004 * centroid.normalized() + Eigen::Vector3d(3e-4, -2e-4, 1e-4);
  const Matrix3X<double> x0 = WithPoints(c, {p0});
  const Index corner = c.F(f, 1);
  const double margin = 1e-3;
  auto run = [&](const Matrix3X<double>& x) {
    Matrix3X<double> y = x;
    ProjectOutOfSurface(&y, {}, {nv}, c.F, margin);
    return Eigen::Vector3d(y.col(nv));
  };
  // Derivatives with respect to the point (0..2) and to one face corner (3..5).
  Matrix3X<Jet> xj = x0.cast<Jet>();
  for (int k = 0; k < 3; ++k) {
    xj(k, nv).v[k] = 1.0;
    xj(k, corner).v[3 + k] = 1.0;
  }
  const ContactResult r = ProjectOutOfSurface(&xj, {}, {nv}, c.F, margin);
  ASSERT_EQ(r.projected, 1);
  const double hstep = 1e-7;
  double largest = 0;
  for (int j = 0; j < 6; ++j) {
    Matrix3X<double> xp = x0, xm = x0;
    const Index col = j < 3 ? nv : corner;
    xp(j % 3, col) += hstep;
    xm(j % 3, col) -= hstep;
    const Eigen::Vector3d fd = (run(xp) - run(xm)) / (2 * hstep);
    for (int i = 0; i < 3; ++i) {
      EXPECT_NEAR(xj(i, nv).v[j], fd(i), 1e-7) << "output " << i << " wrt " << j;
      largest = std::max(largest, std::abs(fd(i)));
    }
  }
  EXPECT_GT(largest, 0.1);
  const Eigen::Vector3d value = run(x0);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(xj(i, nv).a, value(i), 1e-17);
}

TEST(ContactProjection, RejectsOpenSurfacesAndBadIndices) {
  const Surface c = Icosphere(2, 0.05);
  Matrix3X<double> x = WithPoints(c, {Eigen::Vector3d::Zero()});
  const Index e = static_cast<Index>(c.x.cols());
  EXPECT_THROW(ProjectOutOfSurface(&x, {}, {e}, Triangles(c.F.topRows(10)), 0.0), std::invalid_argument);
  EXPECT_THROW(ProjectOutOfSurface(&x, {}, {e + 1}, c.F, 0.0), std::invalid_argument);
  EXPECT_THROW(ProjectOutOfSurface(&x, {}, {e}, c.F, -1.0), std::invalid_argument);
  EXPECT_THROW(ProjectOutOfSurface(&x, std::vector<uint8_t>(3, 0), {e}, c.F, 0.0), std::invalid_argument);
}

}  // namespace
}  // namespace respira::sim
