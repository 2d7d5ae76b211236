#include "respira/calibration/config.h"

#include <filesystem>
#include <fstream>
#include <sstream>

#include "respira/data_io/curve.h"
#include "respira/data_io/error.h"
#include "respira/data_io/mesh_io.h"
#include "respira/data_io/json_node.h"

namespace respira::calibration {

namespace fs = std::filesystem;
using data_io::IoError;
using data_io::strict_json::Json;
using data_io::strict_json::Node;

const char* ParameterModeToString(ParameterMode m) { return m == ParameterMode::kValue ? "value" : "factor"; }
const char* TransformToString(Transform t) {
  return t == Transform::kLog ? "log" : t == Transform::kLogit ? "logit" : "identity";
}
const char* DerivativesToString(Derivatives d) {
  return d == Derivatives::kExact ? "exact" : d == Derivatives::kCentral ? "central" : "forward";
}
const char* LossToString(Loss l) {
  return l == Loss::kNone ? "none" : l == Loss::kHuber ? "huber" : "cauchy";
}
const char* DataKindToString(DataKind k) {
  switch (k) {
    case DataKind::kMonitor:
      return "monitor";
    case DataKind::kLoop:
      return "loop";
    case DataKind::kMarkers:
      return "markers";
    case DataKind::kSurface:
      break;
  }
  return "surface";
}

namespace {

std::string Resolve(const std::string& base_dir, const std::string& p) {
  if (p.empty() || fs::path(p).is_absolute() || base_dir.empty()) return p;
  return (fs::path(base_dir) / p).lexically_normal().string();
}

template <typename E, size_t N>
E Choice(const Node& n, const char* const (&names)[N], const E (&values)[N]) {
  const std::string s = n.String();
  std::string list;
  for (size_t i = 0; i < N; ++i) {
    if (s == names[i]) return values[i];
    list += (i ? ", " : "") + std::string(names[i]);
  }
  n.Fail("expected one of " + list + ", got \"" + s + "\"");
}

// One column of a curve file by its full header cell or its name, or -1.
int FindColumn(const data_io::Curve& c, const std::string& name) {
  const int i = c.Column(name);
  if (i >= 0) return i;
  // "lungs.volume_m3" is stored as name "lungs.volume", unit m3.
  const size_t u = name.rfind('_');
  return u == std::string::npos ? -1 : c.Column(name.substr(0, u));
}

ParameterSpec ReadParameter(const Node& n) {
  n.Keys({"name", "pointers", "mode", "start", "lower", "upper", "transform"});
  ParameterSpec p;
  p.pointer_field = n.pointer();
  p.name = n.Required("name").String();
  if (p.name.empty()) n.Child("name").Fail("a parameter needs a non-empty name");
  const Node ptrs = n.Required("pointers");
  if (ptrs.ArraySize() == 0) ptrs.Fail("at least one pointer is required");
  for (size_t i = 0; i < ptrs.ArraySize(); ++i) p.pointers.push_back(ptrs.At(i).String());
  if (auto m = n.Optional("mode"))
    p.mode = Choice(*m, {"value", "factor"}, {ParameterMode::kValue, ParameterMode::kFactor});
  if (auto t = n.Optional("transform"))
    p.transform =
        Choice(*t, {"log", "logit", "identity"}, {Transform::kLog, Transform::kLogit, Transform::kIdentity});
  p.start = n.Required("start").Number();
  p.lower = n.Required("lower").Number();
  p.upper = n.Required("upper").Number();
  if (!(p.lower < p.upper))
    n.Fail("lower (" + Node::Format(p.lower) + ") must be below upper (" + Node::Format(p.upper) + ")");
  if (!(p.start >= p.lower && p.start <= p.upper))
    n.Child("start").Fail("the start " + Node::Format(p.start) + " is outside the bounds [" +
                          Node::Format(p.lower) + ", " + Node::Format(p.upper) + "]");
  if (p.transform == Transform::kLog && !(p.lower > 0))
    n.Child("lower").Fail(
        "the log transform needs lower > 0 (use \"transform\": \"identity\" for quantities that may be 0)");
  if (p.transform == Transform::kLogit && !(p.start > p.lower && p.start < p.upper))
    n.Child("start").Fail("the logit transform needs the start strictly inside the bounds");
  return p;
}

DataItem ReadData(const Node& n, size_t index, const std::string& base_dir) {
  DataItem d;
  d.field = n.pointer();
  d.name = "data[" + std::to_string(index) + "]";
  n.ExpectObject();
  const std::string kind = n.Required("kind").String();
  if (kind == "monitor") {
    n.Keys({"kind", "name", "file", "columns", "measured", "sigma", "relative"});
    d.kind = DataKind::kMonitor;
  } else if (kind == "loop") {
    n.Keys({"kind", "name", "file", "x", "y", "sigma_x", "sigma_y"});
    d.kind = DataKind::kLoop;
  } else if (kind == "markers") {
    n.Keys({"kind", "name", "file", "placement", "sigma_m"});
    d.kind = DataKind::kMarkers;
  } else if (kind == "surface") {
    n.Keys({"kind", "name", "file", "region", "time_s", "sigma_m"});
    d.kind = DataKind::kSurface;
  } else {
    n.Child("kind").Fail("expected monitor, loop, markers or surface, got \"" + kind + "\"");
  }
  if (auto nm = n.Optional("name")) d.name = nm->String();
  d.file = Resolve(base_dir, n.Required("file").String());
  // Errors of the readers name the data file; say where it was named too.
  auto read = [&](const Node& where, auto&& reader) {
    try {
      return reader();
    } catch (const IoError& e) {
      throw IoError(n.file(), where.pointer(), e.what());
    }
  };
  if (d.kind == DataKind::kMarkers) {
    d.sigma_m = n.Required("sigma_m").Positive();
    const Node placement = n.Required("placement");
    const std::string map_file = Resolve(base_dir, placement.String());
    d.placement = read(placement, [&] { return registration::ReadPlacementMap(map_file); });
    d.markers = read(n.Child("file"), [&] { return data_io::ReadMarkers(d.file); });
    if (d.markers.frames() < 1) n.Child("file").Fail(d.file + ": no frames");
    if (d.markers.frames() > 1 && !(d.markers.rate_hz > 0))
      n.Child("file").Fail(d.file + ": the sampling rate must be positive to time the frames");
    return d;
  }
  if (d.kind == DataKind::kSurface) {
    d.sigma_m = n.Required("sigma_m").Positive();
    d.region = n.Required("region").String();
    d.surface_time_s = n.Required("time_s").Number();
    const data_io::Mesh mesh = read(n.Child("file"), [&] { return data_io::ReadMesh(d.file).InMetres(); });
    if (mesh.V.rows() < 1) n.Child("file").Fail(d.file + ": the surface has no points");
    if (mesh.V.rows() > 1000000)
      n.Child("file").Fail(d.file + ": " + std::to_string(mesh.V.rows()) +
                           " points is more than a calibration takes (10^6); decimate the surface");
    d.points_m = mesh.V;
    return d;
  }
  data_io::Curve curve;
  try {
    curve = data_io::ReadCurveCsv(d.file);
  } catch (const IoError& e) {
    throw IoError(n.file(), n.Child("file").pointer(), e.what());
  }
  if (curve.rows() < 2) n.Child("file").Fail(d.file + ": at least 2 rows are required");
  auto column = [&](const std::string& name, const Node& where) {
    const int c = FindColumn(curve, name);
    if (c < 0) where.Fail(d.file + ": no column \"" + name + "\"");
    return curve.values.col(c);
  };
  if (d.kind == DataKind::kMonitor) {
    const Node sigma = n.Required("sigma");
    if (sigma.is_string()) {
      // A column of the file: one sigma per row (error bars that vary).
      d.sigma_per_row = column(sigma.String(), sigma);
      for (int i = 0; i < curve.rows(); ++i)
        if (!(d.sigma_per_row(i) > 0) || !std::isfinite(d.sigma_per_row(i)))
          sigma.Fail(d.file + ": row " + std::to_string(i + 1) + ": sigma must be positive and finite");
      d.sigma = d.sigma_per_row.maxCoeff();
    } else {
      d.sigma = sigma.Positive();
    }
    if (auto r = n.Optional("relative")) d.relative = r->Bool();
    const Node cols = n.Required("columns");
    cols.ExpectObject();
    if (cols.json().empty()) cols.Fail("at least one column is required");
    for (auto it = cols.json().begin(); it != cols.json().end(); ++it)
      if (it.key() != "comment") d.columns.emplace_back(it.key(), cols.Child(it.key()).Number());
    const int t = FindColumn(curve, "time_s");
    if (t < 0 || curve.si_units[t] != "s")
      n.Child("file").Fail(d.file + ": a time column \"time_s\" is required");
    d.time_s = curve.values.col(t);
    for (int i = 1; i < curve.rows(); ++i)
      if (!(d.time_s(i) > d.time_s(i - 1)))
        n.Child("file").Fail(d.file + ": times must increase (row " + std::to_string(i + 1) + ")");
    if (auto m = n.Optional("measured")) {
      d.measured = column(m->String(), *m);
    } else if (curve.names.size() == 2) {
      d.measured = curve.values.col(1 - t);
    } else {
      d.measured = Eigen::VectorXd::Zero(curve.rows());
      for (const auto& [name, c] : d.columns) d.measured += c * column(name, cols.Child(name));
    }
  } else {
    d.x_column = n.Required("x").String();
    d.y_column = n.Required("y").String();
    d.sigma_x = n.Required("sigma_x").Positive();
    d.sigma_y = n.Required("sigma_y").Positive();
    d.x_measured = column(d.x_column, n.Child("x"));
    d.y_measured = column(d.y_column, n.Child("y"));
    if (curve.rows() < 3) n.Child("file").Fail(d.file + ": a loop needs at least 3 points");
  }
  return d;
}

}  // namespace

CalibrationConfig ParseCalibrationConfig(const std::string& json_text, const std::string& name,
                                         const std::string& base_dir) {
  const Json j = data_io::strict_json::ParseJson(json_text, name);
  CalibrationConfig c;
  c.source = name;
  const Node root(j, "", &c.source);
  root.Keys({"format", "version", "description", "scene", "simulation", "parameters", "data", "solver",
             "alignment"});
  data_io::strict_json::CheckFormatHeader(root, "respira-calibration", 1);
  c.scene_path = Resolve(base_dir, root.Required("scene").String());
  const Node sim = root.Required("simulation");
  sim.Keys({"duration_s", "time_step_s"});
  c.duration_s = sim.Required("duration_s").Positive();
  c.time_step_s = sim.Required("time_step_s").Positive();
  if (c.duration_s / c.time_step_s > 1e8) sim.Fail("duration_s / time_step_s is absurdly large");
  const Node params = root.Required("parameters");
  if (params.ArraySize() == 0) params.Fail("at least one parameter is required");
  for (size_t i = 0; i < params.ArraySize(); ++i) {
    c.parameters.push_back(ReadParameter(params.At(i)));
    for (size_t k = 0; k < i; ++k)
      if (c.parameters[k].name == c.parameters[i].name)
        params.At(i).Child("name").Fail("duplicate parameter name \"" + c.parameters[i].name + "\"");
  }
  const Node data = root.Required("data");
  if (data.ArraySize() == 0) data.Fail("at least one data item is required");
  for (size_t i = 0; i < data.ArraySize(); ++i) c.data.push_back(ReadData(data.At(i), i, base_dir));
  if (auto s = root.Optional("solver")) {
    s->Keys({"derivatives", "max_iterations", "loss", "loss_scale", "function_tolerance",
             "gradient_tolerance", "parameter_tolerance", "bootstrap_resamples", "bootstrap_seed",
             "threads"});
    SolverSettings& o = c.solver;
    if (auto d = s->Optional("derivatives"))
      o.derivatives = Choice(*d, {"exact", "central", "forward"},
                             {Derivatives::kExact, Derivatives::kCentral, Derivatives::kForward});
    if (auto m = s->Optional("max_iterations")) o.max_iterations = static_cast<int>(m->Integer(0, 100000));
    if (auto l = s->Optional("loss"))
      o.loss = Choice(*l, {"none", "huber", "cauchy"}, {Loss::kNone, Loss::kHuber, Loss::kCauchy});
    if (auto v = s->Optional("loss_scale")) o.loss_scale = v->Positive();
    if (auto v = s->Optional("function_tolerance")) o.function_tolerance = v->Positive();
    if (auto v = s->Optional("gradient_tolerance")) o.gradient_tolerance = v->Positive();
    if (auto v = s->Optional("parameter_tolerance")) o.parameter_tolerance = v->Positive();
    if (auto v = s->Optional("bootstrap_resamples"))
      o.bootstrap_resamples = static_cast<int>(v->Integer(0, 100000));
    if (auto v = s->Optional("bootstrap_seed"))
      o.bootstrap_seed = static_cast<unsigned>(v->Integer(0, 4294967295LL));
    if (auto v = s->Optional("threads")) o.threads = static_cast<int>(v->Integer(1, 1024));
  }
  if (auto a = root.Optional("alignment")) {
    a->Keys({"warm_up_cycles", "time_offset_s"});
    if (auto w = a->Optional("warm_up_cycles"))
      c.alignment.warm_up_cycles = static_cast<int>(w->Integer(0, 1000));
    if (auto t = a->Optional("time_offset_s")) {
      if (t->json().is_object()) {
        // Fitted: a parameter of the fit (identity transform, seconds).
        t->Keys({"start", "lower", "upper"});
        ParameterSpec p;
        p.name = "time_offset_s";
        p.pointer_field = t->pointer();
        p.transform = Transform::kIdentity;
        p.target = ParameterTarget::kTimeOffset;
        p.start = t->Required("start").Number();
        p.lower = t->Required("lower").Number();
        p.upper = t->Required("upper").Number();
        if (!(p.lower < p.upper))
          t->Fail("lower (" + Node::Format(p.lower) + ") must be below upper (" + Node::Format(p.upper) +
                  ")");
        if (!(p.start >= p.lower && p.start <= p.upper))
          t->Child("start").Fail("the start " + Node::Format(p.start) + " is outside the bounds [" +
                                 Node::Format(p.lower) + ", " + Node::Format(p.upper) + "]");
        for (const ParameterSpec& q : c.parameters)
          if (q.name == p.name)
            t->Fail("a scene parameter is already called \"time_offset_s\", the name of the fitted offset");
        c.parameters.push_back(p);
        c.alignment.fit_time_offset = true;
      } else {
        c.alignment.time_offset_s = t->Number();
      }
    }
  }
  return c;
}

CalibrationConfig LoadCalibrationConfig(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError(path, "", "cannot open the calibration file");
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  if (size > (64 << 20)) throw IoError(path, "", "file too large for a calibration configuration");
  in.seekg(0);
  std::stringstream s;
  s << in.rdbuf();
  return ParseCalibrationConfig(s.str(), path, fs::path(path).parent_path().string());
}

}  // namespace respira::calibration
