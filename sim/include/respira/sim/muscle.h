#pragma once
// Muscular regions (section 2.3 of the source paper): an elastic region (its
// shape memory, shape_memory.h) plus a contraction defined on its contour.
// "Once the contraction directions on the muscular region contours are
// defined, target positions for muscular elements can be defined. The LAF
// could then be activated by varying the stiffness coefficient during the
// simulation." This header gives the three parts of that sentence:
//
//   1. Activation       a(t) in [0, 1]: piecewise-linear events or a smooth
//                       periodic twitch (contraction, relaxation, rest).
//   2. ContractionFibres the contraction directions as segments (i, j): mesh
//                       edges of the region roughly aligned with a fibre
//                       field, built from a direction field, one constant
//                       direction, or a pair of attachment rims.
//   3. AddContractionForces the LAF on each segment, stiffness k(t) = k a(t).
//
// Contraction LAF (one segment (i, j), rest length L0 > 0, current vector
// d = P_i - P_j, L = |d|, u = d / L, contracted length Lc = (1 - c_max) L0):
//   target_i = P_j + Lc u,        F_i = -k (P_i - target_i) = -k (L - Lc) u
//   target_j = P_i - Lc u,        F_j = -k (P_j - target_j) = +k (L - Lc) u
// i.e. each end is pulled towards the point at distance Lc from the other end
// along the segment. The two LAFs are each other's reaction (F_j = -F_i, both
// along d), so the forces carry no net force and no net torque. They derive
// from the energy E = 1/2 k sum_segments (L - Lc)^2 (J): F = -dE/dP. k is in
// N/m per segment; with a(t) = 0 the force is zero.
//
// A segment of zero current length has no direction; it is skipped.
// Everything is deterministic (fixed-order serial loops) and templated on the
// scalar T (double, ceres::Jet). No file I/O. Errors of the builders throw
// std::invalid_argument with a message naming the argument and the cause
// (this header must not depend on model.h, which will include it).
#include <cmath>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "respira/sim/time_function.h"
#include "respira/sim/types.h"

namespace respira::sim {

// ---------------------------------------------------------------- activation

// A smooth periodic twitch. With s = (t - start_s) mod period_s (a = 0 for
// t < start_s):
//   s in [0, Tc):          a = peak (1 - cos(pi s / Tc)) / 2         rises 0 -> peak
//   s in [Tc, Tc + Tr):    a = peak (1 + cos(pi (s - Tc) / Tr)) / 2  falls peak -> 0
//   s in [Tc + Tr, period): a = 0                                    rest
// (Tc = contraction_s, Tr = relaxation_s). a and da/dt are continuous
// everywhere (C1): the half-cosines have zero slope at both ends. The area
// of the contraction phase is peak Tc / 2 and that of the relaxation phase
// peak Tr / 2, so equal durations give equal areas (the paper's Figure 2).
//
// The five numbers are of the model's scalar T, so a fit can free them; the
// time t stays double. Derivatives with respect to them (ceres::Jet): the
// branch and the cycle number n = floor((t - start_s) / period_s) are chosen
// on the values, and s = t - start_s - n period_s carries the derivative
// (ds/dstart_s = -1, ds/dperiod_s = -n). At every joint of the pieces (s = 0,
// Tc, Tc + Tr, the wrap at period_s, and t = start_s) a and its derivatives
// with respect to s, Tc, Tr and peak agree from both sides (the half-cosines
// are flat and equal there), so the derivative does not depend on the branch
// taken and is continuous in the parameters.
template <typename T>
struct PeriodicActivationT {
  T period_s = T(4.0);
  T contraction_s = T(1.0);
  T relaxation_s = T(1.0);
  T start_s = T(0.0);
  T peak = T(1.0);  // 0..1
};
using PeriodicActivation = PeriodicActivationT<double>;

template <typename T>
class ActivationT {
 public:
  enum class Kind { kEvents, kPeriodic };
  // Always 0 (no events).
  ActivationT() = default;
  // Piecewise-linear events (time_function.h conventions: 0 before the first
  // event, last value held); values must lie in [0, 1].
  static ActivationT Events(PiecewiseLinearT<T> events) {
    ActivationT a;
    a.kind_ = Kind::kEvents;
    a.events_ = std::move(events);
    return a;
  }
  static ActivationT Periodic(const PeriodicActivationT<T>& p) {
    ActivationT a;
    a.kind_ = Kind::kPeriodic;
    a.periodic_ = p;
    return a;
  }
  // Full activation from t = 0 on.
  static ActivationT Constant(T value = T(1)) { return Events(PiecewiseLinearT<T>::Constant(value)); }

