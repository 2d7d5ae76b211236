#pragma once
// The discrete model (section 2.2 of the source paper): elements (point masses)
// organised into regions through triangulated surfaces, plus the forces and
// constraints that act on them. A Model is plain data in structure-of-arrays
// form; the step (simulator.h) and the kernels (shape_memory.h, volume.h) are
// functions of it. Build one with ModelBuilder (builder.h); CastModel turns a
// Model<double> into a Model<ceres::Jet<...>> for exact derivatives.
//
// Units: metres, kilograms, seconds, newtons, pascals throughout.
#include <functional>
#include <string>
#include <vector>

#include "respira/sim/contact.h"
#include "respira/sim/layer.h"
#include "respira/sim/lung.h"
#include "respira/sim/membrane.h"
#include "respira/sim/muscle.h"
#include "respira/sim/rigid.h"
#include "respira/sim/time_function.h"
#include "respira/sim/types.h"

// Muscular contraction is wired into Model and the step (muscle.h).
#define RESPIRA_SIM_HAS_MUSCLES 1

namespace respira::sim {

// Shape-memory data of an elastic (or muscular) region: one entry per region
// node, in the order of Region::elements. Rings are global element indices,
// stored as CSR (ring_offset has nodes + 1 entries).
template <typename T>
struct ShapeMemory {
  T k_elasticity_N_per_m = T(0);
  std::vector<int32_t> ring_offset;
  std::vector<Index> ring;
  std::vector<uint8_t> ring_closed;
  std::vector<T> alpha_m, beta_m, gamma_m;
  // Strain stiffening (shape_memory_stiffening.h): e0 of k(e) = k (1 +
  // (e/e0)^2), 0 for the linear law; ring_radius_m: per node, the rest ring
  // radius l_i that makes the strain e = |P - T| / l_i.
  T stiffening_strain = T(0);
  std::vector<double> ring_radius_m;
  // Gather structure for the reaction forces: for region node l, the slots
  // in_slot[in_offset[l] .. in_offset[l+1]) of the per-ring-entry buffer that
  // hold forces on it, in a fixed order (so sums do not depend on threads).
  std::vector<int32_t> in_offset;
  std::vector<int32_t> in_slot;
};

template <typename T>
struct Region {
  std::string name;
  RegionKind kind = RegionKind::kElastic;
  std::vector<Index> elements;  // global element indices; regions may share elements
  Triangles triangles;          // global element indices
  bool closed = false;          // every edge shared by exactly two triangles
  ShapeMemory<T> memory;        // used by kElastic and kMuscular
  Membrane<T> membrane;         // kElastic and kMuscular; empty(): none (membrane.h)
};

// A volume held constant: one closed contour made of the triangles of one or
// several regions (e.g. diaphragm + abdomen). Solved by mass-weighted
// projection along grad V (constraints.h). Its pressure is reported from the
// multiplier.
template <typename T>
struct Compartment {
  std::string name;
  Triangles triangles;          // global indices, outward
  T target_volume_m3 = T(0);
  double tolerance_m3 = 0.0;    // |V - target| allowed after the constraint sweep
  // Density of the contents: under gravity their weight loads the wall as a
  // hydrostatic pressure gradient (hydrostatic.h); 0: none.
  T contents_density_kg_per_m3 = T(0);
  // The distinct elements of the contour and, for each, the face corners it
  // owns (CSR, fixed order), for a thread-count independent gradient gather.
  std::vector<Index> vertices;
  std::vector<int32_t> corner_offset;
  std::vector<int32_t> corner;  // f * 3 + corner
};

// A locally applied force: force_N * factor(t) on each listed element. The
// vector and the factor's values are of the model's scalar (fit parameters).
template <typename T>
struct LocalForceT {
  std::string name;
  std::vector<Index> elements;
  Vec3<T> force_N = Vec3<T>::Zero();
  PiecewiseLinearT<T> factor = PiecewiseLinearT<T>::Constant();
};
using LocalForce = LocalForceT<double>;

// A pressure load on a closed contour: F_i = -p(t) grad_i V, p in Pa
// (positive p pushes inwards, i.e. compresses); p(t) = pressure_Pa factor(t).
template <typename T>
struct PressureLoadT {
  std::string name;
  Triangles triangles;
  T pressure_Pa = T(0);
  PiecewiseLinearT<T> factor = PiecewiseLinearT<T>::Constant();
};
using PressureLoad = PressureLoadT<double>;

// A Linear Actuator Force F = -k (P - P_target) on one element. The target
// comes from a provider: a fixed point, a point that follows another element,
// or any function of the positions and time. Shape memory is a LAF too, but
// it has its own vectorised path (ShapeMemory above).
template <typename T>
struct LinearActuator {
  enum class TargetKind { kFixedPoint, kElement, kFunction };
  std::string name;
  Index element = 0;
  T k_N_per_m = T(0);
  TargetKind target_kind = TargetKind::kFixedPoint;
  Vec3<T> target_point_m = Vec3<T>::Zero();  // kFixedPoint
  Index target_element = 0;                  // kElement: the target is that element's position;
                                             // it receives the opposite force (a zero-length spring)
  std::function<Vec3<T>(const Matrix3X<T>& x, double t_s)> target_function;  // kFunction
};

// An elastic link: a LAF with a rest length between an element and a point
// of another region's surface (barycentric on a triangle):
//   d = P - Q,  F_P = -k (|d| - L0) d / |d|,  and -F_P spread over the
// triangle's corners by the barycentric weights (no net force or torque).
template <typename T>
struct ElasticLink {
  std::string name;
  Index element = 0;
  std::array<Index, 3> corners{0, 0, 0};
  Eigen::Vector3d barycentric = Eigen::Vector3d(1, 0, 0);
  T k_N_per_m = T(0);
  T rest_length_m = T(0);
};

// x_i(t) = x_rest_i + displacement_m * factor(t) for each listed element.
struct ImposedDisplacement {
  std::string name;
  std::vector<Index> elements;
  Eigen::Vector3d displacement_m = Eigen::Vector3d::Zero();
  PiecewiseLinear factor = PiecewiseLinear::Constant();
};

// A named element whose trajectory is monitored.
struct TrackedElement {
  std::string name;
  Index element = 0;
};

template <typename T>
struct Model {
  // ---- elements (3 by #elements / #elements)
  Matrix3X<T> x;           // position, m
  Matrix3X<T> v;           // velocity, m/s
  Matrix3X<double> x_rest; // rest position, m (reference for imposed displacements)
  std::vector<T> mass_kg;
  std::vector<T> damping_N_s_per_m;  // viscous medium: F = -c v
  std::vector<uint8_t> fixed;        // 1: never moves

