// The weight of a compartment's contents on its wall (hydrostatic.h): the
// wall forces sum to rho g V (the contents' weight, analytic), they push the
// lower wall out harder than the upper one, and with no gravity there are none.
#include <gtest/gtest.h>

#include "respira/sim/builder.h"
#include "respira/sim/geometry.h"
#include "respira/sim/hydrostatic.h"
#include "respira/sim/volume.h"

namespace respira::sim {
namespace {

Model<double> Balloon(double density_kg_per_m3) {
  Eigen::MatrixX3d V;
  MatrixX3i F;
  MakeIcosphere(3, 0.1, Eigen::Vector3d(0.3, -0.2, 0.1), &V, &F);
  ModelBuilder b;
  RegionParameters p;
  p.require_closed = true;
  b.AddRegion("wall", V, F, p);
  b.AddCompartment("contents", {"wall"});
  b.SetCompartmentContentsDensity("contents", density_kg_per_m3);
  b.SetGravity({0, -9.81, 0});
  return b.Build();
}

TEST(Hydrostatic, WallForcesSumToTheContentsWeight) {
  const Model<double> m = Balloon(1000.0);
  const Compartment<double>& c = m.compartments[0];
  Matrix3X<double> f = Matrix3X<double>::Zero(3, m.num_elements());
  AddHydrostaticForces(c, m.gravity_m_per_s2, m.x, &f);
  const double V = c.target_volume_m3;
  const Eigen::Vector3d total = f.rowwise().sum();
  // rho g V: 1000 * 9.81 * (about 4.19e-3 m^3) = about 41 N downwards, to round-off.
  EXPECT_NEAR(total.y(), -1000.0 * 9.81 * V, 1e-9 * 1000.0 * 9.81 * V);
  EXPECT_NEAR(total.x(), 0.0, 1e-9);
  EXPECT_NEAR(total.z(), 0.0, 1e-9);
  // The lowest node is pushed down (outwards) by p = rho g R over its lumped
  // area; the highest is pulled down (inwards) as much, its pressure being
  // rho g R below the mean p0 that the volume constraint supplies.
  Eigen::Index lo, hi;
  m.x.row(1).minCoeff(&lo);
  m.x.row(1).maxCoeff(&hi);
  const Eigen::MatrixX3d Vm = m.x.transpose();
  const MatrixX3i F = m.regions[0].triangles.cast<int>();
  const Eigen::VectorXd area = VertexAreas(Vm, F);
  const double R = 0.1, rho_g = 1000.0 * 9.81;
  // Within 3%: the pressure is taken at the faces' centroids, a little above
  // the bottom node (and below the top one).
  EXPECT_NEAR(f(1, lo), -rho_g * R * area(lo), 0.03 * rho_g * R * area(lo));
  EXPECT_NEAR(f(1, hi), -rho_g * R * area(hi), 0.03 * rho_g * R * area(hi));
}

TEST(Hydrostatic, NoGravityNoForce) {
  Model<double> m = Balloon(1000.0);
  m.gravity_m_per_s2.setZero();
  Matrix3X<double> f = Matrix3X<double>::Zero(3, m.num_elements());
  AddHydrostaticForces(m.compartments[0], m.gravity_m_per_s2, m.x, &f);
  EXPECT_EQ(f.cwiseAbs().maxCoeff(), 0.0);
}

TEST(Hydrostatic, ADensityForNoCompartmentIsRefused) {
  ModelBuilder b;
  b.SetCompartmentContentsDensity("nowhere", 1000.0);
  EXPECT_THROW(b.Build(), ModelError);
}

}  // namespace
}  // namespace respira::sim
