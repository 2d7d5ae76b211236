// Placement maps and reference frames: see respira/registration/placement.h.
#include "respira/registration/placement.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <set>

#include "respira/data_io/atomic_file.h"
#include "respira/data_io/error.h"
#include "respira/sim/contact.h"
// The scene loader's strict JSON accessors (file + JSON pointer in every error).
#include "respira/data_io/json_node.h"

namespace respira::registration {

namespace {

using data_io::IoError;
using data_io::strict_json::Json;
using data_io::strict_json::Node;

constexpr const char* kFormat = "respira-marker-placement";
constexpr int kVersion = 1;

std::string RegionList(const sim::Model<double>& model) {
  std::string s;
  for (const auto& r : model.regions) s += (s.empty() ? "" : ", ") + r.name;
  return s;
}

}  // namespace

PlacementMap ParsePlacementMap(const std::string& json_text, const std::string& name) {
  const Json j = data_io::strict_json::ParseJson(json_text, name);  // strict: duplicate keys refused
  const Node root(j, "", &name);
  root.Keys({"format", "version", "description", "markers"});
  data_io::strict_json::CheckFormatHeader(root, kFormat, kVersion);
  PlacementMap map;
  map.source = name;
  const Node markers = root.Required("markers");
  std::map<std::string, std::string> seen;
  for (size_t i = 0; i < markers.ArraySize(); ++i) {
    const Node m = markers.At(i);
    m.Keys({"label", "region", "point_m", "vertex"});
    PlacementEntry e;
    e.pointer = m.pointer();
    const Node label = m.Required("label");
    e.label = label.String();
    while (!e.label.empty() && (e.label.back() == ' ' || e.label.back() == '\t')) e.label.pop_back();
    if (e.label.empty() || e.label.size() > 64) label.Fail("a label must have 1 to 64 characters");
    if (seen.count(e.label)) label.Fail("label \"" + e.label + "\" is already placed by " + seen[e.label]);
    seen[e.label] = e.pointer;
    e.region = m.Required("region").String();
    if (m.Has("point_m") == m.Has("vertex")) m.Fail("give exactly one of \"point_m\" and \"vertex\"");
    if (auto p = m.Optional("point_m")) {
      e.has_point = true;
      e.point_m = p->Vector3();
    }
    if (auto v = m.Optional("vertex"))
      e.vertex = static_cast<int>(v->Integer(0, std::numeric_limits<int>::max()));
    map.markers.push_back(std::move(e));
  }
  return map;
}

PlacementMap ReadPlacementMap(const std::string& path) {
  return ParsePlacementMap(data_io::ReadFileToString(path, std::size_t(64) << 20), path);
}

Placement ResolvePlacement(const PlacementMap& map, const sim::Model<double>& model,
                           double max_projection_m) {
  Placement out;
  out.source = map.source;
  std::map<int, sim::SurfaceSearch> search;  // built on demand, one per region
  for (const PlacementEntry& e : map.markers) {
    const int r = model.FindRegion(e.region);
    if (r < 0)
      throw IoError(map.source, e.pointer + "/region",
                    "no region named \"" + e.region + "\" (regions: " + RegionList(model) + ")");
    const sim::Region<double>& region = model.regions[static_cast<size_t>(r)];
    MarkerCorrespondence c;
    c.label = e.label;
    c.region = r;
    double distance = 0.0;
    if (!e.has_point) {
      const int n = static_cast<int>(region.elements.size());
      if (e.vertex >= n)
        throw IoError(map.source, e.pointer + "/vertex",
                      "vertex " + std::to_string(e.vertex) + " out of range: region \"" + region.name +
                          "\" has " + std::to_string(n) + " vertices (0.." + std::to_string(n - 1) + ")");
      const sim::Index element = region.elements[static_cast<size_t>(e.vertex)];
      c.corners = {element, element, element};
      c.barycentric = Eigen::Vector3d(1, 0, 0);
    } else {
      if (region.triangles.rows() == 0)
        throw IoError(map.source, e.pointer + "/region", "region \"" + region.name + "\" has no triangles");
      auto it = search.find(r);
      if (it == search.end()) {
        it = search.emplace(r, sim::SurfaceSearch()).first;
        it->second.Build(model.x, region.triangles);
      }
      const sim::ClosestFeature f = it->second.Closest(e.point_m);
      distance = f.distance_m;
      if (!(distance <= max_projection_m))
        throw IoError(map.source, e.pointer + "/point_m",
                      "the point is " + Node::Format(1e3 * distance) + " mm from region \"" + region.name +
                          "\" (more than " + Node::Format(1e3 * max_projection_m) +
                          " mm: is it in the model's frame, in metres?)");
      for (int k = 0; k < 3; ++k) c.corners[static_cast<size_t>(k)] = region.triangles(f.triangle, k);
      c.barycentric = f.barycentric;
    }
    out.markers.push_back(c);
    out.projection_distance_m.push_back(distance);
  }
  return out;
}

Eigen::Vector3d CorrespondencePoint(const MarkerCorrespondence& c, const sim::Matrix3X<double>& x) {
  return c.barycentric[0] * x.col(c.corners[0]) + c.barycentric[1] * x.col(c.corners[1]) +
         c.barycentric[2] * x.col(c.corners[2]);
}

std::string SerializePlacementMap(const std::vector<MarkerCorrespondence>& markers,
                                  const sim::Model<double>& model, const std::string& description) {
  nlohmann::ordered_json list = nlohmann::ordered_json::array();
  std::set<std::string> labels;
  for (const MarkerCorrespondence& c : markers) {
    if (c.label.empty() || !labels.insert(c.label).second)
      throw IoError("placement map", c.label, "labels must be unique and non-empty");
    if (c.region < 0 || c.region >= static_cast<int>(model.regions.size()))
      throw IoError("placement map", c.label, "region index " + std::to_string(c.region) + " out of range");
    const sim::Region<double>& region = model.regions[static_cast<size_t>(c.region)];
    nlohmann::ordered_json m{{"label", c.label}, {"region", region.name}};
    int k_vertex = -1;
    for (int k = 0; k < 3; ++k)
      if (c.barycentric[k] >= 1.0 - 1e-12) k_vertex = k;
    const auto it = k_vertex < 0 ? region.elements.end()
                                 : std::find(region.elements.begin(), region.elements.end(),
                                             c.corners[static_cast<size_t>(k_vertex)]);
    if (it != region.elements.end()) {
      m["vertex"] = static_cast<int>(it - region.elements.begin());
    } else {
      const Eigen::Vector3d p = CorrespondencePoint(c, model.x);
      m["point_m"] = {p.x(), p.y(), p.z()};
    }
    list.push_back(m);
  }
  nlohmann::ordered_json j{{"format", kFormat}, {"version", kVersion}};
  if (!description.empty()) j["description"] = description;
  j["markers"] = list;
  return j.dump(1) + "\n";
}

void WritePlacementMap(const std::string& path, const std::vector<MarkerCorrespondence>& markers,
                       const sim::Model<double>& model, const std::string& description) {
  data_io::WriteFileAtomically(path, SerializePlacementMap(markers, model, description));
}

MarkerMatch MatchMarkers(const Placement& placement, const data_io::MarkerTrajectories& trajectories,
                         const std::string& markers_file) {
  MarkerMatch match;
  std::set<std::string> placed;
  for (const MarkerCorrespondence& c : placement.markers) {
    placed.insert(c.label);
    const int point = trajectories.PointIndex(c.label);
    if (point < 0) {
      match.missing_from_file.push_back(c.label);
      continue;
    }
    match.markers.push_back(c);
    match.point.push_back(point);
  }
  for (const std::string& label : trajectories.labels)
    if (!placed.count(label)) match.unplaced.push_back(label);
  if (match.markers.size() < 3)
    throw IoError(placement.source, "/markers",
                  "only " + std::to_string(match.markers.size()) + " of its " +
                      std::to_string(placement.markers.size()) + " labels are in " + markers_file +
                      " (at least 3 are needed to register)");
  return match;
}

int UsableMarkers(const MarkerMatch& match, const data_io::MarkerTrajectories& trajectories, int frame) {
  int n = 0;
  for (int p : match.point) n += trajectories.valid(frame, p) && trajectories.Position(frame, p).allFinite();
  return n;
}

int SelectReferenceFrame(const MarkerMatch& match, const data_io::MarkerTrajectories& trajectories,
                         const sim::Model<double>& model, const std::string& spec,
                         const std::string& markers_file) {
  const int frames = trajectories.frames();
  if (frames == 0) throw IoError(markers_file, "", "the file has no frames");
  auto require = [&](int frame) {
    const int usable = UsableMarkers(match, trajectories, frame);
    if (usable < 3)
      throw IoError(markers_file, "--frame",
                    "frame " + std::to_string(frame) + " has " + std::to_string(usable) +
                        " usable placed marker(s): at least 3 are needed to register");
    return frame;
  };
  if (spec.empty()) {
    int best = 0, best_count = -1;
    for (int f = 0; f < frames; ++f) {
      const int n = UsableMarkers(match, trajectories, f);
      if (n > best_count) {
        best = f;
        best_count = n;
      }
    }
    return require(best);
  }
  if (spec == "end-expiration") {
    // Chest-wall markers: nearest non-layer element belongs to a rigid region.
    std::vector<uint8_t> rigid(static_cast<size_t>(model.num_elements()), 0), candidate(rigid.size(), 0);
    for (const auto& r : model.regions) {
      if (r.kind == sim::RegionKind::kLayer) continue;
      for (sim::Index e : r.elements) {
        candidate[static_cast<size_t>(e)] = 1;
        if (r.kind == sim::RegionKind::kRigid) rigid[static_cast<size_t>(e)] = 1;
      }
    }
    std::vector<int> chest, all;
    for (size_t i = 0; i < match.point.size(); ++i) {
      bool everywhere = true;
      for (int f = 0; f < frames && everywhere; ++f)
        everywhere =
            trajectories.valid(f, match.point[i]) && trajectories.Position(f, match.point[i]).allFinite();
      if (!everywhere) continue;
      all.push_back(match.point[i]);
      if (i >= match.markers.size()) continue;  // unlabelled (--placement auto): no place on the model
      const Eigen::Vector3d p = CorrespondencePoint(match.markers[i], model.x);
      double best = std::numeric_limits<double>::infinity();
      sim::Index nearest = -1;
      for (sim::Index e = 0; e < model.num_elements(); ++e)
        if (candidate[static_cast<size_t>(e)] && (model.x.col(e) - p).squaredNorm() < best) {
          best = (model.x.col(e) - p).squaredNorm();
          nearest = e;
        }
      if (nearest >= 0 && rigid[static_cast<size_t>(nearest)]) chest.push_back(match.point[i]);
    }
    const std::vector<int>& used = chest.size() >= 3 ? chest : all;
    if (used.size() < 3)
      throw IoError(
          markers_file, "--frame end-expiration",
          "fewer than 3 placed markers are measured in every frame: choose the frame with --frame N");
    int best = 0;
    double best_spread = std::numeric_limits<double>::infinity();
    for (int f = 0; f < frames; ++f) {
      Eigen::Vector3d centre = Eigen::Vector3d::Zero();
      for (int p : used) centre += trajectories.Position(f, p) / static_cast<double>(used.size());
      double spread = 0;
      for (int p : used) spread += (trajectories.Position(f, p) - centre).squaredNorm();
      if (spread < best_spread) {
        best_spread = spread;
        best = f;
      }
    }
    return require(best);
  }
  size_t used = 0;
  long long n = -1;
  try {
    n = std::stoll(spec, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != spec.size() || n < 0)
    throw IoError(markers_file, "--frame",
                  "expected a frame number (0-based) or \"end-expiration\", got \"" + spec + "\"");
  if (n >= frames)
    throw IoError(markers_file, "--frame",
                  "frame " + spec + " out of range: the file has " + std::to_string(frames) + " frames (0.." +
                      std::to_string(frames - 1) + ")");
  return require(static_cast<int>(n));
}

MarkerFrame ExtractFrame(const MarkerMatch& match, const data_io::MarkerTrajectories& trajectories,
                         int frame) {
  MarkerFrame out;
  for (int p : match.point) {
    const Eigen::Vector3d x = trajectories.Position(frame, p);
    const bool ok = trajectories.valid(frame, p) && x.allFinite();
    out.measured_m.push_back(ok ? x : Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN()));
    out.valid.push_back(ok ? 1 : 0);
  }
  return out;
}

}  // namespace respira::registration
