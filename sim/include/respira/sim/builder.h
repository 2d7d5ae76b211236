#pragma once
// ModelBuilder: turns surface meshes and parameters into a Model<double>.
//
//   ModelBuilder b;
//   RegionParameters p;  p.mass_kg = 1.0;  p.k_elasticity_N_per_m = 50.0;
//   int sphere = b.AddRegion("sphere", V, F, p);      // V in metres
//   b.AddCompartment("sphere", {"sphere"});           // incompressible
//   b.SetGravity({0, 0, -9.81});
//   Model<double> model = b.Build();
//
// Elements: every mesh vertex becomes an element, except vertices that
// coincide (within share_tolerance_m) with an element already in the model:
// those are shared, so two regions touching along a seam move as one.
// Masses: each region's mass_kg is spread over its vertices in proportion to
// their lumped area; a shared element receives the sum from its regions.
// All errors throw ModelError with a message naming the region and the cause.
#include <map>
#include <optional>
#include <stdexcept>
#include <tuple>
#include <string>
#include <vector>

#include "respira/sim/geometry.h"
#include "respira/sim/model.h"

namespace respira::sim {

class ModelError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Membrane moduli of an elastic or muscular region (membrane.h).
struct MembraneParameters {
  double youngs_modulus_times_thickness_N_per_m = 0.0;  // Et, N/m
  double poisson_ratio = 0.0;                           // nu, (-1, 0.5]
  double bending_modulus_N_m = 0.0;                     // D, N*m
};

struct RegionParameters {
  RegionKind kind = RegionKind::kElastic;
  double mass_kg = 1.0;                 // total region mass, > 0
  double k_elasticity_N_per_m = 0.0;    // shape-memory LAF stiffness (elastic, muscular)
  double stiffening_strain = 0.0;       // e0 of its strain stiffening (shape_memory_stiffening.h); 0: linear
  // A membrane law besides (or instead of, with k = 0) the shape memory
  // (elastic, muscular): none if unset.
  std::optional<MembraneParameters> membrane;
  double damping_N_s_per_m = 0.0;       // viscous medium, per element: F = -c v
  bool require_closed = false;          // reject open or non-manifold surfaces
  double share_tolerance_m = 1e-9;      // vertex merge distance with existing elements
  // Rigid regions (kind kRigid): mass_kg with the inertia of a uniform solid
  // of that mass bounded by the (closed) surface; an open surface is allowed
  // for fixed and driven bodies, whose inertia is never used.
  RigidMotion rigid_motion = RigidMotion::kFree;
  Eigen::Vector3d drive_axis = Eigen::Vector3d::UnitX();
  Eigen::Vector3d drive_pivot_m = Eigen::Vector3d::Zero();
  PiecewiseLinear drive_angle_rad;
  Eigen::Vector3d drive_translation_m = Eigen::Vector3d::Zero();
  PiecewiseLinear drive_translation_factor;
};

class ModelBuilder {
 public:
  // Adds a region from a triangulated surface (V: #V by 3 in metres, F: #F by 3,
  // counter-clockwise from outside). Returns its index.
  int AddRegion(const std::string& name, const Eigen::MatrixX3d& V, const MatrixX3i& F,
                const RegionParameters& params);
  // An incompressible compartment whose contour is the union of the named
  // regions' triangles, which must form a closed, oriented surface. The target
  // volume is the rest volume. tolerance_relative: allowed |V - V0| / V0.
  int AddCompartment(const std::string& name, const std::vector<std::string>& regions,
                     double tolerance_relative = 1e-12);

  void SetGravity(const Eigen::Vector3d& g_m_per_s2) { gravity_ = g_m_per_s2; }
  // The density of compartment `name`'s contents (> 0): under gravity their
  // weight loads its wall as a hydrostatic pressure gradient (hydrostatic.h).
  void SetCompartmentContentsDensity(const std::string& name, double density_kg_per_m3);
  void Fix(const std::vector<Index>& elements);
  void AddLocalForce(LocalForce f);
  // Pressure load on the closed surface of the named region.
  void AddPressureLoad(const std::string& name, const std::string& region, double pressure_Pa,
                       PiecewiseLinear factor = PiecewiseLinear::Constant());
  void AddActuator(LinearActuator<double> a);
  void AddImposedDisplacement(ImposedDisplacement d);
  void Track(const std::string& name, Index element);
  // A layer region (skin, lung): a surface that follows the named regions at
  // a signed distance along their normals (outward +). With offset_m given,
  // every node is placed at that distance; otherwise each keeps its rest
  // distance. Layer elements are never shared with other regions.
  int AddLayerRegion(const std::string& name, const Eigen::MatrixX3d& V, const MatrixX3i& F,
                     const std::vector<std::string>& followed, std::optional<double> offset_m = std::nullopt,
                     double mass_kg = 1e-3);
  // Gives the closed region `region` (a layer, or an elastic or muscular
  // region) a pressure-volume law (lung.h): lung.compliance_m3_per_Pa,
  // resistance_Pa_s_per_m3, relaxation_volume_m3 or the curve; the rest of
  // `lung` is filled in by Build. abdominal_compartment: the compartment
  // whose pressure minus the pleural pressure is the transdiaphragmatic
  // pressure ("" for none). rest_pleural_pressure_Pa given (linear law
  // only): V0 = V_rest + C_L P_pl,rest instead of lung.relaxation_volume_m3,
  // so that the lung at rest (Q = 0) has that pleural pressure.
  void AddLungMechanics(const std::string& region, const LungMechanics<double>& lung,
                        const std::string& abdominal_compartment = "",
                        std::optional<double> rest_pleural_pressure_Pa = std::nullopt);
  // Non-penetration: no element of region_a may enter region_b's closed
  // surface (kept margin_m outside it).
  void AddContact(const std::string& name, const std::string& region_a, const std::string& region_b,
                  double margin_m = 0.0);
  // A plane obstacle (contact.h): no element of `region` may go behind the
  // plane through point_m with normal `normal` (any length > 0; the side it
  // points to is free), kept margin_m in front of it.
  void AddPlaneObstacle(const std::string& name, const std::string& region, const Eigen::Vector3d& point_m,
                        const Eigen::Vector3d& normal, double margin_m = 0.0);
  // Contraction of a muscular region along fibres given by two attachment
  // rims (mesh vertex indices of the region) or, if the rims are empty, by a
  // constant direction. k: the contraction LAF stiffness at full activation.
  void AddMuscleContraction(const std::string& region, const std::vector<int>& rim_a,
                            const std::vector<int>& rim_b, const Eigen::Vector3d& direction,
                            double k_N_per_m, const Activation& activation, const FibreOptions& fibres = {});
  // Joints between rigid regions (region_b empty: the world), at a world
  // anchor point at rest; hinges turn about `axis` (world, at rest).
  void AddBallJoint(const std::string& name, const std::string& region_a, const std::string& region_b,
                    const Eigen::Vector3d& anchor_m);
  void AddHingeJoint(const std::string& name, const std::string& region_a, const std::string& region_b,
                     const Eigen::Vector3d& anchor_m, const Eigen::Vector3d& axis);
  // An elastic link from mesh vertex `vertex_a` of region_a to the closest
  // point of region_b's surface at rest; rest length: the distance at rest,
  // unless rest_length_m >= 0 is given.
  void AddElasticLink(const std::string& name, const std::string& region_a, int vertex_a,
                      const std::string& region_b, double k_N_per_m, double rest_length_m = -1.0);

