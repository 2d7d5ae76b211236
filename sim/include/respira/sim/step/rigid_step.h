#pragma once
// Rigid bodies inside the step (see rigid.h for the model):
//   part 1 -> SumRigidForces: element forces become body force and torque;
//   part 2 -> IntegrateRigidBodies + PlaceRigidElements;
//   part 3 -> ProjectJoints (in the constraint sweep), then elements re-placed;
//   part 4 -> body velocities of jointed bodies follow their corrected poses.
#include <cmath>

#include "respira/sim/rigid.h"
#include "respira/sim/step/workspace.h"

namespace respira::sim {

template <typename T>
void SumRigidForces(const Model<T>& model, const Matrix3X<T>& force, std::vector<Vec3<T>>* F,
                    std::vector<Vec3<T>>* tau) {
  const size_t nb = model.rigid_bodies.size();
  F->assign(nb, Vec3<T>::Zero());
  tau->assign(nb, Vec3<T>::Zero());
  for (size_t b = 0; b < nb; ++b) {
    const RigidBody<T>& body = model.rigid_bodies[b];
    Vec3<T> f = body.mass_kg * model.gravity_m_per_s2;
    Vec3<T> t = Vec3<T>::Zero();
    for (Index e : body.elements) {
      f += force.col(e);
      t += (Vec3<T>(model.x.col(e)) - body.centre_m).cross(Vec3<T>(force.col(e)));
    }
    (*F)[b] = f;
    (*tau)[b] = t;
  }
}

// Pose of a driven body at time t: rotation about the axis through the pivot,
// then the translation, from the rest pose.
template <typename T>
void DrivenPose(const RigidBody<T>& b, double t_s, Vec3<T>* centre, Eigen::Quaternion<T>* q) {
  const double angle = b.drive_angle_rad(t_s);
  const Eigen::Quaterniond R(Eigen::AngleAxisd(angle, b.drive_axis.normalized()));
  const Eigen::Vector3d c = b.drive_pivot_m + R * (b.rest_centre_m - b.drive_pivot_m) +
                            b.drive_translation_m * b.drive_translation_factor(t_s);
  *centre = c.template cast<T>();
  *q = R.template cast<T>();
}

template <typename T>
void IntegrateRigidBodies(Model<T>* model, double t_end_s, double dt, const std::vector<Vec3<T>>& F,
                          const std::vector<Vec3<T>>& tau, StepWorkspace<T>* ws) {
  ws->rigid_centre_previous.resize(model->rigid_bodies.size());
  ws->rigid_orientation_previous.resize(model->rigid_bodies.size());
  ws->rigid_corrected.assign(model->rigid_bodies.size(), 0);
  for (size_t b = 0; b < model->rigid_bodies.size(); ++b) {
    RigidBody<T>& body = model->rigid_bodies[b];
    ws->rigid_centre_previous[b] = body.centre_m;
    ws->rigid_orientation_previous[b] = body.orientation;
    switch (body.motion) {
      case RigidMotion::kFree: IntegrateRigidBody(&body, F[b], tau[b], dt); break;
      case RigidMotion::kFixed: break;
      case RigidMotion::kDriven: {
        Vec3<T> c;
        Eigen::Quaternion<T> q;
        DrivenPose(body, t_end_s, &c, &q);
        body.velocity_m_per_s = (c - body.centre_m) / T(dt);
        const Eigen::Quaternion<T> dq = q * body.orientation.conjugate();
        body.angular_velocity_rad_per_s = T(2.0 / dt) * (ValueOf(dq.w()) < 0 ? T(-1) : T(1)) * dq.vec();
        body.centre_m = c;
        body.orientation = q;
        break;
      }
    }
  }
}

template <typename T>
void PlaceRigidElements(Model<T>* model) {
  for (const RigidBody<T>& body : model->rigid_bodies) {
    const Eigen::Matrix<T, 3, 3> R = body.orientation.toRotationMatrix();
    for (size_t k = 0; k < body.elements.size(); ++k)
      model->x.col(body.elements[k]) = body.centre_m + R * body.offsets_body_m.col(k);  // Jet x double: cheaper
  }
}


// One Gauss-Seidel sweep over the joints. Each joint is projected by itself
// exactly: its constraint C (3 rows: anchor_a - anchor_b; a hinge adds 2:
// t_k . (u_a - u_b), with t_1, t_2 perpendicular to u_b) is driven to zero by
// a few Gauss-Newton steps of the mass-weighted projection
//   J M^-1 J^T lambda = -C,   (dc, dtheta)_body = M_body^-1 J_body^T lambda,
// with M_body = diag(m I, I_world) and J the constraint's derivative with
// respect to each body's translation and world rotation vector. Solving the
// rows together matters: alternating the anchor and the axis corrections of
// one hinge converges only linearly (about 40 sweeps to 1e-10 m on the
// trunk's ribs); the joint's own solve converges quadratically, so the sweep
// converges at the rate of the coupling between joints alone (none for ribs
// hinged to a fixed spine). Returns the largest anchor error (m) before the
// sweep's corrections; marks corrected bodies.
template <typename T>
double ProjectJoints(Model<T>* model, StepWorkspace<T>* ws) {
  using M3 = Eigen::Matrix<T, 3, 3>;
  using M5 = Eigen::Matrix<T, 5, 5>;
  using V5 = Eigen::Matrix<T, 5, 1>;
  double worst = 0;
  for (const Joint& j : model->joints) {
    RigidBody<T>* body[2] = {j.body_a >= 0 ? &model->rigid_bodies[j.body_a] : nullptr,
                             j.body_b >= 0 ? &model->rigid_bodies[j.body_b] : nullptr};
    const bool moves[2] = {body[0] && body[0]->movable(), body[1] && body[1]->movable()};
    const Eigen::Vector3d* anchor_body[2] = {&j.anchor_a_body_m, &j.anchor_b_body_m};
    const Eigen::Vector3d* axis_body[2] = {&j.axis_a_body, &j.axis_b_body};
    const bool hinge = j.type == JointType::kHinge;
    const int rows = hinge ? 5 : 3;
    if (!moves[0] && !moves[1]) continue;
    for (int iteration = 0; iteration < 6; ++iteration) {
      Vec3<T> p[2], u[2], r[2];
      M3 inv_inertia[2];
      for (int s = 0; s < 2; ++s) {
        if (body[s]) {
          p[s] = BodyToWorld(*body[s], *anchor_body[s]);
          u[s] = body[s]->orientation * axis_body[s]->template cast<T>();
          r[s] = p[s] - body[s]->centre_m;
        } else {
          p[s] = anchor_body[s]->template cast<T>();
          u[s] = axis_body[s]->template cast<T>();
          r[s] = Vec3<T>::Zero();
        }
        if (moves[s]) {
          const M3 R = body[s]->orientation.toRotationMatrix();
          inv_inertia[s] = R * body[s]->inertia_body_kg_m2.inverse() * R.transpose();
        }
      }
      const Vec3<T> d = p[0] - p[1];
      const double anchor_error = ValueOf(Sqrt(d.squaredNorm()));
      if (iteration == 0) worst = std::max(worst, anchor_error);
      // Axis rows: two directions perpendicular to u_b.
      Vec3<T> t1 = Vec3<T>::Zero(), t2 = Vec3<T>::Zero();
      V5 C = V5::Zero();
      C.template head<3>() = d;
      double axis_error = 0;
      if (hinge) {
        const Vec3<T> ub = u[1] / Sqrt(u[1].squaredNorm());
        const Vec3<T> helper = std::abs(ValueOf(ub.x())) < 0.9 ? Vec3<T>::UnitX() : Vec3<T>::UnitY();
        t1 = ub.cross(helper);
        t1 /= Sqrt(t1.squaredNorm());
        t2 = ub.cross(t1);
        C(3) = t1.dot(u[0] - u[1]);
        C(4) = t2.dot(u[0] - u[1]);
        axis_error = std::max(std::abs(ValueOf(C(3))), std::abs(ValueOf(C(4))));
      }
      if (anchor_error <= 0.01 * j.tolerance_m && axis_error <= 0.01 * j.tolerance_m) break;
      // Per body s (sign +1 for a, -1 for b): J_s = sign [I, -[r_s]x] for
      // the anchor rows, sign [0, (u_s x t_k)^T] for the axis rows.
      Eigen::Matrix<T, 5, 6> J[2];
      M5 A = M5::Zero();
      for (int s = 0; s < 2; ++s) {
        if (!moves[s]) continue;
        const T sign = s == 0 ? T(1) : T(-1);
        J[s].setZero();
        J[s].template block<3, 3>(0, 0) = sign * M3::Identity();
        M3 rx;
        rx << T(0), -r[s].z(), r[s].y(), r[s].z(), T(0), -r[s].x(), -r[s].y(), r[s].x(), T(0);
        J[s].template block<3, 3>(0, 3) = -sign * rx;
        if (hinge) {
          J[s].template block<1, 3>(3, 3) = sign * u[s].cross(t1).transpose();
          J[s].template block<1, 3>(4, 3) = sign * u[s].cross(t2).transpose();
        }
        Eigen::Matrix<T, 6, 6> Minv = Eigen::Matrix<T, 6, 6>::Zero();
        Minv.template block<3, 3>(0, 0) = M3::Identity() / body[s]->mass_kg;
        Minv.template block<3, 3>(3, 3) = inv_inertia[s];
        A += J[s] * Minv * J[s].transpose();
      }
      if (!hinge) A.template block<2, 2>(3, 3).setIdentity();  // unused rows
      const V5 lambda = A.ldlt().solve(-C);
      for (int s = 0; s < 2; ++s) {
        if (!moves[s]) continue;
        const Eigen::Matrix<T, 6, 1> impulse = J[s].topRows(rows).transpose() * lambda.head(rows);
        body[s]->centre_m += impulse.template head<3>() / body[s]->mass_kg;
        body[s]->orientation =
            RotateByVector(body[s]->orientation, Vec3<T>(inv_inertia[s] * impulse.template tail<3>()));
      }
    }
    if (j.body_a >= 0) ws->rigid_corrected[j.body_a] = 1;
    if (j.body_b >= 0) ws->rigid_corrected[j.body_b] = 1;
  }
  return worst;
}

// Largest joint anchor error (m) of the current poses.
template <typename T>
double JointError(const Model<T>& model) {
  double worst = 0;
  for (const Joint& j : model.joints) {
    const RigidBody<T>* a = j.body_a >= 0 ? &model.rigid_bodies[j.body_a] : nullptr;
    const RigidBody<T>* b = j.body_b >= 0 ? &model.rigid_bodies[j.body_b] : nullptr;
    const Vec3<T> pa = a ? BodyToWorld(*a, j.anchor_a_body_m) : Vec3<T>(j.anchor_a_body_m.template cast<T>());
    const Vec3<T> pb = b ? BodyToWorld(*b, j.anchor_b_body_m) : Vec3<T>(j.anchor_b_body_m.template cast<T>());
    worst = std::max(worst, ValueOf((pb - pa).norm()));
    if (j.type == JointType::kHinge) {
      const Vec3<T> ua = a ? Vec3<T>(a->orientation * j.axis_a_body.template cast<T>())
                           : Vec3<T>(j.axis_a_body.template cast<T>());
      const Vec3<T> ub = b ? Vec3<T>(b->orientation * j.axis_b_body.template cast<T>())
                           : Vec3<T>(j.axis_b_body.template cast<T>());
      // Express the axis misalignment as a distance at unit lever arm.
      worst = std::max(worst, ValueOf(ua.cross(ub).norm()) * 1.0);
    }
  }
  return worst;
}

// Part 4 for jointed bodies: velocities from the corrected poses.
template <typename T>
void AdjustRigidVelocities(Model<T>* model, double dt, const StepWorkspace<T>& ws) {
  for (size_t b = 0; b < model->rigid_bodies.size(); ++b) {
    RigidBody<T>& body = model->rigid_bodies[b];
    if (!body.movable() || !ws.rigid_corrected[b]) continue;
    body.velocity_m_per_s = (body.centre_m - ws.rigid_centre_previous[b]) / T(dt);
    Eigen::Quaternion<T> dq = body.orientation * ws.rigid_orientation_previous[b].conjugate();
    const T sign = ValueOf(dq.w()) < 0 ? T(-1) : T(1);
    body.angular_velocity_rad_per_s = T(2.0 / dt) * sign * dq.vec();
  }
}

}  // namespace respira::sim
