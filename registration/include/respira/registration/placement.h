#pragma once
// Marker placement maps (docs/PLACEMENT_FORMAT.md) and the choice of the
// reference frame: where each labelled skin marker sits on the model, and
// which measured frame the registration fits.
//
//   const PlacementMap map = ReadPlacementMap("map.json");                 // strict, errors name file +
//   pointer const Placement placement = ResolvePlacement(map, scene.model);        // -> MarkerCorrespondence
//   list const data_io::MarkerTrajectories m = data_io::ReadMarkers("trial.c3d"); const MarkerMatch match =
//   MatchMarkers(placement, m, "trial.c3d");     // labels in both; the rest listed const int frame =
//   SelectReferenceFrame(match, m, scene.model, "", "trial.c3d");   // or "12", "end-expiration"
//   problem.markers = match.markers;  problem.reference = ExtractFrame(match, m, frame);
//
// Units: metres; point_m in the model's (generic scene's) frame at rest.
#include <Eigen/Core>
#include <string>
#include <vector>

#include "respira/data_io/markers.h"
#include "respira/registration/registration.h"
#include "respira/sim/model.h"

namespace respira::registration {

// One entry of a map as read (not yet tied to a model).
struct PlacementEntry {
  std::string label;
  std::string region;
  bool has_point = false;  // point_m given (else vertex)
  Eigen::Vector3d point_m = Eigen::Vector3d::Zero();
  int vertex = -1;
  std::string pointer;  // JSON pointer of the entry, for messages ("/markers/3")
};

struct PlacementMap {
  std::string source;  // file name, used in messages
  std::vector<PlacementEntry> markers;
};

// Reads / parses a map. Throws data_io::IoError(file, JSON pointer, problem)
// on bad JSON, unknown or duplicate keys, wrong types, non-finite numbers, a
// wrong format or version, an empty or duplicate label, or neither / both of
// point_m and vertex.
PlacementMap ReadPlacementMap(const std::string& path);
PlacementMap ParsePlacementMap(const std::string& json_text, const std::string& name);

// A map tied to a model: one correspondence per entry, in the map's order.
struct Placement {
  std::string source;
  std::vector<MarkerCorrespondence> markers;
  std::vector<double> projection_distance_m;  // |point_m - its projection| (0 for a vertex)
};

// Ties each entry to the model: point_m is projected onto the region's
// surface (closest point, kept barycentric); vertex is a vertex of the
// region's mesh. Throws IoError(map.source, pointer, ...) for an unknown
// region, a vertex out of range, a region without triangles, or a point
// farther than max_projection_m from its region (a wrong frame or unit).
Placement ResolvePlacement(const PlacementMap& map, const sim::Model<double>& model,
                           double max_projection_m = 0.05);

// The model point of a correspondence at positions x (3 by #elements): sum w_i x[corners_i].
Eigen::Vector3d CorrespondencePoint(const MarkerCorrespondence& c, const sim::Matrix3X<double>& x);

// Writes a map from correspondences on `model` (atomically): a vertex
// correspondence (one barycentric weight of 1) as "vertex", any other as
// "point_m" (its point at rest). Labels must be unique and non-empty.
std::string SerializePlacementMap(const std::vector<MarkerCorrespondence>& markers,
                                  const sim::Model<double>& model, const std::string& description = "");
void WritePlacementMap(const std::string& path, const std::vector<MarkerCorrespondence>& markers,
                       const sim::Model<double>& model, const std::string& description = "");

// The placed labels that the marker file has, paired with its points.
struct MarkerMatch {
  std::vector<MarkerCorrespondence> markers;   // in the map's order
  std::vector<int> point;                      // index of each in the trajectories
  std::vector<std::string> missing_from_file;  // placed by the map, absent from the file
  std::vector<std::string> unplaced;           // in the file, not placed by the map
};
// Throws IoError naming both files if fewer than 3 placed labels are in the file.
MarkerMatch MatchMarkers(const Placement& placement, const data_io::MarkerTrajectories& trajectories,
                         const std::string& markers_file);

// Number of matched markers measured (not NaN, not masked) in `frame`.
int UsableMarkers(const MarkerMatch& match, const data_io::MarkerTrajectories& trajectories, int frame);

// The reference frame (0-based index of a stored frame) from `spec`:
//  - "" (default): the first frame with the most usable markers;
//  - "N": stored frame N (0-based);
//  - "end-expiration": the frame of smallest chest-wall marker spread (RMS
//    distance of the chest-wall markers from their centroid), over the
//    chest-wall markers measured in every frame. Chest-wall markers are those
//    whose model point is nearest to a rigid region (ribs, sternum) among the
//    non-layer regions; if fewer than 3, every matched marker.
// With unlabelled points (match.markers empty, match.point every point of
// the file: --placement auto) every point counts as a chest-wall marker.
// The chosen frame must have at least 3 usable markers. Throws IoError
// (markers_file, "--frame", ...) otherwise, or for a bad spec.
int SelectReferenceFrame(const MarkerMatch& match, const data_io::MarkerTrajectories& trajectories,
                         const sim::Model<double>& model, const std::string& spec,
                         const std::string& markers_file);

// The measurements of `frame`, one per matched marker (valid = 0 where missing).
MarkerFrame ExtractFrame(const MarkerMatch& match, const data_io::MarkerTrajectories& trajectories,
                         int frame);

}  // namespace respira::registration
