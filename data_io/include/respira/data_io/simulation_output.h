#pragma once
// The files of a simulation run, written while sim::Simulator::Run goes:
//
//   DIR/monitors.csv        one row per monitor sample; header =
//                           Simulator::MonitorColumns() (units in the names),
//                           values printed "%.17g" (round-trip exact)
//   DIR/frames/frame_NNNNNN.vtp   the elements (points) and every region's
//                           triangles, with point data velocity_m_per_s,
//                           displacement_m (from rest) and fixed (0/1), cell
//                           data region_id (the triangle's region) and field
//                           data region_name / region_kind (entry = region_id)
//                           and units ("m"); zlib-compressed
//   DIR/simulation.pvd      the frames with their physical time (s), for ParaView
//   DIR/summary.json        the run's summary (see WriteSummaryJson)
//
//   SimulationOutput out(dir, monitor_every, frame_every);
//   options.monitor_every_n_steps = SimulationOutput::ObserverInterval(monitor_every, frame_every);
//   sim::Simulator<double> s(&model, options);
//   auto summary = s.Run([&](const auto& s) { out.Observe(s); return true; });
//   out.Finish(s, summary, scene_path);
//
// Atomicity: monitors.csv is streamed into "monitors.csv.partial" and renamed
// to its final name by Finish; frames, the .pvd and summary.json are each
// written to a temporary file and renamed. So an interrupted run never leaves
// a half-written file under a final name (the .pvd is rewritten after each of
// the first 100 frames and then every 5 s or so, so ParaView can open a run in
// progress). summary.json is written
// last: its presence means the run's outputs are complete.
//
// The directory should be fresh: a run that replaces an earlier one writes
// into a RunDirectory's staging directory (run_directory.h), so no file of
// the earlier run lingers beside this one's, and no other file is touched.
//
// After an unstable run the simulator holds the last good state: Finish
// records it (a last monitor row and frame, if not already written), so the
// monitors end at the last good step.
//
// Writing does not stall the stepping: Observe samples the monitors and
// copies the positions and velocities (the only data of a frame that change
// during a run), and a writer thread formats, compresses and writes them, in
// order, from a bounded queue (Observe waits only when the writer is that
// many samples behind). A write error is thrown (IoError) by the next
// Observe or by Finish, which waits for the writer.
#include <chrono>
#include <cstdio>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "respira/data_io/vtk_output.h"
#include "respira/sim/simulator.h"

namespace respira::data_io {

// What a run will write, estimated before it starts (simulate prints it and
// refuses runs that would write more than a limit).
struct OutputProjection {
  int64_t monitor_rows = 0;
  int64_t frames = 0;
  double monitor_bytes = 0;  // monitors.csv
  double frame_bytes = 0;    // one frame, uncompressed (an upper bound if compressed)
  double pvd_bytes = 0;
  double total_bytes = 0;    // all of the run's files
};

// "1.23 GB" (decimal units).
std::string FormatBytes(double bytes);

class SimulationOutput {
 public:
  // Creates DIR and DIR/frames. monitor_every_n_steps: a CSV row every this
  // many steps (0: only the first and the last state). frame_every_n_steps:
  // a VTK frame every this many steps (0: first and last only; < 0: no frames).
  // Throws IoError if the directory or files cannot be created.
  SimulationOutput(const std::string& directory, int monitor_every_n_steps, int frame_every_n_steps);
  ~SimulationOutput();  // removes monitors.csv.partial if Finish was not reached
  SimulationOutput(const SimulationOutput&) = delete;
  SimulationOutput& operator=(const SimulationOutput&) = delete;

  // The observer interval the simulator must use so that Observe sees every
  // step at which a row or a frame is due: gcd of the two (ignoring 0 / < 0).
  static int ObserverInterval(int monitor_every_n_steps, int frame_every_n_steps);

  // The outputs of a run of `steps` steps of `model` with these intervals (as
  // for the constructor) and `monitor_columns` monitor columns. Pure.
  static OutputProjection Project(const sim::Model<double>& model, size_t monitor_columns, int64_t steps,
                                  int monitor_every_n_steps, int frame_every_n_steps);

  // Records the simulator's current state: a CSV row if simulator.steps() is
  // a multiple of monitor_every_n_steps (or is 0), a frame likewise. Calling
  // it twice at the same step writes nothing new.
  void Observe(const sim::Simulator<double>& simulator);

  // Records the final state (if not yet recorded), closes and renames
  // monitors.csv, writes the .pvd and summary.json. `scene` is stored in
  // summary.json ("scene").
  void Finish(const sim::Simulator<double>& simulator, const sim::SimulationSummary& summary,
              const std::string& scene);

  // Frame points as float32 (half the positions' size; see VtpWriteOptions).
  void SetFramePointsFloat32(bool on) { frame_float32_points_ = on; }

  const std::string& directory() const { return directory_; }
  std::string monitors_path() const { return directory_ + "/monitors.csv"; }
  std::string pvd_path() const { return directory_ + "/simulation.pvd"; }
  std::string summary_path() const { return directory_ + "/summary.json"; }
  int frames_written() const { return static_cast<int>(frames_.size()); }
  int64_t rows_written() const { return rows_; }

 private:
  void WriteRow(const sim::Simulator<double>& s);
  void WriteFrame(const sim::Simulator<double>& s);
  void WriteFrameFile(const sim::Model<double>& m, const sim::Matrix3X<double>& x, const sim::Matrix3X<double>& v,
                      double time_s, const std::string& file, bool float32_points);  // on the writer
  // The writer thread (simulation_output.cpp): runs jobs in order.
  class Writer;
  void Enqueue(std::function<void()> job);
  void WaitForWriter();  // all queued jobs done; rethrows the first error

  std::string directory_;
  int monitor_every_;
  int frame_every_;
  std::FILE* csv_ = nullptr;
  bool header_written_ = false;
  bool finished_ = false;
  int64_t last_row_step_ = -1;
  int64_t last_frame_step_ = -1;
  int64_t rows_ = 0;
  std::vector<PvdEntry> frames_;
  bool frame_float32_points_ = false;
  std::chrono::steady_clock::time_point last_pvd_write_{};  // the writer's
  std::vector<PvdEntry> frames_written_;                     // the writer's: frames on disk
  std::unique_ptr<Writer> writer_;                           // last: stopped first
};

// The summary.json text (pretty JSON): steps, nodes, threads, integrator,
// step_wall_time_s (stepping alone, no I/O; also as wall_time_s),
// total_wall_time_s (the run's stepping, sampling and writing, until its
// outputs are on disk), simulated_time_s, time_step_s,
// critical_time_step_s, termination_type, message, warnings, stop_reason
// ({step, time_s, region, element, what, suggested_time_step_s} or null),
// final_volumes_m3 {regions: {name: m3} (closed regions), compartments:
// {name: m3}}, final_pressures_Pa {compartment: Pa}, and the outputs
// (file names relative to the summary). Pure: no I/O.
std::string SummaryJson(const sim::Simulator<double>& simulator, const sim::SimulationSummary& summary,
                        const std::string& scene, int64_t monitor_rows, int frames);

}  // namespace respira::data_io
