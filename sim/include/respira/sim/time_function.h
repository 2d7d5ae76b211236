#pragma once
// Time functions for loads, imposed displacements and (later) activations.
//
// PiecewiseLinear is CamiTK/LML's load convention: a list of (time_s, value)
// events sorted by time; the value is 0 before the first event, linear between
// events, and the last value is held after the last event. Values are
// dimensionless factors that scale a load's vector (N) or a displacement (m).
#include <string>
#include <utility>
#include <vector>

namespace respira::sim {

struct TimeEvent {
  double time_s = 0.0;
  double value = 0.0;
};

class PiecewiseLinear {
 public:
  PiecewiseLinear() = default;
  // A constant factor 1 from t = 0 on ("always on").
  static PiecewiseLinear Constant(double value = 1.0) { return PiecewiseLinear({{0.0, value}}); }
  // Events must have finite, non-decreasing times; checked by IsValid.
  explicit PiecewiseLinear(std::vector<TimeEvent> events) : events_(std::move(events)) {}

  bool IsValid(std::string* error) const;
  double operator()(double t_s) const;
  const std::vector<TimeEvent>& events() const { return events_; }

 private:
  std::vector<TimeEvent> events_;
};

}  // namespace respira::sim