  // Events: valid PiecewiseLinear with values in [0, 1]. Periodic: finite
  // start_s; period_s, contraction_s, relaxation_s > 0;
  // contraction_s + relaxation_s <= period_s; peak in [0, 1]. (On the values.)
  bool IsValid(std::string* error) const;
  // a(t) in [0, 1] (dimensionless). t_s in seconds.
  T operator()(double t_s) const;
  // max over all t of a(t): the largest event value (0 with no events: a is 0
  // before the first event), or the periodic peak. For the stiffness the
  // contraction LAF reaches at its peak (Simulator::EstimateCriticalTimeStep).
  T MaxValue() const {
    if (kind_ == Kind::kPeriodic) return periodic_.peak;
    T m = T(0);  // the value before the first event
    for (const TimeEventT<T>& e : events_.events())
      if (ValueOf(e.value) > ValueOf(m)) m = e.value;
    return m;
  }

  Kind kind() const { return kind_; }
  const PiecewiseLinearT<T>& events() const { return events_; }
  const PeriodicActivationT<T>& periodic() const { return periodic_; }
  // For a fit's parameter map: the numbers in place (the kind stays).
  PiecewiseLinearT<T>& events() { return events_; }
  PeriodicActivationT<T>& periodic() { return periodic_; }

  // The same activation in scalar U (zero derivative parts).
  template <typename U>
  ActivationT<U> Cast() const {
    if (kind_ == Kind::kEvents) return ActivationT<U>::Events(events_.template Cast<U>());
    const PeriodicActivationT<T>& p = periodic_;
    return ActivationT<U>::Periodic({U(p.period_s), U(p.contraction_s), U(p.relaxation_s), U(p.start_s), U(p.peak)});
  }

 private:
  Kind kind_ = Kind::kEvents;
  PiecewiseLinearT<T> events_;
  PeriodicActivationT<T> periodic_;
};
using Activation = ActivationT<double>;

template <typename T>
bool ActivationT<T>::IsValid(std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error) *error = m;
    return false;
  };
  if (kind_ == Kind::kEvents) {
    std::string e;
    if (!events_.IsValid(&e)) return fail("activation events: " + e);
    for (size_t i = 0; i < events_.events().size(); ++i) {
      const double v = ValueOf(events_.events()[i].value);
      if (!(v >= 0.0 && v <= 1.0))
        return fail("activation event " + std::to_string(i) + ": value " + std::to_string(v) +
                    " is outside [0, 1]");
    }
    return true;
  }
  const double period = ValueOf(periodic_.period_s), tc = ValueOf(periodic_.contraction_s),
               tr = ValueOf(periodic_.relaxation_s), peak = ValueOf(periodic_.peak);
  if (!std::isfinite(ValueOf(periodic_.start_s))) return fail("periodic activation: start_s is not finite");
  if (!(period > 0.0) || !std::isfinite(period)) return fail("periodic activation: period_s must be > 0");
  if (!(tc > 0.0) || !std::isfinite(tc)) return fail("periodic activation: contraction_s must be > 0");
  if (!(tr > 0.0) || !std::isfinite(tr)) return fail("periodic activation: relaxation_s must be > 0");
  if (tc + tr > period) return fail("periodic activation: contraction_s + relaxation_s exceeds period_s");
  if (!(peak >= 0.0 && peak <= 1.0)) return fail("periodic activation: peak must be in [0, 1]");
  return true;
}

