#pragma once
// The simulation run: options, the step loop and its summary.
//
//   sim::Model<double> model = builder.Build();
//   sim::SimulationOptions options;
//   options.time_step_s = 1e-3;  options.duration_s = 2.0;
//   sim::Simulator<double> simulator(&model, options);
//   sim::SimulationSummary summary = simulator.Run([](const auto& s) {
//     auto values = s.SampleMonitors();  // columns: s.MonitorColumns()
//     return true;                       // false stops the run
//   });
//   std::cout << summary.BriefReport() << "\n";
//
// One step from t to t + dt is the paper's algorithm (section 2.4), each part
// in its own file under step/:
//   1. forces.h               sum of the applied forces on every element
//   2. integrate.h            explicit integration without constraints
//   3. project_constraints.h  imposed displacements, incompressibility
//   4. adjust_velocities.h    velocities include the imposed displacements
//
// Stability guard: before the run the critical time step is estimated
// (2 / sqrt(lambda_max(M^-1 K)), by power iteration on the force Jacobian) and
// a warning is issued when time_step_s exceeds it. K is the stiffness of the
// current state, with every muscle contraction LAF at its PEAK stiffness
// k max_t a(t) (Activation::MaxValue), whatever its activation at the current
// time: a muscle at rest at t = 0 still stiffens the model later on. During the run, a
// non-finite value or an element moving more than max_fraction_of_edge of its
// shortest incident edge in one step stops the run (TerminationType::kUnstable)
// with the step, time, region and a suggested time step.
//
// Threads: the per-element loops run on a pool of `threads` threads owned by
// the simulator (internal/thread_pool.h: started once, passive waits); all
// loops are cut in fixed partitions and all reductions use fixed blocks, so
// results are bitwise identical for any count.
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "respira/sim/internal/thread_pool.h"
#include "respira/sim/model.h"
#include "respira/sim/step/workspace.h"

namespace respira::sim {

struct SimulationOptions {
  double time_step_s = 1e-3;
  double duration_s = 1.0;
  IntegratorType integrator = IntegratorType::kSymplecticEuler;
  int threads = 1;
  // Loops over fewer items than this run on one thread (start-up costs more).
  int parallel_min_items = 2048;
  // The observer passed to Run is called at t = 0, every this many steps, and
  // at the end. 0: only at the start and the end.
  int monitor_every_n_steps = 10;
  // Monitor the volume of closed rigid regions too (constant: off by default).
  bool monitor_rigid_volumes = false;
  // Integrate the muscle contraction LAFs implicitly, per node
  // (step/implicit_contraction.h), so that their stiffness does not limit the
  // time step; EstimateCriticalTimeStep then leaves them out. Off: explicit,
  // as every other force. Lumping in [0, 1]: 0 holds each LAF's target over
  // the step (backward Euler: damps the LAF mode), 1 moves it with the
  // node's velocity (no numerical damping; the node's inertia m + h^2 K).
  bool implicit_contraction = false;
  double implicit_contraction_lumping = 0.0;
  struct Constraints {
    int max_sweeps = 100;  // Gauss-Seidel sweeps over coupled constraints
  } constraints;
  struct Guard {
    bool enabled = true;
    double max_fraction_of_edge = 0.5;  // per-step motion limit, of the shortest incident edge
    bool estimate_critical_time_step = true;
  } guard;

  bool IsValid(std::string* error) const;
};

enum class TerminationType {
  kCompleted,          // reached duration_s
  kUnstable,           // non-finite value or excessive motion (see stop)
  kConstraintFailure,  // a constraint could not be satisfied
  kStoppedByObserver,  // the observer returned false
  // Stopped on a request from outside (SIGINT, SIGTERM): the caller's observer
  // returned false for it and the caller sets this (the Simulator cannot tell
  // why its observer said stop). The state is that of a completed step.
  kInterrupted,
};
const char* TerminationTypeToString(TerminationType t);

// Where and why a run stopped early.
struct StopReason {
  int64_t step = -1;      // index of the failed step (0-based); -1: none
  double time_s = 0.0;    // time at the start of the failed step
  std::string region;     // region of the offending element, if any
  Index element = -1;
  std::string what;
  double suggested_time_step_s = 0.0;  // 0: none (a smaller time step would not help)
  // kUnstable only: a layer folded (a layer node jumped; `what` counts the
  // layer's triangles that inverted) rather than the integration going unstable. Layer nodes are
  // placed from what they follow, so no time step is suggested.
  bool geometric_fold = false;
};

struct SimulationSummary {
  TerminationType termination_type = TerminationType::kCompleted;
  std::string message;
  int64_t steps = 0;                    // steps completed
  double simulated_time_s = 0.0;
  double wall_time_s = 0.0;             // stepping alone, without the observer (= step_wall_time_s)
  double total_wall_time_s = 0.0;       // the whole of Run: stepping, observer, estimates
  int nodes = 0;
  double time_step_s = 0.0;
  double critical_time_step_s = 0.0;    // estimate; 0 if not estimated
  std::vector<std::string> warnings;
  StopReason stop;
  std::vector<std::pair<std::string, double>> final_volumes_m3;  // regions (closed) and compartments

