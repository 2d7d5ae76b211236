#pragma once
// Lungs with their own pressure (issue 12 item 3): a closed lung surface
// whose volume V obeys a pressure-volume law, and whose pleural pressure acts
// on what surrounds it.
//
//   lung recoil   P_L = P_alv - P_pl = (V - V0) / C_L        (linear), or
//                 P_L = curve(V)                             (piecewise linear, ascending V,
//                                                             extrapolated along the end segments)
//   airways       P_alv = P_mouth - R Q,  P_mouth = 0,  Q = dV/dt
//   so            P_pl = -R Q - P_L(V)
//
// Units: V, V0 in m^3, C_L in m^3/Pa, R in Pa s/m^3, pressures in Pa (gauge,
// relative to the mouth), Q in m^3/s (positive: inspiration).
//
// Force. The pleural space pulls the structures around the lung towards it
// with the pressure P_pl: on the lung surface F_j = P_pl grad_j V (grad V
// points outwards, so a negative P_pl pulls the wall inwards). A wall whose
// rest shape was taken at a pleural pressure P_b (a trunk meshed at
// end-expiration, P_pl about -5 cmH2O) holds P_b by its own pre-stress, so
// the forces are (P_pl - P_b) grad_j V (balanced_pleural_pressure_Pa; the
// wall's recoil at rest against the lung's is then an equilibrium). This is
// -dE/dx of the lung's elastic energy E = (V - V0)^2 / (2 C_L) plus the
// airway dissipation (power P_pl Q = -R Q^2 - P_L Q): the recoil is
// conservative, the resistance only dissipates. On a closed surface
// sum_j grad_j V = 0, so the pleural forces have no net force.
//
// A lung that is a layer (the trunk's lungs) has no dynamics of its own: its
// nodes are placed from the surfaces it follows (layer.h). Its forces are
// passed back to the followed vertices through the layer's binding weights,
// node j bound to the triangle (c_0, c_1, c_2) with barycentric b_k giving
// b_k F_j to c_k. The weights sum to 1, so the force passed back sums to the
// force on the layer (and still has no net force); the offset along the
// normal is not differentiated (the normal's turning is a second-order
// effect for offsets of millimetres on a lung of centimetres of curvature).
// A lung that is an elastic or muscular region takes the forces on its own
// nodes.
//
// Flow. Q at step n is the backward difference of the lung volume over the
// last completed step, Q_n = (V_n - V_{n-1}) / dt (0 before the first step):
// a function of the positions only, so Jet derivatives through a run are
// exact. The resistance then acts as an explicit damper on the one mode that
// changes V: stable while dt R mu < 2, with mu = sum_e |G_e|^2 / m_e the
// volume's mobility (G_e the pleural gradient passed to element e; a free
// rigid body counts with its mass and inertia), and the recoil a spring of
// stiffness G G^T / C_L (critical step 2 sqrt(C_L / mu)). Simulator checks
// both before a run (LungTimeStepLimit).
#include <algorithm>
#include <string>
#include <vector>

#include "respira/sim/layer.h"
#include "respira/sim/types.h"

