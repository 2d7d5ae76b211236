#include "respira/phantoms/trunk_shapes.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <stdexcept>
#include <string>
#include <utility>

#include <Eigen/Geometry>

namespace respira::phantoms {

using sim::MeshVolume;

void MakeBoxTube(const Eigen::MatrixX3d& path, double width_m, double height_m, Eigen::MatrixX3d* V, MatrixX3i* F) {
  const int P = static_cast<int>(path.rows());
  V->resize(4 * P, 3);
  for (int p = 0; p < P; ++p) {
    const Eigen::Vector3d a = path.row(std::max(p - 1, 0)).transpose();
    const Eigen::Vector3d b = path.row(std::min(p + 1, P - 1)).transpose();
    const Eigen::Vector3d t = (b - a).normalized();
    Eigen::Vector3d ref(0, 0, 1);
    if (std::abs(t.dot(ref)) > 0.9) ref = Eigen::Vector3d(0, 1, 0);
    const Eigen::Vector3d n1 = t.cross(ref).normalized();
    const Eigen::Vector3d n2 = n1.cross(t);
    const Eigen::Vector3d c = path.row(p).transpose();
    const double w = 0.5 * width_m, h = 0.5 * height_m;
    V->row(4 * p + 0) = (c + w * n1 + h * n2).transpose();
    V->row(4 * p + 1) = (c - w * n1 + h * n2).transpose();
    V->row(4 * p + 2) = (c - w * n1 - h * n2).transpose();
    V->row(4 * p + 3) = (c + w * n1 - h * n2).transpose();
  }
  F->resize(8 * (P - 1) + 4, 3);
  int f = 0;
  for (int p = 0; p + 1 < P; ++p)
    for (int k = 0; k < 4; ++k) {
      const int a = 4 * p + k, b = 4 * p + (k + 1) % 4, c = a + 4, d = b + 4;
      F->row(f++) << a, b, d;
      F->row(f++) << a, d, c;
    }
  const int e = 4 * (P - 1);
  F->row(f++) << 0, 2, 1;
  F->row(f++) << 0, 3, 2;
  F->row(f++) << e + 0, e + 1, e + 2;
  F->row(f++) << e + 0, e + 2, e + 3;
  if (MeshVolume(*V, *F) < 0)
    for (int i = 0; i < F->rows(); ++i) std::swap((*F)(i, 1), (*F)(i, 2));
}

MatrixX3i MirroredTriangles(const Eigen::MatrixX3d& V, const Eigen::MatrixX3d& twin_V, const MatrixX3i& twin_F) {
  if (V.rows() != twin_V.rows())
    throw std::invalid_argument("MirroredTriangles: " + std::to_string(V.rows()) + " vertices, but the twin has " +
                                std::to_string(twin_V.rows()));
  // Few vertices (a rib has a few hundred): a quadratic search is enough.
  std::vector<int> to_mine(static_cast<size_t>(twin_V.rows()), -1);
  for (Eigen::Index t = 0; t < twin_V.rows(); ++t) {
    const Eigen::RowVector3d m(-twin_V(t, 0), twin_V(t, 1), twin_V(t, 2));
    Eigen::Index best = 0;
    const double d = (V.rowwise() - m).rowwise().squaredNorm().minCoeff(&best);
    if (!(d <= 1e-24))
      throw std::invalid_argument("MirroredTriangles: twin vertex " + std::to_string(t) +
                                  " has no mirror image among the vertices");
    to_mine[t] = static_cast<int>(best);
  }
  MatrixX3i F(twin_F.rows(), 3);
  for (Eigen::Index f = 0; f < twin_F.rows(); ++f)
    F.row(f) << to_mine[twin_F(f, 0)], to_mine[twin_F(f, 2)], to_mine[twin_F(f, 1)];
  return F;
}

void MakeStraightBoxTube(const Eigen::Vector3d& from, const Eigen::Vector3d& to, double width_m, double height_m,
                         Eigen::MatrixX3d* V, MatrixX3i* F) {
  Eigen::MatrixX3d path(2, 3);
  path.row(0) = from.transpose();
  path.row(1) = to.transpose();
  MakeBoxTube(path, width_m, height_m, V, F);
}

Eigen::MatrixX3d RibCentreLine(double A_m, double B_m, double z_posterior_m, double drop_m, double gap_rad, int side,
                               double spacing_m) {
  const double psi0 = -M_PI / 2 + gap_rad, psi1 = M_PI / 2 - gap_rad;
  // Arc length by fine sampling, then about spacing_m between points.
  const int fine = 2000;
  double length = 0;
  for (int i = 0; i < fine; ++i) {
    const double u0 = psi0 + (psi1 - psi0) * i / fine, u1 = psi0 + (psi1 - psi0) * (i + 1) / fine;
    length += std::hypot(A_m * (std::cos(u1) - std::cos(u0)), B_m * (std::sin(u1) - std::sin(u0)));
  }
  const int n = std::max(3, static_cast<int>(std::ceil(length / spacing_m)) + 1);
  // Equal arc-length spacing by inverting the cumulative length.
  std::vector<double> cum(fine + 1, 0.0);
  for (int i = 0; i < fine; ++i) {
    const double u0 = psi0 + (psi1 - psi0) * i / fine, u1 = psi0 + (psi1 - psi0) * (i + 1) / fine;
    cum[i + 1] = cum[i] + std::hypot(A_m * (std::cos(u1) - std::cos(u0)), B_m * (std::sin(u1) - std::sin(u0)));
  }
  const double s0 = std::sin(psi0), s1 = std::sin(psi1);
  Eigen::MatrixX3d P(n, 3);
  int j = 0;
  for (int k = 0; k < n; ++k) {
    const double target = length * k / (n - 1);
    while (j < fine - 1 && cum[j + 1] < target) ++j;
    const double frac = cum[j + 1] > cum[j] ? std::clamp((target - cum[j]) / (cum[j + 1] - cum[j]), 0.0, 1.0) : 0.0;
    const double psi = psi0 + (psi1 - psi0) * (j + frac) / fine;
    P(k, 0) = side * A_m * std::cos(psi);
    P(k, 1) = B_m * std::sin(psi);
    P(k, 2) = z_posterior_m - drop_m * (std::sin(psi) - s0) / (s1 - s0);
  }
  return P;
}

void CageSemiAxes(const RibCage& cage, double psi, double z_m, double* A_m, double* B_m) {
  const int n = static_cast<int>(cage.A_m.size());
  auto height = [&](int i) { return cage.z_posterior_m[i] - cage.drop_m * (1 + std::sin(psi)) / 2; };
  if (n == 1 || z_m >= height(0)) {
    *A_m = cage.A_m[0];
    *B_m = cage.B_m[0];
    return;
  }
  for (int i = 0; i + 1 < n; ++i) {
    const double z0 = height(i), z1 = height(i + 1);
    if (z_m >= z1) {
      const double t = (z0 - z_m) / (z0 - z1);
      *A_m = cage.A_m[i] + t * (cage.A_m[i + 1] - cage.A_m[i]);
      *B_m = cage.B_m[i] + t * (cage.B_m[i + 1] - cage.B_m[i]);
      return;
    }
  }
  *A_m = cage.A_m[n - 1];
  *B_m = cage.B_m[n - 1];
}

namespace {

Eigen::Vector3d UnitSphere(double t, double p) {
  return Eigen::Vector3d(std::sin(t) * std::cos(p), std::sin(t) * std::sin(p), std::cos(t));
}

// Polar angles of the rings in (t0, t1] ... spaced by about `spacing` along
// the mapped meridians (mean over azimuths): count = max(1, round(L /
// spacing)), the last one at t1.
std::vector<double> RingAngles(const std::function<Eigen::Vector3d(const Eigen::Vector3d&)>& map, double t0,
                               double t1, double spacing) {
  constexpr int kFine = 512, kMeridians = 16;
  std::vector<double> cum(kFine + 1, 0.0);
  for (int m = 0; m < kMeridians; ++m) {
    const double p = 2 * M_PI * (m + 0.5) / kMeridians;
    Eigen::Vector3d prev = map(UnitSphere(t0, p));
    for (int i = 1; i <= kFine; ++i) {
      const Eigen::Vector3d q = map(UnitSphere(t0 + (t1 - t0) * i / kFine, p));
      cum[i] += (q - prev).norm() / kMeridians;
      prev = q;
    }
  }
  for (int i = 1; i <= kFine; ++i) cum[i] += cum[i - 1];
  const int n = std::max(1, static_cast<int>(std::lround(cum[kFine] / spacing)));
  std::vector<double> t;
  int j = 0;
  for (int k = 1; k <= n; ++k) {
    const double target = cum[kFine] * k / n;
    while (j < kFine - 1 && cum[j + 1] < target) ++j;
    const double frac = cum[j + 1] > cum[j] ? std::clamp((target - cum[j]) / (cum[j + 1] - cum[j]), 0.0, 1.0) : 0.0;
    t.push_back(k == n ? t1 : t0 + (t1 - t0) * (j + frac) / kFine);
  }
  return t;
}

// One ring at polar angle t: points at equal mapped arc length, about
// edge apart (at least 3), starting at azimuth 0; *fraction = arc-length
// fraction of each point in [0, 1).
std::vector<Eigen::Vector3d> Ring(const std::function<Eigen::Vector3d(const Eigen::Vector3d&)>& map, double t,
                                  double edge, std::vector<double>* fraction) {
  constexpr int kFine = 720;
  std::vector<Eigen::Vector3d> fine(kFine + 1);
  std::vector<double> cum(kFine + 1, 0.0);
  for (int i = 0; i <= kFine; ++i) {
    fine[i] = map(UnitSphere(t, 2 * M_PI * i / kFine));
    if (i > 0) cum[i] = cum[i - 1] + (fine[i] - fine[i - 1]).norm();
  }
  const int n = std::max(3, static_cast<int>(std::lround(cum[kFine] / edge)));
  std::vector<Eigen::Vector3d> pts;
  fraction->clear();
  int j = 0;
  for (int k = 0; k < n; ++k) {
    const double target = cum[kFine] * k / n;
    while (j < kFine - 1 && cum[j + 1] < target) ++j;
    const double frac = cum[j + 1] > cum[j] ? std::clamp((target - cum[j]) / (cum[j + 1] - cum[j]), 0.0, 1.0) : 0.0;
    pts.push_back(map(UnitSphere(t, 2 * M_PI * (j + frac) / kFine)));
    fraction->push_back(static_cast<double>(k) / n);
  }
  return pts;
}

// A ring of vertices first .. first + n - 1 with their arc-length
// fractions u in [0, 1), ascending from 0; a pole has n = 1.
struct RingIndex {
  int first, n;
  std::vector<double> u;
};

// Triangles between consecutive rings (rings[r] nearer the start, e.g. the
// north pole), all with the same orientation: a fan where a ring is a pole,
// else a zip that advances on the ring whose next point comes first in
// arc-length fraction (ties: the first ring), so every triangle spans
// neighbouring fractions even when the counts differ.
std::vector<Eigen::Vector3i> ZipRings(const std::vector<RingIndex>& rings) {
  std::vector<Eigen::Vector3i> tris;
  for (size_t r = 0; r + 1 < rings.size(); ++r) {
    const RingIndex& A = rings[r];
    const RingIndex& B = rings[r + 1];
    auto a = [&](int i) { return A.first + i % A.n; };
    auto b = [&](int j) { return B.first + j % B.n; };
    if (A.n == 1) {
      for (int j = 0; j < B.n; ++j) tris.emplace_back(a(0), b(j + 1), b(j));
      continue;
    }
    if (B.n == 1) {
      for (int i = 0; i < A.n; ++i) tris.emplace_back(a(i), a(i + 1), b(0));
      continue;
    }
    int i = 0, j = 0;
    while (i < A.n || j < B.n) {
      const double ua = i + 1 < A.n ? A.u[i + 1] : 1.0;
      const double ub = j + 1 < B.n ? B.u[j + 1] : 1.0;
      if (i < A.n && (j >= B.n || ua <= ub)) {
        tris.emplace_back(a(i), a(i + 1), b(j));
        ++i;
      } else {
        tris.emplace_back(a(i), b(j + 1), b(j));
        ++j;
      }
    }
  }
  return tris;
}

}  // namespace

void MakeMappedSphereRings(const std::function<Eigen::Vector3d(const Eigen::Vector3d&)>& map, double edge_m,
                           Eigen::MatrixX3d* V, MatrixX3i* F, std::vector<double>* polar_angle_rad) {
  const double spacing = edge_m * std::sqrt(3.0) / 2;
  // Ring latitudes: the north half ends on the equator; the south half's
  // last "ring" is the south pole.
  std::vector<double> t = RingAngles(map, 0.0, M_PI / 2, spacing);
  const std::vector<double> south = RingAngles(map, M_PI / 2, M_PI, spacing);
  t.insert(t.end(), south.begin(), south.end() - 1);
  std::vector<Eigen::Vector3d> pts{map(UnitSphere(0.0, 0.0))};
  std::vector<double> angle{0.0};
  std::vector<RingIndex> rings{{0, 1, {0.0}}};
  for (double tk : t) {
    std::vector<double> u;
    const std::vector<Eigen::Vector3d> ring = Ring(map, tk, edge_m, &u);
    rings.push_back({static_cast<int>(pts.size()), static_cast<int>(ring.size()), u});
    pts.insert(pts.end(), ring.begin(), ring.end());
    angle.insert(angle.end(), ring.size(), tk);
  }
  rings.push_back({static_cast<int>(pts.size()), 1, {0.0}});
  pts.push_back(map(UnitSphere(M_PI, 0.0)));
  angle.push_back(M_PI);
  const std::vector<Eigen::Vector3i> tris = ZipRings(rings);
  V->resize(static_cast<Eigen::Index>(pts.size()), 3);
  for (size_t k = 0; k < pts.size(); ++k) V->row(static_cast<Eigen::Index>(k)) = pts[k].transpose();
  F->resize(static_cast<Eigen::Index>(tris.size()), 3);
  for (size_t k = 0; k < tris.size(); ++k) F->row(static_cast<Eigen::Index>(k)) = tris[k].transpose();
  if (MeshVolume(*V, *F) < 0)
    for (Eigen::Index f = 0; f < F->rows(); ++f) std::swap((*F)(f, 1), (*F)(f, 2));
  if (polar_angle_rad) *polar_angle_rad = angle;
}

void MakeDomeAbdomen(double edge_m, double a_m, double b_m, double z_rim_m, double dome_height_m,
                     double abdomen_depth_m, Eigen::MatrixX3d* V, MatrixX3i* F_dome, MatrixX3i* F_abdomen) {
  auto map = [&](const Eigen::Vector3d& u) {
    return Eigen::Vector3d(a_m * u.x(), b_m * u.y(), z_rim_m + (u.z() >= 0 ? dome_height_m : abdomen_depth_m) * u.z());
  };
  MatrixX3i F;
  std::vector<double> t;
  MakeMappedSphereRings(map, edge_m, V, &F, &t);
  std::vector<int> dome, abdomen;
  for (int f = 0; f < F.rows(); ++f) {
    const double t_max = std::max({t[F(f, 0)], t[F(f, 1)], t[F(f, 2)]});
    (t_max <= M_PI / 2 ? dome : abdomen).push_back(f);
  }
  F_dome->resize(static_cast<int>(dome.size()), 3);
  F_abdomen->resize(static_cast<int>(abdomen.size()), 3);
  for (size_t k = 0; k < dome.size(); ++k) F_dome->row(k) = F.row(dome[k]);
  for (size_t k = 0; k < abdomen.size(); ++k) F_abdomen->row(k) = F.row(abdomen[k]);
}

void MakeLungSurface(double edge_m, double a_m, double b_m, double z_rim_m, double gap_m, double dome_height_m,
                     double wall_m, double lung_height_m, const RibCage& cage, double inset_m, double footprint,
                     Eigen::MatrixX3d* V, MatrixX3i* F) {
  const double fa = footprint * a_m, fb = footprint * b_m;
  auto map = [&](const Eigen::Vector3d& u) {
    const double x = u.x(), y = u.y(), z = u.z();
    // The dome at the lung's foot (normalised radius footprint r), raised by the gap.
    const double base =
        z_rim_m + gap_m + dome_height_m * std::sqrt(std::max(0.0, 1 - footprint * footprint * (x * x + y * y)));
    if (z < 0) return Eigen::Vector3d(fa * x, fb * y, base + wall_m * (1 + z));
    const double zz = base + wall_m + lung_height_m * std::sqrt(z);
    double A, B;
    CageSemiAxes(cage, std::atan2(y, std::abs(x)), zz, &A, &B);
    return Eigen::Vector3d(std::min(fa, A - inset_m) * x, std::min(fb, B - inset_m) * y, zz);
  };
  MakeMappedSphereRings(map, edge_m, V, F);
}

void MakeSkinSurface(double a_m, double b_m, double z_rim_m, double abdomen_depth_m, double z_top_m, double blend_m,
                     const RibCage& cage, double offset_m, double edge_m, Eigen::MatrixX3d* V, MatrixX3i* F) {
  const double ao = a_m + offset_m, bo = b_m + offset_m, d = abdomen_depth_m + offset_m;
  const double quarter = M_PI / 2 * std::max(ao, d);  // rough arc length from the pole to the equator
  const int rows_abdomen = std::max(2, static_cast<int>(std::ceil(quarter / edge_m)));
  const int rows_cage = std::max(1, static_cast<int>(std::ceil((z_top_m - z_rim_m) / edge_m)));
  std::vector<Eigen::Vector3d> pts{Eigen::Vector3d(0, 0, z_rim_m - d)};
  std::vector<RingIndex> rings{{0, 1, {0.0}}};
  // A ring of points(phi) with about one vertex per edge_m of its length
  // (at least 8), at equal steps of phi.
  auto ring = [&](auto point) {
    constexpr int kFine = 360;
    double length = 0;
    for (int i = 0; i < kFine; ++i)
      length += (point(2 * M_PI * (i + 1) / kFine) - point(2 * M_PI * i / kFine)).norm();
    const int n = std::max(8, static_cast<int>(std::lround(length / edge_m)));
    RingIndex r{static_cast<int>(pts.size()), n, {}};
    for (int j = 0; j < n; ++j) {
      pts.push_back(point(2 * M_PI * j / n));
      r.u.push_back(static_cast<double>(j) / n);
    }
    rings.push_back(r);
  };
  for (int k = 1; k <= rows_abdomen; ++k) {
    const double t = M_PI - (M_PI / 2) * k / rows_abdomen;
    ring([&](double phi) {
      return Eigen::Vector3d(ao * std::sin(t) * std::cos(phi), bo * std::sin(t) * std::sin(phi),
                             z_rim_m + d * std::cos(t));
    });
  }
  for (int k = 1; k <= rows_cage; ++k) {
    const double z = z_rim_m + (z_top_m - z_rim_m) * k / rows_cage;
    const double w = blend_m > 0 ? std::clamp((z - z_rim_m) / blend_m, 0.0, 1.0) : 1.0;
    ring([&](double phi) {
      double A, B;
      CageSemiAxes(cage, std::atan2(std::sin(phi), std::abs(std::cos(phi))), z, &A, &B);
      A = (1 - w) * a_m + w * A;
      B = (1 - w) * b_m + w * B;
      return Eigen::Vector3d((A + offset_m) * std::cos(phi), (B + offset_m) * std::sin(phi), z);
    });
  }
  V->resize(static_cast<int>(pts.size()), 3);
  for (size_t k = 0; k < pts.size(); ++k) V->row(k) = pts[k].transpose();
  // From the bottom pole up; outward = the pole's fan facing down.
  const std::vector<Eigen::Vector3i> tris = ZipRings(rings);
  F->resize(static_cast<int>(tris.size()), 3);
  for (size_t k = 0; k < tris.size(); ++k) F->row(k) = tris[k].transpose();
  const Eigen::Vector3d a = V->row((*F)(0, 0)), b = V->row((*F)(0, 1)), c = V->row((*F)(0, 2));
  if (((b - a).cross(c - a)).z() > 0)
    for (Eigen::Index f = 0; f < F->rows(); ++f) std::swap((*F)(f, 1), (*F)(f, 2));
}

void ExtractSubmesh(const Eigen::MatrixX3d& V, const MatrixX3i& F_sub, Eigen::MatrixX3d* V_out, MatrixX3i* F_out,
                    std::vector<int>* original) {
  std::vector<int> map(V.rows(), -1);
  std::vector<char> used(V.rows(), 0);
  for (int f = 0; f < F_sub.rows(); ++f)
    for (int c = 0; c < 3; ++c) used[F_sub(f, c)] = 1;
  original->clear();
  for (int i = 0; i < V.rows(); ++i)
    if (used[i]) {
      map[i] = static_cast<int>(original->size());
      original->push_back(i);
    }
  V_out->resize(static_cast<int>(original->size()), 3);
  for (size_t k = 0; k < original->size(); ++k) V_out->row(k) = V.row((*original)[k]);
  F_out->resize(F_sub.rows(), 3);
  for (int f = 0; f < F_sub.rows(); ++f)
    for (int c = 0; c < 3; ++c) (*F_out)(f, c) = map[F_sub(f, c)];
}

std::vector<int> BoundaryVertices(const MatrixX3i& F, int num_vertices) {
  std::map<std::pair<int, int>, int> count;
  for (int f = 0; f < F.rows(); ++f)
    for (int c = 0; c < 3; ++c) {
      const int a = F(f, c), b = F(f, (c + 1) % 3);
      ++count[{std::min(a, b), std::max(a, b)}];
    }
  std::vector<char> on(num_vertices, 0);
  for (const auto& [e, n] : count)
    if (n == 1) on[e.first] = on[e.second] = 1;
  std::vector<int> out;
  for (int i = 0; i < num_vertices; ++i)
    if (on[i]) out.push_back(i);
  return out;
}

double MeanEdgeLength(const Eigen::MatrixX3d& V, const MatrixX3i& F) {
  std::map<std::pair<int, int>, char> edges;
  for (int f = 0; f < F.rows(); ++f)
    for (int c = 0; c < 3; ++c) {
      const int a = F(f, c), b = F(f, (c + 1) % 3);
      edges[{std::min(a, b), std::max(a, b)}] = 1;
    }
  double sum = 0;
  for (const auto& [e, unused] : edges) sum += (V.row(e.first) - V.row(e.second)).norm();
  return edges.empty() ? 0.0 : sum / static_cast<double>(edges.size());
}

}  // namespace respira::phantoms
