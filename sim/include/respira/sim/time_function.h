#pragma once
// Time functions for loads, imposed displacements and activations.
//
// PiecewiseLinear is CamiTK/LML's load convention: a list of (time_s, value)
// events sorted by time; the value is 0 before the first event, linear between
// events, and the last value is held after the last event. Values are
// dimensionless factors that scale a load's vector (N) or a displacement (m).
//
// The values are of the model's scalar T (double, or ceres::Jet when a fit
// frees them); the event times and the evaluation time stay double, so the
// interpolation weights are plain numbers and f(t) is linear in the values.
#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "respira/sim/types.h"

namespace respira::sim {

template <typename T>
struct TimeEventT {
  double time_s = 0.0;
  T value = T(0);
};
using TimeEvent = TimeEventT<double>;

template <typename T>
class PiecewiseLinearT {
 public:
  PiecewiseLinearT() = default;
  // A constant factor from t = 0 on ("always on").
  static PiecewiseLinearT Constant(T value = T(1)) { return PiecewiseLinearT({{0.0, value}}); }
  // Events must have finite, non-decreasing times; checked by IsValid.
  explicit PiecewiseLinearT(std::vector<TimeEventT<T>> events) : events_(std::move(events)) {}

  bool IsValid(std::string* error) const {
    for (size_t i = 0; i < events_.size(); ++i) {
      if (!std::isfinite(events_[i].time_s) || !IsFiniteValue(events_[i].value)) {
        if (error) *error = "event " + std::to_string(i) + " is not finite";
        return false;
      }
      if (i > 0 && events_[i].time_s < events_[i - 1].time_s) {
        if (error) *error = "event " + std::to_string(i) + " is earlier than the event before it";
        return false;
      }
    }
    return true;
  }
  T operator()(double t) const {
    if (events_.empty() || t < events_.front().time_s) return T(0);
    if (t >= events_.back().time_s) return events_.back().value;
    // Events are few (a handful per load): a linear scan is fastest.
    for (size_t i = 1; i < events_.size(); ++i) {
      const TimeEventT<T>& a = events_[i - 1];
      const TimeEventT<T>& b = events_[i];
      if (t < b.time_s) {
        const double span = b.time_s - a.time_s;
        return span > 0 ? T(a.value + (b.value - a.value) * (t - a.time_s) / span) : b.value;
      }
    }
    return events_.back().value;
  }
  const std::vector<TimeEventT<T>>& events() const { return events_; }
  // For a fit's parameter map and CastModel: the value of event i.
  T& value(size_t i) { return events_[i].value; }

  // The same function in scalar U (values with zero derivative parts).
  template <typename U>
  PiecewiseLinearT<U> Cast() const {
    std::vector<TimeEventT<U>> e;
    e.reserve(events_.size());
    for (const TimeEventT<T>& x : events_) e.push_back({x.time_s, U(x.value)});
    return PiecewiseLinearT<U>(std::move(e));
  }

 private:
  std::vector<TimeEventT<T>> events_;
};
using PiecewiseLinear = PiecewiseLinearT<double>;

}  // namespace respira::sim