template <typename T>
T ActivationT<T>::operator()(double t_s) const {
  using std::cos;
  constexpr double kPi = 3.14159265358979323846;
  if (kind_ == Kind::kEvents) return events_(t_s);
  const PeriodicActivationT<T>& p = periodic_;
  if (!(t_s >= ValueOf(p.start_s))) return T(0);
  T s;
  if constexpr (std::is_same_v<T, double>) {
    s = std::fmod(t_s - p.start_s, p.period_s);
    if (s < 0.0) s += p.period_s;  // round-off guard
  } else {
    // The value as in the double path; the derivative through s = t - start - n period.
    const double since = t_s - ValueOf(p.start_s), period = ValueOf(p.period_s);
    double sv = std::fmod(since, period);
    if (sv < 0.0) sv += period;
    const double n = std::round((since - sv) / period);
    s = (T(t_s) - p.start_s) - T(n) * p.period_s;
    s.a = sv;  // exactly the double path's value (the same branch, the same a)
  }
  if (ValueOf(s) < ValueOf(p.contraction_s)) return p.peak * 0.5 * (1.0 - cos(kPi * s / p.contraction_s));
  s -= p.contraction_s;
  if (ValueOf(s) < ValueOf(p.relaxation_s)) return p.peak * 0.5 * (1.0 + cos(kPi * s / p.relaxation_s));
  return T(0);
}

// ---------------------------------------------------------------- fibres

// The contraction segments of one muscular region. segments[s] = (i, j) are
// global element indices with i < j, sorted by (i, j); rest_length_m[s] is
// the rest length L0 (m, geometry) and contracted_length_m[s] =
// (1 - max_contraction) L0 the length the activated LAF pulls towards (of
// the model's scalar T, with max_contraction, so a fit can free it).
template <typename T>
struct ContractionFibresT {
  std::vector<std::pair<Index, Index>> segments;
  std::vector<double> rest_length_m;
  std::vector<T> contracted_length_m;
  T max_contraction = T(0.3);  // fraction of the rest length, in [0, 1)

  size_t size() const { return segments.size(); }
  // Sizes agree, indices in [0, num_elements) and distinct, lengths finite
  // and > 0, Lc = (1 - max_contraction) L0 within 1e-12 relative (values).
  bool IsValid(Index num_elements, std::string* error) const;

  // The same fibres in scalar U (zero derivative parts).
  template <typename U>
  ContractionFibresT<U> Cast() const {
    ContractionFibresT<U> out;
    out.segments = segments;
    out.rest_length_m = rest_length_m;
    out.contracted_length_m.reserve(contracted_length_m.size());
    for (const T& c : contracted_length_m) out.contracted_length_m.push_back(U(c));
    out.max_contraction = U(max_contraction);
    return out;
  }
};
using ContractionFibres = ContractionFibresT<double>;

template <typename T>
bool ContractionFibresT<T>::IsValid(Index num_elements, std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error) *error = m;
    return false;
  };
  if (rest_length_m.size() != segments.size() || contracted_length_m.size() != segments.size())
    return fail("contraction fibres: " + std::to_string(segments.size()) + " segments but " +
                std::to_string(rest_length_m.size()) + " rest lengths and " +
                std::to_string(contracted_length_m.size()) + " contracted lengths");
  const double c = ValueOf(max_contraction);
  if (!(c >= 0.0 && c < 1.0)) return fail("contraction fibres: max_contraction must be in [0, 1)");
  for (size_t s = 0; s < segments.size(); ++s) {
    const auto [i, j] = segments[s];
    const std::string where = "contraction fibres: segment " + std::to_string(s) + ": ";
    if (i < 0 || i >= num_elements || j < 0 || j >= num_elements)
      return fail(where + "element index out of range [0, " + std::to_string(num_elements) + ")");
    if (i == j) return fail(where + "both ends are element " + std::to_string(i));
    const double L0 = rest_length_m[s], Lc = ValueOf(contracted_length_m[s]);
    if (!(L0 > 0.0) || !std::isfinite(L0)) return fail(where + "rest length must be positive and finite");
    if (!std::isfinite(Lc) || std::abs(Lc - (1.0 - c) * L0) > 1e-12 * L0)
      return fail(where + "contracted length is not (1 - max_contraction) * rest length");
  }
  return true;
}

