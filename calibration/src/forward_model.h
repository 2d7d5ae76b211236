#pragma once
// One forward simulation of a calibration: set the parameters on a copy of
// the model built once, step for the fit's duration, record the monitored
// quantities the data need at the steps they need, and turn them into the
// whitened residuals of every data item. Templated on the scalar (double,
// ceres::Jet). Private to calibration.
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "parameter_map.h"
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
    kTracked
  };
  Kind kind = Kind::kCompartmentVolume;
  int index = 0;
  int axis = 0;
  std::string column;
};

// A data item in terms of quantities and steps.
struct ResidualPlan {
  DataKind kind = DataKind::kMonitor;
  // monitor: r_i = (sum_k c_k q_k(t_i) - y_i) / sigma, t_i in simulation time
  std::vector<int> quantities;
  std::vector<double> coefficients;
  std::vector<double> sim_time_s, measured;
  double sigma = 1.0;
  bool relative = false;  // changes from the first sample (DataItem::relative)
  // loop: r_i = distance of (x_i / sx, y_i / sy) to the simulated closed
  // polyline (q_x / sx, q_y / sy) over the steps loop_steps
  int qx = 0, qy = 0;
  std::vector<int64_t> loop_steps;
  std::vector<double> x, y;
  double sigma_x = 1.0, sigma_y = 1.0;
  int size() const { return static_cast<int>(kind == DataKind::kMonitor ? measured.size() : x.size()); }
};

struct RunPlan {
  sim::SimulationOptions options;  // the fit's fixed time step and duration
  std::vector<Quantity> quantities;
  std::vector<uint8_t> record;  // per step 0..total: record the quantities there
  std::vector<ResidualPlan> items;
  int64_t total_steps() const { return static_cast<int64_t>(record.size()) - 1; }
};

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
// recorded steps around it).
template <typename T>
T AtTime(const Recording<T>& r, double dt, double t_s, int q) {
  const double f = t_s / dt;
  int64_t k = static_cast<int64_t>(std::floor(f));
  const int64_t last = static_cast<int64_t>(r.row_of_step.size()) - 1;
  k = std::clamp<int64_t>(k, 0, last);
  const double w = f - static_cast<double>(k);
  if (k == last || w <= 1e-12) return r.at(k, q);
  return T(1 - w) * r.at(k, q) + T(w) * r.at(k + 1, q);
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

// Residuals of item `it` (whitened), appended to *r; the simulated values
// (monitor: one per row; loop: the closest point, 2 per row) to *simulated.
template <typename T>
void ItemResiduals(const ResidualPlan& it, const Recording<T>& rec, double dt, std::vector<T>* r,
                   std::vector<double>* simulated) {
  if (it.kind == DataKind::kMonitor) {
    auto at = [&](size_t i) {
      T y = T(0);
      for (size_t k = 0; k < it.quantities.size(); ++k)
        y += T(it.coefficients[k]) * AtTime(rec, dt, it.sim_time_s[i], it.quantities[k]);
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
      r->push_back((y[i] - T(it.measured[i])) / T(it.sigma));
      if (simulated) simulated->push_back(sim::ValueOf(y[i]));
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
  for (const ResidualPlan& it : plan.items) ItemResiduals(it, rec, plan.options.time_step_s, r, simulated);
  return true;
}

}  // namespace respira::calibration
