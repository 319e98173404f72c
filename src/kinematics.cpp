// finemotion._step: the tool point's kinematics (ToolKinematics) and the free plant's step
// (FreePlant and Plant.advance).

#include "step.hpp"

#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/kinematics.hpp>

namespace finemotion_step {

void Tool::second_order(const Vec &q, const Vec &v, Vec3 &x, Mat &J_p, Mat &dJ_p) {
  pinocchio::computeJointJacobiansTimeVariation(model, data, In(q), In(v));
  x = pinocchio::updateFramePlacement(model, data, frame).translation();
  J6.setZero();
  dJ6.setZero();
  pinocchio::getFrameJacobian(model, data, frame, pinocchio::LOCAL_WORLD_ALIGNED, J6);
  pinocchio::getFrameJacobianTimeVariation(model, data, frame, pinocchio::LOCAL_WORLD_ALIGNED,
                                           dJ6);
  J_p = J6.topRows<3>();
  dJ_p = dJ6.topRows<3>();
}

void Tool::jacobian(const Vec &q, Vec3 &x, Mat &J_p) {
  J6.setZero();
  pinocchio::computeFrameJacobian(model, data, q, frame, pinocchio::LOCAL_WORLD_ALIGNED, J6);
  x = data.oMf[frame].translation();
  J_p = J6.topRows<3>();
}

Vec3 Tool::position(const Vec &q) {
  pinocchio::forwardKinematics(model, data, In(q));
  return pinocchio::updateFramePlacement(model, data, frame).translation();
}

void Tool::velocity(const Vec &q, const Vec &v, Vec3 &x, Vec3 &xdot) {
  pinocchio::forwardKinematics(model, data, In(q), In(v));
  x = pinocchio::updateFramePlacement(model, data, frame).translation();
  xdot = pinocchio::getFrameVelocity(model, data, frame, pinocchio::LOCAL_WORLD_ALIGNED).linear();
}

Vec Plant::acceleration(double t, const Vec &q, const Vec &v, const Vec &tau) {
  Vec applied = damped ? Vec(tau - damping.cwiseProduct(v)) : tau;
  if (push && start <= t && t < end) {
    Vec3 x;
    Mat J_p(3, model.nv);
    tool->jacobian(q, x, J_p);
    applied = applied + J_p.transpose() * force;
  }
  return pinocchio::aba(model, data, In(q), In(v), In(applied));
}

Vec Plant::integrate(const Vec &q, const Vec &dq) {
  if (nq_is_nv) return q + dq;
  return pinocchio::integrate(model, q, dq);
}

void Plant::advance(double t, const Vec &q, const Vec &v, const Vec &tau, double h, Vec &q_next,
             Vec &v_next) {
  const double half = 0.5 * h;
  const Vec a1 = acceleration(t, q, v, tau);
  const Vec v2 = v + half * a1;
  const Vec a2 = acceleration(t + half, integrate(q, half * v), v2, tau);
  const Vec v3 = v + half * a2;
  const Vec a3 = acceleration(t + half, integrate(q, half * v2), v3, tau);
  const Vec v4 = v + h * a3;
  const Vec a4 = acceleration(t + h, integrate(q, h * v3), v4, tau);
  const double sixth = h / 6.0;
  q_next = integrate(q, sixth * (v + 2.0 * (v2 + v3) + v4));
  v_next = v + sixth * (a1 + 2.0 * (a2 + a3) + a4);
}

}  // namespace finemotion_step
