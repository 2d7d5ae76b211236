#include "respira/data_io/simulation_output.h"

#include <cerrno>
#include <chrono>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <exception>
#include <filesystem>
#include <mutex>
#include <numeric>
#include <thread>

#include <nlohmann/json.hpp>

#include "respira/data_io/atomic_file.h"
#include "respira/data_io/error.h"

namespace respira::data_io {

namespace {

std::string FrameName(int index) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "frame_%06d.vtp", index);
  return buf;
}

// JSON has no NaN / inf: write null for them.
nlohmann::json Number(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

}  // namespace

// One thread that runs the queued jobs in order. The queue is bounded: Push
// waits while it is full. The first error a job throws is kept (the jobs
// after it are dropped) and rethrown by Push and Wait.
class SimulationOutput::Writer {
 public:
  explicit Writer(size_t capacity) : capacity_(capacity), thread_([this] { Loop(); }) {}
  ~Writer() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
    }
    work_.notify_all();
    thread_.join();
  }
  void Push(std::function<void()> job) {
    std::unique_lock<std::mutex> lock(mutex_);
    changed_.wait(lock, [&] { return queue_.size() < capacity_ || error_; });
    if (error_) std::rethrow_exception(error_);
    queue_.push_back(std::move(job));
    work_.notify_one();
  }
  void Wait() {
    std::unique_lock<std::mutex> lock(mutex_);
    changed_.wait(lock, [&] { return (queue_.empty() && !busy_) || error_; });
    if (error_) std::rethrow_exception(error_);
  }

 private:
  void Loop() {
    std::unique_lock<std::mutex> lock(mutex_);
    for (;;) {
      work_.wait(lock, [&] { return stop_ || !queue_.empty(); });
      if (stop_) return;  // a run that ends without Finish: what is left is dropped
      std::function<void()> job = std::move(queue_.front());
      queue_.pop_front();
      busy_ = true;
      lock.unlock();
      std::exception_ptr e;
      try {
        job();
      } catch (...) {
        e = std::current_exception();
      }
      lock.lock();
      busy_ = false;
      if (e && !error_) error_ = e;
      if (error_) queue_.clear();
      changed_.notify_all();
    }
  }
  std::mutex mutex_;
  std::condition_variable work_, changed_;
  std::deque<std::function<void()>> queue_;
  bool busy_ = false, stop_ = false;
  std::exception_ptr error_;
  const size_t capacity_;
  std::thread thread_;  // last: starts when the rest is ready
};

void SimulationOutput::Enqueue(std::function<void()> job) { writer_->Push(std::move(job)); }
void SimulationOutput::WaitForWriter() { writer_->Wait(); }

SimulationOutput::SimulationOutput(const std::string& directory, int monitor_every_n_steps, int frame_every_n_steps)
    : directory_(directory.empty() ? std::string(".") : directory),
      monitor_every_(monitor_every_n_steps),
      frame_every_(frame_every_n_steps) {
  MakeDirectories(directory_);
  if (frame_every_ >= 0) MakeDirectories(directory_ + "/frames");
  const std::string partial = monitors_path() + ".partial";
  csv_ = std::fopen(partial.c_str(), "wb");
  if (!csv_) throw IoError(partial, "", std::string("cannot open for writing: ") + std::strerror(errno));
  // 8 samples ahead at most: a trunk frame's copy is about 0.7 MB.
  writer_ = std::make_unique<Writer>(8);
}

SimulationOutput::~SimulationOutput() {
  writer_.reset();  // no job runs past here
  if (csv_) {
    std::fclose(csv_);
    if (!finished_) std::remove((monitors_path() + ".partial").c_str());
  }
}

int SimulationOutput::ObserverInterval(int monitor_every_n_steps, int frame_every_n_steps) {
  const int m = std::max(monitor_every_n_steps, 0), f = std::max(frame_every_n_steps, 0);
  if (m == 0) return f;
  if (f == 0) return m;
  return std::gcd(m, f);
}

void SimulationOutput::Observe(const sim::Simulator<double>& s) {
  const int64_t step = s.steps();
  if (step == 0 || (monitor_every_ > 0 && step % monitor_every_ == 0)) WriteRow(s);
  if (frame_every_ >= 0 && (step == 0 || (frame_every_ > 0 && step % frame_every_ == 0))) WriteFrame(s);
}

void SimulationOutput::WriteRow(const sim::Simulator<double>& s) {
  if (s.steps() == last_row_step_) return;
  std::string header;
  if (!header_written_) {
    const auto& cols = s.MonitorColumns();
    for (size_t i = 0; i < cols.size(); ++i) header += (i ? "," : "") + cols[i];
    header += '\n';
    header_written_ = true;
  }
  Enqueue([this, header = std::move(header), values = s.SampleMonitors()] {
    if (!header.empty()) std::fputs(header.c_str(), csv_);
    for (size_t i = 0; i < values.size(); ++i) std::fprintf(csv_, "%s%.17g", i ? "," : "", values[i]);
    if (std::fputc('\n', csv_) == EOF) throw IoError(monitors_path() + ".partial", "", "write failed (disk full?)");
    // Flushed per row: a crash loses at most the row being written.
    std::fflush(csv_);
  });
  last_row_step_ = s.steps();
  ++rows_;
}

