#pragma once
// Voxelisation of closed triangle meshes into a label map: the inverse of
// isosurface.h, for making synthetic MRI from simulated meshes (the demo's
// subject) and for comparing surfaces on an image grid.
//
// A voxel belongs to the mesh when its CENTRE lies inside the closed surface.
// How: the mesh is mapped into the grid's voxel-index space through the
// inverse of T_ras_from_voxel (so oblique and anisotropic grids, and mirrored
// ones, det < 0, are handled exactly), and VTK's vtkPolyDataToImageStencil
// rasterises it there (slice by slice, ray parity; orientation does not
// matter). The enclosed volume of a smooth closed surface is recovered to
// O(voxel / radius): a 2 mm voxel sphere of 50 mm radius within 1%.
#include <Eigen/Core>
#include <cstdint>
#include <string>

#include "respira/data_io/mesh.h"
#include "respira/data_io/volume.h"

namespace respira::data_io {

// Sets voxel (i, j, k, frame) of `volume` to `label` wherever the voxel
// centre is inside `mesh` (world RAS coordinates, any unit; converted to
// metres); other voxels are left as they are, so several meshes can be
// painted one after the other (later ones win). Returns the number of voxels
// set. Throws IoError (file `name`) if the volume is inconsistent (data size
// against dims), the frame is out of range, the affine is singular or not
// finite, or the mesh has no triangles or a vertex index out of range.
int64_t VoxelizeMesh(const Mesh& mesh, float label, Volume* volume, int64_t frame = 0,
                     const std::string& name = "");

}  // namespace respira::data_io
