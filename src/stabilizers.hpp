// The constraint stabilizers of finemotion/stabilizers/, compiled: one struct per class, each
// the compiled form the class's `compiled()` returns, constructed (and checked) from the same
// parameters. A struct gives its Python name, its constructor's arguments (`Args`, which
// step.cpp binds), its state size per component and `evaluate`, operation by operation as the
// Python law. Adding a stabilizer: its struct here, its name in `StabilizerLaw`.

#pragma once

#include "checks.hpp"

#include <algorithm>
#include <tuple>
#include <variant>

namespace finemotion_step {

// u (m) and the state's rate, from phi, phi_dot (m) and the state (state_size * m).
struct NoStabilizerLaw {
  static constexpr const char *name = "NoStabilizer";
  using Args = std::tuple<>;
  int state_size() const { return 0; }
  void evaluate(const Vec &phi, const Vec &, const Vec &state, Vec &u, Vec &rate) const {
    u = 0.0 * phi;
    rate = state;
  }
};

struct BaumgarteLaw {
  static constexpr const char *name = "BaumgarteStabilizer";
  using Args = std::tuple<double, double>;
  double kd, kp;  // a + b, a b
  BaumgarteLaw(double a, double b)
      : kd(positive(a, name, "a") + positive(b, name, "b")), kp(a * b) {}
  int state_size() const { return 0; }
  void evaluate(const Vec &phi, const Vec &phi_dot, const Vec &state, Vec &u, Vec &rate) const {
    u = -kd * phi_dot - kp * phi;
    rate = state;
  }
};

struct PIDLaw {
  static constexpr const char *name = "PIDStabilizer";
  using Args = std::tuple<double, double, double>;
  double kp, ki, kd;
  PIDLaw(double kp_, double ki_, double kd_)
      : kp(positive(kp_, name, "kp")), ki(positive(ki_, name, "ki", true)),
        kd(positive(kd_, name, "kd", true)) {}
  int state_size() const { return 1; }
  void evaluate(const Vec &phi, const Vec &phi_dot, const Vec &state, Vec &u, Vec &rate) const {
    u = -kp * phi - ki * state - kd * phi_dot;
    rate = phi;
  }
};

struct SlidingModeLaw {
  static constexpr const char *name = "SlidingModeStabilizer";
  using Args = std::tuple<double, double, double, double>;
  double a, b, nu, inverse_layer;
  SlidingModeLaw(double a_, double b_, double nu_, double boundary_layer)
      : a(positive(a_, name, "a", true)), b(positive(b_, name, "b")), nu(positive(nu_, name, "nu")),
        inverse_layer(1.0 / positive(boundary_layer, name, "boundary_layer")) {}
  int state_size() const { return 0; }
  void evaluate(const Vec &phi, const Vec &phi_dot, const Vec &state, Vec &u, Vec &rate) const {
    const long m = phi.size();
    u.resize(m);
    for (long i = 0; i < m; ++i) {
      const double s = (phi_dot[i] + nu * phi[i]) * inverse_layer;
      const double sat = s < -1.0 ? -1.0 : (s > 1.0 ? 1.0 : s);
      u[i] = -a * phi_dot[i] - b * sat;
    }
    rate = state;
  }
};

struct SampledSlidingModeLaw {
  static constexpr const char *name = "SampledSlidingModeStabilizer";
  // a, b, nu, period, boundary_layer, compensation, delay_periods, filter_gain (0: the one-step
  // estimate, else the low-pass gain g = 1 - exp(-2 pi f_d T) of disturbance_cutoff f_d)
  using Args = std::tuple<double, double, double, double, double, double, int, double>;
  double a, b, nu, period, inverse_period, inverse_layer, compensation, filter_gain;
  int delay;
  bool filtered;
  SampledSlidingModeLaw(double a_, double b_, double nu_, double period_, double boundary_layer,
                        double compensation_, int delay_, double filter_gain_)
      : a(positive(a_, name, "a", true)), b(positive(b_, name, "b")),
        nu(positive(nu_, name, "nu")), period(positive(period_, name, "period")),
        inverse_period(1.0 / period), inverse_layer(1.0 / positive(boundary_layer, name,
                                                                   "boundary_layer")),
        compensation(at_most(positive(compensation_, name, "compensation", true), 1.0, name,
                             "compensation")),
        filter_gain(at_most(positive(filter_gain_, name, "filter_gain", true), 1.0, name,
                            "filter_gain")),
        delay(static_cast<int>(at_most(positive(delay_, name, "delay_periods", true), 1000.0,
                                       name, "delay_periods"))),
        filtered(filter_gain > 0.0) {}
  // (phi_dot_m[k-1], u[k-1], ..., u[k-1-d]) per component, and the filtered estimate.
  int state_size() const { return 2 + delay + (filtered ? 1 : 0); }
  void evaluate(const Vec &phi, const Vec &phi_dot, const Vec &state, Vec &u, Vec &rate) const {
    const long m = phi.size();
    Vec d_hat(m), p = phi, pd = phi_dot;
    for (long i = 0; i < m; ++i) {
      const double cause = state[(1 + delay) * m + i];
      const double value = (phi_dot[i] - state[i]) * inverse_period - cause;
      d_hat[i] = std::min(std::max(value, -b), b);
      if (filtered) {
        const double last = state[(2 + delay) * m + i];
        d_hat[i] = last + filter_gain * (d_hat[i] - last);
      }
    }
    for (int j = delay; j > 0; --j) {
      for (long i = 0; i < m; ++i) {
        const double acceleration = state[m + (j - 1) * m + i] + compensation * d_hat[i];
        p[i] += period * pd[i] + 0.5 * period * period * acceleration;
        pd[i] += period * acceleration;
      }
    }
    u.resize(m);
    for (long i = 0; i < m; ++i) {
      const double s = (pd[i] + nu * p[i]) * inverse_layer;
      u[i] = -a * pd[i] - b * std::min(std::max(s, -1.0), 1.0) - compensation * d_hat[i];
    }
    Vec fresh(state.size());
    fresh.head(m) = phi_dot;
    fresh.segment(m, m) = u;
    if (delay) fresh.segment(2 * m, delay * m) = state.segment(m, delay * m);
    if (filtered) fresh.segment((2 + delay) * m, m) = d_hat;
    rate = (fresh - state) * inverse_period;
  }
};

// Super-twisting on sigma = phi_dot + nu phi: u = -k1 |sigma|^(1/2) sign(sigma) + w,
// w_dot = -k2 sign(sigma); the state is w.
struct SuperTwistingLaw {
  static constexpr const char *name = "SuperTwistingStabilizer";
  using Args = std::tuple<double, double, double>;
  double k1, k2, nu;
  SuperTwistingLaw(double k1_, double k2_, double nu_)
      : k1(positive(k1_, name, "k1")), k2(positive(k2_, name, "k2")),
        nu(positive(nu_, name, "nu")) {}
  int state_size() const { return 1; }
  void evaluate(const Vec &phi, const Vec &phi_dot, const Vec &state, Vec &u, Vec &rate) const {
    const long m = phi.size();
    u.resize(m);
    rate.resize(m);
    for (long i = 0; i < m; ++i) {
      const double sigma = phi_dot[i] + nu * phi[i];
      const double sign = sigma > 0.0 ? 1.0 : (sigma < 0.0 ? -1.0 : 0.0);
      u[i] = -k1 * std::sqrt(std::abs(sigma)) * sign + state[i];
      rate[i] = -k2 * sign;
    }
  }
};

using StabilizerLaw = std::variant<NoStabilizerLaw, BaumgarteLaw, PIDLaw, SlidingModeLaw,
                                   SampledSlidingModeLaw, SuperTwistingLaw>;

struct Stabilizer {
  StabilizerLaw law;
  int state_size() const {
    return std::visit([](const auto &s) { return s.state_size(); }, law);
  }
  void evaluate(const Vec &phi, const Vec &phi_dot, const Vec &state, Vec &u, Vec &rate) const {
    std::visit([&](const auto &s) { s.evaluate(phi, phi_dot, state, u, rate); }, law);
  }
};

}  // namespace finemotion_step
