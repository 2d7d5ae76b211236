// The diaphragm dome: the up-facing part of the abdominal surface with lung
// above it. See diaphragm.h for the definition.
#include "respira/data_io/diaphragm.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <numeric>
#include <set>

#include <Eigen/Dense>

#include "isosurface_internal.h"
#include "respira/data_io/error.h"

namespace respira::data_io {
namespace {

// Nearest-voxel lookup of world points in one frame.
class VoxelSampler {
 public:
  VoxelSampler(const Volume& v, int64_t frame)
      : v_(v), data_(v.data.data() + frame * v.VoxelsPerFrame()),
        index_from_ras_(v.T_ras_from_voxel.inverse()) {}
  // Value of the voxel nearest to p (RAS, m), or NaN outside the image.
  float At(const Eigen::Vector3d& p) const {
    const Eigen::Vector3d q = index_from_ras_.topLeftCorner<3, 3>() * p + index_from_ras_.topRightCorner<3, 1>();
    const double i = std::floor(q[0] + 0.5), j = std::floor(q[1] + 0.5), k = std::floor(q[2] + 0.5);
    if (!(i >= 0 && j >= 0 && k >= 0 && i < v_.nx() && j < v_.ny() && k < v_.nz()))
      return std::numeric_limits<float>::quiet_NaN();
    return data_[static_cast<int64_t>(i) + v_.nx() * (static_cast<int64_t>(j) + v_.ny() * static_cast<int64_t>(k))];
  }

