#include "respira/sim/builder.h"

#include <cmath>
#include <limits>
#include <map>
#include <tuple>
#include <sstream>
#include <unordered_map>

#include "respira/sim/contact.h"
#include "respira/sim/layer.h"
#include "respira/sim/shape_memory.h"
#include "respira/sim/step/workspace.h"
#include "respira/sim/volume.h"

namespace respira::sim {

namespace {

std::string Where(const std::string& region) { return "region '" + region + "': "; }

// Contour gather structure (see Compartment): distinct vertices and, for each,
// the face corners it owns, in increasing corner order.
void BuildContourIndex(const Triangles& F, std::vector<Index>* vertices, std::vector<int32_t>* offset,
                       std::vector<int32_t>* corner) {
  std::map<Index, std::vector<int32_t>> by_vertex;
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k) by_vertex[F(f, k)].push_back(static_cast<int32_t>(3 * f + k));
  vertices->clear();
  offset->assign(1, 0);
  corner->clear();
  for (const auto& [v, corners] : by_vertex) {
    vertices->push_back(v);
    corner->insert(corner->end(), corners.begin(), corners.end());
    offset->push_back(static_cast<int32_t>(corner->size()));
  }
}

}  // namespace

Index ModelBuilder::FindOrAddElement(const Eigen::Vector3d& p, double tol) {
  // Linear scan is quadratic; a hash of quantised positions keeps it linear.
  // The grid cell is the tolerance, and the 27 neighbouring cells are checked.
  if (tol > 0) {
    const auto key = [&](const Eigen::Vector3d& q, int dx, int dy, int dz) {
      return std::make_tuple(static_cast<long long>(std::floor(q.x() / tol)) + dx,
                             static_cast<long long>(std::floor(q.y() / tol)) + dy,
                             static_cast<long long>(std::floor(q.z() / tol)) + dz);
    };
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz) {
          auto it = grid_.find(key(p, dx, dy, dz));
          if (it == grid_.end()) continue;
          for (Index e : it->second)
            if ((positions_[e] - p).norm() <= tol) return e;
        }
    const Index id = static_cast<Index>(positions_.size());
    positions_.push_back(p);
    grid_[key(p, 0, 0, 0)].push_back(id);
    return id;
  }
  positions_.push_back(p);
  return static_cast<Index>(positions_.size()) - 1;
}

int ModelBuilder::AddRegion(const std::string& name, const Eigen::MatrixX3d& V, const MatrixX3i& F,
                            const RegionParameters& params) {
  if (name.empty()) throw ModelError("a region needs a name");
  for (const auto& r : regions_)
    if (r.name == name) throw ModelError(Where(name) + "a region of that name already exists");
  if (V.rows() == 0) throw ModelError(Where(name) + "the mesh has no vertices");
  if (!V.allFinite()) throw ModelError(Where(name) + "the mesh has non-finite vertex coordinates");
  if (!(params.mass_kg > 0) || !std::isfinite(params.mass_kg))
    throw ModelError(Where(name) + "mass_kg must be positive and finite");
  if (!(params.k_elasticity_N_per_m >= 0) || !std::isfinite(params.k_elasticity_N_per_m))
    throw ModelError(Where(name) + "k_elasticity_N_per_m must be >= 0 and finite");
  if (!(params.stiffening_strain >= 0) || !std::isfinite(params.stiffening_strain))
    throw ModelError(Where(name) + "stiffening_strain must be >= 0 (0: linear) and finite");
  if (!(params.damping_N_s_per_m >= 0) || !std::isfinite(params.damping_N_s_per_m))
    throw ModelError(Where(name) + "damping_N_s_per_m must be >= 0 and finite");
  if (params.kind == RegionKind::kLayer)
    throw ModelError(Where(name) + "layer regions are added with AddLayerRegion");
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k)
      if (F(f, k) < 0 || F(f, k) >= V.rows()) {
        std::ostringstream s;
        s << "triangle " << f << " refers to vertex " << F(f, k) << ", but the mesh has " << V.rows()
          << " vertices";
        throw ModelError(Where(name) + s.str());
      }
  const SurfaceTopology topo = AnalyzeSurface(F, static_cast<int>(V.rows()));
  if (topo.degenerate_triangles > 0)
    throw ModelError(Where(name) + std::to_string(topo.degenerate_triangles) +
                     " triangle(s) repeat a vertex");
  if (params.require_closed && !topo.closed) {
    std::ostringstream s;
    s << "a closed surface is required, but the mesh has " << topo.boundary_edges << " boundary edge(s) and "
      << topo.non_manifold_edges << " non-manifold edge(s)";
    throw ModelError(Where(name) + s.str());
  }
  if (!topo.edge_manifold)
    throw ModelError(Where(name) + std::to_string(topo.non_manifold_edges) +
                     " edge(s) are shared by more than two triangles (non-manifold)");
  if (!topo.oriented)
    throw ModelError(Where(name) + "triangles are not consistently oriented");
  PendingRegion r;
  r.name = name;
  r.params = params;
  r.F_local = F;
  r.elements.resize(static_cast<size_t>(V.rows()));
  for (Eigen::Index i = 0; i < V.rows(); ++i)
    r.elements[i] = FindOrAddElement(V.row(i).transpose(), params.share_tolerance_m);
  regions_.push_back(std::move(r));
  return static_cast<int>(regions_.size()) - 1;
}