  bool IsSolutionUsable() const {
    return termination_type == TerminationType::kCompleted ||
           termination_type == TerminationType::kStoppedByObserver ||
           termination_type == TerminationType::kInterrupted;
  }
  std::string BriefReport() const;
  std::string FullReport() const;
};

template <typename T>
class Simulator {
 public:
  // The model must outlive the simulator. Throws std::invalid_argument if the
  // options are invalid.
  Simulator(Model<T>* model, const SimulationOptions& options);

  // One step (the four parts). Returns false if the step failed; then
  // stop_reason() says why and the model holds the last good state.
  // sampled = false: the caller will not read this step's state; layers that
  // nothing in the step reads are then not placed (their nodes keep their
  // last placement until a sampled step, which places them bitwise as if
  // they had been placed in every step). Run samples exactly the steps after
  // which it calls its observer.
  bool Step(bool sampled = true);
  // Steps until duration_s, calling the observer as described above.
  SimulationSummary Run(const std::function<bool(const Simulator&)>& observer = {});

  double time_s() const { return time_s_; }
  int64_t steps() const { return steps_; }
  const Model<T>& model() const { return *model_; }
  const SimulationOptions& options() const { return options_; }
  const StopReason& stop_reason() const { return stop_; }
  TerminationType failure_type() const { return failure_; }

  // Monitor columns with units, and the values of the current state in the
  // same order: "time_s"; per region "<r>.volume_m3" (closed regions without a
  // compartment of the same name; rigid ones only with
  // options.monitor_rigid_volumes, their volume being constant),
  // "<r>.kinetic_energy_J", "<r>.centroid_{x,y,z}_m"; per compartment
  // "<c>.volume_m3", "<c>.pressure_Pa", "<c>.residual_m3"; per lung (lung.h)
  // "<l>.volume_m3", "<l>.flow_m3_per_s", "<l>.alveolar_pressure_Pa",
  // "<l>.pleural_pressure_Pa" and, with an abdominal compartment,
  // "<l>.transdiaphragmatic_pressure_Pa" (its pressure minus P_pl; the lung
  // region itself then has no volume column of its own); per tracked element
  // "<t>.{x,y,z}_m"; per joint "<j>.angle_rad" (JointAngle).
  const std::vector<std::string>& MonitorColumns() const { return columns_; }
  std::vector<double> SampleMonitors() const;
  // The rotation of joint `joint`'s body b relative to its body a since the
  // simulator was made (the rest pose), rad: for a hinge the signed angle
  // about its axis (right-hand rule, axis_a_body), in [-pi, pi]; for a ball
  // joint the total rotation angle, in [0, pi].
  double JointAngle(int joint) const;

  // Compartment pressures of the last step, Pa (gauge, positive compressed).
  const std::vector<T>& CompartmentPressures() const { return ws_.pressure_Pa; }
  T RegionVolume(int region) const;       // m^3 (closed regions)
  T CompartmentVolume(int compartment) const;
  T KineticEnergy(int region) const;      // J
  // Lung `lung` (Model::lungs) now: its volume, the flow (backward
  // difference over the last step), alveolar and pleural pressures (lung.h).
  LungState<T> LungStateNow(int lung) const;
  // The mobility mu = G^T M^-1 G of lung `lung`'s volume (m^4/kg; lung.h)
  // and the explicit time-step limit of its law, min(2 sqrt(C_L / mu),
  // 2 / (R mu)) in s (0: none); *which names the smaller.
  double LungMobility(int lung) const;
  double LungTimeStepLimit(int lung, std::string* which = nullptr) const;
  // Estimates the explicit critical time step (s) of the current state, with
  // the muscles at their peak activation (header comment), or without them
  // with implicit_contraction. 0 if no stiffness.
  double EstimateCriticalTimeStep(int iterations = 40) const;

 private:
  bool CheckStep();
  void MakeNodeLists();                 // StepWorkspace's per-node pass lists
  void SaveStart(bool sampled);         // the state RestoreStart restores
  void RestoreStart();                  // undo a failed step
  void PlaceStaleLayers();              // lazy layers not placed since the positions changed
  ParallelOptions Parallel() const;     // the options' threads on pool_
  Model<T>* model_;
  SimulationOptions options_;
  std::unique_ptr<internal::ThreadPool> pool_;  // threads > 1 only
  mutable StepWorkspace<T> ws_;
  Matrix3X<T> velocity_scratch_;
  Eigen::Quaterniond JointRelativeRotation(const Joint& j) const;  // R_a^T R_b now
  std::vector<std::string> columns_;
  std::vector<uint8_t> monitor_region_volume_;       // per region: a volume column
  std::vector<Eigen::Quaterniond> joint_rest_relative_;  // per joint, at construction
  double time_s_ = 0.0;
  int64_t steps_ = 0;
  StopReason stop_;
  TerminationType failure_ = TerminationType::kCompleted;
};

extern template class Simulator<double>;

}  // namespace respira::sim

#include "respira/sim/internal/simulator_impl.h"