 private:
  const Volume& v_;
  const float* data_;
  Eigen::Matrix4d index_from_ras_;
};

Mesh SubMesh(const Mesh& m, const std::vector<Eigen::Index>& tris) {
  Mesh s;
  s.unit = m.unit;
  s.V = m.V;
  s.F.resize(static_cast<Eigen::Index>(tris.size()), 3);
  for (size_t t = 0; t < tris.size(); ++t) s.F.row(static_cast<Eigen::Index>(t)) = m.F.row(tris[t]);
  return internal::CompactMesh(s);
}

int Find(std::vector<int>& parent, int x) {
  while (parent[x] != x) x = parent[x] = parent[parent[x]];
  return x;
}

// The connected piece (triangles sharing vertices) of largest area.
Mesh LargestComponent(const Mesh& m) {
  if (m.F.rows() == 0) return m;
  std::vector<int> parent(static_cast<size_t>(m.V.rows()));
  std::iota(parent.begin(), parent.end(), 0);
  for (Eigen::Index t = 0; t < m.F.rows(); ++t)
    for (int c = 1; c < 3; ++c) {
      const int a = Find(parent, m.F(t, 0)), b = Find(parent, m.F(t, c));
      if (a != b) parent[std::max(a, b)] = std::min(a, b);
    }
  std::vector<double> area(parent.size(), 0.0);
  for (Eigen::Index t = 0; t < m.F.rows(); ++t) {
    const Eigen::Vector3d p0 = m.V.row(m.F(t, 0)), p1 = m.V.row(m.F(t, 1)), p2 = m.V.row(m.F(t, 2));
    area[Find(parent, m.F(t, 0))] += (p1 - p0).cross(p2 - p0).norm();
  }
  const int best = static_cast<int>(std::max_element(area.begin(), area.end()) - area.begin());
  std::vector<Eigen::Index> keep;
  for (Eigen::Index t = 0; t < m.F.rows(); ++t)
    if (Find(parent, m.F(t, 0)) == best) keep.push_back(t);
  return SubMesh(m, keep);
}

// Cleans the triangle selection of the dome on the closed abdominal surface
// (candidates: the triangles that take part, here all; sel: selected at start). The per-triangle
// test flickers along the rim, where the walk to the lung is about max_gap,
// which leaves spikes, notches, stray triangles and "bow-tie" vertices
// (selected triangles meeting at a vertex only). Steps, all deterministic:
//   1. two majority passes over edge neighbours: a candidate with >= 2 of its 3
//      neighbours selected is selected, one with <= 1 is not;
//   2. holes (pieces of unselected candidates enclosed by selected ones)
//      smaller than min_area_m2 are filled;
//   3. at every vertex whose selected triangles form several fans (groups
//      connected through edges around the vertex), all fans but the largest
//      are dropped, repeated until none is left: the result is manifold;
//   4. edge-connected pieces smaller than min_area_m2 are dropped.
std::vector<Eigen::Index> CleanSelection(const Mesh& m, const std::vector<Eigen::Index>& candidates,
                                         std::vector<char> sel, double min_area_m2) {
  const Eigen::Index nc = static_cast<Eigen::Index>(candidates.size());
  // Vertex -> candidate triangles (CSR).
  std::vector<int> start(static_cast<size_t>(m.V.rows()) + 1, 0);
  for (Eigen::Index c = 0; c < nc; ++c)
    for (int k = 0; k < 3; ++k) ++start[m.F(candidates[c], k) + 1];
  for (size_t v = 1; v < start.size(); ++v) start[v] += start[v - 1];
  std::vector<int> incident(static_cast<size_t>(start.back()));
  {
    std::vector<int> fill(start.begin(), start.end() - 1);
    for (Eigen::Index c = 0; c < nc; ++c)
      for (int k = 0; k < 3; ++k) incident[fill[m.F(candidates[c], k)]++] = static_cast<int>(c);
  }
  auto has_vertex = [&](int c, int v) {
    const Eigen::Index t = candidates[c];
    return m.F(t, 0) == v || m.F(t, 1) == v || m.F(t, 2) == v;
  };
  // Edge neighbours among the candidates (-1: none); the input is manifold.
  std::vector<std::array<int, 3>> nb(static_cast<size_t>(nc), {-1, -1, -1});
  for (Eigen::Index c = 0; c < nc; ++c)
    for (int k = 0; k < 3; ++k) {
      const int a = m.F(candidates[c], k), b = m.F(candidates[c], (k + 1) % 3);
      for (int q = start[a]; q < start[a + 1]; ++q)
        if (incident[q] != c && has_vertex(incident[q], b)) nb[c][k] = incident[q];
    }
  for (int pass = 0; pass < 2; ++pass) {
    std::vector<char> next = sel;
    for (Eigen::Index c = 0; c < nc; ++c) {
      int count = 0;
      for (int n : nb[c]) count += n >= 0 && sel[n];
      next[c] = count >= 2;
    }
    sel.swap(next);
  }
  // Holes: pieces of unselected candidates, smaller than min_area_m2, whose
  // every edge neighbour is a selected candidate, are filled.
  auto tri_area = [&](int c) {
    const Eigen::Index t = candidates[c];
    const Eigen::Vector3d p0 = m.V.row(m.F(t, 0)), p1 = m.V.row(m.F(t, 1)), p2 = m.V.row(m.F(t, 2));
    return 0.5 * (p1 - p0).cross(p2 - p0).norm();
  };
  {
    std::vector<char> seen(static_cast<size_t>(nc), 0);
    for (Eigen::Index c0 = 0; c0 < nc; ++c0) {
      if (sel[c0] || seen[c0]) continue;
      std::vector<int> hole{static_cast<int>(c0)}, stack{static_cast<int>(c0)};
      seen[c0] = 1;
      bool enclosed = true;
      double area = 0;
      while (!stack.empty()) {
        const int c = stack.back();
        stack.pop_back();
        area += tri_area(c);
        for (int n : nb[c]) {
          if (n < 0) enclosed = false;  // borders a triangle that takes no part
          else if (!sel[n] && !seen[n]) seen[n] = 1, hole.push_back(n), stack.push_back(n);
        }
      }
      if (enclosed && area < min_area_m2)
        for (int c : hole) sel[c] = 1;
    }
  }
  std::vector<int> around, fan, size;
  std::vector<size_t> stack;
  for (int pass = 0; pass < 20; ++pass) {
    bool changed = false;
    for (Eigen::Index v = 0; v < m.V.rows(); ++v) {
      int selected = 0;
      for (int q = start[v]; q < start[v + 1]; ++q) selected += sel[incident[q]] != 0;
      if (selected < 2) continue;
      around.clear();
      for (int q = start[v]; q < start[v + 1]; ++q)
        if (sel[incident[q]]) around.push_back(incident[q]);
      if (around.size() < 2) continue;
      fan.assign(around.size(), -1);
      int fans = 0;
      for (size_t s = 0; s < around.size(); ++s) {
        if (fan[s] >= 0) continue;
        stack.assign(1, s);
        fan[s] = fans;
        while (!stack.empty()) {
          const int c = around[stack.back()];
          stack.pop_back();
          for (int n : nb[c])
            for (size_t r = 0; r < around.size(); ++r)
              if (around[r] == n && fan[r] < 0) fan[r] = fans, stack.push_back(r);
        }
        ++fans;
      }
      if (fans < 2) continue;
      size.assign(static_cast<size_t>(fans), 0);
      for (int f : fan) ++size[f];
      const int keep = static_cast<int>(std::max_element(size.begin(), size.end()) - size.begin());
      for (size_t r = 0; r < around.size(); ++r)
        if (fan[r] != keep) sel[around[r]] = 0, changed = true;
    }
    if (!changed) break;
  }
  // Edge-connected pieces and their areas.
  std::vector<int> piece(static_cast<size_t>(nc), -1);
  std::vector<double> area;
  for (Eigen::Index c0 = 0; c0 < nc; ++c0) {
    if (!sel[c0] || piece[c0] >= 0) continue;
    const int id = static_cast<int>(area.size());
    area.push_back(0.0);
    std::vector<int> stack{static_cast<int>(c0)};
    piece[c0] = id;
    while (!stack.empty()) {
      const int c = stack.back();
      stack.pop_back();
      area[id] += tri_area(c);
      for (int n : nb[c])
        if (n >= 0 && sel[n] && piece[n] < 0) piece[n] = id, stack.push_back(n);
    }
  }
  std::vector<Eigen::Index> out;
  for (Eigen::Index c = 0; c < nc; ++c)
    if (sel[c] && area[piece[c]] >= min_area_m2) out.push_back(candidates[c]);
  return out;
}

// Apex by a quadratic height fit near the top (see diaphragm.h).
void FindApex(const Mesh& m, double band_m, double max_rise_m, DiaphragmPhase* out) {
  Eigen::Index top = 0;
  m.V.col(2).maxCoeff(&top);
  const Eigen::Vector3d high = m.V.row(top).transpose();
  out->highest_vertex_ras_m = high;
  out->apex_ras_m = high;
  out->apex_from_fit = false;
  std::vector<Eigen::Index> near;
  for (Eigen::Index p = 0; p < m.V.rows(); ++p)
    if (m.V(p, 2) >= high.z() - band_m) near.push_back(p);
  if (near.size() >= 12) {
    Eigen::MatrixXd A(static_cast<Eigen::Index>(near.size()), 6);
    Eigen::VectorXd b(static_cast<Eigen::Index>(near.size()));
    Eigen::Vector2d lo = Eigen::Vector2d::Constant(HUGE_VAL), hi = -lo;
    for (size_t r = 0; r < near.size(); ++r) {
      const double x = m.V(near[r], 0) - high.x(), y = m.V(near[r], 1) - high.y();
      A.row(static_cast<Eigen::Index>(r)) << 1, x, y, x * x, x * y, y * y;
      b[static_cast<Eigen::Index>(r)] = m.V(near[r], 2) - high.z();
      lo = lo.cwiseMin(Eigen::Vector2d(x, y));
      hi = hi.cwiseMax(Eigen::Vector2d(x, y));
    }
    const Eigen::VectorXd c = A.colPivHouseholderQr().solve(b);
    Eigen::Matrix2d H;
    H << 2 * c[3], c[4], c[4], 2 * c[5];
    if (c.allFinite() && H(0, 0) < 0 && H.determinant() > 0) {
      const Eigen::Vector2d xy = H.ldlt().solve(-Eigen::Vector2d(c[1], c[2]));
      if ((xy.array() >= lo.array()).all() && (xy.array() <= hi.array()).all()) {
        const double x = xy[0], y = xy[1];
        const double s = c[0] + c[1] * x + c[2] * y + c[3] * x * x + c[4] * x * y + c[5] * y * y;
        // A cap cut by the image (or by max_gap) extrapolates upwards: refuse
        // a peak more than max_rise_m above the highest vertex.
        if (s >= -band_m && s <= max_rise_m) {
          out->apex_ras_m = high + Eigen::Vector3d(x, y, s);
          out->apex_from_fit = true;
        }
      }
    }
  }
  out->apex_height_m = out->apex_ras_m.z();
}

}  // namespace

bool DiaphragmOptions::IsValid(std::string* why) const {
  auto fail = [why](const std::string& s) {
    if (why) *why = s;
    return false;
  };
  const bool have_threshold = !std::isnan(threshold);
  const bool have_labels = !lung_labels.empty() || !abdomen_labels.empty();
  if (!have_labels && !have_threshold) return fail("labels/threshold: give lung and abdomen labels, or a threshold");
  if (have_labels && have_threshold) return fail("labels/threshold: give labels or a threshold, not both");
  if (have_labels) {
    if (lung_labels.empty()) return fail("lung_labels: empty");
    if (abdomen_labels.empty()) return fail("abdomen_labels: empty");
    const std::set<int> lung(lung_labels.begin(), lung_labels.end());
    for (int a : abdomen_labels)
      if (lung.count(a)) return fail("labels: " + std::to_string(a) + " is both a lung and an abdomen label");
  }
  if (have_threshold && !std::isfinite(threshold)) return fail("threshold: must be finite");
  if (!(max_gap_m > 0) || !std::isfinite(max_gap_m)) return fail("max_gap_m: must be finite and > 0");
  if (!(min_up_component >= -1 && min_up_component < 1)) return fail("min_up_component: must be in [-1, 1)");
  const std::string problem = internal::SurfaceProcessingProblem(indicator_sigma_m, mesh_smoothing_iterations,
                                                                 mesh_smoothing_pass_band, target_edge_length_m);
  if (!problem.empty()) return fail(problem);
  if (!(min_piece_area_m2 >= 0) || !std::isfinite(min_piece_area_m2))
    return fail("min_piece_area_m2: must be finite and >= 0");
  if (!(apex_fit_band_m >= 0) || !std::isfinite(apex_fit_band_m))
    return fail("apex_fit_band_m: must be finite and >= 0");
  return true;
}

DiaphragmPhase ExtractDiaphragmPhase(const Volume& volume, int64_t frame, const DiaphragmOptions& options,
                                     const std::string& name) {
  std::string why;
  if (!options.IsValid(&why)) throw IoError(name, "options", why);
  internal::ValidateVolume(volume, frame, name);
  const bool intensity = options.abdomen_labels.empty();
  internal::RegionSpec abdomen, lung;
  abdomen.labels = options.abdomen_labels;
  lung.labels = options.lung_labels;
  abdomen.threshold = lung.threshold = options.threshold;
  lung.below = true;

  // The closed abdominal surface is not needed: no padding, so the image
  // border adds no faces (they could not have lung above anyway).
  Mesh closed = internal::ExtractRegionSurface(volume, frame, abdomen, /*pad=*/false,
                                               options.indicator_sigma_m, nullptr);
  closed = internal::SmoothMesh(closed, options.mesh_smoothing_iterations, options.mesh_smoothing_pass_band);

  const VoxelSampler sampler(volume, frame);
  const Eigen::Vector3d edge = internal::VoxelEdges_m(volume);
  const double step = 0.5 * edge.minCoeff();
  const double reentry = edge.norm();  // near the start the nearest voxel may be the abdomen's own
  const int steps = std::max(1, static_cast<int>(std::ceil(options.max_gap_m / step)));
  // Every triangle takes part in the clean-up (a staircase surface has some
  // down-facing facets inside an up-facing region); only up-facing ones with
  // lung above start selected.
  std::vector<Eigen::Index> candidates(static_cast<size_t>(closed.F.rows()));
  std::iota(candidates.begin(), candidates.end(), Eigen::Index(0));
  std::vector<char> lung_above_of(candidates.size(), 0);
  for (Eigen::Index t = 0; t < closed.F.rows(); ++t) {
    const Eigen::Vector3d p0 = closed.V.row(closed.F(t, 0)), p1 = closed.V.row(closed.F(t, 1)),
                          p2 = closed.V.row(closed.F(t, 2));
    const Eigen::Vector3d n = (p1 - p0).cross(p2 - p0);
    const double len = n.norm();
    if (!(len > 0) || !(n.z() / len > options.min_up_component)) continue;
    const Eigen::Vector3d c = (p0 + p1 + p2) / 3.0;
    bool lung_above = false;
    if (intensity) {
      lung_above = lung.Contains(sampler.At(c + Eigen::Vector3d(0, 0, options.max_gap_m)));
    } else {
      for (int s = 1; s <= steps && !lung_above; ++s) {
        const double h = std::min(options.max_gap_m, s * step);
        const float v = sampler.At(c + Eigen::Vector3d(0, 0, h));
        if (std::isnan(v)) break;  // left the image
        if (lung.Contains(v)) lung_above = true;
        else if (h > reentry && abdomen.Contains(v)) break;
      }
    }
    lung_above_of[static_cast<size_t>(t)] = lung_above;
  }
  Mesh dome = SubMesh(closed, CleanSelection(closed, candidates, lung_above_of, options.min_piece_area_m2));
  if (options.largest_component_only) dome = LargestComponent(dome);
  dome = internal::DecimateMesh(dome, options.target_edge_length_m);

  DiaphragmPhase out;
  out.frame = frame;
  out.surface = dome;
  out.vertices = dome.V.rows();
  out.triangles = dome.F.rows();
  out.area_m2 = internal::MeshArea_m2(dome);
  if (dome.F.rows() > 0) FindApex(dome, std::max(options.apex_fit_band_m, 2.0 * edge.maxCoeff()), edge.maxCoeff(), &out);
  return out;
}

std::vector<DiaphragmPhase> ExtractDiaphragm(const Volume& volume, const DiaphragmOptions& options,
                                             const std::string& name) {
  std::vector<DiaphragmPhase> phases;
  internal::ValidateVolume(volume, 0, name);
  for (int64_t t = 0; t < volume.nt(); ++t) phases.push_back(ExtractDiaphragmPhase(volume, t, options, name));
  return phases;
}

}  // namespace respira::data_io