int ModelBuilder::AddCompartment(const std::string& name, const std::vector<std::string>& regions,
                                 double tolerance_relative) {
  if (regions.empty()) throw ModelError("compartment '" + name + "': no regions given");
  if (!(tolerance_relative > 0)) throw ModelError("compartment '" + name + "': tolerance must be positive");
  compartments_.push_back({name, regions, tolerance_relative});
  return static_cast<int>(compartments_.size()) - 1;
}

void ModelBuilder::Fix(const std::vector<Index>& elements) {
  fixed_.insert(fixed_.end(), elements.begin(), elements.end());
}
void ModelBuilder::AddLocalForce(LocalForce f) { local_forces_.push_back(std::move(f)); }
void ModelBuilder::AddPressureLoad(const std::string& name, const std::string& region, double pressure_Pa,
                                   PiecewiseLinear factor) {
  PressureLoad p;
  p.name = name;
  p.pressure_Pa = pressure_Pa;
  p.factor = std::move(factor);
  pressure_loads_.emplace_back(region, std::move(p));
}
void ModelBuilder::AddActuator(LinearActuator<double> a) { actuators_.push_back(std::move(a)); }
void ModelBuilder::AddImposedDisplacement(ImposedDisplacement d) { imposed_.push_back(std::move(d)); }
void ModelBuilder::Track(const std::string& name, Index element) { tracked_.push_back({name, element}); }
int ModelBuilder::AddLayerRegion(const std::string& name, const Eigen::MatrixX3d& V, const MatrixX3i& F,
                                 const std::vector<std::string>& followed, std::optional<double> offset_m,
                                 double mass_kg) {
  if (followed.empty()) throw ModelError(Where(name) + "a layer must follow at least one region");
  if (offset_m && !std::isfinite(*offset_m)) throw ModelError(Where(name) + "offset_m is not finite");
  RegionParameters p;
  p.kind = RegionKind::kElastic;  // validated as a surface like any other, then marked as a layer
  p.mass_kg = mass_kg;
  p.share_tolerance_m = 0;  // a layer never shares elements with what it follows
  const int r = AddRegion(name, V, F, p);
  regions_[r].params.kind = RegionKind::kLayer;
  layers_.push_back({r, followed, offset_m});
  return r;
}

void ModelBuilder::AddLungMechanics(const std::string& region, const LungMechanics<double>& lung,
                                    const std::string& abdominal_compartment,
                                    std::optional<double> rest_pleural_pressure_Pa) {
  const std::string where = "lung '" + region + "': ";
  const auto& cv = lung.curve_volume_m3;
  const auto& cp = lung.curve_pressure_Pa;
  if (cv.size() != cp.size()) throw ModelError(where + "the curve's volumes and pressures differ in number");
  if (cv.empty()) {
    if (!(lung.compliance_m3_per_Pa > 0) || !std::isfinite(lung.compliance_m3_per_Pa))
      throw ModelError(where + "compliance_m3_per_Pa must be positive and finite");
    if (rest_pleural_pressure_Pa && !std::isfinite(*rest_pleural_pressure_Pa))
      throw ModelError(where + "rest_pleural_pressure_Pa must be finite");
    if (!rest_pleural_pressure_Pa && (!(lung.relaxation_volume_m3 >= 0) || !std::isfinite(lung.relaxation_volume_m3)))
      throw ModelError(where + "relaxation_volume_m3 must be >= 0 and finite");
  } else {
    if (cv.size() < 2) throw ModelError(where + "a recoil curve needs at least 2 points");
    if (rest_pleural_pressure_Pa) throw ModelError(where + "a rest pleural pressure needs the linear law");
    for (size_t k = 0; k < cv.size(); ++k) {
      if (!std::isfinite(cv[k]) || !std::isfinite(cp[k])) throw ModelError(where + "the curve has a non-finite value");
      if (k > 0 && !(cv[k] > cv[k - 1])) throw ModelError(where + "the curve's volumes must increase");
      if (k > 0 && !(cp[k] > cp[k - 1]))
        throw ModelError(where + "the curve's pressures must increase (a lung with a falling recoil is unstable)");
    }
  }
  if (!(lung.resistance_Pa_s_per_m3 >= 0) || !std::isfinite(lung.resistance_Pa_s_per_m3))
    throw ModelError(where + "resistance_Pa_s_per_m3 must be >= 0 and finite");
  if (!std::isfinite(lung.balanced_pleural_pressure_Pa))
    throw ModelError(where + "balanced_pleural_pressure_Pa must be finite");
  for (const PendingLung& p : lungs_)
    if (p.region == region) throw ModelError(where + "the region already has a lung law");
  lungs_.push_back({region, abdominal_compartment, lung, rest_pleural_pressure_Pa});
}

