#include "respira/sim/rigid.h"

namespace respira::sim {

MassProperties ComputeMassProperties(const Eigen::MatrixX3d& V, const MatrixX3i& F, double density) {
  // Sums over signed tetrahedra (0, a, b, c): volume, first and second
  // moments (covariance integrals, as in Blow & Binstock / Eberly).
  double vol = 0;
  Eigen::Vector3d first = Eigen::Vector3d::Zero();
  Eigen::Matrix3d second = Eigen::Matrix3d::Zero();  // integral of x x^T dV
  const Eigen::Matrix3d canonical = (Eigen::Matrix3d() << 2, 1, 1, 1, 2, 1, 1, 1, 2).finished() / 120.0;
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    Eigen::Matrix3d A;  // columns a, b, c
    A.col(0) = V.row(F(f, 0)).transpose();
    A.col(1) = V.row(F(f, 1)).transpose();
    A.col(2) = V.row(F(f, 2)).transpose();
    const double det = A.determinant();  // 6 x signed tet volume
    vol += det / 6.0;
    first += det / 24.0 * (A.col(0) + A.col(1) + A.col(2));
    second += det * A * canonical * A.transpose();
  }
  MassProperties p;
  p.volume_m3 = vol;
  p.mass_kg = density * vol;
  if (vol != 0) p.centre_of_mass_m = first / vol;
  // Covariance about the centre of mass, then I = tr(C) 1 - C.
  const Eigen::Matrix3d C = density * (second - vol * p.centre_of_mass_m * p.centre_of_mass_m.transpose());
  p.inertia_kg_m2 = C.trace() * Eigen::Matrix3d::Identity() - C;
  return p;
}

const char* RigidMotionToString(RigidMotion m) {
  switch (m) {
    case RigidMotion::kFree: return "free";
    case RigidMotion::kFixed: return "fixed";
    case RigidMotion::kDriven: return "driven";
  }
  return "unknown";
}

bool RigidMotionFromString(const std::string& s, RigidMotion* m) {
  for (RigidMotion c : {RigidMotion::kFree, RigidMotion::kFixed, RigidMotion::kDriven})
    if (s == RigidMotionToString(c)) {
      *m = c;
      return true;
    }
  return false;
}

const char* JointTypeToString(JointType t) { return t == JointType::kBall ? "ball" : "hinge"; }

}  // namespace respira::sim
