// Iso-surface extraction with VTK flying edges, in world coordinates.
// See isosurface.h for the contract and isosurface_internal.h for helpers.
#include "respira/data_io/isosurface.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <sstream>

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <vtkCellArray.h>
#include <vtkDiscreteFlyingEdges3D.h>
#include <vtkFlyingEdges3D.h>
#include <vtkFloatArray.h>
#include <vtkImageData.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkQuadricDecimation.h>
#include <vtkSmartPointer.h>
#include <vtkUnsignedCharArray.h>
#include <vtkWindowedSincPolyDataFilter.h>

#include "isosurface_internal.h"
#include "respira/data_io/error.h"

namespace respira::data_io {
namespace internal {
namespace {

// Both flying-edges filters emit triangles whose right-hand normals point
// towards decreasing scalar values, i.e. OUT of the region, in index space
// (checked by the sphere-volume tests). A mirroring affine (det < 0) reverses
// that in world space, so those triangles are flipped.
constexpr bool kVtkTrianglesPointInward = false;

// A scalar field on a box of voxel indices [lo, lo + n) (lo may be -1: pad).
struct Grid {
  std::array<int64_t, 3> lo{0, 0, 0};
  std::array<int64_t, 3> n{0, 0, 0};
  int64_t size() const { return n[0] * n[1] * n[2]; }
  int64_t index(int64_t gi, int64_t gj, int64_t gk) const { return gi + n[0] * (gj + n[1] * gk); }
};

// 1D Gaussian convolution along `axis` with replicated borders.
void Convolve(std::vector<float>& f, const Grid& g, int axis, double sigma_vox) {
  const int r = std::max(1, static_cast<int>(std::ceil(3.0 * sigma_vox)));
  std::vector<double> w(2 * r + 1);
  double sum = 0;
  for (int d = -r; d <= r; ++d) sum += w[d + r] = std::exp(-0.5 * d * d / (sigma_vox * sigma_vox));
  for (double& x : w) x /= sum;
  const int64_t len = g.n[axis];
  const int64_t stride = axis == 0 ? 1 : axis == 1 ? g.n[0] : g.n[0] * g.n[1];
  const int a1 = (axis + 1) % 3, a2 = (axis + 2) % 3;
  std::vector<float> line(len);
  for (int64_t u2 = 0; u2 < g.n[a2]; ++u2) {
    for (int64_t u1 = 0; u1 < g.n[a1]; ++u1) {
      std::array<int64_t, 3> c{0, 0, 0};
      c[a1] = u1;
      c[a2] = u2;
      const int64_t base = g.index(c[0], c[1], c[2]);
      for (int64_t s = 0; s < len; ++s) line[s] = f[base + s * stride];
      for (int64_t s = 0; s < len; ++s) {
        double acc = 0;
        for (int d = -r; d <= r; ++d) {
          const int64_t q = std::clamp<int64_t>(s + d, 0, len - 1);
          acc += w[d + r] * line[q];
        }
        f[base + s * stride] = static_cast<float>(acc);
      }
    }
  }
}

Mesh PolyDataToMesh(vtkPolyData* pd, const Eigen::Matrix4d* T, bool flip) {
  Mesh m;
  m.unit = LengthUnit::kMetre;
  vtkPoints* pts = pd->GetPoints();
  const vtkIdType np = pts ? pts->GetNumberOfPoints() : 0;
  m.V.resize(np, 3);
  for (vtkIdType p = 0; p < np; ++p) {
    double x[3];
    pts->GetPoint(p, x);
    Eigen::Vector3d v(x[0], x[1], x[2]);
    if (T) v = T->topLeftCorner<3, 3>() * v + T->topRightCorner<3, 1>();
    m.V.row(p) = v.transpose();
  }
  vtkCellArray* polys = pd->GetPolys();
  std::vector<std::array<int, 3>> tris;
  tris.reserve(polys ? polys->GetNumberOfCells() : 0);
  if (polys) {
    vtkIdType npts = 0;
    const vtkIdType* ids = nullptr;
    polys->InitTraversal();
    while (polys->GetNextCell(npts, ids)) {
      for (vtkIdType k = 1; k + 1 < npts; ++k) {  // fan (flying edges gives triangles)
        std::array<int, 3> t{static_cast<int>(ids[0]), static_cast<int>(ids[k]),
                             static_cast<int>(ids[k + 1])};
        if (flip) std::swap(t[1], t[2]);
        if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) continue;
        tris.push_back(t);
      }
    }
  }
  m.F.resize(static_cast<Eigen::Index>(tris.size()), 3);
  for (size_t t = 0; t < tris.size(); ++t)
    for (int c = 0; c < 3; ++c) m.F(static_cast<Eigen::Index>(t), c) = tris[t][c];
  return CompactMesh(m);
}

vtkSmartPointer<vtkPolyData> MeshToPolyData(const Mesh& m, double scale) {
  auto pts = vtkSmartPointer<vtkPoints>::New();
  pts->SetDataTypeToDouble();
  pts->SetNumberOfPoints(m.V.rows());
  for (Eigen::Index p = 0; p < m.V.rows(); ++p)
    pts->SetPoint(p, scale * m.V(p, 0), scale * m.V(p, 1), scale * m.V(p, 2));
  auto polys = vtkSmartPointer<vtkCellArray>::New();
  polys->AllocateExact(m.F.rows(), 3 * m.F.rows());
  for (Eigen::Index t = 0; t < m.F.rows(); ++t) {
    const vtkIdType ids[3] = {m.F(t, 0), m.F(t, 1), m.F(t, 2)};
    polys->InsertNextCell(3, ids);
  }
  auto pd = vtkSmartPointer<vtkPolyData>::New();
  pd->SetPoints(pts);
  pd->SetPolys(polys);
  return pd;
}

}  // namespace

void ValidateVolume(const Volume& volume, int64_t frame, const std::string& name) {
  for (int a = 0; a < 4; ++a)
    if (volume.dims[a] <= 0)
      throw IoError(name, "dims", "dimension " + std::to_string(a) + " is " +
                                      std::to_string(volume.dims[a]) + ", expected > 0");
  const double count = static_cast<double>(volume.dims[0]) * volume.dims[1] * volume.dims[2] * volume.dims[3];
  if (count != static_cast<double>(volume.data.size()))
    throw IoError(name, "data", "holds " + std::to_string(volume.data.size()) +
                                    " voxels, dims say " + std::to_string(static_cast<int64_t>(count)));
  if (frame < 0 || frame >= volume.nt())
    throw IoError(name, "frame", "frame " + std::to_string(frame) + " out of range [0, " +
                                     std::to_string(volume.nt()) + ")");
  const Eigen::Matrix4d& T = volume.T_ras_from_voxel;
  if (!T.allFinite()) throw IoError(name, "affine", "voxel-to-world affine is not finite");
  const double det = T.topLeftCorner<3, 3>().determinant();
  const double scale = T.topLeftCorner<3, 3>().cwiseAbs().maxCoeff();
  if (!(std::fabs(det) > 1e-12 * scale * scale * scale) || scale == 0.0)
    throw IoError(name, "affine", "voxel-to-world affine is singular");
}

Eigen::Vector3d VoxelEdges_m(const Volume& volume) {
  const Eigen::Matrix3d L = volume.T_ras_from_voxel.topLeftCorner<3, 3>();
  return Eigen::Vector3d(L.col(0).norm(), L.col(1).norm(), L.col(2).norm());
}

Mesh ExtractRegionSurface(const Volume& volume, int64_t frame, const RegionSpec& region,
                          bool pad, double sigma_m, int64_t* region_voxels) {
  const int64_t nx = volume.nx(), ny = volume.ny(), nz = volume.nz();
  const float* data = volume.data.data() + frame * volume.VoxelsPerFrame();
  const bool labels = !region.labels.empty();

  // Bounding box and count of the region.
  std::array<int64_t, 3> bmin{nx, ny, nz}, bmax{-1, -1, -1};
  int64_t count = 0;
  for (int64_t k = 0; k < nz; ++k)
    for (int64_t j = 0; j < ny; ++j) {
      const float* row = data + nx * (j + ny * k);
      for (int64_t i = 0; i < nx; ++i) {
        if (!region.Contains(row[i])) continue;
        ++count;
        bmin[0] = std::min(bmin[0], i), bmax[0] = std::max(bmax[0], i);
        bmin[1] = std::min(bmin[1], j), bmax[1] = std::max(bmax[1], j);
        bmin[2] = std::min(bmin[2], k), bmax[2] = std::max(bmax[2], k);
      }
    }
  if (region_voxels) *region_voxels = count;
  if (count == 0) return Mesh{};

  const Eigen::Vector3d edge = VoxelEdges_m(volume);
  std::array<double, 3> sigma_vox{0, 0, 0};
  for (int a = 0; a < 3; ++a) {
    sigma_vox[a] = sigma_m > 0 ? sigma_m / edge[a] : 0.0;
    if (sigma_vox[a] < 0.05) sigma_vox[a] = 0.0;  // below that the kernel is a delta
  }
  const bool smooth = sigma_vox[0] > 0 || sigma_vox[1] > 0 || sigma_vox[2] > 0;

  Grid g;
  const std::array<int64_t, 3> n{nx, ny, nz};
  for (int a = 0; a < 3; ++a) {
    const int64_t margin = 1 + (sigma_vox[a] > 0 ? static_cast<int64_t>(std::ceil(3 * sigma_vox[a])) : 0);
    const int64_t lo = std::max<int64_t>(bmin[a] - margin, pad ? -1 : 0);
    const int64_t hi = std::min<int64_t>(bmax[a] + margin, pad ? n[a] : n[a] - 1);
    g.lo[a] = lo;
    g.n[a] = hi - lo + 1;
  }
  auto in_image = [&](int64_t i, int64_t j, int64_t k) {
    return i >= 0 && j >= 0 && k >= 0 && i < nx && j < ny && k < nz;
  };

  auto image = vtkSmartPointer<vtkImageData>::New();
  image->SetDimensions(static_cast<int>(g.n[0]), static_cast<int>(g.n[1]), static_cast<int>(g.n[2]));
  image->SetOrigin(static_cast<double>(g.lo[0]), static_cast<double>(g.lo[1]), static_cast<double>(g.lo[2]));
  image->SetSpacing(1, 1, 1);
  vtkSmartPointer<vtkPolyData> surface;

  if (labels && !smooth) {
    // 0/1 indicator, pad voxels 0: vtkDiscreteFlyingEdges3D on label 1.
    std::vector<unsigned char> ind(static_cast<size_t>(g.size()), 0);
    for (int64_t gk = 0; gk < g.n[2]; ++gk)
      for (int64_t gj = 0; gj < g.n[1]; ++gj)
        for (int64_t gi = 0; gi < g.n[0]; ++gi) {
          const int64_t i = gi + g.lo[0], j = gj + g.lo[1], k = gk + g.lo[2];
          if (in_image(i, j, k) && region.Contains(data[i + nx * (j + ny * k)])) ind[g.index(gi, gj, gk)] = 1;
        }
    auto arr = vtkSmartPointer<vtkUnsignedCharArray>::New();
    arr->SetArray(ind.data(), g.size(), 1);  // 1: VTK must not free our buffer
    image->GetPointData()->SetScalars(arr);
    auto fe = vtkSmartPointer<vtkDiscreteFlyingEdges3D>::New();
    fe->SetInputData(image);
    fe->SetValue(0, 1.0);
    fe->ComputeNormalsOff();
    fe->ComputeGradientsOff();
    fe->ComputeScalarsOff();
    fe->Update();
    surface = fe->GetOutput();
  } else {
    // Float field: the indicator (level 0.5) or the intensity (level threshold).
    const double level = labels ? 0.5 : region.threshold;
    float fill_below = static_cast<float>(level - 1.0);  // for NaN voxels in intensity mode
    if (!labels) {
      float lowest = std::numeric_limits<float>::infinity();
      for (int64_t v = 0; v < volume.VoxelsPerFrame(); ++v)
        if (!std::isnan(data[v])) lowest = std::min(lowest, data[v]);
      if (std::isfinite(lowest) && lowest < level) fill_below = lowest;
    }
    std::vector<float> f(static_cast<size_t>(g.size()), 0.0f);
    for (int64_t gk = 0; gk < g.n[2]; ++gk)
      for (int64_t gj = 0; gj < g.n[1]; ++gj)
        for (int64_t gi = 0; gi < g.n[0]; ++gi) {
          int64_t i = gi + g.lo[0], j = gj + g.lo[1], k = gk + g.lo[2];
          float value;
          if (labels) {
            value = in_image(i, j, k) && region.Contains(data[i + nx * (j + ny * k)]) ? 1.0f : 0.0f;
          } else {
            // Pad voxels take their neighbour's value for now (fixed below).
            i = std::clamp<int64_t>(i, 0, nx - 1), j = std::clamp<int64_t>(j, 0, ny - 1),
            k = std::clamp<int64_t>(k, 0, nz - 1);
            value = data[i + nx * (j + ny * k)];
            if (std::isnan(value)) value = fill_below;
          }
          f[g.index(gi, gj, gk)] = value;
        }
    for (int a = 0; a < 3; ++a)
      if (sigma_vox[a] > 0) Convolve(f, g, a, sigma_vox[a]);
    if (pad) {
      // Pad voxels (outside the image) reflect their in-image neighbour about
      // the level when it is inside, so the surface closes half a voxel out.
      for (int64_t gk = 0; gk < g.n[2]; ++gk)
        for (int64_t gj = 0; gj < g.n[1]; ++gj)
          for (int64_t gi = 0; gi < g.n[0]; ++gi) {
            const int64_t i = gi + g.lo[0], j = gj + g.lo[1], k = gk + g.lo[2];
            if (in_image(i, j, k)) continue;
            const int64_t ci = std::clamp<int64_t>(i, 0, nx - 1) - g.lo[0];
            const int64_t cj = std::clamp<int64_t>(j, 0, ny - 1) - g.lo[1];
            const int64_t ck = std::clamp<int64_t>(k, 0, nz - 1) - g.lo[2];
            const double nb = f[g.index(ci, cj, ck)];
            const double below = nb >= level ? 2 * level - nb : nb;
            f[g.index(gi, gj, gk)] =
                static_cast<float>(std::min(below, std::nextafter(level, -HUGE_VAL)));
          }
    }
    auto arr = vtkSmartPointer<vtkFloatArray>::New();
    arr->SetArray(f.data(), g.size(), 1);
    image->GetPointData()->SetScalars(arr);
    auto fe = vtkSmartPointer<vtkFlyingEdges3D>::New();
    fe->SetInputData(image);
    fe->SetValue(0, level);
    fe->ComputeNormalsOff();
    fe->ComputeGradientsOff();
    fe->ComputeScalarsOff();
    fe->InterpolateAttributesOff();
    fe->Update();
    surface = fe->GetOutput();
    // The filter's output owns its own arrays; f may go out of scope now.
    image->GetPointData()->SetScalars(nullptr);
  }
  const double det = volume.T_ras_from_voxel.topLeftCorner<3, 3>().determinant();
  const bool flip = kVtkTrianglesPointInward != (det < 0);
  return PolyDataToMesh(surface, &volume.T_ras_from_voxel, flip);
}

Mesh SmoothMesh(const Mesh& mesh, int iterations, double pass_band) {
  if (iterations <= 0 || mesh.F.rows() == 0) return mesh;
  auto pd = MeshToPolyData(mesh, 1.0);
  auto f = vtkSmartPointer<vtkWindowedSincPolyDataFilter>::New();
  f->SetInputData(pd);
  f->SetNumberOfIterations(iterations);
  f->SetPassBand(pass_band);
  f->NormalizeCoordinatesOn();  // scale-independent (our coordinates are in metres)
  f->FeatureEdgeSmoothingOff();
  f->BoundarySmoothingOff();
  f->NonManifoldSmoothingOn();
  f->Update();
  return PolyDataToMesh(f->GetOutput(), nullptr, false);
}

Mesh DecimateMesh(const Mesh& mesh, double target_edge_length_m) {
  if (!(target_edge_length_m > 0) || mesh.F.rows() < 8) return mesh;
  const double e0 = MeshMeanEdge_m(mesh);
  if (!(target_edge_length_m > e0)) return mesh;
  // Triangle count scales with (edge length)^-2 at a fixed area.
  const double reduction = std::min(0.99, 1.0 - (e0 / target_edge_length_m) * (e0 / target_edge_length_m));
  // Quadric errors are absolute; decimate in millimetres to keep them O(1).
  auto pd = MeshToPolyData(mesh, 1000.0);
  auto d = vtkSmartPointer<vtkQuadricDecimation>::New();
  d->SetInputData(pd);
  d->SetTargetReduction(reduction);
  d->VolumePreservationOn();
  d->Update();
  Mesh out = PolyDataToMesh(d->GetOutput(), nullptr, false);
  out.V *= 1e-3;
  return out;
}

std::string SurfaceProcessingProblem(double indicator_sigma_m, int mesh_smoothing_iterations,
                                     double mesh_smoothing_pass_band, double target_edge_length_m) {
  if (!(indicator_sigma_m >= 0) || !std::isfinite(indicator_sigma_m))
    return "indicator_sigma_m: must be finite and >= 0";
  if (mesh_smoothing_iterations < 0 || mesh_smoothing_iterations > 10000)
    return "mesh_smoothing_iterations: must be in [0, 10000]";
  if (!(mesh_smoothing_pass_band > 0 && mesh_smoothing_pass_band <= 2))
    return "mesh_smoothing_pass_band: must be in (0, 2]";
  if (!(target_edge_length_m >= 0) || !std::isfinite(target_edge_length_m))
    return "target_edge_length_m: must be finite and >= 0";
  return "";
}

double MeshArea_m2(const Mesh& m) {
  double a = 0;
  for (Eigen::Index t = 0; t < m.F.rows(); ++t) {
    const Eigen::Vector3d p0 = m.V.row(m.F(t, 0)), p1 = m.V.row(m.F(t, 1)), p2 = m.V.row(m.F(t, 2));
    a += 0.5 * (p1 - p0).cross(p2 - p0).norm();
  }
  return a;
}

double MeshEnclosedVolume_m3(const Mesh& m) {
  // Relative to the centroid of the vertices, for round-off (the result does
  // not depend on the reference point when the surface is closed).
  const Eigen::Vector3d c = m.V.rows() ? Eigen::Vector3d(m.V.colwise().mean().transpose()) : Eigen::Vector3d::Zero();
  double v = 0;
  for (Eigen::Index t = 0; t < m.F.rows(); ++t) {
    const Eigen::Vector3d p0 = m.V.row(m.F(t, 0)).transpose() - c, p1 = m.V.row(m.F(t, 1)).transpose() - c,
                          p2 = m.V.row(m.F(t, 2)).transpose() - c;
    v += p0.dot(p1.cross(p2)) / 6.0;
  }
  return v;
}

double MeshMeanEdge_m(const Mesh& m) {
  if (m.F.rows() == 0) return 0.0;
  double s = 0;
  for (Eigen::Index t = 0; t < m.F.rows(); ++t)
    for (int c = 0; c < 3; ++c) s += (m.V.row(m.F(t, c)) - m.V.row(m.F(t, (c + 1) % 3))).norm();
  return s / (3.0 * m.F.rows());
}

Mesh CompactMesh(const Mesh& m) {
  std::vector<int> remap(static_cast<size_t>(m.V.rows()), -1);
  for (Eigen::Index t = 0; t < m.F.rows(); ++t)
    for (int c = 0; c < 3; ++c) remap[m.F(t, c)] = 0;
  int next = 0;
  for (int& r : remap)
    if (r == 0) r = next++;
  Mesh out;
  out.unit = m.unit;
  out.V.resize(next, 3);
  for (Eigen::Index p = 0; p < m.V.rows(); ++p)
    if (remap[p] >= 0) out.V.row(remap[p]) = m.V.row(p);
  out.F.resize(m.F.rows(), 3);
  for (Eigen::Index t = 0; t < m.F.rows(); ++t)
    for (int c = 0; c < 3; ++c) out.F(t, c) = remap[m.F(t, c)];
  return out;
}

}  // namespace internal

