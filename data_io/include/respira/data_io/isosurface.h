#pragma once
// Iso-surfaces of image volumes (label maps or intensity images), in WORLD
// coordinates: RAS, metres, through the volume's full voxel-to-world affine
// (oblique and anisotropic voxels included).
//
// How: the region of interest is turned into a scalar field on the voxel grid
// (cropped to the region's bounding box plus a margin), the surface is
// extracted in voxel-index space with VTK (vtkDiscreteFlyingEdges3D for an
// unsmoothed label map, vtkFlyingEdges3D otherwise), and every output point is
// mapped through T_ras_from_voxel. VTK image data only knows spacing and
// origin, hence the index-space extraction. Triangles are oriented so that
// their normals (right-hand rule, V[F(t,1)]-V[F(t,0)] x V[F(t,2)]-V[F(t,0)])
// point OUT of the region, also when det(T_ras_from_voxel) < 0.
//
// Where the surface lies:
//   - label map, no smoothing: on the mid-points between the centres of
//     inside and outside voxels (the discrete flying-edges surface);
//   - label map with indicator smoothing: on the 0.5 level of the Gaussian-
//     smoothed 0/1 indicator of the region, which removes most of the
//     voxel staircase (sub-voxel accuracy on smooth shapes);
//   - intensity: on the level `threshold`, linearly interpolated between voxel
//     centres; the region is value >= threshold.
// With `pad` the grid is padded by one background voxel on every side where
// the region touches the image border, so the surface is closed (the pad
// voxels are set below the level after any smoothing).
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "respira/data_io/mesh.h"
#include "respira/data_io/volume.h"

namespace respira::data_io {

struct IsoSurfaceOptions {
  // Label-map mode: the region is the union of the voxels whose value is one
  // of `labels` (|value - label| < 0.5). Leave empty for intensity mode.
  std::vector<int> labels;
  // Intensity mode (labels empty): the region is value >= threshold. NaN
  // (the default) means "not set".
  double threshold = std::numeric_limits<double>::quiet_NaN();
  // Which 3D frame of a 4D volume, 0-based.
  int64_t frame = 0;
  // Pad with one background voxel where the region touches the image border,
  // so that the surface closes.
  bool pad = true;
  // Standard deviation, in metres (isotropic in world space, so it is
  // converted per axis into voxels of that axis), of a Gaussian applied
  // before extraction: to the 0/1 region indicator in label mode, to the
  // intensities in intensity mode. 0 = off. About 1 voxel is "light".
  double indicator_sigma_m = 0.0;
  // vtkWindowedSincPolyDataFilter on the world-space mesh: iterations (0 =
  // off) and pass band (0 < pass band <= 2; smaller is smoother).
  int mesh_smoothing_iterations = 0;
  double mesh_smoothing_pass_band = 0.1;
  // vtkQuadricDecimation towards this mean edge length in metres (0 = off).
  // Decimation only ever removes triangles: a target below the current mean
  // edge length does nothing.
  double target_edge_length_m = 0.0;

  // True if the options are consistent; otherwise false and *why (if not
  // null) says which field is wrong.
  bool IsValid(std::string* why = nullptr) const;
};

struct IsoSurfaceSummary {
  int64_t vertices = 0;
  int64_t triangles = 0;
  double area_m2 = 0.0;
  // Divergence theorem, sum over triangles of (v0 . (v1 x v2)) / 6: the
  // enclosed volume when the surface is closed and outward oriented.
  double enclosed_volume_m3 = 0.0;
  double mean_edge_length_m = 0.0;
  // Number of region voxels in the frame, and that count times the voxel
  // volume |det(T_ras_from_voxel)| (the "voxel-count volume").
  int64_t region_voxels = 0;
  double region_volume_m3 = 0.0;
};

// Extracts the iso-surface of `volume` (frame options.frame) in RAS metres.
// Returns a Mesh with unit kMetre; an empty mesh if the region is empty.
// Throws IoError (file `name`) if the options are invalid, the frame is out of
// range, the volume is inconsistent (data size vs dims) or its affine is not
// finite or singular.
Mesh ExtractIsoSurface(const Volume& volume, const IsoSurfaceOptions& options,
                       IsoSurfaceSummary* summary = nullptr, const std::string& name = "");

}  // namespace respira::data_io