struct FibreOptions {
  // An edge is a fibre segment when |cos(edge, fibre direction)| >= this.
  // 0.8: within about 37 degrees, which on a triangulated surface keeps
  // roughly one edge line in three (a triangle fan has edge lines every
  // 60 degrees, so every node has an edge within 30 degrees of any direction).
  double min_abs_cos = 0.8;
  double max_contraction = 0.3;  // physiological: sarcomeres shorten by ~30%
};

// The undirected edges of F (global indices), each once as (min, max), sorted.
std::vector<std::pair<Index, Index>> UniqueEdges(const Triangles& F);

// Fibres from a direction field: direction is 3 by elements.size(), one
// vector per region node in the order of `elements` (need not be unit; a zero
// vector means "no direction here"). Fibre directions are axial (u and -u are
// the same fibre), so an edge (i, j) is tested against the sign-aligned mean
// of its two end directions, normalised: it is kept when
// |cos(P_j - P_i, fibre)| >= options.min_abs_cos. Edges whose two ends have
// no direction are not kept. X: rest positions (3 by #elements, m); every
// corner of F must be in `elements`. Throws std::invalid_argument.
ContractionFibres FibresFromDirectionField(const Matrix3X<double>& X, const std::vector<Index>& elements,
                                           const Triangles& F, const Matrix3X<double>& direction,
                                           const FibreOptions& options = {});
// One constant direction for the whole region (compared with the edges as
// is, not projected on the surface).
ContractionFibres FibresFromDirection(const Matrix3X<double>& X, const Triangles& F,
                                      const Eigen::Vector3d& direction, const FibreOptions& options = {});

// The fibre direction field of a muscle stretched between two attachment
// rims A and B (global element indices, e.g. the tendon ends of a spindle-
// shaped biceps): at region node i, with a(i) and b(i) the elements of rim A
// and rim B nearest to P_i (Euclidean; ties to the lower index),
//   w_i = P_b(i) - P_a(i),   n_i = vertex normal (sum of incident face area vectors)
//   d_i = (w_i - (w_i . n^_i) n^_i) / |...|     tangent-plane projection, unit.
// Why nearest points and the tangent plane: fibres run on the contour, from
// one attachment to the other; using the nearest rim points (not the rim
// centroids) lets fibres fan out on broad attachments, and the projection
// makes them follow the surface (meridians on a spindle) instead of cutting
// the caps, so the caps near the tendons contract too. Where the projection
// is degenerate (|tangent part| < 0.1 |w|: the pole of a spindle, where all
// meridians meet) the node gets a zero vector and its edges are judged by
// their other end. Returns 3 by elements.size(). Throws std::invalid_argument
// for empty rims or indices that are not region elements.
Matrix3X<double> RimDirectionField(const Matrix3X<double>& X, const std::vector<Index>& elements,
                                   const Triangles& F, const std::vector<Index>& rim_a,
                                   const std::vector<Index>& rim_b);
// FibresFromDirectionField(X, elements, F, RimDirectionField(...), options).
ContractionFibres FibresFromRims(const Matrix3X<double>& X, const std::vector<Index>& elements,
                                 const Triangles& F, const std::vector<Index>& rim_a,
                                 const std::vector<Index>& rim_b, const FibreOptions& options = {});

// ---------------------------------------------------------------- forces

// Adds the contraction LAFs (formula at the top) of all segments with
// stiffness k_N_per_m (already multiplied by the activation) to *force
// (3 by #elements, N). x: positions, 3 by #elements (m). Serial, fixed order.
template <typename T, typename S>
void AddContractionForces(const Matrix3X<T>& x, const ContractionFibresT<S>& fibres, const T& k_N_per_m,
                          Matrix3X<T>* force) {
  // With double and k = 0 there is nothing to add. Not for Jets: at k = 0
  // the derivative dF/dk = -(L - Lc) u is not zero.
  if constexpr (std::is_same_v<T, double>) {
    if (k_N_per_m == 0.0) return;
  }
  const size_t ns = fibres.segments.size();
  for (size_t s = 0; s < ns; ++s) {
    const Index i = fibres.segments[s].first, j = fibres.segments[s].second;
    const Vec3<T> d = x.col(i) - x.col(j);
    const T L2 = d.squaredNorm();
    if (!(ValueOf(L2) > 0.0)) continue;  // no direction
    const T L = Sqrt(L2);
    const Vec3<T> f = (-k_N_per_m * (L - T(fibres.contracted_length_m[s])) / L) * d;
    force->col(i) += f;
    force->col(j) -= f;
  }
}

