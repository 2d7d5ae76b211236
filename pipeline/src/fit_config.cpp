// LoadFitConfig: the strict reader of the respira-fit format (fit_config.h,
// docs/FIT_FORMAT.md). It uses the scene loader's JSON node (file + pointer in
// every error) so that fit errors read like scene and calibration errors.
#include "respira/pipeline/fit_config.h"

#include <filesystem>
#include <fstream>
#include <sstream>

#include "respira/data_io/error.h"
#include "respira/data_io/json_node.h"

namespace respira::pipeline {

namespace {

namespace fs = std::filesystem;
using data_io::IoError;
using data_io::strict_json::Node;

std::string ReadText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError(path, "", "cannot open the fit configuration");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// A file named at `n`: resolved against base_dir, and it must exist.
std::string InputFile(const Node& n, const std::string& base_dir) {
  const std::string text = n.String();
  if (text.empty()) n.Fail("expected a file name, got an empty string");
  fs::path p(text);
  if (p.is_relative()) p = fs::path(base_dir) / p;
  p = p.lexically_normal();
  std::error_code ec;
  if (!fs::is_regular_file(p, ec)) n.Fail("no such file: " + p.string());
  return p.string();
}

std::vector<int> Labels(const Node& n) {
  std::vector<int> out;
  const size_t count = n.ArraySize();
  if (count == 0) n.Fail("expected at least one label");
  for (size_t i = 0; i < count; ++i)
    out.push_back(static_cast<int>(n.At(i).Integer(-2147483647, 2147483647)));
  return out;
}

bool IsStageReference(const std::string& s) {
  return s.size() > 1 && s[0] == '@' && s.find('/') != std::string::npos;
}

// The calibration body's file keys (docs/CALIBRATION_FORMAT.md).
bool IsFileKey(const std::string& key) { return key == "scene" || key == "file" || key == "placement"; }

// Visits every string under a file key of the calibration body.
template <typename F>
void ForEachFileString(nlohmann::json& j, const std::string& pointer, F&& f) {
  if (j.is_object()) {
    for (auto it = j.begin(); it != j.end(); ++it) {
      const std::string child = pointer + "/" + data_io::strict_json::EscapePointerToken(it.key());
      if (it.value().is_string() && IsFileKey(it.key()))
        f(it.value(), child);
      else
        ForEachFileString(it.value(), child, f);
    }
  } else if (j.is_array()) {
    for (size_t i = 0; i < j.size(); ++i) ForEachFileString(j[i], pointer + "/" + std::to_string(i), f);
  }
}

const char* const kStages[] = {"import", "register", "rest_shape", "calibrate", "simulate", "report"};

}  // namespace

FitConfig ParseFitConfig(const std::string& text, const std::string& name, const std::string& base_dir) {
  FitConfig c;
  c.source = name;
  c.base_dir = base_dir;
  c.json = data_io::strict_json::ParseJson(text, name);
  const Node root(c.json, "", &c.source);
  root.Keys({"format", "version", "description", "subject", "model", "registration", "rest_shape",
             "calibration", "simulation", "report"});
  data_io::strict_json::CheckFormatHeader(root, "respira-fit", 1);

  // ---- subject
  const Node subject = root.Required("subject");
  subject.Keys({"id", "markers", "mri", "surfaces", "curves"});
  c.subject_id = subject.Required("id").String();
  if (c.subject_id.empty() || c.subject_id.find_first_of("/\\ \t\n") != std::string::npos)
    subject.Child("id").Fail("expected a non-empty id without slashes or white space");
  const Node markers = subject.Required("markers");
  markers.Keys({"file", "placement", "frame", "marker_sigma_mm", "marker_radius_mm", "track"});
  c.markers.file = InputFile(markers.Required("file"), base_dir);
  const Node placement = markers.Required("placement");
  c.markers.placement = placement.String() == "auto" ? "auto" : InputFile(placement, base_dir);
  if (auto f = markers.Optional("frame")) {
    if (f->is_number())
      c.markers.frame = std::to_string(f->Integer(0, 1 << 30));
    else
      c.markers.frame = f->String();
  }
  if (auto s = markers.Optional("marker_sigma_mm")) c.markers.marker_sigma_mm = s->Positive();
  c.registration_marker_sigma_mm = c.markers.marker_sigma_mm;
  if (auto r = markers.Optional("marker_radius_mm")) c.markers.marker_radius_mm = r->NonNegative();
  if (auto t = markers.Optional("track")) c.markers.track = t->Bool();
  if (auto mri = subject.Optional("mri")) {
    mri->Keys(
        {"file", "label_lung", "label_abdomen", "threshold", "phase_times_s", "reference_phase", "frame"});
    if (auto fr = mri->Optional("frame")) {
      const std::string frame = fr->String();
      if (frame != "mri" && frame != "markers")
        fr->Fail("expected \"mri\" or \"markers\", got \"" + frame + "\"");
      c.mri.in_marker_frame = frame == "markers";
    }
    c.mri.file = InputFile(mri->Required("file"), base_dir);
    const bool has_threshold = mri->Has("threshold") && !mri->json()["threshold"].is_null();
    if (has_threshold) {
      c.mri.threshold = mri->Child("threshold").Number();
      if (mri->Has("label_lung")) mri->Child("label_lung").Fail("give labels or a threshold, not both");
      if (mri->Has("label_abdomen")) mri->Child("label_abdomen").Fail("give labels or a threshold, not both");
    } else {
      c.mri.label_lung = Labels(mri->Required("label_lung"));
      c.mri.label_abdomen = Labels(mri->Required("label_abdomen"));
    }
    if (auto t = mri->Optional("phase_times_s")) {
      const size_t n = t->ArraySize();
      for (size_t i = 0; i < n; ++i) {
        c.mri.phase_times_s.push_back(t->At(i).Number());
        if (i > 0 && !(c.mri.phase_times_s[i] > c.mri.phase_times_s[i - 1]))
          t->At(i).Fail("phase times must increase");
      }
    }
    if (auto r = mri->Optional("reference_phase")) {
      c.mri.reference_phase = static_cast<int>(r->Integer(0, 100000));
      if (!c.mri.phase_times_s.empty() &&
          c.mri.reference_phase >= static_cast<int>(c.mri.phase_times_s.size()))
        r->Fail("reference phase " + std::to_string(c.mri.reference_phase) + " but only " +
                std::to_string(c.mri.phase_times_s.size()) + " phase time(s)");
    }
  }
  if (auto surfaces = subject.Optional("surfaces")) {
    for (size_t i = 0, n = surfaces->ArraySize(); i < n; ++i) {
      const Node s = surfaces->At(i);
      s.Keys({"file", "region", "frame"});
      FitSurface f;
      f.file = InputFile(s.Required("file"), base_dir);
      f.region = s.Required("region").String();
      if (auto fr = s.Optional("frame")) {
        const std::string frame = fr->String();
        if (frame != "mri" && frame != "markers")
          fr->Fail("expected \"mri\" or \"markers\", got \"" + frame + "\"");
        f.in_marker_frame = frame == "markers";
      }
      c.surfaces.push_back(f);
    }
  }
  if (auto curves = subject.Optional("curves")) {
    for (size_t i = 0, n = curves->ArraySize(); i < n; ++i) {
      const Node k = curves->At(i);
      k.Keys({"file"});
      c.curves.push_back(InputFile(k.Required("file"), base_dir));
    }
  }

  // ---- model
  const Node model = root.Required("model");
  model.Keys({"scene", "phantom", "options"});
  if (model.Has("scene") == model.Has("phantom")) model.Fail("give exactly one of \"scene\" and \"phantom\"");
  if (auto s = model.Optional("scene")) {
    c.model.scene = InputFile(*s, base_dir);
    if (model.Has("options")) model.Child("options").Fail("\"options\" go with a \"phantom\"");
  } else {
    c.model.phantom = model.Child("phantom").String();
    if (c.model.phantom != "trunk")
      model.Child("phantom").Fail("expected \"trunk\", got \"" + c.model.phantom + "\"");
    if (auto o = model.Optional("options")) {
      o->Keys({"mesh_size_mm", "period_s", "contraction_s", "relaxation_s", "duration_s"});
      if (auto v = o->Optional("mesh_size_mm")) c.model.mesh_size_mm = v->Positive();
      if (auto v = o->Optional("period_s")) c.model.period_s = v->Positive();
      if (auto v = o->Optional("contraction_s")) c.model.contraction_s = v->Positive();
      if (auto v = o->Optional("relaxation_s")) c.model.relaxation_s = v->Positive();
      if (auto v = o->Optional("duration_s")) c.model.duration_s = v->Positive();
    }
  }

  // ---- stage options
  if (auto r = root.Optional("registration")) {
    r->Keys({"marker_sigma_mm", "accept_poor_fit"});
    if (auto s = r->Optional("marker_sigma_mm")) c.registration_marker_sigma_mm = s->Positive();
    if (auto a = r->Optional("accept_poor_fit")) c.accept_poor_fit = a->Bool();
  }
  if (auto r = root.Optional("rest_shape")) {
    r->Keys({"posture"});
    if (auto p = r->Optional("posture")) {
      c.rest_shape_posture = p->String();
      if (c.rest_shape_posture != "none" && c.rest_shape_posture != "supine" &&
          c.rest_shape_posture != "upright")
        p->Fail("expected none, supine or upright, got \"" + c.rest_shape_posture + "\"");
    }
  }
  if (auto cal = root.Optional("calibration")) {
    cal->ExpectObject();
    c.calibration = cal->json();
    // Its own keys are checked by the calibration reader when the stage runs
    // (the scene it names does not exist yet); the files are checked here.
    ForEachFileString(c.calibration, "/calibration", [&](nlohmann::json& value, const std::string& pointer) {
      const std::string s = value.get<std::string>();
      const Node n(value, pointer, &c.source);
      if (IsStageReference(s)) {
        const std::string stage = s.substr(1, s.find('/') - 1);
        bool known = false;
        for (const char* k : kStages) known = known || stage == k;
        if (!known || stage == "calibrate" || stage == "simulate" || stage == "report")
          n.Fail("\"@" + stage + "/...\" does not name an earlier stage (import, register, rest_shape)");
      } else {
        InputFile(n, base_dir);
      }
    });
  }
  if (auto s = root.Optional("simulation")) {
    s->Keys({"duration_s", "time_step_s", "frames_at_phases", "frame_every_n_steps"});
    if (auto v = s->Optional("duration_s")) c.simulation.duration_s = v->Positive();
    if (auto v = s->Optional("time_step_s")) c.simulation.time_step_s = v->Positive();
    if (auto v = s->Optional("frames_at_phases")) v->Bool();
    if (auto v = s->Optional("frame_every_n_steps"))
      c.simulation.frame_every_n_steps = static_cast<int>(v->Integer(0, 1 << 30));
  }
  if (auto r = root.Optional("report")) {
    r->Keys({"title"});
    if (auto t = r->Optional("title")) c.report_title = t->String();
  }
  if (c.report_title.empty()) c.report_title = c.subject_id;
  return c;
}

FitConfig LoadFitConfig(const std::string& path) {
  const fs::path abs = fs::absolute(path).lexically_normal();
  return ParseFitConfig(ReadText(abs.string()), abs.string(), abs.parent_path().string());
}

std::vector<std::string> FitConfig::InputFiles() const {
  std::vector<std::string> files{markers.file};
  if (markers.placement != "auto") files.push_back(markers.placement);
  if (mri.IsSet()) files.push_back(mri.file);
  for (const auto& s : surfaces) files.push_back(s.file);
  for (const auto& k : curves) files.push_back(k);
  if (!model.scene.empty()) files.push_back(model.scene);
  nlohmann::json body = calibration;
  ForEachFileString(body, "/calibration", [&](nlohmann::json& value, const std::string&) {
    const std::string s = value.get<std::string>();
    if (IsStageReference(s)) return;
    fs::path p(s);
    if (p.is_relative()) p = fs::path(base_dir) / p;
    files.push_back(p.lexically_normal().string());
  });
  return files;
}

nlohmann::json ResolveCalibrationBody(const FitConfig& config, const std::string& run_dir) {
  nlohmann::json body = config.calibration;
  ForEachFileString(body, "/calibration", [&](nlohmann::json& value, const std::string&) {
    const std::string s = value.get<std::string>();
    fs::path p;
    if (IsStageReference(s))
      p = fs::absolute(fs::path(run_dir) / s.substr(1));
    else if (fs::path(s).is_relative())
      p = fs::path(config.base_dir) / s;
    else
      p = s;
    value = p.lexically_normal().string();
  });
  return body;
}

}  // namespace respira::pipeline
