// finemotion._step: the controller's front end (FrontEndLaw.step and shape_command of
// finemotion/frontend.py), operation by operation.

#include "step.hpp"

#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/rnea.hpp>

#include <Eigen/LU>

namespace finemotion_step {

namespace {

Vec clip(const Vec &tau, const Vec &low, const Vec &high) {
  return tau.cwiseMax(low).cwiseMin(high);
}

// pin.crba: the upper triangle, made symmetric (the bindings return the full matrix).
const Mat &mass_matrix(const Model &model, Data &data, const Vec &q) {
  pinocchio::crba(model, data, In(q));
  data.M.triangularView<Eigen::StrictlyLower>() =
      data.M.transpose().triangularView<Eigen::StrictlyLower>();
  return data.M;
}

}  // namespace

Vec shape_command(const Vec &tau, const Vec &low, const Vec &high, const Vec *a_row) {
  const Vec clipped = clip(tau, low, high);
  if (a_row == nullptr) return clipped;
  const Vec &a = *a_row;
  const double target = a.dot(tau);
  if (!(a.array() != 0.0).any()) return clipped;
  double reach = -kInf;
  for (long i = 0; i < a.size(); ++i) {
    if (!(std::abs(a[i]) > 0.0)) continue;
    const double lo = std::isfinite(low[i]) ? std::abs(low[i]) : 0.0;
    const double hi = std::isfinite(high[i]) ? std::abs(high[i]) : 0.0;
    reach = std::max(reach, (std::abs(tau[i]) + std::max(lo, hi)) / std::abs(a[i]));
  }
  double lo = -reach, hi = reach;
  for (int it = 0; it < 80; ++it) {
    const double mid = 0.5 * (lo + hi);
    if (a.dot(clip(tau + mid * a, low, high)) < target)
      lo = mid;
    else
      hi = mid;
    if (hi - lo <= 1e-15 * std::max(1.0, std::abs(mid))) break;
  }
  return clip(tau + 0.5 * (lo + hi) * a, low, high);
}

Vec FrontEnd::gravity(const Vec &q) {
  return pinocchio::computeGeneralizedGravity(model, data, In(q));
}

Vec FrontEnd::acceleration(const Vec &q, const Vec &v, const Vec &tau) {
  const Mat M = mass_matrix(model, data, q) + period_damping;
  const Vec zero = Vec::Zero(nv);
  const Vec h = pinocchio::rnea(model, data, In(q), In(v), In(zero));
  return M.partialPivLu().solve(tau - h - damping.cwiseProduct(v));
}

void FrontEnd::step(Controller &law, const Vec &q_m, const Vec &v_m, const Vec &z,
                    const Vec &q_d, const Vec &v_d, const Vec &a_d, Command &cmd, Vec &z_dot) {
  const double T = period;
  const long law_size = z.size() - state_size;
  const auto f = z.tail(state_size);
  const bool started = f[3 * nv] > 0.5;
  const Vec lag_state = f.segment(3 * nv + 1, nv);
  // sent[j], applied[j]: u[k-1-j] and its period average, newest first.
  auto sent = [&](int j) { return f.segment(4 * nv + 1 + j * nv, nv); };
  auto applied = [&](int j) { return f.segment(4 * nv + 1 + history + j * nv, nv); };
  Vec q_hat, v_hat, delta;
  if (!started) {
    q_hat = q_m;
    v_hat = observe ? Vec(Vec::Zero(nv)) : v_m;
    delta = Vec::Zero(nv);
  } else if (observe) {
    q_hat = f.head(nv);
    v_hat = f.segment(nv, nv);
    delta = f.segment(2 * nv, nv);
    const Vec a = acceleration(q_hat, v_hat, applied(delay)) + delta;
    const Vec predicted_q = (q_hat + T * v_hat) + (0.5 * T * T) * a;
    const Vec predicted_v = v_hat + T * a;
    const Vec residual = q_m - predicted_q;
    q_hat = predicted_q + l_q * residual;
    v_hat = predicted_v + l_v * residual;
    delta = delta + l_d * residual;
  } else {
    q_hat = q_m;
    v_hat = v_m;
    delta = Vec::Zero(nv);
  }
  Vec position = q_m, velocity = v_hat;
  if (predict && started) {
    for (int j = delay - 1; j >= 0; --j) {
      const Vec a = acceleration(position, velocity, applied(j)) + delta;
      position = (position + T * velocity) + (0.5 * T * T) * a;
      velocity = velocity + T * a;
    }
  }
  const Vec law_z = z.head(law_size);
  Vec law_rate;
  law.step(position, velocity, law_z, q_d, v_d, a_d, cmd, law_rate);
  Vec tau = cmd.tau;
  if (reject && started) tau = tau - mass_matrix(model, data, position) * delta;
  if (friction) {
    tau = tau + coulomb.cwiseProduct(
                    (velocity / friction_velocity).unaryExpr([](double x) { return std::tanh(x); }));
    tau = tau + viscous.cwiseProduct(velocity);
  }
  Vec shaped = tau;
  bool changed = false;
  if (rated || limited) {
    Vec low = Vec::Constant(nv, -kInf), high = Vec::Constant(nv, kInf);
    if (limited) {
      low = -limits;
      high = limits;
    }
    if (rated) {
      const Vec last = started ? Vec(sent(0)) : gravity(q_m);
      low = low.cwiseMax(last - rate_step);
      high = high.cwiseMin(last + rate_step);
    }
    high = high.cwiseMax(low);
    if ((tau.array() < low.array()).any() || (tau.array() > high.array()).any()) {
      if (keeps) {
        Vec3 x;
        Mat J_p(3, nv);
        tool->jacobian(position, x, J_p);
        const int m = surface->dim();
        Vec theta_s(m);
        Mat G(m, 3), unused(m, 3);
        surface->evaluate(x, nullptr, theta_s, G, unused);
        const Mat J = G * J_p;
        // (M^-1 J^T)^T: np.linalg.solve(mass_matrix(q), J.T).T
        const Mat kept = mass_matrix(model, data, position).partialPivLu().solve(J.transpose());
        if (m == 1) {
          const Vec row = kept.col(0);
          shaped = shape_command(tau, low, high, &row);
        } else {
          shaped = shape_command(tau, low, high, nullptr);
        }
      } else {
        shaped = shape_command(tau, low, high, nullptr);
      }
      changed = shaped != tau;
    }
  }
  const int parameters = law.p;
  if (anti_windup && parameters && changed) law_rate.head(parameters).setZero();
  const Vec start = started ? lag_state : shaped;
  const Vec averaged = shaped + (start - shaped) * average;
  const Vec lag_next = shaped + (start - shaped) * decay;
  Vec fresh(state_size);
  fresh.head(nv) = q_hat;
  fresh.segment(nv, nv) = v_hat;
  fresh.segment(2 * nv, nv) = delta;
  fresh[3 * nv] = 1.0;
  fresh.segment(3 * nv + 1, nv) = lag_next;
  for (int j = 0; j <= delay; ++j) {
    const bool first = j == 0 || !started;
    fresh.segment(4 * nv + 1 + j * nv, nv) = first ? shaped : Vec(sent(j - 1));
    fresh.segment(4 * nv + 1 + history + j * nv, nv) = first ? averaged : Vec(applied(j - 1));
  }
  z_dot.resize(z.size());
  z_dot.head(law_size) = law_rate;
  z_dot.tail(state_size) = (fresh - f) * (1.0 / T);
  cmd.tau = shaped;
}

}  // namespace finemotion_step
