// Voxelisation of a closed mesh (voxelize.h) with vtkPolyDataToImageStencil,
// in voxel-index space: VTK image stencils know only spacing and origin, so
// the mesh is brought onto the unit grid by the inverse affine instead.
#include "respira/data_io/voxelize.h"

#include <vtkCellArray.h>
#include <vtkImageStencilData.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkPolyDataToImageStencil.h>
#include <vtkSmartPointer.h>

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>

#include "isosurface_internal.h"
#include "respira/data_io/error.h"

namespace respira::data_io {

int64_t VoxelizeMesh(const Mesh& mesh, float label, Volume* volume, int64_t frame, const std::string& name) {
  internal::ValidateVolume(*volume, frame, name);
  if (mesh.F.rows() == 0) throw IoError(name, "mesh", "has no triangles to voxelise");
  const Eigen::Index nv = mesh.V.rows();
  if (mesh.F.minCoeff() < 0 || mesh.F.maxCoeff() >= nv)
    throw IoError(name, "mesh",
                  "a triangle's vertex index is out of range (" + std::to_string(nv) + " vertices)");
  const Eigen::Matrix4d voxel_from_ras = volume->T_ras_from_voxel.inverse();
  const double per_m = MetresPer(mesh.unit);
  auto points = vtkSmartPointer<vtkPoints>::New();
  points->SetDataTypeToDouble();
  points->SetNumberOfPoints(nv);
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
  for (Eigen::Index v = 0; v < nv; ++v) {
    const Eigen::Vector3d p = per_m * mesh.V.row(v).transpose();
    const Eigen::Vector3d ijk = (voxel_from_ras * p.homogeneous()).head<3>();
    if (!ijk.allFinite()) throw IoError(name, "mesh", "vertex " + std::to_string(v) + " is not finite");
    lo = lo.cwiseMin(ijk);
    hi = hi.cwiseMax(ijk);
    points->SetPoint(v, ijk.data());
  }
  auto cells = vtkSmartPointer<vtkCellArray>::New();
  for (Eigen::Index t = 0; t < mesh.F.rows(); ++t) {
    const vtkIdType ids[3] = {mesh.F(t, 0), mesh.F(t, 1), mesh.F(t, 2)};
    cells->InsertNextCell(3, ids);
  }
  auto poly = vtkSmartPointer<vtkPolyData>::New();
  poly->SetPoints(points);
  poly->SetPolys(cells);
  // Only the voxels of the mesh's bounding box (clipped to the grid).
  int extent[6];
  for (int a = 0; a < 3; ++a) {
    const int64_t n = volume->dims[a];
    extent[2 * a] = static_cast<int>(std::clamp<double>(std::floor(lo(a)), 0, n - 1));
    extent[2 * a + 1] = static_cast<int>(std::clamp<double>(std::ceil(hi(a)), 0, n - 1));
    if (hi(a) < 0 || lo(a) > n - 1) return 0;  // entirely outside the grid
  }
  auto stencil = vtkSmartPointer<vtkPolyDataToImageStencil>::New();
  stencil->SetInputData(poly);
  stencil->SetOutputOrigin(0, 0, 0);
  stencil->SetOutputSpacing(1, 1, 1);
  stencil->SetOutputWholeExtent(extent);
  stencil->Update();
  vtkImageStencilData* s = stencil->GetOutput();
  const int64_t nx = volume->dims[0], ny = volume->dims[1], nz = volume->dims[2];
  float* data = volume->data.data() + frame * nx * ny * nz;
  int64_t set = 0;
  for (int z = extent[4]; z <= extent[5]; ++z)
    for (int y = extent[2]; y <= extent[3]; ++y) {
      int iter = 0, r1, r2;
      while (s->GetNextExtent(r1, r2, extent[0], extent[1], y, z, iter))
        for (int x = r1; x <= r2; ++x) {
          data[x + nx * (y + ny * static_cast<int64_t>(z))] = label;
          ++set;
        }
    }
  return set;
}

}  // namespace respira::data_io
