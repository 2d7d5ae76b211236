// The subject scene writer: see respira/registration/subject_scene.h.
#include "respira/registration/subject_scene.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iterator>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <set>

#include "mesh_self_intersection.h"
#include "respira/data_io/atomic_file.h"
#include "respira/data_io/error.h"
#include "respira/data_io/mesh_io.h"
#include "respira/data_io/scene.h"
#include "respira/registration/transform_estimation.h"
#include "respira/sim/contact.h"

namespace respira::registration {

namespace {

namespace fs = std::filesystem;
// ordered_json keeps the generic scene's key order, so the two files diff well.
using Json = nlohmann::ordered_json;

// The similarity of `from` onto `to` (Umeyama, transform_estimation.h) and
// its RMS residual in metres.
Eigen::Matrix4d FitSimilarity(const Eigen::Matrix3Xd& from, const Eigen::Matrix3Xd& to, double* rms_m) {
  const Similarity S = EstimateSimilarityUmeyama(from, to, Eigen::VectorXd(), true);
  *rms_m = 0.0;
  for (Eigen::Index i = 0; i < from.cols(); ++i) *rms_m += (S.Apply(from.col(i)) - to.col(i)).squaredNorm();
  *rms_m = from.cols() > 0 ? std::sqrt(*rms_m / static_cast<double>(from.cols())) : 0.0;
  return S.ToMatrix();
}

Eigen::Vector3d Apply(const Eigen::Matrix4d& T, const Eigen::Vector3d& p) {
  return T.topLeftCorner<3, 3>() * p + T.topRightCorner<3, 1>();
}
// The scale s of a similarity [s R | t].
double ScaleOf(const Eigen::Matrix4d& T) {
  return std::cbrt(std::abs(T.topLeftCorner<3, 3>().determinant()));
}
Eigen::Matrix3d RotationOf(const Eigen::Matrix4d& T) { return T.topLeftCorner<3, 3>() / ScaleOf(T); }

Json ToJson(const Eigen::Vector3d& v) { return Json::array({v.x(), v.y(), v.z()}); }
Eigen::Vector3d FromJson(const Json& j) {
  return Eigen::Vector3d(j.at(0).get<double>(), j.at(1).get<double>(), j.at(2).get<double>());
}

// Selections that name elements by coordinates (docs/SCENE_FORMAT.md).
bool IsGeometricSelection(const Json& selection) {
  if (!selection.is_object()) return false;
  for (const char* key : {"within_sphere", "within_box", "above_z_m", "below_z_m"})
    if (selection.contains(key)) return true;
  return false;
}

// Region r's mesh in local indices, positions from x (3 by #elements).
data_io::Mesh RegionMesh(const sim::Model<double>& model, int r, const sim::Matrix3X<double>& x,
                         const std::map<sim::Index, int>& local) {
  const sim::Region<double>& region = model.regions[static_cast<size_t>(r)];
  data_io::Mesh mesh;
  mesh.V.resize(static_cast<Eigen::Index>(region.elements.size()), 3);
  for (size_t i = 0; i < region.elements.size(); ++i)
    mesh.V.row(static_cast<Eigen::Index>(i)) = x.col(region.elements[i]).transpose();
  mesh.F.resize(region.triangles.rows(), 3);
  for (Eigen::Index f = 0; f < region.triangles.rows(); ++f)
    for (int k = 0; k < 3; ++k) mesh.F(f, k) = local.at(region.triangles(f, k));
  return mesh;
}

double MeanEdge(const data_io::Mesh& m) {
  double sum = 0;
  for (Eigen::Index f = 0; f < m.F.rows(); ++f)
    for (int k = 0; k < 3; ++k) sum += (m.V.row(m.F(f, k)) - m.V.row(m.F(f, (k + 1) % 3))).norm();
  return m.F.rows() > 0 ? sum / (3.0 * static_cast<double>(m.F.rows())) : 0.0;
}

// A bound on the distance between triangles f and g of m: the smallest
// distance of a corner of one to the other triangle (exact unless edges
// cross, which self-intersection already reports).
double TriangleGap(const data_io::Mesh& m, Eigen::Index f, Eigen::Index g) {
  double gap = std::numeric_limits<double>::infinity();
  for (const auto& [a, b] : {std::pair<Eigen::Index, Eigen::Index>{f, g}, {g, f}})
    for (int k = 0; k < 3; ++k)
      gap = std::min(
          gap, sim::ClosestPointOnTriangle(m.V.row(m.F(a, k)).transpose(), m.V.row(m.F(b, 0)).transpose(),
                                           m.V.row(m.F(b, 1)).transpose(), m.V.row(m.F(b, 2)).transpose())
                   .distance_m);
  return gap;
}

class SubjectSceneWriter {
 public:
  SubjectSceneWriter(std::string generic_path, const sim::Matrix3X<double>& x_subject,
                     const Eigen::Matrix4d& similarity, std::string dir, const SubjectSceneOptions& options)
      : path_(std::move(generic_path)),
        x_(x_subject),
        S_(similarity),
        dir_(std::move(dir)),
        options_(options) {}

