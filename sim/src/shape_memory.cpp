#include "respira/sim/shape_memory.h"

namespace respira::sim {

ShapeMemoryCoordinates ComputeShapeMemoryCoordinates(const Eigen::Vector3d& P,
                                                     const Eigen::Matrix3Xd& Q, bool closed) {
  // Same frame as ShapeMemoryTarget, evaluated at rest.
  const int n = static_cast<int>(Q.cols());
  const Eigen::Vector3d c = Q.rowwise().mean();
  Eigen::Vector3d m = Eigen::Vector3d::Zero();
  const int edges = closed ? n : n - 1;
  for (int k = 0; k < edges; ++k) m += (Q.col(k) - c).cross(Q.col((k + 1) % n) - c);
  const Eigen::Vector3d nu = m.normalized();
  const Eigen::Vector3d a1 = Q.col(0) - c;
  const Eigen::Vector3d e1 = (a1 - a1.dot(nu) * nu).normalized();
  const Eigen::Vector3d e2 = nu.cross(e1);
  const Eigen::Vector3d d = P - c;
  return {d.dot(e1), d.dot(e2), d.dot(nu)};
}

}  // namespace respira::sim