void ModelBuilder::AddContact(const std::string& name, const std::string& a, const std::string& b,
                              double margin_m) {
  if (!(margin_m >= 0) || !std::isfinite(margin_m)) throw ModelError("contact '" + name + "': margin_m must be >= 0");
  contacts_.push_back({name, a, b, margin_m});
}

void ModelBuilder::SetCompartmentContentsDensity(const std::string& name, double density_kg_per_m3) {
  if (!(density_kg_per_m3 > 0) || !std::isfinite(density_kg_per_m3))
    throw ModelError("compartment '" + name + "': the contents' density must be > 0 and finite");
  contents_density_[name] = density_kg_per_m3;
}

void ModelBuilder::AddPlaneObstacle(const std::string& name, const std::string& region,
                                    const Eigen::Vector3d& point_m, const Eigen::Vector3d& normal,
                                    double margin_m) {
  if (!(margin_m >= 0) || !std::isfinite(margin_m))
    throw ModelError("plane obstacle '" + name + "': margin_m must be >= 0");
  if (!point_m.allFinite()) throw ModelError("plane obstacle '" + name + "': point_m must be finite");
  if (!normal.allFinite() || !(normal.norm() > 0))
    throw ModelError("plane obstacle '" + name + "': the normal must be finite and non-zero");
  PlaneObstacle p;
  p.name = name;
  p.point_m = point_m;
  p.unit_normal = normal.normalized();
  p.margin_m = margin_m;
  planes_.push_back({region, std::move(p)});
}

void ModelBuilder::AddMuscleContraction(const std::string& region, const std::vector<int>& rim_a,
                                        const std::vector<int>& rim_b, const Eigen::Vector3d& direction,
                                        double k, const Activation& activation, const FibreOptions& fibres) {
  std::string err;
  if (!activation.IsValid(&err)) throw ModelError("muscle '" + region + "': activation: " + err);
  if (!(k >= 0) || !std::isfinite(k)) throw ModelError("muscle '" + region + "': k_N_per_m must be >= 0");
  muscles_.push_back({region, rim_a, rim_b, direction, k, activation, fibres});
}

void ModelBuilder::AddBallJoint(const std::string& name, const std::string& a, const std::string& b,
                                const Eigen::Vector3d& anchor_m) {
  joints_.push_back({name, JointType::kBall, a, b, anchor_m, Eigen::Vector3d::UnitZ()});
}
void ModelBuilder::AddHingeJoint(const std::string& name, const std::string& a, const std::string& b,
                                 const Eigen::Vector3d& anchor_m, const Eigen::Vector3d& axis) {
  if (!(axis.norm() > 0)) throw ModelError("joint '" + name + "': the hinge axis is zero");
  joints_.push_back({name, JointType::kHinge, a, b, anchor_m, axis.normalized()});
}
void ModelBuilder::AddElasticLink(const std::string& name, const std::string& a, int vertex_a,
                                  const std::string& b, double k, double rest_length_m) {
  if (!(k >= 0) || !std::isfinite(k)) throw ModelError("link '" + name + "': k_N_per_m must be >= 0");
  links_.push_back({name, a, b, vertex_a, k, rest_length_m});
}