// E = 1/2 k sum_s (L_s - Lc_s)^2 (J), the energy whose negative gradient is
// AddContractionForces.
template <typename T, typename S>
T ContractionEnergy(const Matrix3X<T>& x, const ContractionFibresT<S>& fibres, const T& k_N_per_m) {
  T e = T(0);
  for (size_t s = 0; s < fibres.segments.size(); ++s) {
    const Vec3<T> d = x.col(fibres.segments[s].first) - x.col(fibres.segments[s].second);
    const T stretch = Sqrt(d.squaredNorm()) - T(fibres.contracted_length_m[s]);
    e += stretch * stretch;
  }
  return T(0.5) * k_N_per_m * e;
}

// ---------------------------------------------------------------- the model's entry

// One muscular region's contraction, as Model<T>::muscles will hold it.
// region: the name of the muscular region (its shape memory gives the
// elasticity); k_N_per_m: the peak stiffness per segment, reached at a = 1.
template <typename T>
struct MuscleContraction {
  std::string region;
  ContractionFibresT<T> fibres;
  T k_N_per_m = T(0);
  ActivationT<T> activation;
};

// k(t) = k_N_per_m a(t), N/m.
template <typename T>
T ContractionStiffness(const MuscleContraction<T>& m, double t_s) {
  return m.k_N_per_m * m.activation(t_s);
}

// The largest k(t) over the activation: k_N_per_m max_t a(t), N/m.
template <typename T>
T PeakContractionStiffness(const MuscleContraction<T>& m) {
  return m.k_N_per_m * m.activation.MaxValue();
}

// The forces of one muscle at time t_s: AddContractionForces with k(t).
template <typename T>
void AddMuscleContractionForces(const MuscleContraction<T>& m, const Matrix3X<T>& x, double t_s,
                                Matrix3X<T>* force) {
  AddContractionForces(x, m.fibres, ContractionStiffness(m, t_s), force);
}

// For CastModel: the same muscle in scalar U (every number -- k, the
// activation's, max_contraction and the contracted lengths -- with zero
// derivative part).
template <typename U>
MuscleContraction<U> CastMuscleContraction(const MuscleContraction<double>& m) {
  MuscleContraction<U> out;
  out.region = m.region;
  out.fibres = m.fibres.template Cast<U>();
  out.k_N_per_m = U(m.k_N_per_m);
  out.activation = m.activation.template Cast<U>();
  return out;
}

// ---------------------------------------------------------------- measurements

// The fibre axis: the unit principal direction of the segments, i.e. the
// eigenvector of the largest eigenvalue of sum_s d_s d_s^T / |d_s| (each
// segment weighted by its length), at positions x. Sign: its largest
// component is positive. Zero vector if there is no segment.
Eigen::Vector3d FibreAxis(const Matrix3X<double>& x, const ContractionFibres& fibres);

// Extent (m) of the listed elements projected on `axis` (normalised here):
// max_e (x_e . a) - min_e (x_e . a). The muscle's length along its fibres with
// axis = FibreAxis, its width across them with a perpendicular axis. 0 for no
// element.
template <typename T>
double ExtentAlongAxis(const Matrix3X<T>& x, const std::vector<Index>& elements, const Eigen::Vector3d& axis) {
  if (elements.empty()) return 0.0;
  const Eigen::Vector3d a = axis.normalized();
  double lo = 0.0, hi = 0.0;
  for (size_t k = 0; k < elements.size(); ++k) {
    const Index e = elements[k];
    const double p = ValueOf(x(0, e)) * a.x() + ValueOf(x(1, e)) * a.y() + ValueOf(x(2, e)) * a.z();
    if (k == 0 || p < lo) lo = p;
    if (k == 0 || p > hi) hi = p;
  }
  return hi - lo;
}

}  // namespace respira::sim