  SubjectSceneReport Write() {
    const std::string text = data_io::ReadFileToString(path_, std::size_t(256) << 20);
    try {
      scene_ = Json::parse(text);
    } catch (const Json::exception& e) {
      throw data_io::IoError(path_, "", std::string("invalid JSON: ") + e.what());
    }
    LoadGenericWithProbes();
    CheckPositions();
    data_io::MakeDirectories(dir_);
    s_ = ScaleOf(S_);
    R_ = RotationOf(S_);
    if (!(s_ > 0) || !R_.allFinite() || (R_.transpose() * R_ - Eigen::Matrix3d::Identity()).norm() > 1e-6)
      throw data_io::IoError(path_, "similarity",
                             "the generic -> subject transform is not a similarity [s R | t]");
    WriteRegions();
    RewriteJoints();
    RewriteLinks();
    RewriteLoadsAndConstraints();
    RewriteMonitors();
    if (scene_.contains("output")) {
      scene_.erase("output");
      report_.rederived.push_back("/output: dropped (the caller chooses the run directory)");
    }
    std::string description = "respira register: the subject scene of " +
                              fs::path(path_).filename().string() +
                              " (same arrays, names, parameters and mesh vertex order; geometry re-derived)";
    if (scene_.contains("description") && scene_["description"].is_string())
      description += ". Generic scene: " + scene_["description"].get<std::string>();
    scene_["description"] = description;
    report_.scene_path = (fs::path(dir_) / "scene.json").string();
    data_io::WriteFileAtomically(report_.scene_path, scene_.dump(1) + "\n");
    if (options_.load_back) {
      try {
        data_io::LoadScene(report_.scene_path);
      } catch (const data_io::IoError& e) {
        report_.problems.push_back(std::string("the subject scene does not load: ") + e.what());
      }
    }
    return std::move(report_);
  }

 private:
  // Loads the generic scene as `respira simulate` does, with one zero
  // "probe" force per coordinate selection appended to the loads: the scene
  // loader then evaluates those selections itself (one place for their
  // semantics) and the probe's elements are the selection's.
  void LoadGenericWithProbes() {
    Json probed = scene_;
    std::set<std::string> names;
    if (probed.contains("loads") && probed["loads"].is_array())
      for (const Json& l : probed["loads"])
        if (l.is_object() && l.contains("name") && l["name"].is_string())
          names.insert(l["name"].get<std::string>());
    for (const char* section : {"loads", "constraints"}) {
      if (!scene_.contains(section) || !scene_[section].is_array()) continue;
      for (size_t i = 0; i < scene_[section].size(); ++i) {
        const Json& item = scene_[section][i];
        if (!item.is_object() || !item.contains("elements") || !IsGeometricSelection(item["elements"]))
          continue;
        std::string name = "subject-probe-" + std::to_string(probes_.size());
        while (names.count(name)) name += "x";
        names.insert(name);
        probes_.push_back({section, i, name});
        if (!probed.contains("loads")) probed["loads"] = Json::array();
        probed["loads"].push_back(Json{
            {"type", "local_force"}, {"name", name}, {"elements", item["elements"]}, {"force_N", {0, 0, 0}}});
      }
    }
    generic_ = data_io::ParseScene(probed.dump(), path_, fs::path(path_).parent_path().string()).model;
    local_.resize(generic_.regions.size());
    for (size_t r = 0; r < generic_.regions.size(); ++r)
      for (size_t i = 0; i < generic_.regions[r].elements.size(); ++i)
        local_[r].emplace(generic_.regions[r].elements[i], static_cast<int>(i));
  }