  // Global element indices of region `r`'s vertices, in mesh vertex order.
  const std::vector<Index>& RegionElements(int r) const { return regions_.at(r).elements; }
  Index num_elements() const { return static_cast<Index>(positions_.size()); }
  const Eigen::Vector3d& Position(Index e) const { return positions_.at(e); }

  // Validates everything and produces the model. Throws ModelError.
  Model<double> Build() const;

 private:
  struct PendingRegion {
    std::string name;
    RegionParameters params;
    std::vector<Index> elements;  // per mesh vertex
    MatrixX3i F_local;
  };
  struct PendingJoint {
    std::string name;
    JointType type;
    std::string a, b;
    Eigen::Vector3d anchor_m, axis;
  };
  struct PendingLink {
    std::string name, a, b;
    int vertex_a;
    double k, rest_length_m;
  };
  struct PendingLayer {
    int region;
    std::vector<std::string> followed;
    std::optional<double> offset_m;
  };
  struct PendingLung {
    std::string region, abdominal_compartment;
    LungMechanics<double> lung;
    std::optional<double> rest_pleural_pressure_Pa;
  };
  std::vector<PendingLung> lungs_;
  struct PendingContact {
    std::string name, a, b;
    double margin_m;
  };
  struct PendingMuscle {
    std::string region;
    std::vector<int> rim_a, rim_b;
    Eigen::Vector3d direction;
    double k;
    Activation activation;
    FibreOptions fibres;
  };
  struct PendingCompartment {
    std::string name;
    std::vector<std::string> regions;
    double tolerance_relative;
  };
  Index FindOrAddElement(const Eigen::Vector3d& p, double tol);

  std::vector<Eigen::Vector3d> positions_;
  // Hash of positions quantised by the share tolerance, for FindOrAddElement.
  std::map<std::tuple<long long, long long, long long>, std::vector<Index>> grid_;
  std::vector<PendingRegion> regions_;
  std::vector<PendingCompartment> compartments_;
  std::vector<Index> fixed_;
  std::vector<LocalForce> local_forces_;
  std::vector<std::pair<std::string, PressureLoad>> pressure_loads_;  // region name, load
  std::vector<LinearActuator<double>> actuators_;
  std::vector<ImposedDisplacement> imposed_;
  std::vector<TrackedElement> tracked_;
  std::vector<PendingJoint> joints_;
  std::vector<PendingLink> links_;
  std::vector<PendingMuscle> muscles_;
  std::vector<PendingLayer> layers_;
  std::vector<PendingContact> contacts_;
  struct PendingPlane {
    std::string region;
    PlaneObstacle plane;
  };
  std::vector<PendingPlane> planes_;
  std::map<std::string, double> contents_density_;  // compartment name -> kg/m^3
  Eigen::Vector3d gravity_ = Eigen::Vector3d::Zero();
};

// Builds the ordered 1-rings and rest coordinates of the shape memory of the
// region with the given triangles (global indices) at positions X.
// Throws ModelError for non-manifold vertices or degenerate rings.
ShapeMemory<double> BuildShapeMemory(const std::string& region_name,
                                     const std::vector<Index>& elements, const Triangles& F,
                                     const Matrix3X<double>& X, double k_elasticity_N_per_m);

// The rest data (per triangle Dm^-1 and area, per interior edge the hinge,
// its rest angle and weight) of a membrane on triangles F (global indices) at
// positions X. Throws ModelError for bad moduli, degenerate triangles and
// non-manifold or inconsistently oriented edges.
Membrane<double> BuildMembrane(const std::string& region_name, const Triangles& F, const Matrix3X<double>& X,
                               const MembraneParameters& params);

}  // namespace respira::sim
