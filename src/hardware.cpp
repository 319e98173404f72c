// finemotion._step: what a real arm does between the controller and the rigid-body dynamics
// (HardwareLoop and its effects, finemotion/hardware.py), operation by operation.

#include "step.hpp"

#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/crba.hpp>

#include <Eigen/LU>

namespace finemotion_step {

namespace {

// np.maximum and np.minimum: a NaN on either side gives NaN.
double nan_max(double a, double b) { return (std::isnan(a) || std::isnan(b)) ? a + b : (a < b ? b : a); }
double nan_min(double a, double b) { return (std::isnan(a) || std::isnan(b)) ? a + b : (b < a ? b : a); }

// np.clip(x, low, high), entry by entry.
Vec clipped(const Vec &x, const Vec &low, const Vec &high) {
  Vec out(x.size());
  for (long i = 0; i < x.size(); ++i) out[i] = nan_min(nan_max(x[i], low[i]), high[i]);
  return out;
}

// np.any(a != b) (a NaN differs from itself).
bool differ(const Vec &a, const Vec &b) {
  for (long i = 0; i < a.size(); ++i)
    if (a[i] != b[i]) return true;
  return false;
}

}  // namespace

void Devices::start(long instants, const RowMat &noise) {
  const long width = position_sigma.size() + torque_sigma.size();
  if (width && (noise.rows() < instants || noise.cols() != width))
    refuse("Hardware", "the noises must hold " + std::to_string(instants) + " rows of " +
                           std::to_string(width) + " entries, got (" +
                           std::to_string(noise.rows()) + ", " + std::to_string(noise.cols()) +
                           ")");
  noise_ = noise;
  measured_q.resize(instants, nv);
  measured_v.resize(instants, nv);
  instant = commands = 0;
  saturation_events = rate_limit_events = 0;
  has_previous_ = has_filtered_ = observing_ = has_sent_ = has_last_ = has_applied_ = false;
}

void Devices::measure(const Vec &q, const Vec &v, Vec &q_m, Vec &v_m) {
  const long k = instant;
  if (k >= measured_q.rows()) refuse("Hardware", "more control instants than the run has");
  Vec angles = q;
  if (encoder_step.size())
    angles = encoder_step.cwiseProduct(
        angles.cwiseQuotient(encoder_step).unaryExpr([](double x) { return std::nearbyint(x); }));
  if (position_sigma.size())
    angles = angles + position_sigma.cwiseProduct(noise_.row(k).head(nv).transpose());
  Vec seen;
  switch (velocity) {
    case Velocity::Exact:
      seen = v;
      break;
    case Velocity::Observer:
      if (!observing_ || !has_sent_) {
        observer_q_ = angles;
        observer_v_ = Vec::Zero(nv);
        observing_ = true;
        seen = Vec::Zero(nv);
      } else {
        // ObservedVelocity: the model's acceleration under what was sent (Robot.forward_dynamics),
        // then VelocityObserver.update.
        const Vec a = pinocchio::aba(model, data, In(observer_q_), In(observer_v_),
                                     In(sent_ - model.damping.cwiseProduct(observer_v_)));
        const double T = period;
        const Vec predicted_q = (observer_q_ + T * observer_v_) + (0.5 * T * T) * a;
        const Vec predicted_v = observer_v_ + T * a;
        const Vec r = angles - predicted_q;
        observer_q_ = predicted_q + alpha * r;
        observer_v_ = predicted_v + (beta / T) * r;
        seen = observer_v_;
      }
      break;
    case Velocity::Difference:
    case Velocity::Filtered: {
      const Vec previous = has_previous_ ? previous_ : angles;
      previous_ = angles;
      has_previous_ = true;
      const Vec difference = (angles - previous) / period;
      if (velocity == Velocity::Difference) {
        seen = difference;
      } else {
        filtered_ = has_filtered_ ? Vec(filtered_ + filter_gain * (difference - filtered_))
                                  : difference;
        has_filtered_ = true;
        seen = filtered_;
      }
      break;
    }
  }
  measured_q.row(k) = angles.transpose();
  measured_v.row(k) = seen.transpose();
  instant = k + 1;
  const long shown = std::max(0L, k - delay);
  q_m = measured_q.row(shown).transpose();
  v_m = measured_v.row(shown).transpose();
}

Vec Devices::command(const Vec &tau) {
  Vec out = tau;
  if (velocity == Velocity::Observer) {
    // What the controller knows it sent: clipped at the limits, without the noise.
    sent_ = limits.size() ? clipped(tau, -limits, limits) : tau;
    has_sent_ = true;
  }
  if (torque_sigma.size()) {
    const long column = position_sigma.size();
    out = out + torque_sigma.cwiseProduct(noise_.row(commands).segment(column, nv).transpose());
  }
  if (rate_step.size() && has_last_) {
    const Vec limited = clipped(out, last_ - rate_step, last_ + rate_step);
    if (differ(limited, out)) ++rate_limit_events;
    out = limited;
  }
  if (limits.size()) {
    const Vec saturated = clipped(out, -limits, limits);
    if (differ(saturated, out)) ++saturation_events;
    out = saturated;
  }
  if (rate_step.size()) {
    last_ = out;
    has_last_ = true;
  }
  if (!has_applied_) {
    applied_ = out;
    has_applied_ = true;
  }
  ++commands;
  return out;
}

Vec Devices::apply(double t, const Vec &q, const Vec &v, const Vec &target, double h,
                   Plant &plant) {
  // ActuatorLag.
  if (lag <= 0.0 || !has_applied_) {
    applied_ = target;
    has_applied_ = true;
  } else {
    const double gain = 1.0 - std::exp(-h / lag);
    applied_ = applied_ + gain * (target - applied_);
  }
  if (!friction || !(h > 0.0)) return applied_;
  // JointFriction, held over the step, from the acceleration without it.
  const Vec a_free = plant.acceleration(t, q, v, applied_);
  const Vec viscous_torque = (-viscous).cwiseProduct(v);
  if (!dry) return applied_ + viscous_torque;
  const Vec ratio = v / stribeck_velocity;
  const Vec level =
      coulomb + (stribeck - coulomb)
                    .cwiseProduct((-(ratio.cwiseProduct(ratio))).unaryExpr(
                        [](double x) { return std::exp(x); }));
  pinocchio::crba(plant.model, plant.data, In(q));
  Mat M = plant.data.M;
  M.triangularView<Eigen::StrictlyLower>() = M.transpose().triangularView<Eigen::StrictlyLower>();
  const Vec inertia = M.inverse().diagonal().cwiseInverse();  // effective_inertia
  const Vec stopping = (-inertia).cwiseProduct(v + h * a_free) / h;
  return applied_ + (viscous_torque + clipped(stopping, -level, level));
}

}  // namespace finemotion_step