ShapeMemory<double> BuildShapeMemory(const std::string& region_name, const std::vector<Index>& elements,
                                     const Triangles& F, const Matrix3X<double>& X,
                                     double k_elasticity_N_per_m) {
  ShapeMemory<double> sm;
  sm.k_elasticity_N_per_m = k_elasticity_N_per_m;
  const int nodes = static_cast<int>(elements.size());
  std::unordered_map<Index, int> local;
  for (int l = 0; l < nodes; ++l) local.emplace(elements[l], l);
  // For every node, the directed ring edges a -> b of its incident faces
  // (face (i, a, b) counter-clockwise).
  std::vector<std::vector<std::pair<Index, Index>>> fan(nodes);
  std::map<std::pair<Index, Index>, Index> opposite;  // directed edge (a, b) -> third vertex
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      const Index i = F(f, k), a = F(f, (k + 1) % 3), b = F(f, (k + 2) % 3);
      fan[local.at(i)].emplace_back(a, b);
      opposite[{a, b}] = i;
    }
  sm.ring_offset.assign(1, 0);
  for (int l = 0; l < nodes; ++l) {
    const Index node = elements[l];
    auto& edges = fan[l];
    if (edges.empty())
      throw ModelError(Where(region_name) + "element " + std::to_string(node) + " belongs to no triangle");
    // Start at a boundary neighbour (one that is never an edge's end) if any.
    std::map<Index, Index> next;
    std::map<Index, int> is_end;
    for (const auto& [a, b] : edges) {
      if (!next.emplace(a, b).second)
        throw ModelError(Where(region_name) + "element " + std::to_string(node) +
                         " has a non-manifold neighbourhood");
      is_end[b] += 1;
    }
    Index start = edges.front().first;
    bool closed = true;
    for (const auto& [a, b] : edges)
      if (!is_end.count(a)) {
        start = a;
        closed = false;
      }
    std::vector<Index> ring{start};
    Index cur = start;
    while (true) {
      auto it = next.find(cur);
      if (it == next.end()) break;
      cur = it->second;
      if (cur == start) break;
      ring.push_back(cur);
      if (ring.size() > edges.size() + 1) break;
    }
    const size_t expected = closed ? edges.size() : edges.size() + 1;
    if (ring.size() != expected)
      throw ModelError(Where(region_name) + "element " + std::to_string(node) +
                       " joins two separate fans of triangles (non-manifold vertex)");
    if (!closed && ring.size() == 2) {
      // A corner with one triangle: complete the fan with the vertex across.
      auto it = opposite.find({ring[1], ring[0]});
      if (it == opposite.end())
        throw ModelError(Where(region_name) + "element " + std::to_string(node) +
                         " has only two neighbours and no triangle beyond them: its shape cannot be memorised");
      ring.insert(ring.begin() + 1, it->second);
    }
    if (static_cast<int>(ring.size()) > kMaxRing)
      throw ModelError(Where(region_name) + "element " + std::to_string(node) + " has " +
                       std::to_string(ring.size()) + " neighbours; at most " + std::to_string(kMaxRing) +
                       " are supported");
    Eigen::Matrix3Xd Q(3, static_cast<Eigen::Index>(ring.size()));
    for (size_t k = 0; k < ring.size(); ++k) Q.col(k) = X.col(ring[k]);
    // Degenerate rings (collinear neighbours) would give NaN targets.
    const Eigen::Vector3d c = Q.rowwise().mean();
    Eigen::Vector3d m = Eigen::Vector3d::Zero();
    const int n = static_cast<int>(ring.size());
    for (int k = 0; k < (closed ? n : n - 1); ++k) m += (Q.col(k) - c).cross(Q.col((k + 1) % n) - c);
    const double scale = (Q.colwise() - c).squaredNorm() / n;
    if (!(m.norm() > 1e-10 * scale))
      throw ModelError(Where(region_name) + "element " + std::to_string(node) +
                       " has a degenerate (flat or collinear) ring of neighbours");
    const ShapeMemoryCoordinates abg = ComputeShapeMemoryCoordinates(X.col(node), Q, closed);
    sm.ring.insert(sm.ring.end(), ring.begin(), ring.end());
    sm.ring_offset.push_back(static_cast<int32_t>(sm.ring.size()));
    sm.ring_closed.push_back(closed ? 1 : 0);
    sm.alpha_m.push_back(abg.alpha_m);
    sm.beta_m.push_back(abg.beta_m);
    sm.gamma_m.push_back(abg.gamma_m);
    sm.ring_radius_m.push_back(std::sqrt(scale));
  }
  // Reaction gather: ring slot s (holding a force on ring[s]) goes to the
  // local node of ring[s]; slots are listed in increasing order.
  std::vector<std::vector<int32_t>> incoming(nodes);
  for (size_t s = 0; s < sm.ring.size(); ++s) {
    auto it = local.find(sm.ring[s]);
    if (it == local.end())
      throw ModelError(Where(region_name) + "a ring refers to an element outside the region");
    incoming[it->second].push_back(static_cast<int32_t>(s));
  }
  sm.in_offset.assign(1, 0);
  for (int l = 0; l < nodes; ++l) {
    sm.in_slot.insert(sm.in_slot.end(), incoming[l].begin(), incoming[l].end());
    sm.in_offset.push_back(static_cast<int32_t>(sm.in_slot.size()));
  }
  return sm;
}

