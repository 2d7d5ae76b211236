#include "respira/sim/time_function.h"

#include <cmath>

namespace respira::sim {

bool PiecewiseLinear::IsValid(std::string* error) const {
  for (size_t i = 0; i < events_.size(); ++i) {
    if (!std::isfinite(events_[i].time_s) || !std::isfinite(events_[i].value)) {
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

double PiecewiseLinear::operator()(double t) const {
  if (events_.empty() || t < events_.front().time_s) return 0.0;
  if (t >= events_.back().time_s) return events_.back().value;
  // Events are few (a handful per load): a linear scan is fastest.
  for (size_t i = 1; i < events_.size(); ++i) {
    const TimeEvent& a = events_[i - 1];
    const TimeEvent& b = events_[i];
    if (t < b.time_s) {
      const double span = b.time_s - a.time_s;
      return span > 0 ? a.value + (b.value - a.value) * (t - a.time_s) / span : b.value;
    }
  }
  return events_.back().value;
}

}  // namespace respira::sim
