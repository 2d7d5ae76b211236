#pragma once
// The subject scene: the generic scene rewritten for one subject from the
// registered positions of its elements (issue 9, section 3.3).
//
//   SubjectSceneReport r = WriteSubjectScene("trunk/scene.json", result.x_subject, result.similarity,
//                                            "out/subject");
//   // out/subject/scene.json + out/subject/<region>.ply; `respira simulate out/subject/scene.json`
//
// What is kept: every array of the generic scene (regions, compartments,
// loads, constraints, joints, links, contacts, monitors) in the same order
// with the same names and the same parameters, so that a parameter named by a
// JSON pointer (/regions/3/k_elasticity_N_per_m) means the same thing in both;
// every region's mesh as <region name>.ply in metres with the SAME vertex
// count, vertex order and triangles as the generic mesh (vertex i of region r
// is x_subject.col(RegionElements(r)[i])), so errors and parameters carry over
// vertex by vertex.
//
// What is re-derived (everything geometric):
//  - from the subject meshes, by the scene loader itself (these are defined by
//    the rest shape): shape-memory rest shapes, compartment target volumes,
//    default link rest lengths, LAF targets at rest positions, layer
//    bindings; a layer's "offset_m" is dropped, so that each layer node keeps
//    its rest distance to the subject surfaces it follows (the soft-tissue
//    thickness is subject specific);
//  - by each bone's transform T_r (the similarity, scale included, of its
//    generic vertices onto its subject vertices, Umeyama): joint anchors and
//    axes (the mean of the two bones' images, so that a joint holds at rest),
//    drive pivots, axes and translations of driven bones;
//  - by the global similarity S = [s R | t] (generic -> subject): explicit
//    LAF targets (S), imposed displacements and explicit link rest lengths
//    (scaled by s; displacements rotated by R), force and contraction
//    directions (rotated by R);
//  - element selections given by coordinates (within_sphere, within_box,
//    above_z_m, below_z_m), evaluated on the GENERIC rest shape by the scene
//    loader, become explicit vertex lists {"region", "vertices"}, and
//    monitors given by "nearest_to_m" become {"region", "vertex"}: the same
//    elements in both scenes.
// Dropped: "output" (the caller chooses the run directory). Gravity is kept
// as given (it is a property of the posture, not of the subject's shape).
//
// Checks on the subject meshes (SubjectSceneReport::problems, empty when all
// pass): no inverted triangle (normal against the generic normal turned by
// R), no self-intersection that the generic mesh does not have (CGAL's
// Polygon_mesh_processing::does_self_intersect), and the written scene loads.
//
// Errors: a generic scene that does not load, x_subject of the wrong size or
// not finite, or a coordinate selection without "region" whose elements do
// not lie in one region throw data_io::IoError naming the file and the JSON
// pointer. All files are written atomically.
#include <Eigen/Core>
#include <string>
#include <vector>

#include "respira/sim/types.h"

namespace respira::registration {

struct SubjectSceneOptions {
  bool check_self_intersections = true;
  // After writing, load the subject scene back as `respira simulate` will.
  bool load_back = true;
  bool IsValid(std::string* error) const;
};

struct SubjectSceneReport {
  std::string scene_path;               // DIR/scene.json
  std::vector<std::string> mesh_paths;  // one per region, in the scene's order
  // One line per re-derived item, e.g. "/joints/3: anchor and axis moved by the bones' transforms".
  std::vector<std::string> rederived;
  // Per-region transform (4x4, generic -> subject) of every rigid region, in
  // the scene's region order (identity for non-rigid regions), and the RMS of
  // its fit (m): how far the subject bone is from a similar copy of the generic one.
  std::vector<Eigen::Matrix4d> region_transform;
  std::vector<double> region_transform_rms_m;
  // Inverted or self-intersecting triangles, a scene that does not load back.
  std::vector<std::string> problems;
  bool IsUsable() const { return problems.empty(); }
};

// generic_scene_path: the generic scene (the model whose elements x_subject
// gives, as data_io::LoadScene builds it). x_subject: 3 by #elements, metres.
// similarity: generic -> subject, [s R | t; 0 0 0 1]. subject_dir is created.
SubjectSceneReport WriteSubjectScene(const std::string& generic_scene_path,
                                     const sim::Matrix3X<double>& x_subject,
                                     const Eigen::Matrix4d& similarity, const std::string& subject_dir,
                                     const SubjectSceneOptions& options = {});

}  // namespace respira::registration
