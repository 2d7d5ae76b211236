#pragma once
// Private helpers shared by isosurface.cpp and diaphragm.cpp (not installed).
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "respira/data_io/mesh.h"
#include "respira/data_io/volume.h"

namespace respira::data_io::internal {

// Which voxels form a region: one of `labels` (|v - L| < 0.5), or, when labels
// is empty, v >= threshold (below = true: v < threshold). NaN is never inside.
struct RegionSpec {
  std::vector<int> labels;
  double threshold = 0.0;
  bool below = false;

  bool Contains(float v) const {
    if (std::isnan(v)) return false;
    if (!labels.empty()) {
      for (int l : labels)
        if (std::fabs(static_cast<double>(v) - l) < 0.5) return true;
      return false;
    }
    return below ? v < threshold : v >= threshold;
  }
};

// Throws IoError(name, ...) unless dims are positive, data.size() matches
// dims, `frame` is in range and the affine is finite and invertible.
void ValidateVolume(const Volume& volume, int64_t frame, const std::string& name);

// Voxel edge lengths in metres: the norms of the affine's first three columns.
Eigen::Vector3d VoxelEdges_m(const Volume& volume);

// The region's surface in RAS metres, oriented outward, no mesh filters.
// `sigma_m` as IsoSurfaceOptions::indicator_sigma_m. *region_voxels (if not
// null) receives the number of region voxels in the frame.
Mesh ExtractRegionSurface(const Volume& volume, int64_t frame, const RegionSpec& region,
                          bool pad, double sigma_m, int64_t* region_voxels);

// The checks that IsoSurfaceOptions and DiaphragmOptions share (the
// indicator smoothing, the mesh smoothing and the decimation target): "" if
// all are valid, else "field: problem".
std::string SurfaceProcessingProblem(double indicator_sigma_m, int mesh_smoothing_iterations,
                                     double mesh_smoothing_pass_band, double target_edge_length_m);

// vtkWindowedSincPolyDataFilter (iterations > 0) on a world-space mesh.
Mesh SmoothMesh(const Mesh& mesh, int iterations, double pass_band);
// vtkQuadricDecimation towards a mean edge length (no-op if <= current).
Mesh DecimateMesh(const Mesh& mesh, double target_edge_length_m);

double MeshArea_m2(const Mesh& mesh);
double MeshEnclosedVolume_m3(const Mesh& mesh);
double MeshMeanEdge_m(const Mesh& mesh);
// Drops vertices no triangle uses (indices remapped, order kept).
Mesh CompactMesh(const Mesh& mesh);

}  // namespace respira::data_io::internal