  void CheckPositions() const {
    if (x_.cols() != generic_.num_elements())
      throw data_io::IoError(path_, "x_subject",
                             "the subject positions have " + std::to_string(x_.cols()) +
                                 " elements, the generic model has " +
                                 std::to_string(generic_.num_elements()));
    if (!x_.allFinite())
      throw data_io::IoError(path_, "x_subject", "the subject positions are not all finite");
  }

  int RegionIndex(const std::string& name) const { return generic_.FindRegion(name); }

  // Meshes, bone transforms, layer offsets, drives and contraction directions.
  void WriteRegions() {
    Json& regions = scene_["regions"];
    const size_t n = generic_.regions.size();
    report_.region_transform.assign(n, Eigen::Matrix4d::Identity());
    report_.region_transform_rms_m.assign(n, 0.0);
    for (size_t r = 0; r < n; ++r) {
      const sim::Region<double>& region = generic_.regions[r];
      Json& item = regions[r];
      const std::string where = "/regions/" + std::to_string(r);
      const data_io::Mesh generic_mesh = RegionMesh(generic_, static_cast<int>(r), generic_.x, local_[r]);
      const data_io::Mesh mesh = RegionMesh(generic_, static_cast<int>(r), x_, local_[r]);
      CheckTriangles(region.name, generic_mesh, mesh);
      const std::string file = region.name + ".ply";
      const std::string mesh_path = (fs::path(dir_) / file).string();
      data_io::WriteMesh(mesh_path, mesh);
      report_.mesh_paths.push_back(mesh_path);
      item["mesh"] = Json{{"file", file}, {"units", "m"}};
      if (region.kind == sim::RegionKind::kRigid) {
        report_.region_transform[r] =
            FitSimilarity(generic_mesh.V.transpose(), mesh.V.transpose(), &report_.region_transform_rms_m[r]);
        RewriteDrive(&item, report_.region_transform[r], where);
      }
      if (item.contains("layer") && item["layer"].contains("offset_m")) {
        item["layer"].erase("offset_m");
        report_.rederived.push_back(where +
                                    "/layer/offset_m: dropped; each node keeps its rest distance to the "
                                    "subject surfaces it follows");
      }
      if (item.contains("contraction") && item["contraction"].contains("direction")) {
        item["contraction"]["direction"] = ToJson(R_ * FromJson(item["contraction"]["direction"]));
        report_.rederived.push_back(where + "/contraction/direction: rotated by the similarity");
      }
    }
  }

  void RewriteDrive(Json* item, const Eigen::Matrix4d& T, const std::string& where) {
    if (!item->contains("rigid") || !(*item)["rigid"].contains("drive")) return;
    Json& d = (*item)["rigid"]["drive"];
    const Eigen::Matrix3d R = RotationOf(T);
    d["pivot_m"] = ToJson(Apply(T, d.contains("pivot_m") ? FromJson(d["pivot_m"]) : Eigen::Vector3d::Zero()));
    if (d.contains("axis")) d["axis"] = ToJson((R * FromJson(d["axis"])).normalized());
    if (d.contains("translation_m"))
      d["translation_m"] = ToJson(ScaleOf(T) * (R * FromJson(d["translation_m"])));
    report_.rederived.push_back(where +
                                "/rigid/drive: pivot, axis and translation moved by the bone's transform");
  }

