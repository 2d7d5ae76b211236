// The membrane law (membrane.h): forces against finite differences of the
// energy, rigid invariance, the constant-strain patch test, and static
// equilibria against analytic thin-shell solutions at three mesh resolutions
// (a pressurised sphere, a clamped plate strip), plus the smooth-stretch vs
// bumpy energies that made the shape memory mesh-dependent (issue 12).
//
// Why the bending weight is |e|^2 / (A1 + A2) with E = D/2 w theta^2: on an
// equilateral lattice of edge h, let w(x, y) be a small deflection with
// constant Hessian H. For an edge of direction t and in-plane normal n, the
// linear interpolants on its two triangles differ in slope across the edge by
//   theta = h/(2 sqrt 3) (3 n.Hn - t.Ht)
// (expand w about the edge midpoint; the apexes are at +-(sqrt 3 / 2) h n).
// Each of the three directions has 2 / (sqrt 3 h^2) edges per unit area and
// weight |e|^2 / (A1 + A2) = 2 / sqrt 3, so the energy per area is
//   D/2 (1/9) sum_dirs (3 n.Hn - t.Ht)^2.
// With principal curvatures a, b, 3 n.Hn - t.Ht = (a + b) + 2 (a - b) cos 2phi,
// and over three directions 60 degrees apart the sum is 3 (a + b)^2 +
// 6 (a - b)^2, so the energy per area is exactly
//   D/2 [(a + b)^2 - (8/3) a b] = D/2 [(w_xx + w_yy)^2 - 2 (1 - nu_b) det H],
// the Kirchhoff plate energy with bending Poisson ratio nu_b = -1/3. A clamped
// plate (w = dw/dn = 0 on the boundary: the integral of det H vanishes)
// therefore deflects as a Kirchhoff plate of modulus D; the strip test checks
// it.
#include "respira/sim/membrane.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <functional>
#include <random>

#include "respira/sim/builder.h"
#include "respira/sim/simulator.h"
#include "respira/sim/volume.h"
#include "sim_test_util.h"