Model<double> ModelBuilder::Build() const {
  Model<double> m;
  const Index n = num_elements();
  if (n == 0) throw ModelError("the model has no elements");
  m.x.resize(3, n);
  for (Index i = 0; i < n; ++i) m.x.col(i) = positions_[i];
  m.v.setZero(3, n);
  m.x_rest = m.x;
  m.mass_kg.assign(n, 0.0);
  m.damping_N_s_per_m.assign(n, 0.0);
  m.fixed.assign(n, 0);
  m.gravity_m_per_s2 = gravity_;
  for (const PendingRegion& pr : regions_) {
    Region<double> r;
    r.name = pr.name;
    r.kind = pr.params.kind;
    // Distinct elements, in first-use order (a mesh may repeat a position).
    std::vector<uint8_t> seen(n, 0);
    for (Index e : pr.elements)
      if (!seen[e]) {
        seen[e] = 1;
        r.elements.push_back(e);
      }
    r.triangles.resize(pr.F_local.rows(), 3);
    for (Eigen::Index f = 0; f < pr.F_local.rows(); ++f)
      for (int k = 0; k < 3; ++k) r.triangles(f, k) = pr.elements[pr.F_local(f, k)];
    MatrixX3i Fg = r.triangles.cast<int>();
    const SurfaceTopology topo = AnalyzeSurface(Fg, n);
    if (topo.degenerate_triangles > 0)
      throw ModelError(Where(r.name) + "merging coincident vertices made triangles degenerate");
    r.closed = topo.closed && topo.oriented;
    // Mass spread by lumped area over the region's elements.
    Eigen::MatrixX3d V = m.x.transpose();
    const Eigen::VectorXd A = VertexAreas(V, Fg);
    double total = 0;
    for (Index e : r.elements) total += A(e);
    for (Index e : r.elements) {
      const double share = total > 0 ? A(e) / total : 1.0 / r.elements.size();
      m.mass_kg[e] += pr.params.mass_kg * share;
      // Shared elements take the larger medium coefficient of their regions.
      m.damping_N_s_per_m[e] = std::max(m.damping_N_s_per_m[e], pr.params.damping_N_s_per_m);
    }
    if (r.kind == RegionKind::kElastic || r.kind == RegionKind::kMuscular)  // layers have no memory
    {
      r.memory = BuildShapeMemory(r.name, r.elements, r.triangles, m.x, pr.params.k_elasticity_N_per_m);
      r.memory.stiffening_strain = pr.params.stiffening_strain;
    }
    if (pr.params.membrane) {
      if (r.kind != RegionKind::kElastic && r.kind != RegionKind::kMuscular)
        throw ModelError(Where(r.name) + "a membrane applies to elastic and muscular regions only");
      r.membrane = BuildMembrane(r.name, r.triangles, m.x, *pr.params.membrane);
    }
    if (r.kind == RegionKind::kRigid) {
      RigidBody<double> body;
      body.name = r.name;
      body.region = static_cast<int>(m.regions.size());
      body.motion = pr.params.rigid_motion;
      body.mass_kg = pr.params.mass_kg;
      if (r.closed) {
        const MassProperties mp = ComputeMassProperties(V, Fg, 1.0);
        if (!(mp.volume_m3 > 0))
          throw ModelError(Where(r.name) + "a rigid region's closed surface must enclose a positive volume");
        body.rest_centre_m = mp.centre_of_mass_m;
        body.inertia_body_kg_m2 = mp.inertia_kg_m2 * (pr.params.mass_kg / mp.mass_kg);
      } else if (body.motion == RigidMotion::kFree) {
        throw ModelError(Where(r.name) + "a free rigid region needs a closed surface (for its inertia)");
      } else {
        Eigen::Vector3d c = Eigen::Vector3d::Zero();
        for (Index e : r.elements) c += m.x.col(e);
        body.rest_centre_m = c / static_cast<double>(r.elements.size());
      }
      body.centre_m = body.rest_centre_m;
      body.elements = r.elements;
      body.offsets_body_m.resize(3, static_cast<Eigen::Index>(r.elements.size()));
      for (size_t k = 0; k < r.elements.size(); ++k)
        body.offsets_body_m.col(k) = m.x.col(r.elements[k]) - body.rest_centre_m;
      body.drive_axis = pr.params.drive_axis;
      body.drive_pivot_m = pr.params.drive_pivot_m;
      body.drive_angle_rad = pr.params.drive_angle_rad;
      body.drive_translation_m = pr.params.drive_translation_m;
      body.drive_translation_factor = pr.params.drive_translation_factor;
      std::string err;
      if (!body.drive_angle_rad.IsValid(&err) || !body.drive_translation_factor.IsValid(&err))
        throw ModelError(Where(r.name) + "drive: " + err);
      m.rigid_bodies.push_back(std::move(body));
    }
    m.regions.push_back(std::move(r));
  }
  for (Index e : fixed_) {
    if (e < 0 || e >= n) throw ModelError("fixed element " + std::to_string(e) + " does not exist");
    m.fixed[e] = 1;
  }
  auto check_elements = [&](const std::string& what, const std::vector<Index>& es) {
    for (Index e : es)
      if (e < 0 || e >= n) throw ModelError(what + ": element " + std::to_string(e) + " does not exist");
  };
  std::string error;
  for (const LocalForce& f : local_forces_) {
    check_elements("local force '" + f.name + "'", f.elements);
    if (!f.force_N.allFinite()) throw ModelError("local force '" + f.name + "': force_N is not finite");
    if (!f.factor.IsValid(&error)) throw ModelError("local force '" + f.name + "': " + error);
    m.local_forces.push_back(f);
  }
  for (const auto& [region, load] : pressure_loads_) {
    const int r = m.FindRegion(region);
    if (r < 0) throw ModelError("pressure load '" + load.name + "': no region '" + region + "'");
    if (!m.regions[r].closed)
      throw ModelError("pressure load '" + load.name + "': region '" + region + "' is not a closed surface");
    PressureLoad p = load;
    p.triangles = m.regions[r].triangles;
    m.pressure_loads.push_back(std::move(p));
  }
  for (const auto& a : actuators_) {
    check_elements("actuator '" + a.name + "'", {a.element});
    if (a.target_kind == LinearActuator<double>::TargetKind::kElement)
      check_elements("actuator '" + a.name + "'", {a.target_element});
    m.actuators.push_back(a);
  }
  for (const auto& d : imposed_) {
    check_elements("imposed displacement '" + d.name + "'", d.elements);
    if (!d.factor.IsValid(&error)) throw ModelError("imposed displacement '" + d.name + "': " + error);
    m.imposed_displacements.push_back(d);
  }
  for (const auto& t : tracked_) {
    check_elements("tracked element '" + t.name + "'", {t.element});
    m.tracked.push_back(t);
  }
  auto body_of = [&](const std::string& what, const std::string& region) {
    if (region.empty()) return -1;
    for (size_t b = 0; b < m.rigid_bodies.size(); ++b)
      if (m.rigid_bodies[b].name == region) return static_cast<int>(b);
    throw ModelError(what + ": '" + region + "' is not a rigid region");
  };
  for (const PendingJoint& pj : joints_) {
    Joint j;
    j.name = pj.name;
    j.type = pj.type;
    j.body_a = body_of("joint '" + pj.name + "'", pj.a);
    j.body_b = body_of("joint '" + pj.name + "'", pj.b);
    if (j.body_a < 0) throw ModelError("joint '" + pj.name + "': region_a must be a rigid region");
    // At rest every body has the identity orientation: body-frame anchors are
    // offsets from the centre of mass.
    j.anchor_a_body_m = pj.anchor_m - m.rigid_bodies[j.body_a].rest_centre_m;
    j.anchor_b_body_m = j.body_b >= 0 ? Eigen::Vector3d(pj.anchor_m - m.rigid_bodies[j.body_b].rest_centre_m)
                                      : pj.anchor_m;
    j.axis_a_body = j.axis_b_body = pj.axis;
    m.joints.push_back(j);
  }
  for (const PendingLink& pl : links_) {
    const std::string what = "link '" + pl.name + "'";
    int ra = -1, rb = -1;
    for (size_t r = 0; r < regions_.size(); ++r) {
      if (regions_[r].name == pl.a) ra = static_cast<int>(r);
      if (regions_[r].name == pl.b) rb = static_cast<int>(r);
    }
    if (ra < 0 || rb < 0) throw ModelError(what + ": unknown region '" + (ra < 0 ? pl.a : pl.b) + "'");
    if (pl.vertex_a < 0 || pl.vertex_a >= static_cast<int>(regions_[ra].elements.size()))
      throw ModelError(what + ": vertex " + std::to_string(pl.vertex_a) + " is not in region '" + pl.a + "'");
    ElasticLink<double> l;
    l.name = pl.name;
    l.element = regions_[ra].elements[pl.vertex_a];
    l.k_N_per_m = pl.k;
    const Eigen::Vector3d p = m.x.col(l.element);
    double best = std::numeric_limits<double>::infinity();
    const Triangles& T = m.regions[rb].triangles;
    for (Eigen::Index f = 0; f < T.rows(); ++f) {
      const ClosestFeature cf = ClosestPointOnTriangle(p, m.x.col(T(f, 0)), m.x.col(T(f, 1)), m.x.col(T(f, 2)));
      if (cf.distance_m < best) {
        best = cf.distance_m;
        l.corners = {T(f, 0), T(f, 1), T(f, 2)};
        l.barycentric = cf.barycentric;
      }
    }
    if (!std::isfinite(best)) throw ModelError(what + ": region '" + pl.b + "' has no triangles");
    l.rest_length_m = pl.rest_length_m >= 0 ? pl.rest_length_m : best;
    m.links.push_back(l);
  }
  for (const PendingLayer& pl : layers_) {
    Model<double>::Layer layer;
    layer.region = pl.region;
    layer.nodes = m.regions[pl.region].elements;
    std::vector<Eigen::Vector3i> tris;
    for (const std::string& f : pl.followed) {
      const int r = m.FindRegion(f);
      if (r < 0) throw ModelError(Where(m.regions[pl.region].name) + "follows unknown region '" + f + "'");
      if (m.regions[r].kind == RegionKind::kLayer)
        throw ModelError(Where(m.regions[pl.region].name) + "cannot follow another layer ('" + f + "')");
      for (Eigen::Index t = 0; t < m.regions[r].triangles.rows(); ++t)
        tris.push_back(m.regions[r].triangles.row(t).transpose().cast<int>());
    }
    Triangles followed(static_cast<Eigen::Index>(tris.size()), 3);
    for (size_t t = 0; t < tris.size(); ++t) followed.row(t) = tris[t].transpose();
    try {
      layer.binding = BindLayer(m.x, layer.nodes, followed, pl.offset_m);
    } catch (const std::invalid_argument& e) {
      throw ModelError(Where(m.regions[pl.region].name) + e.what());
    }
    // Start where the binding says (at the given offset), at rest.
    PlaceLayer(m.x, layer.binding, layer.nodes, &m.x);
    for (Index e : layer.nodes) m.x_rest.col(e) = m.x.col(e);
    m.layers.push_back(std::move(layer));
  }
  for (const PendingContact& pc : contacts_) {
    const int ra = m.FindRegion(pc.a), rb = m.FindRegion(pc.b);
    if (ra < 0 || rb < 0)
      throw ModelError("contact '" + pc.name + "': unknown region '" + (ra < 0 ? pc.a : pc.b) + "'");
    if (!m.regions[rb].closed)
      throw ModelError("contact '" + pc.name + "': region '" + pc.b + "' must be a closed surface");
    m.contacts.push_back({pc.name, m.regions[ra].elements, m.regions[rb].triangles, pc.margin_m});
  }
  for (const auto& [name, density] : contents_density_) {
    bool known = false;
    for (const PendingCompartment& pc : compartments_) known |= pc.name == name;
    if (!known) throw ModelError("compartment '" + name + "': a contents density for no such compartment");
  }
  for (const PendingPlane& pp : planes_) {
    const int r = m.FindRegion(pp.region);
    if (r < 0) throw ModelError("plane obstacle '" + pp.plane.name + "': unknown region '" + pp.region + "'");
    PlaneObstacle plane = pp.plane;
    plane.elements = m.regions[r].elements;
    m.planes.push_back(std::move(plane));
  }
  for (const PendingMuscle& pm : muscles_) {
    const std::string what = "muscle '" + pm.region + "'";
    const int r = m.FindRegion(pm.region);
    if (r < 0) throw ModelError(what + ": no such region");
    if (m.regions[r].kind != RegionKind::kMuscular) throw ModelError(what + ": the region is not muscular");
    int pr = -1;
    for (size_t q = 0; q < regions_.size(); ++q)
      if (regions_[q].name == pm.region) pr = static_cast<int>(q);
    auto to_elements = [&](const std::vector<int>& verts) {
      std::vector<Index> out;
      for (int v : verts) {
        if (v < 0 || v >= static_cast<int>(regions_[pr].elements.size()))
          throw ModelError(what + ": rim vertex " + std::to_string(v) + " is not in the region's mesh");
        out.push_back(regions_[pr].elements[v]);
      }
      return out;
    };
    MuscleContraction<double> mc;
    mc.region = pm.region;
    mc.k_N_per_m = pm.k;
    mc.activation = pm.activation;
    try {
      if (!pm.rim_a.empty() || !pm.rim_b.empty())
        mc.fibres = FibresFromRims(m.x, m.regions[r].elements, m.regions[r].triangles, to_elements(pm.rim_a),
                                   to_elements(pm.rim_b), pm.fibres);
      else
        mc.fibres = FibresFromDirection(m.x, m.regions[r].triangles, pm.direction, pm.fibres);
    } catch (const std::invalid_argument& e) {
      throw ModelError(what + ": " + e.what());
    }
    if (mc.fibres.size() == 0) throw ModelError(what + ": no mesh edge follows the contraction direction");
    m.muscles.push_back(std::move(mc));
  }
  for (const PendingCompartment& pc : compartments_) {
    Compartment<double> c;
    c.name = pc.name;
    std::vector<Eigen::Vector3i> tris;
    for (const std::string& rn : pc.regions) {
      const int r = m.FindRegion(rn);
      if (r < 0) throw ModelError("compartment '" + pc.name + "': no region '" + rn + "'");
      for (Eigen::Index f = 0; f < m.regions[r].triangles.rows(); ++f)
        tris.push_back(m.regions[r].triangles.row(f).transpose().cast<int>());
    }
    c.triangles.resize(static_cast<Eigen::Index>(tris.size()), 3);
    for (size_t f = 0; f < tris.size(); ++f) c.triangles.row(f) = tris[f].transpose();
    const SurfaceTopology topo = AnalyzeSurface(c.triangles.cast<int>(), n);
    if (!topo.closed || !topo.oriented) {
      std::ostringstream s;
      s << "compartment '" << pc.name << "': its regions do not form a closed, consistently oriented surface ("
        << topo.boundary_edges << " boundary edge(s), " << topo.non_manifold_edges << " non-manifold edge(s))";
      throw ModelError(s.str());
    }
    c.target_volume_m3 = SurfaceVolume(m.x, c.triangles);
    if (!(c.target_volume_m3 > 0))
      throw ModelError("compartment '" + pc.name +
                       "': the enclosed volume is not positive (are the triangles oriented inwards?)");
    c.tolerance_m3 = pc.tolerance_relative * c.target_volume_m3;
    if (auto d = contents_density_.find(pc.name); d != contents_density_.end())
      c.contents_density_kg_per_m3 = d->second;
    BuildContourIndex(c.triangles, &c.vertices, &c.corner_offset, &c.corner);
    m.compartments.push_back(std::move(c));
  }
  for (const PendingLung& pl : lungs_) {
    const std::string where = "lung '" + pl.region + "': ";
    LungMechanics<double> lung = pl.lung;
    lung.name = pl.region;
    lung.region = m.FindRegion(pl.region);
    if (lung.region < 0) throw ModelError(where + "no such region");
    const Region<double>& region = m.regions[lung.region];
    if (!region.closed) throw ModelError(where + "the region must be a closed surface (its volume is the lung volume)");
    if (region.kind == RegionKind::kRigid) throw ModelError(where + "a rigid region cannot change its volume");
    for (size_t l = 0; l < m.layers.size(); ++l)
      if (m.layers[l].region == lung.region) lung.layer = static_cast<int>(l);
    lung.nodes = region.elements;
    std::map<Index, int32_t> local;
    for (size_t j = 0; j < lung.nodes.size(); ++j) local[lung.nodes[j]] = static_cast<int32_t>(j);
    lung.faces.resize(region.triangles.rows(), 3);
    for (Eigen::Index f = 0; f < region.triangles.rows(); ++f)
      for (int k = 0; k < 3; ++k) lung.faces(f, k) = local.at(region.triangles(f, k));
    if (!pl.abdominal_compartment.empty()) {
      for (size_t c = 0; c < m.compartments.size(); ++c)
        if (m.compartments[c].name == pl.abdominal_compartment) lung.abdominal_compartment = static_cast<int>(c);
      if (lung.abdominal_compartment < 0)
        throw ModelError(where + "no compartment named '" + pl.abdominal_compartment + "'");
    }
    if (pl.rest_pleural_pressure_Pa) {
      // P_pl = -(V - V0) / C_L at rest: V0 = V_rest + C_L P_pl,rest.
      lung.relaxation_volume_m3 =
          SurfaceVolume(m.x, region.triangles) + lung.compliance_m3_per_Pa * *pl.rest_pleural_pressure_Pa;
      if (!(lung.relaxation_volume_m3 > 0))
        throw ModelError(where + "rest_pleural_pressure_Pa gives a relaxation volume <= 0 (C_L P_pl too negative)");
    }
    m.lungs.push_back(std::move(lung));
  }
  return m;
}

}  // namespace respira::sim
