#pragma once
// The diaphragm dome from an MRI/CT volume (label map or intensity image), as
// an open triangle surface in WORLD coordinates: RAS, metres. "Up" is +S, the
// third RAS axis (superior). For a 4D series there is one surface per frame
// (respiratory phase), in frame order.
//
// Definition (label map). The dome is the part of the closed surface of the
// abdominal region (union of `abdomen_labels`, see isosurface.h) whose
// triangles
//   (1) face up: the outward unit normal has an S component > min_up_component;
//   (2) have lung above: walking from the triangle's centroid straight up
//       (+S) for at most max_gap_m, a voxel of a lung label is met (the
//       nearest voxel of each sample, samples every half smallest voxel edge)
//       before the walk re-enters the abdominal region. The gap exists
//       because the diaphragm muscle itself often separates the two labels.
// Triangle normals point up, out of the abdomen, towards the lung.
// The selection is then cleaned along its ragged rim, where the walk length is
// close to max_gap: two majority passes over edge neighbours (a triangle of the
// abdominal surface is kept iff >= 2 of its 3 neighbours are; this also takes
// in the few down-facing facets of a voxel staircase), filling of
// enclosed holes smaller than min_piece_area_m2, removal of
// "bow-tie" vertices (all but the largest fan of triangles at a vertex are
// dropped, so the surface is manifold), and removal of edge-connected pieces
// smaller than min_piece_area_m2.
//
// Definition (intensity image, `threshold` set). The "abdomen" is the region
// value >= threshold (tissue) and the "lung" value < threshold (air, dark in
// CT and in most MRI sequences). Every up-facing tissue surface has dark
// voxels right above it, so condition (2) becomes: the point max_gap_m
// straight above the centroid is still "lung", i.e. the dark region above is
// at least max_gap_m thick; this drops thin dark gaps (noise, fat lines) and
// keeps the floor of the lungs. Air outside the body above an up-facing skin
// surface (e.g. the shoulders) also passes this test: crop the image or use
// largest_component_only. Image noise tilts vertical walls (body outline,
// sides of the lungs) so that some of their facets face slightly up: raise
// min_up_component (e.g. 0.3) for noisy images.
//
// Apex. apex_ras_m is the maximum of a least-squares quadratic height fit
// z = c0 + c1 x + c2 y + c3 x^2 + c4 x y + c5 y^2 (x, y, z: R, A, S)
// to the dome vertices lying within max(apex_fit_band_m, 2 x the largest voxel
// edge) below the highest vertex: a sub-voxel estimate of the highest point
// that does not depend on which staircase vertex happens to be highest. If
// the fit is not a cap (Hessian not negative definite, its maximum lies
// outside the fitted vertices' R-A bounding box, or more than one (largest)
// voxel edge above the highest vertex, as when the image cuts the dome),
// apex_ras_m is the highest vertex. highest_vertex_ras_m is always the raw
// highest vertex.
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "respira/data_io/mesh.h"
#include "respira/data_io/volume.h"

namespace respira::data_io {

struct DiaphragmOptions {
  // Label-map mode: both lists non-empty, disjoint.
  std::vector<int> lung_labels;
  std::vector<int> abdomen_labels;
  // Intensity mode (both label lists empty): see the header comment. NaN =
  // not set.
  double threshold = std::numeric_limits<double>::quiet_NaN();
  // Largest distance straight up from the abdominal surface to the lung.
  double max_gap_m = 0.010;
  // Outward normal S component a dome triangle must exceed (0: any upward).
  double min_up_component = 0.0;
  // As IsoSurfaceOptions: Gaussian sigma (m) on the abdominal indicator (or on
  // the intensities), windowed-sinc mesh smoothing (applied to the closed
  // abdominal surface, before the dome is cut out), decimation of the dome
  // towards a mean edge length (m). All off by default.
  double indicator_sigma_m = 0.0;
  int mesh_smoothing_iterations = 0;
  double mesh_smoothing_pass_band = 0.1;
  double target_edge_length_m = 0.0;
  // Edge-connected pieces of the dome smaller than this are dropped, and
  // holes smaller than this are filled (m^2).
  double min_piece_area_m2 = 1e-4;
  // Keep only the connected piece of largest area (e.g. one dome).
  bool largest_component_only = false;
  // See "Apex" above.
  double apex_fit_band_m = 0.005;

  bool IsValid(std::string* why = nullptr) const;
};

struct DiaphragmPhase {
  int64_t frame = 0;
  Mesh surface;  // open, unit kMetre, RAS; empty if no dome was found
  double area_m2 = 0.0;
  Eigen::Vector3d apex_ras_m = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  double apex_height_m = std::numeric_limits<double>::quiet_NaN();  // apex_ras_m.z() (S)
  bool apex_from_fit = false;  // false: apex_ras_m is the highest vertex
  Eigen::Vector3d highest_vertex_ras_m = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  int64_t vertices = 0;
  int64_t triangles = 0;
};

// One frame. Throws IoError (file `name`) on invalid options, frame out of
// range or an inconsistent volume / singular affine. An empty dome is not an
// error here (surface empty, apex NaN); callers decide.
DiaphragmPhase ExtractDiaphragmPhase(const Volume& volume, int64_t frame,
                                     const DiaphragmOptions& options, const std::string& name = "");

// Every frame, in order: result[t].frame == t.
std::vector<DiaphragmPhase> ExtractDiaphragm(const Volume& volume, const DiaphragmOptions& options,
                                             const std::string& name = "");

}  // namespace respira::data_io
