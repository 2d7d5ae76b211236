#pragma once
// Step part 3: take local and global constraints into account by direct
// projection along the constraint gradient (section 2.4 of the paper).
//
// - Imposed displacements put their elements at x_rest + d f(t).
// - Each compartment's volume is restored by moving its free elements along
//   the mass-weighted volume gradient taken at the start of the step (as in
//   SHAKE), dx_i = l grad_i V(x_n) / m_i (pinned
//   elements have infinite mass and do not move). V(x + l d) is a cubic in l,
//   so one projection is exact and non-iterative: l is the real root of
//   smallest magnitude of V(l) = V_target (none: the step fails).
// - Coupled constraints (compartments sharing elements) are swept in turn,
//   Gauss-Seidel style, until every residual is within its tolerance.
//
// Pressure: the projection is the impulse of a force F_i = l grad_i V / dt^2,
// i.e. of a pressure p = l / dt^2 (Pa) on the contour. It is reported gauge
// (relative to the outside medium), positive when the content is compressed.
#include <string>
#include <type_traits>

#include "respira/sim/contact.h"
#include "respira/sim/internal/parallel_for.h"
#include "respira/sim/internal/jet_pack.h"
#include "respira/sim/layer.h"
#include "respira/sim/step/rigid_step.h"
#include "respira/sim/step/workspace.h"
#include "respira/sim/volume.h"