void SimulationOutput::WriteFrame(const sim::Simulator<double>& s) {
  if (s.steps() == last_frame_step_) return;
  const int index = static_cast<int>(frames_.size());
  const std::string file = "frames/" + FrameName(index);
  frames_.push_back({s.time_s(), file});
  last_frame_step_ = s.steps();
  // The writer reads the model's topology, rest positions and fixed flags,
  // which no step changes, and this step's copy of x and v.
  Enqueue([this, &m = s.model(), x = s.model().x, v = s.model().v, time_s = s.time_s(), file,
           float32 = frame_float32_points_] { WriteFrameFile(m, x, v, time_s, file, float32); });
}

void SimulationOutput::WriteFrameFile(const sim::Model<double>& m, const sim::Matrix3X<double>& x,
                                      const sim::Matrix3X<double>& v, double time_s, const std::string& file,
                                      bool float32_points) {
  const Eigen::Index n = m.num_elements();
  Eigen::Index triangles = 0;
  for (const auto& r : m.regions) triangles += r.triangles.rows();
  // Every region's triangles, with region_id per triangle, named by
  // region_name / region_kind, so that a ParaView user can threshold one
  // region (ribs, lungs) in or out.
  PolyDataFrame frame;
  frame.V_m = x.transpose();
  frame.F.resize(triangles, 3);
  CellArray region_id{"region_id", Eigen::VectorXi(triangles)};
  FieldStrings names{"region_name", {}}, kinds{"region_kind", {}};
  Eigen::Index row = 0;
  for (size_t r = 0; r < m.regions.size(); ++r) {
    const Eigen::Index nt = m.regions[r].triangles.rows();
    frame.F.middleRows(row, nt) = m.regions[r].triangles.cast<int>();
    region_id.values.segment(row, nt).setConstant(static_cast<int>(r));
    row += nt;
    names.values.push_back(m.regions[r].name);
    kinds.values.push_back(sim::RegionKindToString(m.regions[r].kind));
  }
  frame.cell_data = {region_id};
  frame.field_strings = {names, kinds};
  frame.point_data.push_back({"velocity_m_per_s", v.transpose()});
  frame.point_data.push_back({"displacement_m", (x - m.x_rest).transpose()});
  Eigen::MatrixXd fixed(n, 1);
  for (Eigen::Index i = 0; i < n; ++i) fixed(i, 0) = m.fixed[static_cast<size_t>(i)] ? 1.0 : 0.0;
  frame.point_data.push_back({"fixed", fixed});
  VtpWriteOptions options;
  options.float32_points = float32_points;
  options.time_s = time_s;
  WritePolyDataFrame(directory_ + "/" + file, frame, options);
  frames_written_.push_back({time_s, file});
  // The .pvd is rewritten so that a run in progress can be opened; for long
  // runs with many frames, at most every few seconds (the rewrite is linear
  // in the frame count). Finish writes the complete one.
  const auto now = std::chrono::steady_clock::now();
  if (frames_written_.size() <= 100 || now - last_pvd_write_ > std::chrono::seconds(5)) {
    WritePvd(pvd_path(), frames_written_);
    last_pvd_write_ = now;
  }
}

void SimulationOutput::Finish(const sim::Simulator<double>& s, const sim::SimulationSummary& summary,
                              const std::string& scene) {
  if (finished_) return;
  const auto start = std::chrono::steady_clock::now();
  // The final (or last good) state.
  WriteRow(s);
  if (frame_every_ >= 0) WriteFrame(s);
  WaitForWriter();
  if (frame_every_ >= 0) WritePvd(pvd_path(), frames_);
  const std::string partial = monitors_path() + ".partial";
  const bool ok = std::fflush(csv_) == 0 && !std::ferror(csv_);
  std::fclose(csv_);
  csv_ = nullptr;
  if (!ok) {
    std::remove(partial.c_str());
    throw IoError(partial, "", "write failed (disk full?)");
  }
  if (std::rename(partial.c_str(), monitors_path().c_str()) != 0)
    throw IoError(monitors_path(), "", std::string("cannot rename into place: ") + std::strerror(errno));
  finished_ = true;
  sim::SimulationSummary complete = summary;  // the run's time until its outputs are on disk
  complete.total_wall_time_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  WriteFileAtomically(summary_path(), SummaryJson(s, complete, scene, rows_, frames_written()) + "\n");
}