namespace respira::sim {

template <typename T>
struct LungMechanics {
  std::string name;               // the lung region's name; monitors "<name>.volume_m3", ...
  int region = -1;                // the lung region (closed)
  int layer = -1;                 // its index in Model::layers, or -1 (forces on its own nodes)
  std::vector<Index> nodes;       // the lung region's elements
  Eigen::Matrix<int32_t, Eigen::Dynamic, 3, Eigen::RowMajor> faces;  // corners as indices into nodes, outward
  T compliance_m3_per_Pa = T(0);  // C_L (unused with a curve)
  T resistance_Pa_s_per_m3 = T(0);
  T relaxation_volume_m3 = T(0);  // V0: volume at zero transpulmonary pressure (unused with a curve)
  // Optional nonlinear recoil: P_L(V) through these points (V ascending,
  // at least 2). Empty: the linear law.
  std::vector<double> curve_volume_m3, curve_pressure_Pa;
  int abdominal_compartment = -1;  // for the transdiaphragmatic pressure; -1: none
  // The pleural pressure the surrounding structures are pre-stressed
  // against in their rest shape (their rest shape is their shape under it):
  // the forces are (P_pl - this) grad V. 0: none.
  double balanced_pleural_pressure_Pa = 0.0;
};

// The state of a lung at one instant.
template <typename T>
struct LungState {
  T volume_m3 = T(0);
  T flow_m3_per_s = T(0);
  T pleural_pressure_Pa = T(0);
  T alveolar_pressure_Pa = T(0);
};

// P_L(V) = P_alv - P_pl, Pa.
template <typename T>
T LungRecoilPressurePa(const LungMechanics<T>& lung, const T& volume_m3) {
  const std::vector<double>& cv = lung.curve_volume_m3;
  if (cv.empty()) return (volume_m3 - lung.relaxation_volume_m3) / lung.compliance_m3_per_Pa;
  const std::vector<double>& cp = lung.curve_pressure_Pa;
  // The segment holding V (the first or last beyond the ends); chosen on the
  // value, so the derivative is the segment's slope.
  const double v = ValueOf(volume_m3);
  size_t k = static_cast<size_t>(std::upper_bound(cv.begin(), cv.end(), v) - cv.begin());
  k = std::min(std::max<size_t>(k, 1), cv.size() - 1);
  const double slope = (cp[k] - cp[k - 1]) / (cv[k] - cv[k - 1]);
  return T(cp[k - 1]) + T(slope) * (volume_m3 - T(cv[k - 1]));
}

// The lung's state from its volume and flow: P_alv = -R Q, P_pl = P_alv - P_L(V).
template <typename T>
LungState<T> LungStateFrom(const LungMechanics<T>& lung, const T& volume_m3, const T& flow_m3_per_s) {
  LungState<T> s;
  s.volume_m3 = volume_m3;
  s.flow_m3_per_s = flow_m3_per_s;
  s.alveolar_pressure_Pa = -lung.resistance_Pa_s_per_m3 * flow_m3_per_s;
  s.pleural_pressure_Pa = s.alveolar_pressure_Pa - LungRecoilPressurePa(lung, volume_m3);
  return s;
}

// Q_n = (V_n - V_{n-1}) / dt; 0 without a previous volume (dt <= 0).
template <typename T>
T LungFlowM3PerS(const T& volume_m3, const T& previous_volume_m3, double dt_s) {
  return dt_s > 0 ? (volume_m3 - previous_volume_m3) / T(dt_s) : T(0);
}

// The enclosed volume (m^3) of the lung surface at x, and grad_j V for each
// lung node j into *gradient (3 by #nodes). Serial, fixed order.
template <typename T>
T LungVolumeAndGradient(const Matrix3X<T>& x, const LungMechanics<T>& lung, Matrix3X<T>* gradient) {
  const int n = static_cast<int>(lung.nodes.size());
  if (gradient->cols() != n) gradient->resize(3, n);
  gradient->setZero();
  T six_v = T(0);
  const T sixth = T(1) / T(6);
  for (Eigen::Index f = 0; f < lung.faces.rows(); ++f) {
    const int ia = lung.faces(f, 0), ib = lung.faces(f, 1), ic = lung.faces(f, 2);
    const Vec3<T> a = x.col(lung.nodes[ia]), b = x.col(lung.nodes[ib]), c = x.col(lung.nodes[ic]);
    const Vec3<T> bc = b.cross(c);
    six_v += a.dot(bc);
    gradient->col(ia) += sixth * bc;
    gradient->col(ib) += sixth * c.cross(a);
    gradient->col(ic) += sixth * a.cross(b);
  }
  return six_v * sixth;
}

// Adds the pleural forces P_pl grad_j V (gradient from LungVolumeAndGradient)
// to *force: on the followed vertices through the binding weights when
// `binding` is given (the lung is a layer), else on the lung's own nodes.
template <typename T>
void AddPleuralForces(const LungMechanics<T>& lung, const LayerBinding* binding, const Matrix3X<T>& gradient,
                      const T& pleural_pressure_Pa, Matrix3X<T>* force) {
  const int n = static_cast<int>(lung.nodes.size());
  for (int j = 0; j < n; ++j) {
    const Vec3<T> f = pleural_pressure_Pa * gradient.col(j);
    if (!binding) {
      force->col(lung.nodes[j]) += f;
      continue;
    }
    const std::array<Index, 3>& c = binding->corners[j];
    const Eigen::Vector3d& w = binding->barycentric[j];
    for (int k = 0; k < 3; ++k) force->col(c[k]) += T(w(k)) * f;
  }
}

}  // namespace respira::sim