namespace respira::sim {
namespace {

using Forces = std::function<Matrix3X<double>(const Matrix3X<double>&)>;

Matrix3X<double> MembraneForces(const Membrane<double>& m, const Triangles& F, const Matrix3X<double>& x) {
  Matrix3X<double> f = Matrix3X<double>::Zero(3, x.cols());
  AddMembraneForces(m, F, x, &f);
  return f;
}

struct Surface {
  Matrix3X<double> X;  // 3 by #V
  Triangles F;
};

Surface Icosphere(int subdivisions, double radius_m) {
  Eigen::MatrixX3d V;
  MatrixX3i F;
  MakeIcosphere(subdivisions, radius_m, Eigen::Vector3d::Zero(), &V, &F);
  return {V.transpose(), F.cast<Index>()};
}

// Equilateral lattice, edge h: rows j = 0..rows-1 at y = j (sqrt 3 / 2) h,
// columns i = 0..cols-1 at x = (i + (j odd) / 2) h; triangles counter-
// clockwise seen from +z.
Surface Lattice(int cols, int rows, double h) {
  Surface s;
  s.X.resize(3, cols * rows);
  for (int j = 0; j < rows; ++j)
    for (int i = 0; i < cols; ++i)
      s.X.col(j * cols + i) = Eigen::Vector3d((i + 0.5 * (j % 2)) * h, j * std::sqrt(3.0) / 2 * h, 0.0);
  std::vector<Eigen::Vector3i> tri;
  auto id = [&](int i, int j) { return j * cols + i; };
  for (int j = 0; j + 1 < rows; ++j)
    for (int i = 0; i + 1 < cols; ++i) {
      if (j % 2 == 0) {
        tri.emplace_back(id(i, j), id(i + 1, j), id(i, j + 1));
        tri.emplace_back(id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
      } else {
        tri.emplace_back(id(i, j), id(i + 1, j), id(i + 1, j + 1));
        tri.emplace_back(id(i, j), id(i + 1, j + 1), id(i, j + 1));
      }
    }
  s.F.resize(static_cast<Eigen::Index>(tri.size()), 3);
  for (size_t t = 0; t < tri.size(); ++t) s.F.row(static_cast<Eigen::Index>(t)) = tri[t].cast<Index>().transpose();
  return s;
}

MembraneParameters Moduli(double Et, double nu, double D) {
  MembraneParameters p;
  p.youngs_modulus_times_thickness_N_per_m = Et;
  p.poisson_ratio = nu;
  p.bending_modulus_N_m = D;
  return p;
}

// max |F - F_fd| / max |F| with F_fd the central difference of the energy.
double FiniteDifferenceError(const Membrane<double>& m, const Triangles& F, const Matrix3X<double>& x, double step_m) {
  const Matrix3X<double> f = MembraneForces(m, F, x);
  double err = 0.0;
  for (Eigen::Index i = 0; i < x.cols(); ++i)
    for (int k = 0; k < 3; ++k) {
      Matrix3X<double> xp = x, xm = x;
      xp(k, i) += step_m;
      xm(k, i) -= step_m;
      const double fd = -(MembraneEnergy(m, F, xp) - MembraneEnergy(m, F, xm)) / (2 * step_m);
      err = std::max(err, std::abs(fd - f(k, i)));
    }
  return err / f.cwiseAbs().maxCoeff();
}

Matrix3X<double> Perturbed(const Matrix3X<double>& X, double amplitude_m, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-amplitude_m, amplitude_m);
  Matrix3X<double> x = X;
  for (Eigen::Index i = 0; i < x.cols(); ++i)
    for (int k = 0; k < 3; ++k) x(k, i) += u(rng);
  return x;
}

TEST(Membrane, ForcesAreMinusTheEnergyGradient) {
  const Surface s = Icosphere(1, 0.05);  // 42 nodes, curved rest (non-zero rest angles)
  const Matrix3X<double> x = Perturbed(s.X, 0.003, 7);
  // Stretch alone, bending alone, both (each term at a scale where it shows).
  for (const MembraneParameters& p : {Moduli(800.0, 0.45, 0.0), Moduli(0.0, 0.3, 2e-3), Moduli(800.0, 0.3, 2e-3)}) {
    const Membrane<double> m = BuildMembrane("sphere", s.F, s.X, p);
    EXPECT_LT(FiniteDifferenceError(m, s.F, x, 1e-7), 1e-6)
        << "Et " << p.youngs_modulus_times_thickness_N_per_m << " D " << p.bending_modulus_N_m << " (seed 7)";
  }
}

TEST(Membrane, NoForceAtRestOrUnderRigidMotion) {
  const Surface s = Icosphere(2, 0.05);
  const Membrane<double> m = BuildMembrane("sphere", s.F, s.X, Moduli(800.0, 0.45, 2e-3));
  EXPECT_LT(MembraneEnergy(m, s.F, s.X), 1e-25);  // round-off of F^T F - I
  const double scale = MembraneForces(m, s.F, Perturbed(s.X, 1e-4, 3)).cwiseAbs().maxCoeff();
  std::mt19937 rng(11);
  for (int trial = 0; trial < 5; ++trial) {
    const Eigen::Matrix3d R = testing::RandomRotation(&rng);
    const Eigen::Vector3d t(0.3 * trial, -0.1, 0.05);
    const Matrix3X<double> x = (R * s.X).colwise() + t;
    EXPECT_LT(MembraneForces(m, s.F, x).cwiseAbs().maxCoeff(), 1e-9 * scale) << "trial " << trial << " (seed 11)";
  }
  // A deformed state: no net force or torque (the forces are a gradient of a
  // rigid-invariant energy).
  const Matrix3X<double> x = Perturbed(s.X, 0.004, 5);
  const Matrix3X<double> f = MembraneForces(m, s.F, x);
  Eigen::Vector3d net = Eigen::Vector3d::Zero(), torque = Eigen::Vector3d::Zero();
  for (Eigen::Index i = 0; i < x.cols(); ++i) {
    net += f.col(i);
    torque += Eigen::Vector3d(x.col(i)).cross(Eigen::Vector3d(f.col(i)));
  }
  const double fmax = f.cwiseAbs().maxCoeff();
  EXPECT_LT(net.norm(), 1e-10 * fmax);
  EXPECT_LT(torque.norm(), 1e-10 * fmax * 0.05);
}

TEST(Membrane, PatchTestUniformStretchGivesTheAnalyticStress) {
  // An irregular flat patch (lattice with jittered interior nodes) under
  // x -> ((1 + ex) x, (1 + ey) y): every triangle has the same Green strain,
  // so the interior nodes carry no force and each edge's nodes carry the
  // traction of the first Piola-Kirchhoff stress P = F S.
  const double h = 0.01, Et = 500.0, nu = 0.4, ex = 0.02, ey = -0.01;
  Surface s = Lattice(9, 9, h);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> jitter(-0.2 * h, 0.2 * h);
  for (int j = 1; j < 8; ++j)
    for (int i = 1; i < 8; ++i) {
      s.X(0, j * 9 + i) += jitter(rng);
      s.X(1, j * 9 + i) += jitter(rng);
    }
  // Straight left and right edges, so that the traction has a clean normal.
  for (int j = 0; j < 9; ++j) {
    s.X(0, j * 9) = 0.0;
    s.X(0, j * 9 + 8) = 8.25 * h;
  }
  const Membrane<double> m = BuildMembrane("patch", s.F, s.X, Moduli(Et, nu, 1e-3));
  Matrix3X<double> x = s.X;
  x.row(0) *= 1 + ex;
  x.row(1) *= 1 + ey;
  const Matrix3X<double> f = MembraneForces(m, s.F, x);
  const double lambda = Et * nu / (1 - nu * nu), mu = Et / (2 * (1 + nu));
  const double Exx = ((1 + ex) * (1 + ex) - 1) / 2, Eyy = ((1 + ey) * (1 + ey) - 1) / 2;
  const double Sxx = lambda * (Exx + Eyy) + 2 * mu * Exx, Syy = lambda * (Exx + Eyy) + 2 * mu * Eyy;
  double area = 0.0;
  for (double a : m.rest_area_m2) area += a;
  const double energy = area * (lambda / 2 * std::pow(Exx + Eyy, 2) + mu * (Exx * Exx + Eyy * Eyy));
  EXPECT_NEAR(MembraneEnergy(m, s.F, x), energy, 1e-10 * energy);
  const double traction = (1 + ex) * Sxx;  // P_xx, N/m
  double right = 0.0, interior = 0.0;
  for (int j = 0; j < 9; ++j) right += f(0, j * 9 + 8);
  for (int j = 1; j < 8; ++j)
    for (int i = 1; i < 8; ++i) interior = std::max(interior, f.col(j * 9 + i).norm());
  const double height = 8 * std::sqrt(3.0) / 2 * h;
  EXPECT_NEAR(right, -traction * height, 1e-9 * traction * height);  // the membrane pulls the edge back
  EXPECT_LT(interior, 1e-10 * traction * h);
  // The top edge (row 8, from x = 0 to 8.25 h) carries P_yy = (1 + ey) Syy.
  double top = 0.0;
  for (int i = 0; i < 9; ++i) top += f(1, 8 * 9 + i);
  EXPECT_NEAR(top, -(1 + ey) * Syy * 8.25 * h, 1e-9 * std::abs(Syy) * h);
}

// Static equilibrium by Newton iterations with conjugate gradients on the
// free coordinates; K u from central differences of the forces (the forces
// are smooth, so this is K u to O(eps^2)). Returns the final |F| / |F0|.
double SolveStatic(const Forces& force, const std::vector<uint8_t>& fixed, Matrix3X<double>* x, double length_m,
                   int newton_steps = 2) {
  const Eigen::Index n = x->cols();
  auto mask = [&](Matrix3X<double>* v) {
    for (Eigen::Index i = 0; i < n; ++i)
      if (fixed[i]) v->col(i).setZero();
  };
  Matrix3X<double> r = force(*x);
  mask(&r);
  const double r0 = r.norm();
  for (int it = 0; it < newton_steps && r.norm() > 1e-9 * r0; ++it) {
    auto K = [&](const Matrix3X<double>& u) {
      const double eps = 1e-6 * length_m / std::max(u.cwiseAbs().maxCoeff(), 1e-300);
      Matrix3X<double> ku = -(force(*x + eps * u) - force(*x - eps * u)) / (2 * eps);
      mask(&ku);
      return ku;
    };
    Matrix3X<double> du = Matrix3X<double>::Zero(3, n), res = r, p = r;
    double rr = res.squaredNorm();
    const double stop = 1e-20 * rr;
    // (A third Newton step gains nothing: the residual is then at the
    // finite differences' noise.)
    for (int k = 0; k < 5000 && rr > stop; ++k) {
      const Matrix3X<double> Kp = K(p);
      const double alpha = rr / (p.array() * Kp.array()).sum();
      du += alpha * p;
      res -= alpha * Kp;
      const double rr1 = res.squaredNorm();
      p = res + (rr1 / rr) * p;
      rr = rr1;
    }
    *x += du;
    r = force(*x);
    mask(&r);
  }
  return r.norm() / r0;
}

TEST(Membrane, PressurisedSphereMatchesTheMembraneSolution) {
  // w = p R^2 (1 - nu) / (2 Et): small strain (w / R = 1e-3).
  const double R = 0.05, Et = 500.0, nu = 0.45, D = 1e-4;
  const double p = 2e-3 * Et / (R * (1 - nu));
  const double expected = p * R * R * (1 - nu) / (2 * Et);
  for (int sub : {2, 3, 4}) {  // 162, 642, 2562 nodes
    const Surface s = Icosphere(sub, R);
    const Membrane<double> m = BuildMembrane("sphere", s.F, s.X, Moduli(Et, nu, D));
    const Forces force = [&](const Matrix3X<double>& x) {
      Matrix3X<double> f = MembraneForces(m, s.F, x);
      for (Eigen::Index t = 0; t < s.F.rows(); ++t) {
        Vec3<double> g[3];
        FaceVolumeGradient<double>(x.col(s.F(t, 0)), x.col(s.F(t, 1)), x.col(s.F(t, 2)), &g[0], &g[1], &g[2]);
        for (int k = 0; k < 3; ++k) f.col(s.F(t, k)) += p * g[k];  // internal pressure pushes outwards
      }
      return f;
    };
    Matrix3X<double> x = s.X;
    const double residual = SolveStatic(force, std::vector<uint8_t>(s.X.cols(), 0), &x, R);
    const Eigen::Vector3d c = x.rowwise().mean();
    double w = 0.0;
    for (Eigen::Index i = 0; i < x.cols(); ++i) w += (x.col(i) - c).norm() - R;
    w /= static_cast<double>(x.cols());
    std::printf("sphere %d nodes: w = %.6g m, analytic %.6g m, ratio %.4f, residual %.2g\n", int(x.cols()), w,
                expected, w / expected, residual);
    EXPECT_LT(residual, 1e-5);  // |F| / |F(rest)|: far below what the 5% check could notice
    EXPECT_NEAR(w / expected, 1.0, 0.05) << x.cols() << " nodes";
  }
}

TEST(Membrane, ClampedPlateStripMatchesKirchhoffTheory) {
  // A strip of width b, clamped along both long sides, three widths long
  // with clamped ends, under uniform load q. At its centre the deflection is
  // that of the infinite clamped strip, w0 = q b^4 / (384 D) (Timoshenko &
  // Woinowsky-Krieger, table 35: 0.00260 q b^4 / D for b/a -> infinity,
  // 0.00254 at 2). A clamped edge is a fixed band of triangles (two fixed
  // lattice rows): a piecewise-linear surface has its slope on triangles, so
  // the zero slope holds on the band's midline, which is where the edge is
  // (rows at y = (j - 1/2) s, s = (sqrt 3 / 2) h, rows 0, 1 and M - 1, M
  // fixed, b = (M - 1) s). Putting the edge on the inner fixed row instead
  // gives 1.78, 1.37, 1.18 times the deflection at M = 8, 14, 26 (the strip
  // is then wider by s: first order).
  const double b = 0.06, Et = 200.0, nu = 0.3, D = 2e-3, q = 0.5;
  const double expected = q * std::pow(b, 4) / (384 * D);
  for (int M : {8, 14, 26}) {
    const double s_row = b / (M - 1), h = s_row / (std::sqrt(3.0) / 2);
    const double length = 3 * b;
    const int cols = static_cast<int>(std::ceil(length / h)) + 3;
    Surface s = Lattice(cols, M + 1, h);
    s.X.row(0).array() -= h;             // column 1 at x = 0
    s.X.row(1).array() -= 0.5 * s_row;   // row j at y = (j - 1/2) s
    std::vector<uint8_t> fixed(s.X.cols(), 0);
    for (Eigen::Index i = 0; i < s.X.cols(); ++i) {
      const double px = s.X(0, i), py = s.X(1, i);
      fixed[i] = py < s_row || py > b - s_row || px < 1e-9 * h || px > length - 1e-9 * h;
    }
    const Membrane<double> m = BuildMembrane("plate", s.F, s.X, Moduli(Et, nu, D));
    const double nodal = q * std::sqrt(3.0) / 2 * h * h;  // q times a node's lumped area
    const Forces force = [&](const Matrix3X<double>& x) {
      Matrix3X<double> f = MembraneForces(m, s.F, x);
      f.row(2).array() -= nodal;
      return f;
    };
    Matrix3X<double> x = s.X;
    const double residual = SolveStatic(force, fixed, &x, h);
    // The node nearest the centre (on row M/2, the strip's middle line).
    Eigen::Index centre = 0;
    double best = 1e300;
    for (Eigen::Index i = 0; i < x.cols(); ++i) {
      const double d = std::hypot(s.X(0, i) - length / 2, s.X(1, i) - b / 2);
      if (d < best) best = d, centre = i;
    }
    const double w0 = -(x(2, centre) - s.X(2, centre));
    std::printf("plate strip, %d rows (%d nodes): w0 = %.6g m, analytic %.6g m, ratio %.4f, residual %.2g\n", M + 1,
                int(x.cols()), w0, expected, w0 / expected, residual);
    EXPECT_LT(residual, 1e-6);
    EXPECT_NEAR(w0 / expected, 1.0, 0.05) << M + 1 << " rows";
  }
}

TEST(Membrane, StretchEnergyDoesNotDependOnTheMesh) {
  // A smooth 1% stretch of a sphere costs its area times the analytic energy
  // density W = e^2 Et / (1 - nu) (biaxial Green strain e) at every
  // resolution, while the shape memory's (k = 100 N/m) falls with refinement
  // (issue 12). A random radial 0.5 mm bump field is reported beside it.
  const double R = 0.05, Et = 500.0, nu = 0.45, D = 1e-4;
  const double e = (1.01 * 1.01 - 1) / 2;
  const double density = e * e * Et / (1 - nu);
  double first_ratio = 0.0;
  for (int sub : {2, 3, 4}) {
    const Surface s = Icosphere(sub, R);
    const Membrane<double> m = BuildMembrane("sphere", s.F, s.X, Moduli(Et, nu, D));
    double area = 0.0;
    for (double a : m.rest_area_m2) area += a;
    const Matrix3X<double> stretched = 1.01 * s.X;
    const double smooth = MembraneEnergy(m, s.F, stretched);
    std::mt19937 rng(17);
    std::uniform_real_distribution<double> u(-5e-4, 5e-4);
    Matrix3X<double> bumpy = s.X;
    for (Eigen::Index i = 0; i < s.X.cols(); ++i) bumpy.col(i) += u(rng) * s.X.col(i).normalized();
    const double bump = MembraneEnergy(m, s.F, bumpy);
    Membrane<double> stretch_only = m;
    stretch_only.bending_modulus_N_m = 0.0;
    const double bump_stretch = MembraneEnergy(stretch_only, s.F, bumpy);
    testing::SphereSpec spec;
    spec.subdivisions = sub;
    spec.radius_m = R;
    spec.k_N_per_m = 100.0;
    const Model<double> sm = testing::ElasticSphere(spec);
    const double sm_smooth = testing::ShapeMemoryEnergy(sm.regions[0], stretched);
    const double sm_bump = testing::ShapeMemoryEnergy(sm.regions[0], bumpy);
    std::printf("sphere %d nodes: membrane: 1%% stretch %.6g J (sphere %.6g J), 0.5 mm bumps %.6g J (in-plane %.6g J), "
                "bumps / stretch %.4g (in-plane %.4g); shape memory k = 100 N/m: stretch %.4g J, bumps %.4g J, "
                "bumps / stretch %.4g\n",
                int(s.X.cols()), smooth, 4 * M_PI * R * R * density, bump, bump_stretch, bump / smooth,
                bump_stretch / smooth, sm_smooth, sm_bump, sm_bump / sm_smooth);
    EXPECT_NEAR(smooth, area * density, 1e-9 * smooth) << s.X.cols() << " nodes";
    // The mesh's area approaches the sphere's (chord error).
    EXPECT_NEAR(area / (4 * M_PI * R * R), 1.0, 0.03) << s.X.cols() << " nodes";
    if (sub == 2) first_ratio = bump_stretch / smooth;
    // The in-plane cost of the bumps, relative to the stretch, stays within
    // a factor 8 of the coarsest mesh's (second-order strain from the bumps'
    // slopes grows as the nodes get closer); the shape memory's grows x110.
    EXPECT_LT(bump_stretch / smooth, 8 * first_ratio) << s.X.cols() << " nodes";
  }
}

TEST(Membrane, CriticalTimeStepOfOneTriangle) {
  // Two corners fixed, the third (mass m) free: in the triangle's plane the
  // stiffness along the gradient of its barycentric coordinate is
  // A (lambda + 2 mu) |g|^2 = A Et / (1 - nu^2) / h^2 (h: its height), so
  // dt = 2 sqrt(m / k).
  const double Et = 300.0, nu = 0.35, mass = 0.02;
  Eigen::MatrixX3d V(3, 3);
  V << 0, 0, 0, 0.03, 0, 0, 0.01, 0.02, 0;
  MatrixX3i F(1, 3);
  F << 0, 1, 2;
  // A model by hand (two fixed corners cannot be given distinct masses
  // through the builder), with the builder's rest data.
  Model<double> model;
  model.x = V.transpose();
  model.v.setZero(3, 3);
  model.x_rest = model.x;
  model.mass_kg = {1.0, 1.0, mass};
  model.damping_N_s_per_m = {0, 0, 0};
  model.fixed = {1, 1, 0};
  Region<double> r;
  r.name = "triangle";
  r.elements = {0, 1, 2};
  r.triangles = F.cast<Index>();
  r.membrane = BuildMembrane(r.name, r.triangles, model.x, Moduli(Et, nu, 0.0));
  model.regions.push_back(r);
  Simulator<double> sim(&model, SimulationOptions{});
  const double height = 0.02, area = 0.5 * 0.03 * 0.02;
  const double k = area * Et / (1 - nu * nu) / (height * height);
  const double expected = 2 * std::sqrt(mass / k);
  EXPECT_NEAR(sim.EstimateCriticalTimeStep(), expected, 1e-4 * expected);
}

TEST(Membrane, CriticalTimeStepScalesWithEdgeForStretchAndEdgeSquaredForBending) {
  // Abdominal-wall-like tissue (E 20 kPa, 10 mm thick, 1000 kg/m^3): Et =
  // 200 N/m, D = E t^3 / (12 (1 - nu^2)) = 2.1e-3 N m, 10 kg/m^2, on spheres
  // of radius 0.15 m with mean edges of about 23, 12 and 6 mm. In-plane
  // waves give dt ~ h sqrt(rho_s / Et) (halves with h), bending dt ~ h^2
  // sqrt(rho_s / D) (quarters with h).
  const double R = 0.15, Et = 200.0, nu = 0.45, D = 2.1e-3, rho_s = 10.0;
  double previous[2] = {0.0, 0.0};
  for (int sub : {3, 4, 5}) {
    Eigen::MatrixX3d V;
    MatrixX3i F;
    MakeIcosphere(sub, R, Eigen::Vector3d::Zero(), &V, &F);
    double dt[2];
    for (int bending = 0; bending < 2; ++bending) {
      ModelBuilder b;
      RegionParameters p;
      p.mass_kg = rho_s * 4 * M_PI * R * R;
      p.membrane = bending ? Moduli(0.0, nu, D) : Moduli(Et, nu, 0.0);
      b.AddRegion("sphere", V, F, p);
      Model<double> m = b.Build();
      SimulationOptions o;
      o.guard.estimate_critical_time_step = false;
      Simulator<double> sim(&m, o);
      dt[bending] = sim.EstimateCriticalTimeStep(300);
    }
    const double edge = std::sqrt(4 * M_PI * R * R / F.rows() * 4 / std::sqrt(3.0));
    std::printf("sphere %d nodes, edge %.1f mm: critical dt in-plane %.4g s, bending %.4g s\n", int(V.rows()),
                1e3 * edge, dt[0], dt[1]);
    if (previous[0] > 0) {
      EXPECT_NEAR(previous[0] / dt[0], 2.0, 0.3) << V.rows() << " nodes";
      EXPECT_NEAR(previous[1] / dt[1], 4.0, 0.6) << V.rows() << " nodes";
    }
    previous[0] = dt[0];
    previous[1] = dt[1];
  }
}

TEST(Membrane, BuilderRejectsBadModuliAndBuildsRestData) {
  Eigen::MatrixX3d V;
  MatrixX3i F;
  MakeIcosphere(1, 0.05, Eigen::Vector3d::Zero(), &V, &F);
  {
    ModelBuilder b;
    RegionParameters p;
    p.membrane = Moduli(100.0, 0.45, 1e-3);
    b.AddRegion("s", V, F, p);
    const Model<double> m = b.Build();
    const Membrane<double>& mb = m.regions[0].membrane;
    EXPECT_EQ(mb.rest_area_m2.size(), static_cast<size_t>(F.rows()));
    EXPECT_EQ(mb.hinge.size(), static_cast<size_t>(F.rows() * 3 / 2));  // closed: every edge is a hinge
    for (double a : mb.hinge_rest_angle_rad) EXPECT_GT(a, 0.0);        // convex seen from outside
    // The cast keeps the moduli and rest data.
    const Model<double> c = CastModel<double>(m);
    EXPECT_EQ(c.regions[0].membrane.bending_modulus_N_m, 1e-3);
    EXPECT_EQ(c.regions[0].membrane.hinge_weight, mb.hinge_weight);
  }
  for (const MembraneParameters& bad : {Moduli(-1.0, 0.3, 0.0), Moduli(1.0, 0.6, 0.0), Moduli(1.0, 0.3, -1.0)}) {
    ModelBuilder b;
    RegionParameters p;
    p.membrane = bad;
    b.AddRegion("s", V, F, p);
    try {
      b.Build();
      ADD_FAILURE() << "accepted bad moduli";
    } catch (const ModelError& e) {
      EXPECT_NE(std::string(e.what()).find("region 's': membrane:"), std::string::npos) << e.what();
    }
  }
}

}  // namespace
}  // namespace respira::sim