namespace respira::sim {

// Sum of per-face terms in fixed blocks (deterministic for any thread count).
template <typename T, typename FaceTerm>
T BlockedSum(Eigen::Index faces, const ParallelOptions& par, std::vector<T>* blocks, const FaceTerm& term) {
  const int nb = static_cast<int>((faces + kReductionBlock - 1) / kReductionBlock);
  blocks->assign(static_cast<size_t>(nb), T(0));
  internal::ParallelForOutlined(
      nb, par,
      [&](int b) {
        T s = T(0);
        const Eigen::Index end = std::min<Eigen::Index>(faces, Eigen::Index(b + 1) * kReductionBlock);
        for (Eigen::Index f = Eigen::Index(b) * kReductionBlock; f < end; ++f) s += term(f);
        (*blocks)[b] = s;
      },
      /*work=*/faces);
  T total = T(0);
  for (const T& s : *blocks) total += s;
  return total;
}

template <typename T>
T CompartmentVolume(const Matrix3X<T>& x, const Compartment<T>& c, const ParallelOptions& par,
                    std::vector<T>* blocks) {
  const Triangles& F = c.triangles;
  return BlockedSum<T>(F.rows(), par, blocks, [&](Eigen::Index f) {
           return x.col(F(f, 0)).dot(x.col(F(f, 1)).cross(x.col(F(f, 2))));
         }) / T(6);
}

// Projects one compartment. Returns false (with *error) if the cubic has no
// real root. Adds l / dt^2 to *pressure_Pa.
template <typename T>
bool ProjectCompartment(Model<T>* model, const Compartment<T>& c, double dt, const ParallelOptions& par,
                        StepWorkspace<T>* ws, T* pressure_Pa, std::string* error) {
  Matrix3X<T>& x = model->x;
  const Triangles& F = c.triangles;
  const Eigen::Index nf = F.rows();
  // grad V at the start of the step (SHAKE), at the face corners, then
  // gathered per vertex in a fixed order. Why the start of the step and not
  // the unconstrained positions: explicit forces (a pressure load, the push
  // of a neighbour) were evaluated there too, so at equilibrium the
  // constraint impulse cancels them exactly; with the gradient at the
  // predicted positions the mismatch acts as a follower load that slowly
  // pumps energy into tangential modes of a pressurised surface.
  // (The loops use plain scalar 3-vectors: see internal::S3.)
  using V = internal::S3<T>;
  const Matrix3X<T>& x0 = ws->x_previous;
  auto at = [](const Matrix3X<T>& m, Index i) { return V{m(0, i), m(1, i), m(2, i)}; };
  auto put = [](Matrix3X<T>& m, Eigen::Index i, const V& v) {
    m(0, i) = v.x;
    m(1, i) = v.y;
    m(2, i) = v.z;
  };
  // Jets: kPackLanes faces at a time (internal::JetPack), the rest below.
  Eigen::Index lane_faces = 0;
  if constexpr (internal::JetTraits<T>::kIsJet) {
    using Lane = typename internal::LaneOf<T>::type;
    using P3 = internal::S3<Lane>;
    constexpr int L = internal::kPackLanes;
    const int groups = static_cast<int>(nf / L);
    lane_faces = Eigen::Index(groups) * L;
    auto gather = [&](Eigen::Index f0, int corner) {
      P3 v;
      for (int i = 0; i < L; ++i) {
        const Index e = F(f0 + i, corner);
        internal::SetLane(&v.x, i, x0(0, e));
        internal::SetLane(&v.y, i, x0(1, e));
        internal::SetLane(&v.z, i, x0(2, e));
      }
      return v;
    };
    auto scatter = [&](Eigen::Index f0, int corner, const P3& g) {
      for (int i = 0; i < L; ++i) {
        const Eigen::Index col = 3 * (f0 + i) + corner;
        ws->corner_gradient(0, col) = internal::GetLane<T>(g.x, i);
        ws->corner_gradient(1, col) = internal::GetLane<T>(g.y, i);
        ws->corner_gradient(2, col) = internal::GetLane<T>(g.z, i);
      }
    };
    internal::ParallelForOutlined(
        groups, par,
        [&](int q) {
          const Eigen::Index f0 = Eigen::Index(q) * L;
          const P3 a = gather(f0, 0), b = gather(f0, 1), cc = gather(f0, 2);
          scatter(f0, 0, b.cross(cc));
          scatter(f0, 1, cc.cross(a));
          scatter(f0, 2, a.cross(b));
        },
        /*work=*/nf);
  }
  internal::ParallelForOutlined(
      static_cast<int>(nf - lane_faces), par,
      [&](int k) {
        const Eigen::Index f = lane_faces + k;
        // 6 grad V at the corners: b x c, c x a, a x b (the 1/6 is applied below).
        const V a = at(x0, F(f, 0)), b = at(x0, F(f, 1)), cc = at(x0, F(f, 2));
        put(ws->corner_gradient, 3 * f, b.cross(cc));
        put(ws->corner_gradient, 3 * f + 1, cc.cross(a));
        put(ws->corner_gradient, 3 * f + 2, a.cross(b));
      },
      /*work=*/nf);
  const int nv = static_cast<int>(c.vertices.size());
  const T sixth = T(1.0 / 6.0);
  internal::ParallelForOutlined(nv, par, [&](int k) {
    const Index e = c.vertices[k];
    V g{T(0), T(0), T(0)};
    for (int s = c.corner_offset[k]; s < c.corner_offset[k + 1]; ++s) g += at(ws->corner_gradient, c.corner[s]);
    put(ws->direction, e, g * (sixth * ws->inverse_mass[e]));  // 0 for pinned elements
  });
  // 6 V(l) = c0 + c1 l + c2 l^2 + c3 l^3, summed over faces in fixed blocks.
  // With a(l) = a + l da etc.: c0 = a.(b x c), c1 = da.(b x c) + db.(c x a)
  // + dc.(a x b), c2 = a.(db x dc) + b.(dc x da) + c.(da x db),
  // c3 = da.(db x dc) (cyclic identities of the triple product).
  const Matrix3X<T>& d = ws->direction;
  const int nb = static_cast<int>((nf + kReductionBlock - 1) / kReductionBlock);
  ws->block_cubic.assign(static_cast<size_t>(nb), {T(0), T(0), T(0), T(0)});
  internal::ParallelForOutlined(
      nb, par,
      [&](int blk) {
        T s0 = T(0), s1 = T(0), s2 = T(0), s3 = T(0);
        const Eigen::Index end = std::min<Eigen::Index>(nf, Eigen::Index(blk + 1) * kReductionBlock);
        Eigen::Index f = Eigen::Index(blk) * kReductionBlock;
        if constexpr (std::is_same_v<T, double> || internal::JetTraits<T>::kIsJet) {
          // kPackLanes faces at a time (see internal::Pack; internal::JetPack for
          // Jets); lanes are summed in a fixed order at the end of the block, so
          // the result still does not depend on the thread count.
          using Lane = typename internal::LaneOf<T>::type;
          using P3 = internal::S3<Lane>;
          constexpr int L = internal::kPackLanes;
          Lane p0(0.0), p1(0.0), p2(0.0), p3(0.0);
          auto gather = [&](const Matrix3X<T>& m, const Eigen::Index* rows, int corner) {
            P3 v;
            for (int i = 0; i < L; ++i) {
              const Index e = F(rows[i], corner);
              internal::SetLane(&v.x, i, m(0, e));
              internal::SetLane(&v.y, i, m(1, e));
              internal::SetLane(&v.z, i, m(2, e));
            }
            return v;
          };
          for (; f + L <= end; f += L) {
            Eigen::Index rows[L];
            for (int i = 0; i < L; ++i) rows[i] = f + i;
            const P3 a = gather(x, rows, 0), b = gather(x, rows, 1), cc = gather(x, rows, 2);
            const P3 da = gather(d, rows, 0), db = gather(d, rows, 1), dc = gather(d, rows, 2);
            const P3 bc = b.cross(cc), dbdc = db.cross(dc);
            p0 += a.dot(bc);
            p1 += da.dot(bc) + db.dot(cc.cross(a)) + dc.dot(a.cross(b));
            p2 += a.dot(dbdc) + b.dot(dc.cross(da)) + cc.dot(da.cross(db));
            p3 += da.dot(dbdc);
          }
          for (int i = 0; i < L; ++i) {
            s0 += internal::GetLane<T>(p0, i);
            s1 += internal::GetLane<T>(p1, i);
            s2 += internal::GetLane<T>(p2, i);
            s3 += internal::GetLane<T>(p3, i);
          }
        }
        for (; f < end; ++f) {
          const Index ia = F(f, 0), ib = F(f, 1), ic = F(f, 2);
          const V a = at(x, ia), b = at(x, ib), cc = at(x, ic);
          const V da = at(d, ia), db = at(d, ib), dc = at(d, ic);
          const V bc = b.cross(cc), dbdc = db.cross(dc);
          s0 += a.dot(bc);
          s1 += da.dot(bc) + db.dot(cc.cross(a)) + dc.dot(a.cross(b));
          s2 += a.dot(dbdc) + b.dot(dc.cross(da)) + cc.dot(da.cross(db));
          s3 += da.dot(dbdc);
        }
        ws->block_cubic[blk] = {s0, s1, s2, s3};
      },
      /*work=*/nf);
  std::array<T, 4> coef{T(0), T(0), T(0), T(0)};
  for (const auto& s : ws->block_cubic)
    for (int p = 0; p < 4; ++p) coef[p] += s[p];
  coef[0] -= T(6) * c.target_volume_m3;
  double root = 0.0;
  if (!SmallestRealCubicRoot(ValueOf(coef[0]), ValueOf(coef[1]), ValueOf(coef[2]),
                             ValueOf(coef[3]), &root)) {
    if (error) *error = "compartment '" + c.name + "': the volume constraint has no real solution";
    return false;
  }
  // One Newton step in T from the double root: same value, and for Jets the
  // exact derivative dl = -(dp/dtheta) / p'(l) (implicit function theorem).
  const T l0 = T(root);
  const T p_l = coef[0] + l0 * (coef[1] + l0 * (coef[2] + l0 * coef[3]));
  const T dp_l = coef[1] + l0 * (T(2) * coef[2] + l0 * T(3) * coef[3]);
  const T l = l0 - p_l / dp_l;
  internal::ParallelForOutlined(nv, par, [&](int k) {
    const Index e = c.vertices[k];
    x.col(e) += l * d.col(e);
  });
  *pressure_Pa += l / T(dt * dt);
  return true;
}

// Layers follow their regions at their offsets (they have no dynamics). A
// lazy layer (StepWorkspace::layer_lazy: nothing in the step reads it) is
// placed only in a sampled step; if it was not placed in the step before, it
// is first placed from the start-of-step positions as well, so that its
// velocity and the guard's check of its motion are those of this one step,
// as if it had been placed in every step (placement is a pure function of
// the followed positions: bitwise the same).
template <typename T>
void PlaceLayers(Model<T>* model, const ParallelOptions& par, StepWorkspace<T>* ws) {
  for (size_t l = 0; l < model->layers.size(); ++l) {
    const auto& layer = model->layers[l];
    const bool lazy = ws->node_lists && ws->layer_lazy[l];
    if (lazy && !ws->sampled && !ws->full_step) {
      ws->layer_fresh[l] = 0;
      continue;
    }
    if (lazy && !ws->layer_fresh[l])
      PlaceLayer(ws->x_previous, layer.binding, layer.nodes, &ws->x_previous, &ws->layer_scratch[l], par);
    PlaceLayer(model->x, layer.binding, layer.nodes, &model->x, &ws->layer_scratch[l], par);
    if (ws->node_lists) ws->layer_fresh[l] = ws->layer_placed_now[l] = 1;
  }
}

// Applies every constraint. Returns false (with *error) on failure.
template <typename T>
bool ProjectConstraints(Model<T>* model, double t_end_s, double dt, const ParallelOptions& par, int max_sweeps,
                        StepWorkspace<T>* ws, std::string* error) {
  for (const ImposedDisplacement& d : model->imposed_displacements) {
    const double s = d.factor(t_end_s);
    for (Index e : d.elements)
      model->x.col(e) = (model->x_rest.col(e) + d.displacement_m * s).template cast<T>();
  }
  const size_t nc = model->compartments.size();
  for (size_t c = 0; c < nc; ++c) ws->pressure_Pa[c] = T(0);
  ws->last_sweeps = 0;
  const bool joints = !model->joints.empty();
  const bool contacts = !model->contacts.empty() || !model->planes.empty();
  if (nc == 0 && !joints && !contacts) {
    PlaceLayers(model, par, ws);
    return true;
  }
  double joint_tolerance = 1e300;
  for (const Joint& j : model->joints) joint_tolerance = std::min(joint_tolerance, j.tolerance_m);
  // A compartment that no other constraint can disturb
  // (ws->compartment_coupled) is solved exactly by one projection, once: the
  // sweep below then leaves its volume alone. (Re-projecting it on every
  // sweep of, say, the rib joints cost half of the trunk's step.)
  size_t coupled = 0;
  for (size_t c = 0; c < nc; ++c) {
    if (ws->compartment_coupled[c]) {
      ++coupled;
      continue;
    }
    if (!ProjectCompartment(model, model->compartments[c], dt, par, ws, &ws->pressure_Pa[c], error)) return false;
    ws->residual_m3[c] = 0.0;  // exact up to round-off; measured by the monitors
  }
  // The rest (coupled compartments, joints, contacts) is swept in turn until
  // every residual is within its tolerance. Rigid elements are re-placed
  // after each joint pass only when a contact or a coupled compartment looks
  // at them.
  const bool place_each_sweep = contacts || coupled > 0;
  for (int sweep = 0; sweep < max_sweeps; ++sweep) {
    if (coupled == 0 && !joints && !contacts) break;
    ws->last_sweeps = sweep + 1;
    for (size_t c = 0; c < nc; ++c) {
      if (!ws->compartment_coupled[c]) continue;
      if (!ProjectCompartment(model, model->compartments[c], dt, par, ws, &ws->pressure_Pa[c], error))
        return false;
    }
    if (joints) {
      ProjectJoints(model, ws);
      if (place_each_sweep) PlaceRigidElements(model);
    }
    int contact_moves = 0;
    for (size_t c = 0; c < model->contacts.size(); ++c) {
      const auto& pair = model->contacts[c];
      contact_moves += ProjectOutOfSurface(&model->x, ws->pinned, pair.elements, pair.surface, pair.margin_m,
                                           &ws->contact_search[c], par)
                           .projected;
    }
    for (const PlaneObstacle& plane : model->planes) contact_moves += ProjectAbovePlane(&model->x, ws->pinned, plane);
    if (coupled == 1 && nc == 1 && !joints && !contacts) {
      ws->residual_m3[0] = 0.0;  // one projection is exact up to round-off
      PlaceLayers(model, par, ws);
      return true;
    }
    bool all_within = (!joints || JointError(*model) <= joint_tolerance) && contact_moves == 0;
    for (size_t c = 0; c < nc; ++c) {
      if (!ws->compartment_coupled[c]) continue;
      const Compartment<T>& comp = model->compartments[c];
      ws->residual_m3[c] = ValueOf(CompartmentVolume(model->x, comp, par, &ws->block_sums) -
                                   comp.target_volume_m3);
      if (std::abs(ws->residual_m3[c]) > comp.tolerance_m3) all_within = false;
    }
    if (all_within) {
      if (joints && !place_each_sweep) PlaceRigidElements(model);
      PlaceLayers(model, par, ws);
      return true;
    }
  }
  if (coupled == 0 && !joints && !contacts) {
    PlaceLayers(model, par, ws);
    return true;
  }
  if (error) {
    *error = "coupled constraints did not converge in " + std::to_string(max_sweeps) + " sweeps";
  }
  return false;
}

}  // namespace respira::sim