OutputProjection SimulationOutput::Project(const sim::Model<double>& model, size_t monitor_columns, int64_t steps,
                                           int monitor_every_n_steps, int frame_every_n_steps) {
  // Samples at step 0, every `every` steps, and at the last step.
  auto samples = [&](int every) -> int64_t {
    if (steps <= 0) return 1;
    if (every <= 0) return 2;
    return steps / every + 1 + (steps % every != 0 ? 1 : 0);
  };
  OutputProjection p;
  p.monitor_rows = samples(monitor_every_n_steps);
  // "%.17g" and a separator: at most 24 characters a value (sign, 17 digits, '.', "e-308").
  p.monitor_bytes = 24.0 * static_cast<double>(monitor_columns) * static_cast<double>(p.monitor_rows + 1);
  if (frame_every_n_steps >= 0) {
    p.frames = samples(frame_every_n_steps);
    Eigen::Index triangles = 0;
    for (const auto& r : model.regions) triangles += r.triangles.rows();
    // Raw float64 points and the three point arrays (3 + 3 + 3 + 1 values),
    // int64 connectivity and offsets, and the XML around them. An upper bound
    // when the writer compresses.
    p.frame_bytes = 80.0 * static_cast<double>(model.num_elements()) + 32.0 * static_cast<double>(triangles) + 4096;
    p.pvd_bytes = 100.0 * static_cast<double>(p.frames) + 200;
  }
  p.total_bytes = p.monitor_bytes + static_cast<double>(p.frames) * p.frame_bytes + p.pvd_bytes + 8192;
  return p;
}

std::string FormatBytes(double bytes) {
  const char* units[] = {"B", "kB", "MB", "GB", "TB", "PB", "EB"};
  int u = 0;
  while (bytes >= 1000 && u < 6) {
    bytes /= 1000;
    ++u;
  }
  char buf[32];
  std::snprintf(buf, sizeof buf, u == 0 ? "%.0f %s" : "%.3g %s", bytes, units[u]);
  return buf;
}

std::string SummaryJson(const sim::Simulator<double>& s, const sim::SimulationSummary& summary,
                        const std::string& scene, int64_t monitor_rows, int frames) {
  using nlohmann::json;
  const sim::Model<double>& m = s.model();
  json j;
  j["format"] = "respira-simulation-summary";
  j["version"] = 1;
  j["scene"] = scene;
  j["termination_type"] = sim::TerminationTypeToString(summary.termination_type);
  j["message"] = summary.message;
  j["solution_usable"] = summary.IsSolutionUsable();
  j["steps"] = summary.steps;
  j["nodes"] = summary.nodes;
  j["threads"] = s.options().threads;
  j["integrator"] = sim::IntegratorTypeToString(s.options().integrator);
  j["time_step_s"] = Number(summary.time_step_s);
  j["duration_s"] = Number(s.options().duration_s);
  j["simulated_time_s"] = Number(summary.simulated_time_s);
  j["wall_time_s"] = Number(summary.wall_time_s);
  j["step_wall_time_s"] = Number(summary.wall_time_s);
  j["total_wall_time_s"] = Number(summary.total_wall_time_s);
  j["critical_time_step_s"] = Number(summary.critical_time_step_s);
  j["warnings"] = summary.warnings;
  if (summary.termination_type == sim::TerminationType::kCompleted ||
      summary.termination_type == sim::TerminationType::kStoppedByObserver) {
    j["stop_reason"] = nullptr;
  } else {
    const sim::StopReason& r = summary.stop;
    j["stop_reason"] = {{"step", r.step},
                        {"time_s", Number(r.time_s)},
                        {"region", r.region.empty() ? json(nullptr) : json(r.region)},
                        {"element", r.element >= 0 ? json(r.element) : json(nullptr)},
                        {"what", r.what},
                        {"geometric_fold", r.geometric_fold},
                        {"suggested_time_step_s",
                         r.suggested_time_step_s > 0 ? Number(r.suggested_time_step_s) : json(nullptr)}};
  }
  json regions = json::object(), compartments = json::object(), pressures = json::object();
  for (size_t r = 0; r < m.regions.size(); ++r)
    if (m.regions[r].closed) regions[m.regions[r].name] = Number(s.RegionVolume(static_cast<int>(r)));
  for (size_t c = 0; c < m.compartments.size(); ++c) {
    compartments[m.compartments[c].name] = Number(s.CompartmentVolume(static_cast<int>(c)));
    pressures[m.compartments[c].name] = Number(s.CompartmentPressures()[c]);
  }
  j["final_volumes_m3"] = {{"regions", regions}, {"compartments", compartments}};
  j["final_pressures_Pa"] = pressures;
  json targets = json::object();
  for (const auto& c : m.compartments) targets[c.name] = Number(c.target_volume_m3);
  j["target_volumes_m3"] = targets;
  j["outputs"] = {{"monitors_csv", "monitors.csv"},
                  {"monitor_rows", monitor_rows},
                  {"pvd", frames > 0 ? json("simulation.pvd") : json(nullptr)},
                  {"frames", frames}};
  return j.dump(2);
}

}  // namespace respira::data_io