  // Inverted triangles (normal against the generic one turned by R) and new
  // self-intersections. Triangles already degenerate in the generic model (a
  // few layer nodes are placed off their mesh position at rest, folding the
  // layer there) have no orientation to keep and are not judged.
  void CheckTriangles(const std::string& name, const data_io::Mesh& generic, const data_io::Mesh& subject) {
    auto normal = [](const data_io::Mesh& m, Eigen::Index f) -> Eigen::Vector3d {
      const Eigen::Vector3d a = m.V.row(m.F(f, 0)), b = m.V.row(m.F(f, 1)), c = m.V.row(m.F(f, 2));
      return (b - a).cross(c - a);
    };
    std::vector<uint8_t> judged(static_cast<size_t>(generic.F.rows()), 0);
    int inverted = 0;
    Eigen::Index first = -1;
    for (Eigen::Index f = 0; f < subject.F.rows(); ++f) {
      const Eigen::Vector3d ng = normal(generic, f);
      const double edge2 = (generic.V.row(generic.F(f, 1)) - generic.V.row(generic.F(f, 0))).squaredNorm() +
                           (generic.V.row(generic.F(f, 2)) - generic.V.row(generic.F(f, 0))).squaredNorm();
      judged[static_cast<size_t>(f)] = ng.norm() > 1e-6 * edge2;
      if (judged[static_cast<size_t>(f)] && !(normal(subject, f).dot(R_ * ng) > 0) && inverted++ == 0)
        first = f;
    }
    if (inverted > 0)
      report_.problems.push_back("region '" + name + "': " + std::to_string(inverted) +
                                 " inverted or degenerate triangle(s) (first: " + std::to_string(first) +
                                 ")");
    if (!options_.check_self_intersections) return;
    auto judged_pairs = [&](const data_io::Mesh& m) {
      std::vector<std::pair<int, int>> pairs;
      for (const auto& p : internal::SelfIntersections(m.V, m.F))
        if (judged[static_cast<size_t>(p.first)] && judged[static_cast<size_t>(p.second)]) pairs.push_back(p);
      return pairs;
    };
    const auto subject_pairs = judged_pairs(subject), generic_pairs = judged_pairs(generic);
    std::vector<std::pair<int, int>> new_pairs, added;
    std::set_difference(subject_pairs.begin(), subject_pairs.end(), generic_pairs.begin(),
                        generic_pairs.end(), std::back_inserter(new_pairs));
    // Triangles that nearly touch in the generic mesh (closer than 2% of the
    // mean edge: a fold of the generic layer) may cross after any warp: that
    // is the generic model's, not the registration's.
    const double near_m = 0.02 * MeanEdge(generic);
    for (const auto& p : new_pairs)
      if (!(TriangleGap(generic, p.first, p.second) < near_m)) added.push_back(p);
    if (!added.empty())
      report_.problems.push_back(
          "region '" + name + "': " + std::to_string(added.size()) +
          " pair(s) of intersecting triangles that do not intersect in the generic mesh "
          "(first: " +
          std::to_string(added[0].first) + " and " + std::to_string(added[0].second) + ")");
  }

  // A joint's anchor and axis by the transforms of its bones: the mean of the
  // two images, so that both bones meet there at rest.
  void RewriteJoints() {
    if (!scene_.contains("joints")) return;
    Json& joints = scene_["joints"];
    for (size_t j = 0; j < joints.size(); ++j) {
      Json& joint = joints[j];
      std::vector<Eigen::Matrix4d> T{
          report_.region_transform[static_cast<size_t>(RegionIndex(joint["region_a"].get<std::string>()))]};
      if (joint.contains("region_b"))
        T.push_back(
            report_.region_transform[static_cast<size_t>(RegionIndex(joint["region_b"].get<std::string>()))]);
      const Eigen::Vector3d anchor = FromJson(joint["anchor_m"]);
      Eigen::Vector3d a = Eigen::Vector3d::Zero(), axis = Eigen::Vector3d::Zero();
      for (const Eigen::Matrix4d& t : T) {
        a += Apply(t, anchor) / static_cast<double>(T.size());
        if (joint.contains("axis")) axis += RotationOf(t) * FromJson(joint["axis"]).normalized();
      }
      joint["anchor_m"] = ToJson(a);
      if (joint.contains("axis")) joint["axis"] = ToJson(axis.normalized());
    }
    if (!joints.empty())
      report_.rederived.push_back("/joints: " + std::to_string(joints.size()) +
                                  " anchor(s) and axes moved by their bones' transforms");
  }

  void RewriteLinks() {
    if (!scene_.contains("links")) return;
    int explicit_lengths = 0;
    for (Json& link : scene_["links"])
      if (link.contains("rest_length_m")) {
        link["rest_length_m"] = s_ * link["rest_length_m"].get<double>();
        ++explicit_lengths;
      }
    report_.rederived.push_back(
        "/links: rest lengths at the subject's rest distances" +
        (explicit_lengths > 0
             ? " (" + std::to_string(explicit_lengths) + " explicit rest_length_m scaled by the similarity)"
             : std::string()));
  }

