#pragma once
// One forward simulation of a calibration: set the parameters on a copy of
// the model built once, step for the fit's duration, record the monitored
// quantities the data need at the steps they need, and turn them into the
// whitened residuals of every data item. Templated on the scalar (double,
// ceres::Jet). Private to calibration.
#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "parameter_map.h"
#include "respira/sim/contact.h"
#include "respira/sim/simulator.h"

namespace respira::calibration {

// A monitors.csv column as a function of the state (calibration.cpp maps
// names to these, checked against Simulator::MonitorColumns()).
struct Quantity {
  enum class Kind {
    kCompartmentVolume,
    kCompartmentPressure,
    kRegionVolume,
    kCentroid,
    kKineticEnergy,
    kTracked,
    kElement,       // x(axis, index): a vertex of a surface item's region
    kSurfacePoint,  // sum_k weights_k x(axis, corners_k): a placed marker's model point
    kLung,          // lung index: axis 0 volume, 1 flow, 2 alveolar, 3 pleural, 4 transdiaphragmatic pressure
  };
  Kind kind = Kind::kCompartmentVolume;
  int index = 0;
  int axis = 0;
  std::array<sim::Index, 3> corners{};
  Eigen::Vector3d weights = Eigen::Vector3d::Zero();
  std::string column;  // monitors.csv column (monitor and loop items)
};

// A data item in terms of quantities and steps.
struct ResidualPlan {
  DataKind kind = DataKind::kMonitor;
  // monitor: r_i = (sum_k c_k q_k(t_i) - y_i) / sigma, t_i in simulation time
  std::vector<int> quantities;
  std::vector<double> coefficients;
  std::vector<double> sim_time_s, measured;
  double sigma = 1.0;
  std::vector<double> row_sigma;  // monitor: per-row sigma, if given (else sigma)
  bool relative = false;  // changes from the first sample (DataItem::relative)
  // loop: r_i = distance of (x_i / sx, y_i / sy) to the simulated closed
  // polyline (q_x / sx, q_y / sy) over the steps loop_steps
  int qx = 0, qy = 0;
  std::vector<int64_t> loop_steps;
  std::vector<double> x, y;
  double sigma_x = 1.0, sigma_y = 1.0;
  // markers: per measured sample s, quantities[3 marker_of_sample[s] + axis]
  // at sim_time_s[s] against measured[3 s + axis]; r = (sim - measured) / sigma.
  std::vector<int> marker_of_sample;
  // surface: the region's triangles (global indices) and elements, element
  // surface_elements[i] axis a being quantity quantities[3 i + a]; the
  // measured points (3 by #P) at sim_time_s[0]; r = signed distance / sigma.
  sim::Triangles triangles;
  std::vector<sim::Index> surface_elements;
  Eigen::Matrix3Xd points_m;
  sim::Index num_elements_hint = 0;  // columns of the positions the triangles index
  int size() const {
    switch (kind) {
      case DataKind::kMonitor:
        return static_cast<int>(measured.size());
      case DataKind::kLoop:
        return static_cast<int>(x.size());
      case DataKind::kMarkers:
        return static_cast<int>(3 * marker_of_sample.size());
      case DataKind::kSurface:
        break;
    }
    return static_cast<int>(points_m.cols());
  }
};

struct RunPlan {
  sim::SimulationOptions options;  // the fit's fixed time step and duration
  // The parameter that is the fitted time offset (s, added to every data
  // time: alignment.time_offset_s fitted), or -1.
  int time_offset_parameter = -1;
  std::vector<Quantity> quantities;
  std::vector<uint8_t> record;  // per step 0..total: record the quantities there
  std::vector<ResidualPlan> items;
  // Polled every kStopPollSteps steps of every run (a signal must not wait
  // for a whole fit): true ends the run as failed, *why = kInterrupted.
  std::function<bool()> stop_requested;
  int64_t total_steps() const { return static_cast<int64_t>(record.size()) - 1; }
  bool StopRequested() const { return stop_requested && stop_requested(); }
};
inline constexpr int64_t kStopPollSteps = 64;
inline constexpr const char* kInterrupted = "interrupted";

template <typename T>
struct Recording {
  std::vector<int64_t> row_of_step;  // -1: not recorded
  std::vector<std::vector<T>> rows;  // per recorded step, one value per quantity
  const T& at(int64_t step, int q) const { return rows[row_of_step[step]][q]; }
};

template <typename T>
T Evaluate(const Quantity& q, const sim::Simulator<T>& s) {
  const sim::Model<T>& m = s.model();
  switch (q.kind) {
    case Quantity::Kind::kCompartmentVolume:
      return s.CompartmentVolume(q.index);
    case Quantity::Kind::kCompartmentPressure:
      return s.CompartmentPressures()[q.index];
    case Quantity::Kind::kRegionVolume:
      return s.RegionVolume(q.index);
    case Quantity::Kind::kKineticEnergy:
      return s.KineticEnergy(q.index);
    case Quantity::Kind::kCentroid: {
      const auto& e = m.regions[q.index].elements;
      T c = T(0);
      for (sim::Index i : e) c += m.x(q.axis, i);
      return c / T(static_cast<double>(std::max<size_t>(1, e.size())));
    }
    case Quantity::Kind::kElement:
      return m.x(q.axis, q.index);
    case Quantity::Kind::kSurfacePoint:
      return T(q.weights(0)) * m.x(q.axis, q.corners[0]) + T(q.weights(1)) * m.x(q.axis, q.corners[1]) +
             T(q.weights(2)) * m.x(q.axis, q.corners[2]);
    case Quantity::Kind::kLung: {
      const sim::LungState<T> l = s.LungStateNow(q.index);
      switch (q.axis) {
        case 0: return l.volume_m3;
        case 1: return l.flow_m3_per_s;
        case 2: return l.alveolar_pressure_Pa;
        case 3: return l.pleural_pressure_Pa;
        default: return s.CompartmentPressures()[m.lungs[q.index].abdominal_compartment] - l.pleural_pressure_Pa;
      }
    }
    case Quantity::Kind::kTracked:
      break;
  }
  return m.x(q.axis, m.tracked[q.index].element);
}

// Runs `initial` (a copy is stepped) with parameters p. Returns false when a
// step fails (unstable, constraint failure); *why says why.
template <typename T>
bool RunForward(const sim::Model<T>& initial, const ParameterMap& map, const RunPlan& plan,
                const std::vector<T>& p, Recording<T>* out, std::string* why) {
  sim::Model<T> model = initial;
  ApplyParameters(map, p, &model);
  sim::SimulationOptions o = plan.options;
  o.guard.estimate_critical_time_step = false;
  sim::Simulator<T> s(&model, o);
  const int64_t total = plan.total_steps();
  out->row_of_step.assign(total + 1, -1);
  out->rows.clear();
  auto record = [&] {
    std::vector<T> row;
    row.reserve(plan.quantities.size());
    for (const Quantity& q : plan.quantities) row.push_back(Evaluate(q, s));
    out->row_of_step[s.steps()] = static_cast<int64_t>(out->rows.size());
    out->rows.push_back(std::move(row));
  };
  if (plan.record[0]) record();
  while (s.steps() < total) {
    if (s.steps() % kStopPollSteps == 0 && plan.StopRequested()) {
      *why = kInterrupted;
      return false;
    }
    if (!s.Step()) {
      *why = s.stop_reason().what + " at t = " + std::to_string(s.stop_reason().time_s) + " s";
      return false;
    }
    if (plan.record[s.steps()]) record();
  }
  for (const auto& row : out->rows)
    for (const T& v : row)
      if (!sim::IsFiniteValue(v)) {
        *why = "a monitored value is not finite";
        return false;
      }
  return true;
}

// The monitored quantity q at simulation time t (linear in time between the
// recorded steps k and k + 1 around it; the steps k - 1 .. k + 2 must be
// recorded: t / dt of a Jet is t * (1 / dt), which may round to the next
// integer where the double quotient does not). t may carry a derivative (a fitted time offset): dq/dt is then
// the slope between the two steps, the forward one at a step itself (the
// backward one at the last step), so that it is never dropped.
template <typename T, typename Time>
T AtTime(const Recording<T>& r, double dt, const Time& t_s, int q) {
  const Time f = t_s / dt;
  const int64_t last = static_cast<int64_t>(r.row_of_step.size()) - 1;
  if (last == 0) return r.at(0, q);
  const int64_t k = std::clamp<int64_t>(static_cast<int64_t>(std::floor(sim::ValueOf(f))), 0, last - 1);
  const Time w = f - static_cast<double>(k);
  return (Time(1) - w) * r.at(k, q) + w * r.at(k + 1, q);
}

// Distance from point (px, py) to the closed polyline (xs, ys); also the
// closest point.
template <typename T>
T DistanceToClosedCurve(const std::vector<T>& xs, const std::vector<T>& ys, double px, double py, T* cx,
                        T* cy) {
  using std::sqrt;
  const size_t n = xs.size();
  double best = std::numeric_limits<double>::infinity();
  T best_d2 = T(0);
  for (size_t i = 0; i < n; ++i) {
    const size_t j = (i + 1) % n;
    const T ex = xs[j] - xs[i], ey = ys[j] - ys[i];
    const T len2 = ex * ex + ey * ey;
    T s = T(0);
    if (sim::ValueOf(len2) > 0) s = ((T(px) - xs[i]) * ex + (T(py) - ys[i]) * ey) / len2;
    if (sim::ValueOf(s) < 0) s = T(0);
    if (sim::ValueOf(s) > 1) s = T(1);
    const T qx = xs[i] + s * ex, qy = ys[i] + s * ey;
    const T d2 = (T(px) - qx) * (T(px) - qx) + (T(py) - qy) * (T(py) - qy);
    if (sim::ValueOf(d2) < best) {
      best = sim::ValueOf(d2);
      best_d2 = d2;
      *cx = qx;
      *cy = qy;
    }
  }
  // sqrt at 0 has no derivative: a point exactly on the curve contributes 0.
  return best > 0 ? sqrt(best_d2) : T(0);
}

// Signed distance from p to the simulated surface (the region's triangles
// at positions x): the closest point is found on the values (a BVH,
// sim::SurfaceSearch), its barycentric coordinates then held fixed, so that
// the derivative flows through the simulated vertices. By the envelope
// theorem this is the derivative of the distance itself wherever the closest
// point is unique. On a face the distance is along the face normal (smooth
// through 0); on an edge or a vertex it is |p - q| signed by the
// pseudo-normal.
template <typename T>
T SignedDistanceToSurface(const sim::SurfaceSearch& search, const sim::Matrix3X<T>& x,
                          const Eigen::Vector3d& p) {
  const sim::ClosestFeature f = search.Closest(p);
  const auto tri = search.triangles().row(f.triangle);
  sim::Vec3<T> q = sim::Vec3<T>::Zero();
  for (int c = 0; c < 3; ++c) q += T(f.barycentric(c)) * x.col(tri(c));
  const sim::Vec3<T> d = p.cast<T>() - q;
  if (f.kind == sim::FeatureKind::kFace || !(f.distance_m > 0)) {
    const sim::Vec3<T> n = (x.col(tri(1)) - x.col(tri(0))).cross(x.col(tri(2)) - x.col(tri(0)));
    return n.dot(d) / sim::Sqrt(n.squaredNorm());
  }
  const double side = search.PseudoNormal(f).dot(p - f.point) >= 0 ? 1.0 : -1.0;
  return T(side) * sim::Sqrt(d.squaredNorm());
}

// Residuals of item `it` (whitened), appended to *r; the simulated values
// (monitor: one per row; loop: the closest point, 2 per row; markers: one
// per residual; surface: the signed distance, one per point) to *simulated.
// offset_s: the data clock's offset (0 unless fitted).
template <typename T>
void ItemResiduals(const ResidualPlan& it, const Recording<T>& rec, double dt, const T& offset_s,
                   std::vector<T>* r, std::vector<double>* simulated) {
  if (it.kind == DataKind::kMonitor) {
    auto at = [&](size_t i) {
      T y = T(0);
      for (size_t k = 0; k < it.quantities.size(); ++k)
        y += T(it.coefficients[k]) * AtTime(rec, dt, T(it.sim_time_s[i]) + offset_s, it.quantities[k]);
      return y;
    };
    // Relative: a free offset, profiled out: the simulated curve is shifted
    // by the mean of measured - simulated (the least-squares offset, carrying
    // its derivative), so that only the curve's shape counts.
    std::vector<T> y(it.measured.size());
    T shift = T(0);
    for (size_t i = 0; i < y.size(); ++i) {
      y[i] = at(i);
      if (it.relative) shift += (T(it.measured[i]) - y[i]) / T(static_cast<double>(y.size()));
    }
    for (size_t i = 0; i < it.measured.size(); ++i) {
      y[i] += shift;
      r->push_back((y[i] - T(it.measured[i])) / T(it.row_sigma.empty() ? it.sigma : it.row_sigma[i]));
      if (simulated) simulated->push_back(sim::ValueOf(y[i]));
    }
    return;
  }
  if (it.kind == DataKind::kMarkers) {
    for (size_t s = 0; s < it.marker_of_sample.size(); ++s) {
      const T t = T(it.sim_time_s[s]) + offset_s;
      for (int a = 0; a < 3; ++a) {
        const T y = AtTime(rec, dt, t, it.quantities[3 * it.marker_of_sample[s] + a]);
        r->push_back((y - T(it.measured[3 * s + a])) / T(it.sigma));
        if (simulated) simulated->push_back(sim::ValueOf(y));
      }
    }
    return;
  }
  if (it.kind == DataKind::kSurface) {
    const T t = T(it.sim_time_s[0]) + offset_s;
    sim::Matrix3X<T> x = sim::Matrix3X<T>::Zero(3, it.num_elements_hint);
    for (size_t i = 0; i < it.surface_elements.size(); ++i)
      for (int a = 0; a < 3; ++a) x(a, it.surface_elements[i]) = AtTime(rec, dt, t, it.quantities[3 * i + a]);
    sim::SurfaceSearch search;
    search.Build(x, it.triangles);
    for (Eigen::Index i = 0; i < it.points_m.cols(); ++i) {
      const T d = SignedDistanceToSurface(search, x, it.points_m.col(i));
      r->push_back(d / T(it.sigma));
      if (simulated) simulated->push_back(sim::ValueOf(d));
    }
    return;
  }
  std::vector<T> xs, ys;
  for (int64_t s : it.loop_steps) {
    xs.push_back(rec.at(s, it.qx) / T(it.sigma_x));
    ys.push_back(rec.at(s, it.qy) / T(it.sigma_y));
  }
  for (size_t i = 0; i < it.x.size(); ++i) {
    T cx = T(0), cy = T(0);
    r->push_back(DistanceToClosedCurve(xs, ys, it.x[i] / it.sigma_x, it.y[i] / it.sigma_y, &cx, &cy));
    if (simulated) {
      simulated->push_back(sim::ValueOf(cx) * it.sigma_x);
      simulated->push_back(sim::ValueOf(cy) * it.sigma_y);
    }
  }
}

// A whole evaluation in T: every item's residuals, concatenated.
template <typename T>
bool AllResiduals(const sim::Model<T>& initial, const ParameterMap& map, const RunPlan& plan,
                  const std::vector<T>& p, std::vector<T>* r, std::vector<double>* simulated,
                  std::string* why) {
  Recording<T> rec;
  if (!RunForward(initial, map, plan, p, &rec, why)) return false;
  r->clear();
  if (simulated) simulated->clear();
  const T offset = plan.time_offset_parameter >= 0 ? p[plan.time_offset_parameter] : T(0);
  for (const ResidualPlan& it : plan.items)
    ItemResiduals(it, rec, plan.options.time_step_s, offset, r, simulated);
  return true;
}

}  // namespace respira::calibration
