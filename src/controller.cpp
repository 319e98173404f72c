// finemotion._step: the control laws (FineMotionController, SlotineLiController and
// ComputedTorqueController .step), operation by operation.

#include "step.hpp"

#include <pinocchio/algorithm/contact-dynamics.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/regressor.hpp>
#include <pinocchio/algorithm/rnea.hpp>

#include <Eigen/LU>
#include <Eigen/SVD>

namespace finemotion_step {

const double kInvSqrt5 = 1.0 / std::sqrt(5.0);

void Controller::regressor(const Vec &q, const Vec &v, const Vec &v_r, const Vec &a_r, Mat &Y) {
  const Vec plus = (v + v_r) * kInvSqrt5;
  Y = pinocchio::computeJointTorqueRegressor(model, data, q, plus, a_r);
  Y *= 1.25;
  const Vec minus_v = v - v_r;
  Mat minus = pinocchio::computeJointTorqueRegressor(model, data, q, minus_v, a_r);
  minus *= 0.25;
  Y -= minus;
}

Vec Controller::error(const Vec &q, const Vec &q_d) {
  if (nq_is_nv) return q - q_d;
  return pinocchio::difference(model, q_d, q);
}

void Controller::computed_torque(const Vec &q, const Vec &v, const Vec &z, const Vec &q_d, const Vec &v_d,
                     const Vec &a_d, Command &cmd, Vec &z_dot) {
  const Vec e = error(q, q_d);
  const Vec e_dot = v - v_d;
  const Vec a = (a_d - Kv.cwiseProduct(e_dot)) - Kp.cwiseProduct(e);
  cmd.tau = pinocchio::rnea(model, data, In(q), In(v), In(a)) + damping.cwiseProduct(v);
  cmd.lambda_hat.resize(0);
  cmd.u_cs.resize(0);
  cmd.S = e_dot + Kp_over_Kv.cwiseProduct(e);
  cmd.e = e;
  cmd.condition = kNaN;
  z_dot = z;
}

void Controller::slotine_li(const Vec &q, const Vec &v, const Vec &z, const Vec &q_d, const Vec &v_d,
                const Vec &a_d, Command &cmd, Vec &z_dot) {
  const Vec e = error(q, q_d);
  const Vec v_r = v_d - Lambda.cwiseProduct(e);
  const Vec a_r = a_d - Lambda.cwiseProduct(v - v_d);
  const Vec s = v - v_r;
  Mat Y_rb;
  regressor(q, v, v_r, a_r, Y_rb);
  const Vec &theta = theta_hat(z);
  cmd.tau = (Y_rb * theta.head(n10) + v_r.cwiseProduct(theta.tail(nv))) - Kd.cwiseProduct(s);
  cmd.lambda_hat.resize(0);
  cmd.u_cs.resize(0);
  cmd.S = s;
  cmd.e = e;
  cmd.condition = kNaN;
  const Vec s_a = robust.on ? robust.signal(s) : s;
  Vec rate(p);
  rate.head(n10) = -Gamma.head(n10).cwiseProduct(Y_rb.transpose() * s_a);
  rate.tail(nv) = -Gamma.tail(nv).cwiseProduct(v_r.cwiseProduct(s_a));
  if (robust.on) rate += adapting.cwiseProduct(robust.leak(s, z, theta0));
  if (consistent.on) rate += (theta - z) * consistent.inverse_period;
  z_dot = rate;
}

void Controller::fine_motion(const Vec &q, const Vec &v, const Vec &z, const Vec &q_d, const Vec &v_d,
                 const Vec &a_d, Command &cmd, Vec &z_dot) {
  const int k = nv - m;
  // The desired row (FineMotionController._desired_row).
  Vec q1d(nq_is_nv ? k : 0), v1d(k), a1d(k);
  for (int i = 0; i < k; ++i) {
    if (nq_is_nv) q1d[i] = q_d[q1[i]];
    v1d[i] = v_d[q1[i]];
    a1d[i] = a_d[q1[i]];
  }
  const Vec v1r_offset = nq_is_nv ? Vec(v1d + alpha.cwiseProduct(q1d)) : v1d;
  const Vec a1r_offset = a1d + alpha.cwiseProduct(v1d);
  // The constraint (Constraint.evaluate_unchecked).
  Vec3 x;
  Mat J_p(3, nv), dJ_p(3, nv);
  tool->second_order(q, v, x, J_p, dJ_p);
  const Vec3 xdot = J_p * v;
  Vec theta_s(m);
  Mat G(m, 3), HX(m, 3);
  surface.evaluate(x, &xdot, theta_s, G, HX);
  const Vec phi = theta_s.array() - delta;
  const Mat J = G * J_p;
  const Mat Jdot = HX * J_p + G * dJ_p;
  // Constraint.checked_condition.
  double condition;
  if (m == 1) {
    const double J2 = J(0, q2[0]);
    condition = J2 != 0.0 ? std::sqrt(J.row(0).dot(J.row(0))) / std::abs(J2) : kInf;
  } else {
    Mat J2(m, m);
    for (int j = 0; j < m; ++j) J2.col(j) = J.col(q2[j]);
    const double smallest = Eigen::JacobiSVD<Mat>(J2).singularValues()[m - 1];
    const double largest = Eigen::JacobiSVD<Mat>(J).singularValues()[0];
    condition = smallest <= 1e-300 ? kInf : largest / smallest;
  }
  if (!(condition <= max_condition)) {
    throw RunError("singular", condition, q);
  }
  Vec dq1(k), w(k);
  if (nq_is_nv) {
    for (int i = 0; i < k; ++i) {
      const double position = q[q1[i]];
      dq1[i] = position - q1d[i];
      w[i] = v1r_offset[i] - alpha[i] * position;
    }
  } else {
    const Vec full = error(q, q_d);
    for (int i = 0; i < k; ++i) {
      dq1[i] = full[q1[i]];
      w[i] = v1d[i] - alpha[i] * dq1[i];
    }
  }
  Vec b(k);
  for (int i = 0; i < k; ++i) b[i] = a1r_offset[i] - alpha[i] * v[q1[i]];
  Vec v_r(nv), a_r(nv);
  for (int i = 0; i < k; ++i) {
    v_r[q1[i]] = w[i];
    a_r[q1[i]] = b[i];
  }
  Vec phi_dot, gamma;
  if (m == 1) {
    const double inverse = -1.0 / J(0, i2);
    double row1_w = 0.0, row1_b = 0.0;
    for (int i = 0; i < k; ++i) {
      row1_w += J(0, q1[i]) * w[i];
      row1_b += J(0, q1[i]) * b[i];
    }
    v_r[i2] = inverse * row1_w;
    a_r[i2] = inverse * (row1_b + Jdot.row(0).dot(v_r));
  } else {
    Mat J1(m, k), J2(m, m);
    for (int i = 0; i < k; ++i) J1.col(i) = J.col(q1[i]);
    for (int j = 0; j < m; ++j) J2.col(j) = J.col(q2[j]);
    Eigen::PartialPivLU<Mat> lu(J2);
    const Vec vr2 = lu.solve(-(J1 * w));
    for (int j = 0; j < m; ++j) v_r[q2[j]] = vr2[j];
    const Vec ar2 = lu.solve(-(J1 * b + Jdot * v_r));
    for (int j = 0; j < m; ++j) a_r[q2[j]] = ar2[j];
  }
  phi_dot = J * v;
  gamma = Jdot * v;
  const Vec S = v - v_r;
  const Vec &used = theta_hat(z);
  const Vec theta_rb = used.head(n10), theta_b = used.tail(nv);
  Mat Y_rb;
  regressor(q, v, v_r, a_r, Y_rb);
  const Vec feedforward =
      (Y_rb * theta_rb + theta_b.cwiseProduct(v_r)) - Kd.cwiseProduct(S);
  const Vec U = feedforward - J.transpose() * lambda_d;
  Vec u_cs, stabilizer_rate;
  stabilizer.evaluate(phi, phi_dot, z.tail(z.size() - p), u_cs, stabilizer_rate);
  // The multiplier of the controller's own model (FineMotionController._multiplier).
  Vec model_damping;
  if (estimate) {
    for (int j = 1; j < model.njoints; ++j)
      model.inertias[j] =
          pinocchio::Inertia::FromDynamicParameters(theta_rb.segment(10 * (j - 1), 10));
    model_damping = theta_b;
  } else {
    model_damping = damping0;
  }
  const Vec torque = U - model_damping.cwiseProduct(v);
  const Vec drift = gamma - u_cs;
  pinocchio::crba(model, data, In(q));
  pinocchio::nonLinearEffects(model, data, In(q), In(v));
  PINOCCHIO_COMPILER_DIAGNOSTIC_PUSH
  PINOCCHIO_COMPILER_DIAGNOSTIC_IGNORED_DEPRECECATED_DECLARATIONS
  pinocchio::forwardDynamics(model, data, torque, J, drift, 0.0);
  PINOCCHIO_COMPILER_DIAGNOSTIC_POP
  if (!(data.D.minCoeff() > 0.0)) {
    RunError e("indefinite", data.D.minCoeff(), q);
    e.pivots = data.D;
    throw e;
  }
  const Vec lambda_hat = data.lambda_c;
  if (adapts) {
    const Vec S_a = robust.on ? robust.signal(S) : S;
    Vec rate(p);
    rate.head(n10) = -Gamma.head(n10).cwiseProduct(Y_rb.transpose() * S_a);
    rate.tail(nv) = -Gamma.tail(nv).cwiseProduct(v_r.cwiseProduct(S_a));
    if (robust.on) rate += adapting.cwiseProduct(robust.leak(S, z.head(p), theta0));
    if (consistent.on) rate += (used - z.head(p)) * consistent.inverse_period;
    z_dot.resize(z.size());
    z_dot << rate, stabilizer_rate;
  } else {
    z_dot.resize(z.size());
    z_dot << Vec::Zero(p), stabilizer_rate;
  }
  cmd.tau = U + J.transpose() * lambda_hat;
  cmd.lambda_hat = lambda_hat;
  cmd.u_cs = u_cs;
  cmd.S = S;
  cmd.e = dq1;
  cmd.condition = condition;
}

}  // namespace finemotion_step