  void RewriteLoadsAndConstraints() {
    for (const Probe& p : probes_) {
      Json& item = scene_[p.section][p.index];
      const std::string where = "/" + p.section + "/" + std::to_string(p.index) + "/elements";
      const sim::LocalForce* probe = nullptr;
      for (const sim::LocalForce& f : generic_.local_forces)
        if (f.name == p.name) probe = &f;
      int region = -1;
      if (item["elements"].contains("region")) {
        region = RegionIndex(item["elements"]["region"].get<std::string>());
      } else {
        for (size_t r = 0; r < generic_.regions.size() && region < 0; ++r) {
          bool all = true;
          for (sim::Index e : probe->elements) all = all && local_[r].count(e) > 0;
          if (all) region = static_cast<int>(r);
        }
        if (region < 0)
          throw data_io::IoError(
              path_, where,
              "a selection by coordinates without \"region\" spans several regions and cannot "
              "become a vertex list: give it a \"region\"");
      }
      std::vector<int> vertices;
      for (sim::Index e : probe->elements) vertices.push_back(local_[static_cast<size_t>(region)].at(e));
      std::sort(vertices.begin(), vertices.end());
      Json selection{{"region", generic_.regions[static_cast<size_t>(region)].name}, {"vertices", vertices}};
      if (item["elements"].contains("comment")) selection["comment"] = item["elements"]["comment"];
      item["elements"] = selection;
      report_.rederived.push_back(where + ": the coordinate selection is now its " +
                                  std::to_string(vertices.size()) + " vertices of region " +
                                  generic_.regions[static_cast<size_t>(region)].name);
    }
    auto rotate = [&](Json* item, const char* key, double scale) {
      if (item->contains(key)) (*item)[key] = ToJson(scale * (R_ * FromJson((*item)[key])));
    };
    if (scene_.contains("loads"))
      for (size_t i = 0; i < scene_["loads"].size(); ++i) {
        Json& l = scene_["loads"][i];
        rotate(&l, "force_N", 1.0);
        rotate(&l, "total_force_N", 1.0);
        if (l.contains("target_m")) {
          l["target_m"] = ToJson(Apply(S_, FromJson(l["target_m"])));
          report_.rederived.push_back("/loads/" + std::to_string(i) + "/target_m: moved by the similarity");
        }
      }
    if (scene_.contains("constraints"))
      for (Json& c : scene_["constraints"]) rotate(&c, "displacement_m", s_);
  }

  void RewriteMonitors() {
    if (!scene_.contains("monitors") || !scene_["monitors"].contains("track")) return;
    Json& track = scene_["monitors"]["track"];
    for (size_t i = 0; i < track.size(); ++i) {
      Json& t = track[i];
      if (!t.contains("nearest_to_m")) continue;
      const std::string name = t["name"].get<std::string>();
      sim::Index element = -1;
      for (const sim::TrackedElement& te : generic_.tracked)
        if (te.name == name) element = te.element;
      int region = t.contains("region") ? RegionIndex(t["region"].get<std::string>()) : -1;
      for (size_t r = 0; r < generic_.regions.size() && region < 0; ++r)
        if (local_[r].count(element)) region = static_cast<int>(r);
      Json replaced{{"name", name},
                    {"region", generic_.regions[static_cast<size_t>(region)].name},
                    {"vertex", local_[static_cast<size_t>(region)].at(element)}};
      if (t.contains("comment")) replaced["comment"] = t["comment"];
      t = replaced;
      report_.rederived.push_back("/monitors/track/" + std::to_string(i) +
                                  ": nearest_to_m is now the vertex it selected on the generic model");
    }
  }

  struct Probe {
    std::string section;
    size_t index;
    std::string name;
  };

  std::string path_;
  const sim::Matrix3X<double>& x_;
  Eigen::Matrix4d S_;
  std::string dir_;
  SubjectSceneOptions options_;
  Json scene_;
  sim::Model<double> generic_;
  std::vector<std::map<sim::Index, int>> local_;  // per region: element -> first mesh vertex
  std::vector<Probe> probes_;
  double s_ = 1.0;
  Eigen::Matrix3d R_ = Eigen::Matrix3d::Identity();
  SubjectSceneReport report_;
};

}  // namespace

bool SubjectSceneOptions::IsValid(std::string* /*error*/) const { return true; }

SubjectSceneReport WriteSubjectScene(const std::string& generic_scene_path,
                                     const sim::Matrix3X<double>& x_subject,
                                     const Eigen::Matrix4d& similarity, const std::string& subject_dir,
                                     const SubjectSceneOptions& options) {
  return SubjectSceneWriter(generic_scene_path, x_subject, similarity, subject_dir, options).Write();
}

}  // namespace respira::registration
