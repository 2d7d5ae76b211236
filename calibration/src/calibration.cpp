#include "respira/calibration/calibration.h"

#include <ceres/ceres.h>

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <set>
#include <sstream>

#include "forward_model.h"
#include "jet_runner.h"
#include "parameter_map.h"
#include "respira/data_io/error.h"
#include "respira/data_io/scene.h"
#include "respira/data_io/simulation_output.h"
#include "respira/registration/placement.h"
#include "respira/data_io/json_node.h"
#include "scene_pointer.h"

namespace respira::calibration {

namespace fs = std::filesystem;
using data_io::IoError;
using Json = nlohmann::json;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string Fmt(double v) {
  char b[64];
  std::snprintf(b, sizeof b, "%.6g", v);
  return b;
}

std::string ReadText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError(path, "", "cannot open the scene file");
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

double Seconds(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

// ---------------------------------------------------------------- Impl

struct Calibration::Impl {
  CalibrationConfig config;
  Json scene_json;
  std::string scene_dir;
  std::vector<std::vector<std::string>> targets;  // concrete pointers per parameter
  std::vector<std::vector<double>> originals;     // the scene's numbers there
  ParameterMap map;
  sim::Model<double> initial;  // built once, at the start values
  RunPlan plan;
  std::vector<int> item_offset;  // first residual of each item
  int residuals = 0;
  double critical_time_step_s = 0.0;
  double period_s = 0.0;       // of the breathing cycle (0: none)
  double data_origin_s = 0.0;  // simulation time of the data's t = 0
  std::unique_ptr<JetRunner> jet;

  // counters
  int double_runs = 0, jet_runs = 0;
  double double_wall = 0.0, jet_wall = 0.0;

  // the cache: one evaluation (all items) per parameter vector
  struct Eval {
    std::vector<double> u;
    bool has_jacobian = false;
    bool ok = false;
    std::string why;
    Eigen::VectorXd r;
    Eigen::MatrixXd J;  // d r / d u
  } cache;
  // The last evaluations with a Jacobian, kept when `cache` moves on: the
  // trust region's last candidate (evaluated with its gradient by Ceres's
  // projected line search) is often rejected, or ends the solve on a
  // tolerance, and the Jacobian at the solution (covariance) is then one of
  // these, not a new Jet or finite-difference run.
  std::array<Eval, 3> jacobian_cache;
  void ClearCache() {
    cache = Eval{};
    jacobian_cache.fill(Eval{});
  }
  Derivatives derivatives = Derivatives::kExact;

  int n() const { return static_cast<int>(config.parameters.size()); }

  Json SceneAt(const std::vector<double>& p) const {
    Json j = scene_json;
    for (size_t k = 0; k < targets.size(); ++k)  // (a fitted time offset has no targets)
      for (size_t t = 0; t < targets[k].size(); ++t) {
        const Json::json_pointer ptr(targets[k][t]);
        j[ptr] = config.parameters[k].mode == ParameterMode::kValue ? p[k] : originals[k][t] * p[k];
      }
    return j;
  }

  data_io::Scene Build(const std::vector<double>& p, int parameter) const {
    try {
      return data_io::ParseScene(SceneAt(p).dump(), config.scene_path, scene_dir);
    } catch (const IoError& e) {
      const ParameterSpec& s = config.parameters[parameter];
      throw IoError(
          config.source, s.pointer_field,
          "parameter '" + s.name + "' = " + Fmt(p[parameter]) + " makes the scene invalid: " + e.what());
    }
  }

  std::vector<double> Starts() const {
    std::vector<double> p;
    for (const auto& s : config.parameters) p.push_back(s.start);
    return p;
  }
  std::vector<double> ToP(const double* u) const {
    std::vector<double> p(n());
    for (int j = 0; j < n(); ++j) p[j] = FromInternal(config.parameters[j], u[j]);
    return p;
  }

  void ResolveParameters();
  void ProbeParameters(const data_io::Scene& base);
  void PlanData();
  void ChooseTimeStep();

  bool RunDouble(const std::vector<double>& p, Eigen::VectorXd* r, std::vector<double>* simulated,
                 Recording<double>* rec, std::string* why) {
    const auto t0 = std::chrono::steady_clock::now();
    Recording<double> local;
    Recording<double>* out = rec ? rec : &local;
    const bool ok = RunForward(initial, map, plan, p, out, why);
    ++double_runs;
    double_wall += Seconds(t0);
    if (!ok) return false;
    std::vector<double> rr;
    if (simulated) simulated->clear();
    const double offset = plan.time_offset_parameter >= 0 ? p[plan.time_offset_parameter] : 0.0;
    for (const ResidualPlan& it : plan.items)
      ItemResiduals(it, *out, plan.options.time_step_s, offset, &rr, simulated);
    *r = Eigen::Map<Eigen::VectorXd>(rr.data(), static_cast<Eigen::Index>(rr.size()));
    return true;
  }

  // Fills the cache at u (solver coordinates).
  const Eval& Evaluate(const double* u, bool jacobian) {
    std::vector<double> uu(u, u + n());
    if (cache.u == uu && (cache.has_jacobian || !jacobian) && !cache.u.empty()) return cache;
    for (const Eval& e : jacobian_cache)
      if (e.u == uu && !e.u.empty()) return e;
    const Eval& out = EvaluateNew(uu, jacobian);
    if (jacobian && out.ok) {  // newest first
      std::rotate(jacobian_cache.rbegin(), jacobian_cache.rbegin() + 1, jacobian_cache.rend());
      jacobian_cache[0] = out;
    }
    return out;
  }
  const Eval& EvaluateNew(const std::vector<double>& uu, bool jacobian) {
    const double* u = uu.data();
    cache = Eval{};
    cache.u = uu;
    cache.has_jacobian = jacobian;
    if (!jacobian) {
      cache.ok = RunDouble(ToP(u), &cache.r, nullptr, nullptr, &cache.why);
      return cache;
    }
    cache.J.setZero(residuals, n());
    if (derivatives == Derivatives::kExact) {
      if (!jet) jet = std::make_unique<JetRunner>(initial);
      for (int c0 = 0; c0 < n(); c0 += kJetStride) {
        std::vector<int> chunk;
        for (int j = c0; j < std::min(n(), c0 + kJetStride); ++j) chunk.push_back(j);
        const auto t0 = std::chrono::steady_clock::now();
        cache.ok = jet->Run(map, plan, config.parameters, uu, chunk, &cache.r, &cache.J, &cache.why);
        ++jet_runs;
        jet_wall += Seconds(t0);
        if (!cache.ok) return cache;
      }
      // A non-finite derivative would poison the solver and the covariance.
      if (!cache.J.allFinite()) {
        cache.ok = false;
        cache.why = "a derivative of the residuals is not finite";
      }
      return cache;
    }
    cache.ok = RunDouble(ToP(u), &cache.r, nullptr, nullptr, &cache.why);
    if (!cache.ok) return cache;
    const bool central = derivatives == Derivatives::kCentral;
    for (int j = 0; j < n(); ++j) {
      const double h = (central ? 1e-4 : 1e-6) * std::max(1.0, std::abs(uu[j]));
      std::vector<double> up = uu;
      up[j] += h;
      Eigen::VectorXd rp, rm;
      if (!(cache.ok = RunDouble(ToP(up.data()), &rp, nullptr, nullptr, &cache.why))) return cache;
      if (central) {
        std::vector<double> um = uu;
        um[j] -= h;
        if (!(cache.ok = RunDouble(ToP(um.data()), &rm, nullptr, nullptr, &cache.why))) return cache;
        cache.J.col(j) = (rp - rm) / (2 * h);
      } else {
        cache.J.col(j) = (rp - cache.r) / h;
      }
    }
    return cache;
  }
};

void Calibration::Impl::ResolveParameters() {
  std::set<std::string> claimed;
  for (const ParameterSpec& s : config.parameters) {
    std::vector<std::string> all;
    std::vector<double> values;
    if (s.target == ParameterTarget::kTimeOffset) {
      targets.emplace_back();
      originals.emplace_back();
      continue;
    }
    for (size_t k = 0; k < s.pointers.size(); ++k) {
      std::string why;
      const std::vector<std::string> hits = ResolvePointer(scene_json, s.pointers[k], &why);
      const std::string field = s.pointer_field + "/pointers/" + std::to_string(k);
      if (hits.empty())
        throw IoError(
            config.source, field,
            "\"" + s.pointers[k] + "\" matches no number in " + config.scene_path + " (" + why + ")");
      for (const std::string& h : hits) {
        if (!claimed.insert(h).second)
          throw IoError(config.source, field, h + " is already set by another pointer or parameter");
        all.push_back(h);
        values.push_back(scene_json[Json::json_pointer(h)].get<double>());
      }
    }
    if (s.mode == ParameterMode::kValue) {
      // A value parameter replaces every number it names: they should agree with the start.
      (void)values;
    }
    targets.push_back(all);
    originals.push_back(values);
  }
}

void Calibration::Impl::ProbeParameters(const data_io::Scene& base) {
  const std::vector<FieldRef> fields = AllFields(base.model);
  const auto base_print = Fingerprint(base.model, base.options);
  auto field_values = [&](sim::Model<double>& m) {
    std::vector<double> v;
    for (const FieldRef& f : fields) v.push_back(Field(m, f));
    return v;
  };
  sim::Model<double> base_model = base.model;
  const std::vector<double> f0 = field_values(base_model);
  std::vector<int> owner(fields.size(), -1);
  map.labels.assign(n(), {});
  const std::vector<double> start = Starts();
  for (int j = 0; j < n(); ++j) {
    const ParameterSpec& s = config.parameters[j];
    if (s.target == ParameterTarget::kTimeOffset) {
      plan.time_offset_parameter = j;
      map.labels[j].push_back("the offset of the data's clock (s)");
      continue;
    }
    const double far = (s.upper - s.start) >= (s.start - s.lower) ? s.upper : s.lower;
    const double p1 = s.start + 0.3 * (far - s.start), p2 = s.start + 0.6 * (far - s.start);
    std::vector<double> q1 = start, q2 = start;
    q1[j] = p1;
    q2[j] = p2;
    data_io::Scene b1 = Build(q1, j), b2 = Build(q2, j);
    const std::vector<FieldRef> fields1 = AllFields(b1.model);
    if (fields1.size() != fields.size() || b1.model.num_elements() != base.model.num_elements())
      throw IoError(config.source, s.pointer_field,
                    "parameter '" + s.name + "' changes the model's structure (element or item counts)");
    for (const auto* b : {&b1, &b2}) {
      const auto print = Fingerprint(b->model, b->options);
      for (size_t g = 0; g < print.size(); ++g)
        if (print[g].second != base_print[g].second)
          throw IoError(
              config.source, s.pointer_field,
              "parameter '" + s.name + "' changes " + print[g].first +
                  ": the fit cannot take it as a parameter (only masses, damping, stiffnesses, gravity, "
                  "activation peak and timing, max_contraction, link rest lengths and load magnitudes)");
    }
    const std::vector<double> f1 = field_values(b1.model), f2 = field_values(b2.model);
    int moved = 0;
    for (size_t i = 0; i < fields.size(); ++i) {
      const double d1 = f1[i] - f0[i], d2 = f2[i] - f0[i];
      if (d1 == 0.0 && d2 == 0.0) continue;
      const double scale = std::max({std::abs(f0[i]), std::abs(f1[i]), std::abs(f2[i])});
      const double predicted = d1 * (p2 - s.start) / (p1 - s.start);
      if (std::abs(d2 - predicted) > 1e-9 * scale)
        throw IoError(config.source, s.pointer_field,
                      "parameter '" + s.name + "' moves " + FieldLabel(base.model, fields[i]) +
                          " non-affinely (" + Fmt(f0[i]) + ", " + Fmt(f1[i]) + ", " + Fmt(f2[i]) + " at " +
                          Fmt(s.start) + ", " + Fmt(p1) + ", " + Fmt(p2) +
                          "), which the fit does not support");
      if (owner[i] >= 0 && owner[i] != j)
        throw IoError(config.source, s.pointer_field,
                      "parameters '" + config.parameters[owner[i]].name + "' and '" + s.name +
                          "' both move " + FieldLabel(base.model, fields[i]) +
                          "; each number may be moved by one parameter");
      // The period sets the breathing cycles the fit aligns its data to
      // (warm-up cycles), takes the loop over and bootstraps by, all chosen
      // once before the solve.
      if (fields[i].kind == FieldKind::kActivationPeriod)
        throw IoError(config.source, s.pointer_field,
                      "parameter '" + s.name + "' moves " + FieldLabel(base.model, fields[i]) +
                          ", which fixes the breathing cycles the fit aligns, loops and bootstraps over; "
                          "it cannot be a parameter (its contraction_s, relaxation_s, start_s and peak can)");
      owner[i] = j;
      const double b = d1 / (p1 - s.start);
      map.entries.push_back({fields[i], j, f0[i] - b * s.start, b});
      ++moved;
      if (map.labels[j].size() < 6) map.labels[j].push_back(FieldLabel(base.model, fields[i]));
    }
    if (moved == 0)
      throw IoError(config.source, s.pointer_field,
                    "parameter '" + s.name +
                        "' changes nothing the simulator uses (the numbers it names are "
                        "not model parameters)");
  }
}

void Calibration::Impl::PlanData() {
  sim::SimulationOptions o;
  o.guard.estimate_critical_time_step = false;
  sim::Model<double> m = initial;
  sim::Simulator<double> probe(&m, o);
  const std::vector<std::string>& columns = probe.MonitorColumns();
  // The breathing period: the first periodic muscle activation.
  for (const auto& mc : initial.muscles)
    if (mc.activation.kind() == sim::Activation::Kind::kPeriodic && period_s == 0.0)
      period_s = mc.activation.periodic().period_s;
  const Alignment& al = config.alignment;
  if (al.warm_up_cycles > 0 && period_s == 0.0)
    throw IoError(config.source, "/alignment/warm_up_cycles",
                  "warm-up cycles need a periodic muscle activation in the scene (none found)");
  data_origin_s = al.warm_up_cycles * period_s + al.time_offset_s;

  auto quantity = [&](const std::string& column, const std::string& field) -> int {
    if (std::find(columns.begin(), columns.end(), column) == columns.end()) {
      std::string list;
      for (size_t i = 1; i < columns.size() && i < 40; ++i) list += (i > 1 ? ", " : "") + columns[i];
      throw IoError(config.source, field,
                    "\"" + column + "\" is not a column of the simulation's monitors (" + list +
                        (columns.size() > 40 ? ", ..." : "") + ")");
    }
    for (size_t q = 0; q < plan.quantities.size(); ++q)
      if (plan.quantities[q].column == column) return static_cast<int>(q);
    const size_t dot = column.rfind('.');
    const std::string who = column.substr(0, dot), what = column.substr(dot + 1);
    Quantity q;
    q.column = column;
    auto axis = [&](const std::string& w) { return w[w.size() - 3] - 'x'; };  // "centroid_y_m", "y_m"
    bool found = false;
    for (size_t c = 0; c < initial.compartments.size() && !found; ++c)
      if (initial.compartments[c].name == who && (what == "volume_m3" || what == "pressure_Pa")) {
        q.kind =
            what == "volume_m3" ? Quantity::Kind::kCompartmentVolume : Quantity::Kind::kCompartmentPressure;
        q.index = static_cast<int>(c);
        found = true;
      }
    for (size_t l = 0; l < initial.lungs.size() && !found; ++l) {
      if (initial.lungs[l].name != who) continue;
      const char* lung_columns[] = {"volume_m3", "flow_m3_per_s", "alveolar_pressure_Pa", "pleural_pressure_Pa",
                                    "transdiaphragmatic_pressure_Pa"};
      for (int k = 0; k < 5 && !found; ++k)
        if (what == lung_columns[k]) q.kind = Quantity::Kind::kLung, q.index = static_cast<int>(l), q.axis = k,
                                     found = true;
    }
    for (size_t r = 0; r < initial.regions.size() && !found; ++r)
      if (initial.regions[r].name == who) {
        q.index = static_cast<int>(r);
        found = true;
        if (what == "volume_m3")
          q.kind = Quantity::Kind::kRegionVolume;
        else if (what == "kinetic_energy_J")
          q.kind = Quantity::Kind::kKineticEnergy;
        else if (what.rfind("centroid_", 0) == 0)
          q.kind = Quantity::Kind::kCentroid, q.axis = axis(what);
        else
          found = false;
      }
    for (size_t t = 0; t < initial.tracked.size() && !found; ++t)
      if (initial.tracked[t].name == who && (what == "x_m" || what == "y_m" || what == "z_m")) {
        q.kind = Quantity::Kind::kTracked;
        q.index = static_cast<int>(t);
        q.axis = axis(what);
        found = true;
      }
    if (!found)
      throw IoError(config.source, field,
                    "monitor column \"" + column +
                        "\" cannot be fitted (supported: volumes, "
                        "pressures, centroids, kinetic energies, tracked positions, lung flow and pressures)");
    plan.quantities.push_back(q);
    return static_cast<int>(plan.quantities.size()) - 1;
  };
  // A data time t (data clock) is simulation time t + origin + offset; with
  // a fitted offset every offset within its bounds must stay in the run.
  double offset_lo = 0.0, offset_hi = 0.0;
  for (const ParameterSpec& s : config.parameters)
    if (s.target == ParameterTarget::kTimeOffset) offset_lo = s.lower, offset_hi = s.upper;
  auto sim_time = [&](double t_data, const std::string& field, const std::string& what) {
    const double t = t_data + data_origin_s;
    if (t + offset_lo < -1e-12 || t + offset_hi > config.duration_s * (1 + 1e-12))
      throw IoError(
          config.source, field,
          what + ": time " + Fmt(t_data) + " s is simulation time " +
              (offset_lo == offset_hi ? Fmt(t) : "[" + Fmt(t + offset_lo) + ", " + Fmt(t + offset_hi) + "]") +
              " s, outside the simulated [0, " + Fmt(config.duration_s) + "] s");
    return std::clamp(t, -offset_lo, config.duration_s - offset_hi);
  };
  for (const DataItem& d : config.data) {
    ResidualPlan it;
    it.kind = d.kind;
    if (d.kind == DataKind::kMarkers) {
      // The placement map tied to the model (registration's reader and
      // projection), matched with the file's labels.
      registration::MarkerMatch match;
      try {
        match = registration::MatchMarkers(registration::ResolvePlacement(d.placement, initial), d.markers,
                                           d.file);
      } catch (const IoError& e) {
        throw IoError(config.source, d.field + "/placement", e.what());
      }
      for (const registration::MarkerCorrespondence& c : match.markers)
        for (int a = 0; a < 3; ++a) {
          Quantity q;
          q.kind = Quantity::Kind::kSurfacePoint;
          q.axis = a;
          q.corners = c.corners;
          q.weights = c.barycentric;
          it.quantities.push_back(static_cast<int>(plan.quantities.size()));
          plan.quantities.push_back(q);
        }
      for (int f = 0; f < d.markers.frames(); ++f) {
        double t = kNaN;  // checked at the frame's first measured sample
        for (size_t m = 0; m < match.markers.size(); ++m) {
          const int point = match.point[m];
          if (!d.markers.valid(f, point)) continue;  // missing samples are skipped
          if (std::isnan(t))
            t = sim_time(d.markers.TimeS(f), d.field + "/file", d.file + ": frame " + std::to_string(f));
          it.sim_time_s.push_back(t);
          it.marker_of_sample.push_back(static_cast<int>(m));
          const Eigen::Vector3d x = d.markers.Position(f, point);
          it.measured.insert(it.measured.end(), {x.x(), x.y(), x.z()});
        }
      }
      if (it.marker_of_sample.empty())
        throw IoError(config.source, d.field + "/file", d.file + ": no measured sample of a placed marker");
      it.sigma = d.sigma_m;
      plan.items.push_back(std::move(it));
      continue;
    }
    if (d.kind == DataKind::kSurface) {
      const int r = initial.FindRegion(d.region);
      if (r < 0) {
        std::string names;
        for (size_t k = 0; k < initial.regions.size(); ++k)
          names += (k ? ", " : "") + initial.regions[k].name;
        throw IoError(config.source, d.field + "/region",
                      "no region named \"" + d.region + "\" in the scene (regions: " + names + ")");
      }
      it.triangles = initial.regions[r].triangles;
      if (it.triangles.rows() == 0)
        throw IoError(config.source, d.field + "/region",
                      "region \"" + d.region + "\" has no triangles to measure a distance to");
      std::set<sim::Index> vertices(it.triangles.data(), it.triangles.data() + it.triangles.size());
      it.surface_elements.assign(vertices.begin(), vertices.end());
      for (sim::Index e : it.surface_elements)
        for (int a = 0; a < 3; ++a) {
          Quantity q;
          q.kind = Quantity::Kind::kElement;
          q.index = static_cast<int>(e);
          q.axis = a;
          it.quantities.push_back(static_cast<int>(plan.quantities.size()));
          plan.quantities.push_back(q);
        }
      it.num_elements_hint = initial.num_elements();
      it.sim_time_s = {sim_time(d.surface_time_s, d.field + "/time_s", "the surface")};
      it.points_m = d.points_m.transpose();
      it.sigma = d.sigma_m;
      plan.items.push_back(std::move(it));
      continue;
    }
    if (d.kind == DataKind::kMonitor) {
      for (const auto& [column, c] : d.columns) {
        it.quantities.push_back(
            quantity(column, d.field + "/columns/" + data_io::strict_json::EscapePointerToken(column)));
        it.coefficients.push_back(c);
      }
      it.sigma = d.sigma;
      it.row_sigma.assign(d.sigma_per_row.data(), d.sigma_per_row.data() + d.sigma_per_row.size());
      it.relative = d.relative;
      for (Eigen::Index i = 0; i < d.time_s.size(); ++i) {
        it.sim_time_s.push_back(
            sim_time(d.time_s(i), d.field + "/file", d.file + ": row " + std::to_string(i + 1)));
        it.measured.push_back(d.measured(i));
      }
    } else {
      it.qx = quantity(d.x_column, d.field + "/x");
      it.qy = quantity(d.y_column, d.field + "/y");
      it.sigma_x = d.sigma_x;
      it.sigma_y = d.sigma_y;
      it.x.assign(d.x_measured.data(), d.x_measured.data() + d.x_measured.size());
      it.y.assign(d.y_measured.data(), d.y_measured.data() + d.y_measured.size());
    }
    plan.items.push_back(std::move(it));
  }
}

void Calibration::Impl::ChooseTimeStep() {
  auto critical_at = [&](const std::vector<double>& p) {
    sim::Model<double> m = initial;
    ApplyParameters(map, p, &m);
    sim::SimulationOptions o;
    sim::Simulator<double> s(&m, o);
    return s.EstimateCriticalTimeStep();
  };
  const std::vector<double> start = Starts();
  std::vector<double> stiffest = start;
  double critical = critical_at(start);
  for (int j = 0; j < n(); ++j) {
    const ParameterSpec& s = config.parameters[j];
    std::vector<double> lo = start, hi = start;
    lo[j] = s.lower;
    hi[j] = s.upper;
    const double cl = critical_at(lo), ch = critical_at(hi);
    stiffest[j] = (cl > 0 && (ch <= 0 || cl < ch)) ? s.lower : s.upper;
    for (double c : {cl, ch})
      if (c > 0) critical = critical > 0 ? std::min(critical, c) : c;
  }
  const double cs = critical_at(stiffest);
  if (cs > 0) critical = critical > 0 ? std::min(critical, cs) : cs;
  critical_time_step_s = critical;
  double dt = config.time_step_s;
  if (critical > 0) dt = std::min(dt, 0.8 * critical);
  const int64_t steps = std::max<int64_t>(1, static_cast<int64_t>(std::ceil(config.duration_s / dt - 1e-9)));
  plan.options.time_step_s = config.duration_s / static_cast<double>(steps);
  plan.options.duration_s = config.duration_s;
  plan.options.threads = config.solver.threads;
  plan.options.monitor_every_n_steps = 0;
  plan.record.assign(steps + 1, 0);
  const double h = plan.options.time_step_s;
  // The steps around every data time; with a fitted offset, every step its
  // bounds can reach.
  double offset_lo = 0.0, offset_hi = 0.0;
  for (const ParameterSpec& s : config.parameters)
    if (s.target == ParameterTarget::kTimeOffset) offset_lo = s.lower, offset_hi = s.upper;
  for (ResidualPlan& it : plan.items) {
    if (it.kind != DataKind::kLoop) {
      for (double t : it.sim_time_s) {
        const int64_t k0 =
            std::clamp<int64_t>(static_cast<int64_t>(std::floor((t + offset_lo) / h)), 0, steps);
        const int64_t k1 =
            std::clamp<int64_t>(static_cast<int64_t>(std::floor((t + offset_hi) / h)), 0, steps);
        for (int64_t k = std::max<int64_t>(0, k0 - 1); k <= std::min(steps, k1 + 2); ++k) plan.record[k] = 1;
      }
    } else {
      // The last cycle (the whole run without a period), at most 2000 points.
      const int64_t window =
          period_s > 0 ? std::min<int64_t>(steps, static_cast<int64_t>(std::llround(period_s / h))) : steps;
      const int64_t stride = std::max<int64_t>(1, window / 2000);
      for (int64_t k = steps - window; k < steps; k += stride) {
        it.loop_steps.push_back(k);
        plan.record[k] = 1;
      }
    }
  }
}

// ---------------------------------------------------------------- Calibration

Calibration::Calibration(const CalibrationConfig& config) : impl_(new Impl) {
  Impl& I = *impl_;
  I.config = config;
  I.scene_dir = fs::path(config.scene_path).parent_path().string();
  I.scene_json = data_io::strict_json::ParseJson(ReadText(config.scene_path), config.scene_path);
  I.ResolveParameters();
  const data_io::Scene base = I.Build(I.Starts(), 0);
  I.ProbeParameters(base);
  I.initial = base.model;
  I.plan.options = base.options;  // integrator, constraint sweeps, guard; step and duration set below
  I.PlanData();
  I.ChooseTimeStep();
  I.item_offset.clear();
  I.residuals = 0;
  for (const ResidualPlan& it : I.plan.items) {
    I.item_offset.push_back(I.residuals);
    I.residuals += it.size();
  }
  I.derivatives = config.solver.derivatives;
}

Calibration::~Calibration() = default;
int Calibration::num_parameters() const { return impl_->n(); }
int Calibration::num_residuals() const { return impl_->residuals; }
double Calibration::time_step_s() const { return impl_->plan.options.time_step_s; }
double Calibration::critical_time_step_s() const { return impl_->critical_time_step_s; }
const CalibrationConfig& Calibration::config() const { return impl_->config; }

bool Calibration::Residuals(const std::vector<double>& p, Derivatives derivatives, Eigen::VectorXd* residuals,
                            Eigen::MatrixXd* jacobian) {
  Impl& I = *impl_;
  std::vector<double> u(I.n());
  for (int j = 0; j < I.n(); ++j) u[j] = ToInternal(I.config.parameters[j], p[j]);
  const Derivatives saved = I.derivatives;
  I.derivatives = derivatives;
  I.ClearCache();
  const Impl::Eval& e = I.Evaluate(u.data(), jacobian != nullptr);
  I.derivatives = saved;
  if (!e.ok) return false;
  *residuals = e.r;
  if (jacobian) {
    *jacobian = e.J;
    for (int j = 0; j < I.n(); ++j) jacobian->col(j) /= InternalSlope(I.config.parameters[j], u[j]);
  }
  I.ClearCache();
  return true;
}

std::string Calibration::FittedSceneJson(const std::vector<double>& p, const std::string& scene_dir) const {
  Json j = impl_->SceneAt(p);
  j.erase("output");
  if (j.contains("regions") && j["regions"].is_array())
    for (Json& r : j["regions"])
      if (r.is_object() && r.contains("mesh") && r["mesh"].is_object() && r["mesh"].contains("file") &&
          r["mesh"]["file"].is_string()) {
        const fs::path f = r["mesh"]["file"].get<std::string>();
        const fs::path mesh = f.is_relative() ? fs::absolute(fs::path(impl_->scene_dir) / f).lexically_normal() : f;
        r["mesh"]["file"] = scene_dir.empty()
                                ? mesh.string()
                                : mesh.lexically_relative(fs::absolute(scene_dir).lexically_normal()).string();
      }
  return j.dump(2) + "\n";
}

bool Calibration::WriteRun(const std::vector<double>& p, const std::string& dir) const {
  data_io::Scene scene = data_io::ParseScene(FittedSceneJson(p), impl_->config.scene_path, impl_->scene_dir);
  sim::SimulationOptions o = scene.options;
  o.time_step_s = impl_->plan.options.time_step_s;
  o.duration_s = impl_->plan.options.duration_s;
  o.threads = impl_->config.solver.threads;
  const int monitor_every = o.monitor_every_n_steps;
  o.monitor_every_n_steps =
      data_io::SimulationOutput::ObserverInterval(monitor_every, scene.frame_every_n_steps);
  sim::Simulator<double> s(&scene.model, o);
  data_io::SimulationOutput out(dir, monitor_every, scene.frame_every_n_steps);
  const sim::SimulationSummary summary = s.Run([&](const sim::Simulator<double>& sim) {
    out.Observe(sim);
    return true;
  });
  out.Finish(s, summary, dir + "/../fitted_scene.json");
  return summary.termination_type == sim::TerminationType::kCompleted;
}

// ---------------------------------------------------------------- Solve

namespace {

class ItemCost : public ceres::CostFunction {
 public:
  ItemCost(Calibration::Impl* impl, int offset, int size, int n) : impl_(impl), offset_(offset), size_(size) {
    set_num_residuals(size);
    mutable_parameter_block_sizes()->push_back(n);
  }
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;

 private:
  Calibration::Impl* impl_;
  int offset_, size_;
};

class Progress : public ceres::IterationCallback {
 public:
  Progress(const std::function<void(const IterationReport&)>& f, const RunPlan& plan) : f_(f), plan_(plan) {}
  ceres::CallbackReturnType operator()(const ceres::IterationSummary& s) override {
    if (f_) f_({s.iteration, s.cost, s.step_norm, s.trust_region_radius, s.step_is_successful});
    return plan_.StopRequested() ? ceres::SOLVER_ABORT : ceres::SOLVER_CONTINUE;
  }

 private:
  std::function<void(const IterationReport&)> f_;
  const RunPlan& plan_;
};

}  // namespace

bool ItemCost::Evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  const bool want = jacobians != nullptr && jacobians[0] != nullptr;
  const auto& e = impl_->Evaluate(parameters[0], want);
  if (!e.ok) return false;
  const int n = impl_->n();
  for (int i = 0; i < size_; ++i) residuals[i] = e.r(offset_ + i);
  if (want)
    for (int i = 0; i < size_; ++i)
      for (int j = 0; j < n; ++j) jacobians[0][i * n + j] = e.J(offset_ + i, j);
  return true;
}

std::vector<double> CalibrationSummary::Values() const {
  std::vector<double> v;
  for (const auto& p : parameters) v.push_back(p.value);
  return v;
}

bool CalibrationSummary::IsSolutionUsable() const {
  if (!converged) return false;
  for (const auto& p : parameters)
    if (!p.identifiable) return false;
  return true;
}

std::string CalibrationSummary::BriefReport() const {
  std::ostringstream s;
  s << "respira calibration: " << termination_type << ", " << iterations << " iterations, cost "
    << Fmt(initial_cost) << " -> " << Fmt(final_cost) << ", " << double_simulations << " double + "
    << jet_simulations << " Jet simulations, " << Fmt(wall_time_s) << " s";
  return s.str();
}

std::string CalibrationSummary::FullReport() const {
  std::ostringstream s;
  s << BriefReport() << "\n  " << message << "\n";
  s << "  derivatives " << DerivativesToString(derivatives) << ", time step " << Fmt(time_step_s)
    << " s (configured " << Fmt(configured_time_step_s) << " s, critical at the stiffest bounds "
    << Fmt(critical_time_step_s) << " s)\n";
  s << "  reduced chi-square " << Fmt(reduced_chi_square) << " (" << residuals << " residuals)"
    << (covariance_ok ? "" : "; covariance rank-deficient") << "\n";
  char line[256];
  std::snprintf(line, sizeof line, "  %-20s %12s %12s %12s %25s %12s\n", "parameter", "start", "value",
                "std.error", "95% interval", "bootstrap");
  s << line;
  for (const auto& p : parameters) {
    std::string ci = p.identifiable ? "[" + Fmt(p.ci95_lo) + ", " + Fmt(p.ci95_hi) + "]" : "not identifiable";
    std::snprintf(line, sizeof line, "  %-20s %12.6g %12.6g %12.4g %25s %12.4g%s\n", p.name.c_str(), p.start,
                  p.value, p.standard_error, ci.c_str(), p.bootstrap_standard_error,
                  p.at_bound ? "  AT BOUND" : "");
    s << line;
    if (!p.note.empty()) s << "      " << p.note << "\n";
  }
  for (const auto& d : data) {
    s << "  " << d.name << " (" << DataKindToString(d.kind) << "): cost " << Fmt(d.cost_before) << " -> "
      << Fmt(d.cost_after) << ", RMS " << Fmt(d.rms) << " " << d.unit << ", R^2 " << Fmt(d.r_squared);
    if (d.kind == DataKind::kLoop)
      s << ", loop area " << Fmt(d.area_measured) << " measured / " << Fmt(d.area_simulated)
        << " simulated, range " << Fmt(d.range_measured) << " / " << Fmt(d.range_simulated);
    s << "\n";
  }
  return s.str();
}

CalibrationSummary Calibration::Solve(const std::function<void(const IterationReport&)>& progress,
                                      const std::function<bool()>& stop_requested) {
  Impl& I = *impl_;
  const auto t_start = std::chrono::steady_clock::now();
  // Runs poll it (forward_model.h); cleared on every way out, so that later
  // Residuals / WriteRun calls are not cut short by this solve's stop.
  I.plan.stop_requested = stop_requested;
  struct ClearStop {
    RunPlan& plan;
    ~ClearStop() { plan.stop_requested = nullptr; }
  } clear_stop{I.plan};
  const int n = I.n();
  I.double_runs = I.jet_runs = 0;
  I.double_wall = I.jet_wall = 0.0;
  I.derivatives = I.config.solver.derivatives;
  I.ClearCache();
  CalibrationSummary out;
  out.derivatives = I.derivatives;
  out.time_step_s = I.plan.options.time_step_s;
  out.configured_time_step_s = I.config.time_step_s;
  out.critical_time_step_s = I.critical_time_step_s;
  out.residuals = I.residuals;

  std::vector<double> u(n);
  for (int j = 0; j < n; ++j) u[j] = ToInternal(I.config.parameters[j], I.config.parameters[j].start);

  // Per-item costs before, from the evaluation with derivatives that Ceres
  // asks for first (cached): a separate double run would be one more
  // simulation.
  const Impl::Eval& start = I.Evaluate(u.data(), true);
  auto interrupted = [&] {
    out.interrupted = true;
    out.termination_type = "INTERRUPTED";
    out.message = "interrupted before the fit converged; nothing was estimated";
    out.double_simulations = I.double_runs;
    out.jet_simulations = I.jet_runs;
    out.wall_time_s = Seconds(t_start);
    I.ClearCache();  // a run cut short is not an evaluation
    return out;
  };
  if (I.plan.StopRequested()) return interrupted();
  if (!start.ok)
    throw IoError(I.config.source, "/parameters", "the simulation at the start values is unstable: " + start.why);
  const Eigen::VectorXd r0 = start.r;
  std::string why;

  ceres::Problem::Options po;
  po.cost_function_ownership = ceres::TAKE_OWNERSHIP;
  po.loss_function_ownership = ceres::TAKE_OWNERSHIP;
  ceres::Problem problem(po);
  for (size_t k = 0; k < I.plan.items.size(); ++k) {
    ceres::LossFunction* loss = nullptr;
    if (I.config.solver.loss == Loss::kHuber) loss = new ceres::HuberLoss(I.config.solver.loss_scale);
    if (I.config.solver.loss == Loss::kCauchy) loss = new ceres::CauchyLoss(I.config.solver.loss_scale);
    problem.AddResidualBlock(new ItemCost(&I, I.item_offset[k], I.plan.items[k].size(), n), loss, u.data());
  }
  for (int j = 0; j < n; ++j) {
    const ParameterSpec& s = I.config.parameters[j];
    if (s.transform == Transform::kLogit) continue;
    problem.SetParameterLowerBound(u.data(), j, ToInternal(s, s.lower));
    problem.SetParameterUpperBound(u.data(), j, ToInternal(s, s.upper));
  }
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_QR;
  so.max_num_iterations = I.config.solver.max_iterations;
  so.function_tolerance = I.config.solver.function_tolerance;
  so.gradient_tolerance = I.config.solver.gradient_tolerance;
  so.parameter_tolerance = I.config.solver.parameter_tolerance;
  so.num_threads = 1;
  so.logging_type = ceres::SILENT;
  Progress callback(progress, I.plan);
  so.callbacks.push_back(&callback);
  ceres::Solver::Summary cs;
  ceres::Solve(so, &problem, &cs);
  if (I.plan.StopRequested()) return interrupted();
  out.termination_type = ceres::TerminationTypeToString(cs.termination_type);
  out.message = cs.message;
  out.converged = cs.termination_type == ceres::CONVERGENCE;
  out.iterations = static_cast<int>(cs.iterations.size()) - 1;
  out.initial_cost = cs.initial_cost;
  out.final_cost = cs.final_cost;

  // The Jacobian at the solution (also what ceres::Covariance evaluates).
  const Impl::Eval fin = I.Evaluate(u.data(), true);
  const int m = I.residuals;
  const double cost = fin.ok ? 0.5 * fin.r.squaredNorm() : cs.final_cost;
  out.reduced_chi_square = m > n ? 2 * cost / (m - n) : kNaN;
  const double scale = std::max(1.0, std::isfinite(out.reduced_chi_square) ? out.reduced_chi_square : 1.0);

  Eigen::MatrixXd cov_u = Eigen::MatrixXd::Constant(n, n, kNaN);
  std::vector<uint8_t> null_space(n, 0);
  if (fin.ok) {
    std::vector<std::pair<const double*, const double*>> blocks = {{u.data(), u.data()}};
    ceres::Covariance::Options co;
    co.algorithm_type = ceres::DENSE_SVD;
    co.null_space_rank = 0;  // Compute fails when the Jacobian is rank-deficient
    ceres::Covariance cov(co);
    out.covariance_ok = cov.Compute(blocks, &problem);
    if (out.covariance_ok) {
      cov.GetCovarianceBlock(u.data(), u.data(), cov_u.data());
    } else {
      // The pseudo-inverse for the parameters outside the null space, and
      // which parameters the null space touches (eigenvectors of J^T J).
      co.null_space_rank = -1;
      ceres::Covariance pseudo(co);
      if (pseudo.Compute(blocks, &problem)) pseudo.GetCovarianceBlock(u.data(), u.data(), cov_u.data());
      Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(fin.J.transpose() * fin.J);
      const double top = es.eigenvalues().maxCoeff();
      for (int k = 0; k < n; ++k)
        if (!(es.eigenvalues()(k) > 1e-14 * top))
          for (int j = 0; j < n; ++j)
            if (std::abs(es.eigenvectors()(j, k)) > 0.1) null_space[j] = 1;
    }
    cov_u *= scale;
  }

  // Block bootstrap over breathing cycles: one Gauss-Newton step from the fit
  // per resample of whole cycles of every monitor item.
  std::vector<int> block_of_row(m, -1);
  int blocks = 0;
  // Whole cycles after the data's origin; samples past the last whole cycle
  // join it.
  const int cycles =
      I.period_s > 0
          ? static_cast<int>(std::floor((I.config.duration_s - I.data_origin_s) / I.period_s + 1e-9))
          : 0;
  if (cycles >= 2) {
    blocks = cycles;
    for (size_t k = 0; k < I.plan.items.size(); ++k) {
      const ResidualPlan& it = I.plan.items[k];
      if (it.kind != DataKind::kMonitor) continue;
      for (int i = 0; i < it.size(); ++i) {
        const int b = static_cast<int>(std::floor((it.sim_time_s[i] - I.data_origin_s) / I.period_s + 1e-9));
        block_of_row[I.item_offset[k] + i] = std::clamp(b, 0, cycles - 1);
      }
    }
  }
  std::vector<double> boot_se(n, kNaN);
  if (blocks >= 2 && fin.ok && I.config.solver.bootstrap_resamples > 0) {
    std::mt19937_64 rng(I.config.solver.bootstrap_seed);
    std::vector<std::vector<double>> samples;
    for (int b = 0; b < I.config.solver.bootstrap_resamples; ++b) {
      std::vector<double> count(blocks, 0.0);
      for (int k = 0; k < blocks; ++k) count[rng() % static_cast<uint64_t>(blocks)] += 1.0;
      Eigen::VectorXd w(m);
      for (int i = 0; i < m; ++i) w(i) = block_of_row[i] < 0 ? 1.0 : count[block_of_row[i]];
      const Eigen::MatrixXd A = fin.J.transpose() * w.asDiagonal() * fin.J;
      const Eigen::VectorXd g = fin.J.transpose() * (w.asDiagonal() * fin.r);
      Eigen::LDLT<Eigen::MatrixXd> ldlt(A);
      if (ldlt.info() != Eigen::Success || !(ldlt.rcond() > 1e-14)) continue;
      const Eigen::VectorXd du = -ldlt.solve(g);
      std::vector<double> pb(n);
      for (int j = 0; j < n; ++j) pb[j] = FromInternal(I.config.parameters[j], u[j] + du(j));
      samples.push_back(pb);
    }
    out.bootstrap_resamples = static_cast<int>(samples.size());
    out.bootstrap_blocks = blocks;
    if (samples.size() >= 2)
      for (int j = 0; j < n; ++j) {
        double mean = 0, var = 0;
        for (const auto& s : samples) mean += s[j];
        mean /= samples.size();
        for (const auto& s : samples) var += (s[j] - mean) * (s[j] - mean);
        boot_se[j] = std::sqrt(var / (samples.size() - 1));
      }
  }

  out.correlation = Eigen::MatrixXd::Constant(n, n, kNaN);
  for (int j = 0; j < n; ++j) {
    const ParameterSpec& s = I.config.parameters[j];
    ParameterResult p;
    p.name = s.name;
    p.start = s.start;
    p.lower = s.lower;
    p.upper = s.upper;
    p.value = FromInternal(s, u[j]);
    const double span = s.upper - s.lower;
    p.at_bound = std::abs(p.value - s.lower) <= 1e-6 * span || std::abs(s.upper - p.value) <= 1e-6 * span;
    p.bootstrap_standard_error = boot_se[j];
    const double se_u = std::sqrt(cov_u(j, j));
    p.standard_error = InternalSlope(s, u[j]) * se_u;
    p.identifiable = std::isfinite(p.standard_error) && !null_space[j];
    if (null_space[j] || !fin.ok) {
      p.identifiable = false;
      p.note = "in the null space of the Jacobian (rank-deficient covariance): the data do not determine it";
    } else if (!(p.standard_error <= std::abs(p.value))) {
      p.identifiable = false;
      p.note = "relative standard error " + Fmt(100 * p.standard_error / std::abs(p.value)) + "% > 100%";
    }
    if (p.identifiable) {
      p.ci95_lo = FromInternal(s, u[j] - 1.96 * se_u);
      p.ci95_hi = FromInternal(s, u[j] + 1.96 * se_u);
    } else {
      p.ci95_lo = p.ci95_hi = kNaN;
      if (null_space[j]) p.standard_error = kNaN;
    }
    out.parameters.push_back(p);
  }
  for (int a = 0; a < n; ++a)
    for (int b = 0; b < n; ++b)
      if (!null_space[a] && !null_space[b])
        out.correlation(a, b) = cov_u(a, b) / std::sqrt(cov_u(a, a) * cov_u(b, b));

  // Per-item report at the solution (a double run).
  Eigen::VectorXd r1;
  std::vector<double> simulated;
  Recording<double> rec;
  const bool ok1 = I.RunDouble(out.Values(), &r1, &simulated, &rec, &why);
  size_t sim_at = 0;
  for (size_t k = 0; k < I.plan.items.size(); ++k) {
    const ResidualPlan& it = I.plan.items[k];
    const DataItem& d = I.config.data[k];
    DataItemResult res;
    res.name = d.name;
    res.kind = d.kind;
    res.residuals = it.size();
    const int off = I.item_offset[k];
    res.cost_before = 0.5 * r0.segment(off, it.size()).squaredNorm();
    res.cost_after = ok1 ? 0.5 * r1.segment(off, it.size()).squaredNorm() : kNaN;
    if (it.kind == DataKind::kMonitor) {
      const std::string& c0 = d.columns.front().first;
      res.unit = c0.substr(c0.rfind('_') + 1);
      double ss = 0, mean = 0, tot = 0;
      for (double y : it.measured) mean += y / it.measured.size();
      for (int i = 0; i < it.size(); ++i) {
        const double s = ok1 ? simulated[sim_at + i] : kNaN;
        ss += (s - it.measured[i]) * (s - it.measured[i]);
        tot += (it.measured[i] - mean) * (it.measured[i] - mean);
        res.rows.push_back({d.time_s(i), it.measured[i], s});
      }
      sim_at += it.size();
      res.rms = std::sqrt(ss / it.size());
      res.r_squared = tot > 0 ? 1 - ss / tot : kNaN;
    } else if (it.kind == DataKind::kMarkers) {
      // One row per measured sample: [time_s, marker, measured x y z, simulated x y z].
      res.unit = "m";
      const int samples = static_cast<int>(it.marker_of_sample.size());
      Eigen::Vector3d mean = Eigen::Vector3d::Zero();
      for (int i = 0; i < samples; ++i)
        mean += Eigen::Vector3d(it.measured[3 * i], it.measured[3 * i + 1], it.measured[3 * i + 2]) / samples;
      double ss = 0, tot = 0;
      for (int i = 0; i < samples; ++i) {
        std::vector<double> row = {it.sim_time_s[i] - I.data_origin_s, double(it.marker_of_sample[i])};
        for (int a = 0; a < 3; ++a) row.push_back(it.measured[3 * i + a]);
        for (int a = 0; a < 3; ++a) {
          const double sv = ok1 ? simulated[sim_at + 3 * i + a] : kNaN;
          row.push_back(sv);
          ss += (sv - it.measured[3 * i + a]) * (sv - it.measured[3 * i + a]);
          tot += (it.measured[3 * i + a] - mean(a)) * (it.measured[3 * i + a] - mean(a));
        }
        res.rows.push_back(std::move(row));
      }
      sim_at += it.size();
      res.rms = std::sqrt(ss / it.size());
      res.r_squared = tot > 0 ? 1 - ss / tot : kNaN;
    } else if (it.kind == DataKind::kSurface) {
      // One row per measured point: [x, y, z, signed distance to the simulated region] (m).
      res.unit = "m";
      double ss = 0;
      for (int i = 0; i < it.size(); ++i) {
        const double dist = ok1 ? simulated[sim_at + i] : kNaN;
        ss += dist * dist;
        res.rows.push_back({it.points_m(0, i), it.points_m(1, i), it.points_m(2, i), dist});
      }
      sim_at += it.size();
      res.rms = std::sqrt(ss / it.size());
      res.r_squared = kNaN;  // no variance of a distance to explain
    } else {
      res.unit = "sigma";
      double ss = 0, tot = 0, mx = 0, my = 0;
      for (int i = 0; i < it.size(); ++i) mx += it.x[i] / it.size(), my += it.y[i] / it.size();
      for (int i = 0; i < it.size(); ++i) {
        const double sx = ok1 ? simulated[sim_at + 2 * i] : kNaN,
                     sy = ok1 ? simulated[sim_at + 2 * i + 1] : kNaN;
        ss += ok1 ? r1(off + i) * r1(off + i) : kNaN;
        tot += std::pow((it.x[i] - mx) / it.sigma_x, 2) + std::pow((it.y[i] - my) / it.sigma_y, 2);
        res.rows.push_back({it.x[i], it.y[i], sx, sy});
      }
      sim_at += 2 * it.size();
      res.rms = std::sqrt(ss / it.size());
      res.r_squared = tot > 0 ? 1 - ss / tot : kNaN;
      auto area = [](const std::vector<double>& x, const std::vector<double>& y) {
        double a = 0;
        for (size_t i = 0; i < x.size(); ++i)
          a += x[i] * y[(i + 1) % x.size()] - x[(i + 1) % x.size()] * y[i];
        return std::abs(a) / 2;
      };
      auto range = [](const std::vector<double>& y) {
        return y.empty() ? 0.0
                         : *std::max_element(y.begin(), y.end()) - *std::min_element(y.begin(), y.end());
      };
      res.area_measured = area(it.x, it.y);
      res.range_measured = range(it.y);
      if (ok1) {
        std::vector<double> xs, ys;
        for (int64_t s : it.loop_steps) xs.push_back(rec.at(s, it.qx)), ys.push_back(rec.at(s, it.qy));
        res.area_simulated = area(xs, ys);
        res.range_simulated = range(ys);
      }
    }
    out.data.push_back(std::move(res));
  }
  out.double_simulations = I.double_runs;
  out.jet_simulations = I.jet_runs;
  out.double_simulation_wall_s = I.double_wall;
  out.jet_simulation_wall_s = I.jet_wall;
  out.wall_time_s = Seconds(t_start);
  return out;
}

// ---------------------------------------------------------------- JSON

std::string CalibrationJson(const CalibrationConfig& config, const CalibrationSummary& s) {
  auto num = [](double v) { return std::isfinite(v) ? Json(v) : Json(nullptr); };
  Json j;
  j["format"] = "respira-calibration-result";
  j["version"] = 1;
  j["configuration"] = config.source;
  j["scene"] = config.scene_path;
  j["termination_type"] = s.termination_type;
  j["message"] = s.message;
  j["converged"] = s.converged;
  j["usable"] = s.IsSolutionUsable();
  j["iterations"] = s.iterations;
  j["derivatives"] = DerivativesToString(s.derivatives);
  j["forward_simulations"] = {{"double", s.double_simulations},
                              {"jet", s.jet_simulations},
                              {"double_wall_time_s", s.double_simulation_wall_s},
                              {"jet_wall_time_s", s.jet_simulation_wall_s}};
  j["wall_time_s"] = s.wall_time_s;
  j["time_step_s"] = s.time_step_s;
  j["configured_time_step_s"] = s.configured_time_step_s;
  j["critical_time_step_s"] = num(s.critical_time_step_s);
  j["initial_cost"] = s.initial_cost;
  j["final_cost"] = s.final_cost;
  j["residuals"] = s.residuals;
  j["reduced_chi_square"] = num(s.reduced_chi_square);
  j["covariance_rank_deficient"] = !s.covariance_ok;
  j["bootstrap"] = {
      {"method", "block bootstrap over breathing cycles, one Gauss-Newton step from the fit per resample"},
      {"resamples", s.bootstrap_resamples},
      {"blocks", s.bootstrap_blocks}};
  Json params = Json::array();
  for (const auto& p : s.parameters) {
    params.push_back({{"name", p.name},
                      {"value", p.value},
                      {"start", p.start},
                      {"lower", p.lower},
                      {"upper", p.upper},
                      {"standard_error", num(p.standard_error)},
                      {"ci95", p.identifiable ? Json::array({p.ci95_lo, p.ci95_hi}) : Json(nullptr)},
                      {"bootstrap_standard_error", num(p.bootstrap_standard_error)},
                      {"identifiable", p.identifiable},
                      {"at_bound", p.at_bound},
                      {"note", p.note}});
  }
  j["parameters"] = params;
  Json corr = Json::array();
  for (Eigen::Index a = 0; a < s.correlation.rows(); ++a) {
    Json row = Json::array();
    for (Eigen::Index b = 0; b < s.correlation.cols(); ++b) row.push_back(num(s.correlation(a, b)));
    corr.push_back(row);
  }
  j["correlation"] = corr;
  Json data = Json::array();
  for (const auto& d : s.data) {
    Json item = {
        {"name", d.name},           {"kind", DataKindToString(d.kind)},  {"unit", d.unit},
        {"residuals", d.residuals}, {"cost_before", num(d.cost_before)}, {"cost_after", num(d.cost_after)},
        {"rms", num(d.rms)},        {"r_squared", num(d.r_squared)}};
    if (d.kind == DataKind::kLoop) {
      item["area_measured"] = d.area_measured;
      item["area_simulated"] = d.area_simulated;
      item["range_measured"] = d.range_measured;
      item["range_simulated"] = d.range_simulated;
    }
    Json rows = Json::array();
    for (const auto& r : d.rows) {
      Json row = Json::array();
      for (double v : r) row.push_back(num(v));
      rows.push_back(row);
    }
    item["rows"] = rows;
    data.push_back(item);
  }
  j["data"] = data;
  return j.dump(1) + "\n";
}

}  // namespace respira::calibration