  // ---- structure
  std::vector<Region<T>> regions;
  std::vector<Compartment<T>> compartments;

  // ---- forces
  Vec3<T> gravity_m_per_s2 = Vec3<T>::Zero();
  std::vector<LocalForceT<T>> local_forces;
  std::vector<PressureLoadT<T>> pressure_loads;
  std::vector<LinearActuator<T>> actuators;
  std::vector<ElasticLink<T>> links;
  // Contractions of muscular regions: activated LAFs along their fibres.
  std::vector<MuscleContraction<T>> muscles;

  // ---- rigid regions and joints (rigid.h)
  std::vector<RigidBody<T>> rigid_bodies;
  std::vector<Joint> joints;

  // ---- layer regions (passive: placed from the regions they follow)
  struct Layer {
    int region = -1;
    std::vector<Index> nodes;  // the layer region's elements
    LayerBinding binding;
  };
  std::vector<Layer> layers;

  // ---- lungs with their own pressure (lung.h): a closed region, usually a
  // layer, whose pleural pressure acts on what it follows
  std::vector<LungMechanics<T>> lungs;

  // ---- non-penetration: `elements` may not enter the closed `surface`
  struct Contact {
    std::string name;
    std::vector<Index> elements;
    Triangles surface;
    double margin_m = 0.0;
  };
  std::vector<Contact> contacts;
  // Plane obstacles (contact.h): a support such as the table under a supine body.
  std::vector<PlaneObstacle> planes;

  // ---- constraints besides compartments
  std::vector<ImposedDisplacement> imposed_displacements;

  // ---- monitors
  std::vector<TrackedElement> tracked;

  Index num_elements() const { return static_cast<Index>(x.cols()); }
  // Index of the region called `name`, or -1.
  int FindRegion(const std::string& name) const {
    for (size_t r = 0; r < regions.size(); ++r)
      if (regions[r].name == name) return static_cast<int>(r);
    return -1;
  }
};

// Copies a double model into scalar type U (e.g. ceres::Jet) with zero
// derivative parts; set the parameters of interest afterwards.
template <typename U>
Model<U> CastModel(const Model<double>& m);

}  // namespace respira::sim

#include "respira/sim/internal/cast_model.h"
