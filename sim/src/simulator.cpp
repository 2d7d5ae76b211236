#include "respira/sim/simulator.h"

#include <cmath>
#include <sstream>

namespace respira::sim {

bool SimulationOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& e) {
    if (error) *error = e;
    return false;
  };
  if (!(time_step_s > 0) || !std::isfinite(time_step_s)) return fail("time_step_s must be positive and finite");
  if (!(duration_s >= 0) || !std::isfinite(duration_s)) return fail("duration_s must be >= 0 and finite");
  if (duration_s / time_step_s > 1e12) return fail("duration_s / time_step_s is absurdly large");
  if (threads < 1 || threads > 1024) return fail("threads must be in 1..1024");
  if (parallel_min_items < 1) return fail("parallel_min_items must be >= 1");
  if (monitor_every_n_steps < 0) return fail("monitor_every_n_steps must be >= 0");
  if (constraints.max_sweeps < 1) return fail("constraints.max_sweeps must be >= 1");
  if (!(guard.max_fraction_of_edge > 0)) return fail("guard.max_fraction_of_edge must be positive");
  if (!(implicit_contraction_lumping >= 0 && implicit_contraction_lumping <= 1))
    return fail("implicit_contraction_lumping must be in [0, 1]");
  return true;
}

const char* TerminationTypeToString(TerminationType t) {
  switch (t) {
    case TerminationType::kCompleted: return "completed";
    case TerminationType::kUnstable: return "unstable";
    case TerminationType::kConstraintFailure: return "constraint_failure";
    case TerminationType::kStoppedByObserver: return "stopped_by_observer";
    case TerminationType::kInterrupted: return "interrupted";
  }
  return "unknown";
}

std::string SimulationSummary::BriefReport() const {
  std::ostringstream s;
  s << "respira simulation: " << TerminationTypeToString(termination_type) << ", " << steps << " steps, "
    << simulated_time_s << " s simulated in " << wall_time_s << " s, " << nodes << " nodes";
  return s.str();
}

std::string SimulationSummary::FullReport() const {
  std::ostringstream s;
  s << BriefReport() << "\n";
  s << "  message: " << message << "\n";
  s << "  time step: " << time_step_s << " s (estimated critical " << critical_time_step_s << " s)\n";
  for (const auto& w : warnings) s << "  warning: " << w << "\n";
  for (const auto& [name, v] : final_volumes_m3) s << "  final volume " << name << ": " << v << " m^3\n";
  if (steps > 0 && nodes > 0)
    s << "  cost: " << 1e9 * wall_time_s / (static_cast<double>(steps) * nodes) << " ns per node-step\n";
  return s.str();
}

template class Simulator<double>;

}  // namespace respira::sim