bool IsoSurfaceOptions::IsValid(std::string* why) const {
  auto fail = [why](const std::string& s) {
    if (why) *why = s;
    return false;
  };
  const bool have_threshold = !std::isnan(threshold);
  if (labels.empty() && !have_threshold) return fail("labels/threshold: give labels or a threshold");
  if (!labels.empty() && have_threshold) return fail("labels/threshold: give labels or a threshold, not both");
  if (have_threshold && !std::isfinite(threshold)) return fail("threshold: must be finite");
  if (frame < 0) return fail("frame: must be >= 0");
  const std::string problem = internal::SurfaceProcessingProblem(indicator_sigma_m, mesh_smoothing_iterations,
                                                                 mesh_smoothing_pass_band, target_edge_length_m);
  if (!problem.empty()) return fail(problem);
  return true;
}

Mesh ExtractIsoSurface(const Volume& volume, const IsoSurfaceOptions& options,
                       IsoSurfaceSummary* summary, const std::string& name) {
  std::string why;
  if (!options.IsValid(&why)) throw IoError(name, "options", why);
  internal::ValidateVolume(volume, options.frame, name);
  internal::RegionSpec region;
  region.labels = options.labels;
  region.threshold = options.threshold;
  int64_t voxels = 0;
  Mesh m = internal::ExtractRegionSurface(volume, options.frame, region, options.pad,
                                          options.indicator_sigma_m, &voxels);
  m = internal::SmoothMesh(m, options.mesh_smoothing_iterations, options.mesh_smoothing_pass_band);
  m = internal::DecimateMesh(m, options.target_edge_length_m);
  if (summary) {
    summary->vertices = m.V.rows();
    summary->triangles = m.F.rows();
    summary->area_m2 = internal::MeshArea_m2(m);
    summary->enclosed_volume_m3 = internal::MeshEnclosedVolume_m3(m);
    summary->mean_edge_length_m = internal::MeshMeanEdge_m(m);
    summary->region_voxels = voxels;
    summary->region_volume_m3 =
        static_cast<double>(voxels) * std::fabs(volume.T_ras_from_voxel.topLeftCorner<3, 3>().determinant());
  }
  return m;
}

}  // namespace respira::data_io
