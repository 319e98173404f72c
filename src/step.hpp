// The pieces of finemotion._step (see step.cpp): the types, shared by its translation units.
//
// The heavy Pinocchio algorithms are in controller.cpp (the laws) and kinematics.cpp (the tool
// point, the plant), so that a build compiles them in parallel.

#pragma once

#include <pinocchio/multibody.hpp>

#include "stabilizers.hpp"
#include "surfaces.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <utility>
#include <vector>

namespace finemotion_step {

using Model = pinocchio::Model;
using Data = pinocchio::Data;
using RowMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using Matrix6x = pinocchio::Data::Matrix6x;
// Pinocchio's library holds its algorithms instantiated for these argument types: a call
// with them compiles to a call into the library (the one pin's bindings make), not to a
// new instantiation of the algorithm, which would take minutes to build.
using In = Eigen::Ref<const Vec>;

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kPseudoInertiaFloor = 1e-6;  // _consistent.PSEUDO_INERTIA_FLOOR

// ------------------------------------------------------------------ the tool point

// ToolKinematics on a private model and data.
struct Tool {
  Model model;
  Data data;
  pinocchio::FrameIndex frame;
  Matrix6x J6, dJ6;
  Tool(const Model &m, long frame_id)
      : model(m), data(model), frame(static_cast<pinocchio::FrameIndex>(frame_id)),
        J6(Matrix6x::Zero(6, m.nv)), dJ6(Matrix6x::Zero(6, m.nv)) {}

  // x, J_p and Jdot_p (second_order).
  void second_order(const Vec &q, const Vec &v, Vec3 &x, Mat &J_p, Mat &dJ_p);

  // x and J_p (jacobian).
  void jacobian(const Vec &q, Vec3 &x, Mat &J_p);

  Vec3 position(const Vec &q);

  void velocity(const Vec &q, const Vec &v, Vec3 &x, Vec3 &xdot);
};

// ------------------------------------------------------------------ consistent projection

struct Consistency {
  bool on = false;
  int n_bodies = 0;
  double inverse_period = 0.0;

  static Eigen::Matrix4d pseudo(const double *r) {
    // J = [[tr(I)/2 1 - I, h], [h^T, m]] from (m, hx, hy, hz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz).
    const double half_trace = 0.5 * (r[4] + r[6] + r[9]);
    Eigen::Matrix4d J;
    J << half_trace - r[4], -r[5], -r[7], r[1],  //
        -r[5], half_trace - r[6], -r[8], r[2],   //
        -r[7], -r[8], half_trace - r[9], r[3],   //
        r[1], r[2], r[3], r[0];
    return J;
  }

  // P(theta): every body's pseudo-inertia with its eigenvalues raised to the floor, and the
  // damping clipped at zero.
  Vec project(const Vec &theta) const {
    Vec out = theta;
    const int n10 = 10 * n_bodies;
    bool above = true;
    for (int k = 0; k < n_bodies && above; ++k) {
      const double *r = theta.data() + 10 * k;
      const double trace = r[0] + 0.5 * (r[4] + r[6] + r[9]);
      const double floor = kPseudoInertiaFloor * std::max(trace, 1e-9);
      Eigen::Matrix4d shifted = pseudo(r) - floor * Eigen::Matrix4d::Identity();
      Eigen::LLT<Eigen::Matrix4d> llt(shifted);
      if (llt.info() != Eigen::Success) above = false;
    }
    if (!above) {
      for (int k = 0; k < n_bodies; ++k) {
        const double *r = theta.data() + 10 * k;
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> eig(pseudo(r));
        Eigen::Vector4d values = eig.eigenvalues();
        double positive = 0.0;
        for (int i = 0; i < 4; ++i) positive += values[i] > 0.0 ? values[i] : 0.0;
        const double floor = kPseudoInertiaFloor * std::max(positive, 1e-9);
        if (!(values[0] < floor)) continue;
        for (int i = 0; i < 4; ++i) values[i] = std::max(values[i], floor);
        const Eigen::Matrix4d V = eig.eigenvectors();
        const Eigen::Matrix4d J = V * values.asDiagonal() * V.transpose();
        // The inverse of `pseudo`: m = J33, h = J[:3, 3], I = tr(S) 1 - S with S = J[:3, :3].
        double *o = out.data() + 10 * k;
        const double trace = J(0, 0) + J(1, 1) + J(2, 2);
        o[0] = J(3, 3);
        for (int i = 0; i < 3; ++i) o[1 + i] = 0.5 * (J(i, 3) + J(3, i));
        o[4] = trace - J(0, 0);
        o[5] = -0.5 * (J(0, 1) + J(1, 0));
        o[6] = trace - J(1, 1);
        o[7] = -0.5 * (J(0, 2) + J(2, 0));
        o[8] = -0.5 * (J(1, 2) + J(2, 1));
        o[9] = trace - J(2, 2);
      }
    }
    for (long i = n10; i < out.size(); ++i)
      if (out[i] < 0.0) out[i] = 0.0;
    return out;
  }
};

// ------------------------------------------------------------------ robust adaptation

struct Robust {
  bool on = false;
  double dead_zone = 0.0, leakage = 0.0;
  bool e_modification = false;

  Vec signal(const Vec &S) const {
    if (dead_zone <= 0.0) return S;
    Vec out(S.size());
    for (long i = 0; i < S.size(); ++i) {
      const double r = S[i] / dead_zone;
      out[i] = S[i] - dead_zone * (r < -1.0 ? -1.0 : (r > 1.0 ? 1.0 : r));
    }
    return out;
  }
  Vec leak(const Vec &S, const Vec &theta, const Vec &theta0) const {
    if (leakage <= 0.0) return Vec::Zero(theta.size());
    const double gain = e_modification ? leakage * S.norm() : leakage;
    return -gain * (theta - theta0);
  }
};

// ------------------------------------------------------------------ a command

struct Command {
  Vec tau, lambda_hat, u_cs, S, e;
  double condition = kNaN;
};

// ------------------------------------------------------------------ the controllers

enum class Law { FineMotion, SlotineLi, ComputedTorque };

struct Controller {
  Law law = Law::ComputedTorque;
  Model model;
  Data data;
  bool nq_is_nv = true;
  int nv = 0, p = 0, n10 = 0, m = 0, nz = 0;
  Vec Kd, Gamma, alpha, lambda_d, Lambda, Kp, Kv, Kp_over_Kv, damping;
  Vec theta0, damping0, adapting;
  std::vector<int> q1, q2;
  int i2 = 0;
  bool adapts = false, estimate = false;
  Consistency consistent;
  Robust robust;
  Stabilizer stabilizer;
  Surface surface;
  double delta = 0.0, max_condition = kInf;
  Tool *tool = nullptr;
  Vec theta_of_, theta_;  // theta_hat's last z[:p] and its estimate
  bool theta_cached_ = false;

  explicit Controller(const Model &m_) : model(m_), data(model) {}

  // Controller.theta_hat: the estimate the law uses, from the state z (empty when p = 0).
  // Projected once per distinct estimate: the law's step and the log's sample of the same z
  // share it (the reference is good until the next call).
  const Vec &theta_hat(const Vec &z) {
    const auto raw = z.head(p);
    if (!theta_cached_ || raw != theta_of_) {
      theta_of_ = raw;
      theta_ = consistent.on ? consistent.project(theta_of_) : theta_of_;
      theta_cached_ = true;
    }
    return theta_;
  }

  void regressor(const Vec &q, const Vec &v, const Vec &v_r, const Vec &a_r, Mat &Y);

  Vec error(const Vec &q, const Vec &q_d);

  void step(const Vec &q, const Vec &v, const Vec &z, const Vec &q_d, const Vec &v_d,
            const Vec &a_d, Command &cmd, Vec &z_dot) {
    switch (law) {
      case Law::FineMotion:
        return fine_motion(q, v, z, q_d, v_d, a_d, cmd, z_dot);
      case Law::SlotineLi:
        return slotine_li(q, v, z, q_d, v_d, a_d, cmd, z_dot);
      case Law::ComputedTorque:
        return computed_torque(q, v, z, q_d, v_d, a_d, cmd, z_dot);
    }
  }

  void computed_torque(const Vec &q, const Vec &v, const Vec &z, const Vec &q_d, const Vec &v_d,
                       const Vec &a_d, Command &cmd, Vec &z_dot);

  void slotine_li(const Vec &q, const Vec &v, const Vec &z, const Vec &q_d, const Vec &v_d,
                  const Vec &a_d, Command &cmd, Vec &z_dot);

  void fine_motion(const Vec &q, const Vec &v, const Vec &z, const Vec &q_d, const Vec &v_d,
                   const Vec &a_d, Command &cmd, Vec &z_dot);
};

// ------------------------------------------------------------------ the front end

// FrontEndLaw (finemotion/frontend.py), operation by operation: the extended-state observer,
// the prediction across the delay and the lag, disturbance rejection, friction compensation,
// command shaping and anti-windup around one of the laws above. Arms with nq == nv.
struct FrontEnd {
  bool observe = false, predict = false, reject = false, anti_windup = true, friction = false;
  bool limited = false, rated = false, keeps = false;
  int nv = 0, delay = 0, history = 0, state_size = 0;
  double period = 0.0, decay = 0.0, average = 0.0, friction_velocity = 0.05;
  double l_q = 0.0, l_v = 0.0, l_d = 0.0;
  Vec limits, rate_step, coulomb, viscous, damping;
  Mat period_damping;
  Model model;  // the controller's model as given (the law's copy may hold its estimate)
  Data data;
  Tool *tool = nullptr;  // the fine-motion law's tool point: the kept row J_phi M^-1
  Surface *surface = nullptr;

  FrontEnd() : data(model) {}
  void set_model(const Model &m) {
    model = m;
    data = Data(model);
  }

  Vec gravity(const Vec &q);
  Vec acceleration(const Vec &q, const Vec &v, const Vec &tau);
  // The law's step through the front end: `law_z` is z's head (the law's state), `z_dot` the
  // whole rate (the law's, then the front end's).
  void step(Controller &law, const Vec &q_m, const Vec &v_m, const Vec &z, const Vec &q_d,
            const Vec &v_d, const Vec &a_d, Command &cmd, Vec &z_dot);
};

// shape_command: the point of the box [low, high] closest to tau keeping a.tau (a empty: clip).
Vec shape_command(const Vec &tau, const Vec &low, const Vec &high, const Vec *a);

// ------------------------------------------------------------------ the hardware

struct Plant;

enum class Velocity { Exact, Difference, Filtered, Observer };

// HardwareLoop (finemotion/hardware.py), operation by operation: the arm's sensing (encoder,
// position noise, velocity estimate, delay), its actuation (torque noise, rate limit,
// saturation, lag) and the true arm's joint friction, on an arm with nq == nv. The noises are
// drawn in Python from the run's generator, in the order the Python loop draws them: one row
// per control instant, the position's then the torque's.
struct Devices {
  int nv = 0, delay = 0;
  double period = 0.0;
  Vec encoder_step, position_sigma, torque_sigma, rate_step, limits;  // empty: off
  Velocity velocity = Velocity::Exact;
  double filter_gain = 0.0, alpha = 0.0, beta = 0.0;  // the filter's; the observer's
  double lag = 0.0;                                   // the actuators' time constant (0: none)
  bool friction = false, dry = false;
  Vec coulomb, viscous, stribeck;
  double stribeck_velocity = 0.01;
  Model model;  // the observer's: the controller's model as given
  Data data;

  Devices() : data(model) {}
  void set_model(const Model &m) {
    model = m;
    data = Data(model);
  }

  // A run of `instants` control instants with these noises (rows: instants, or none).
  void start(long instants, const RowMat &noise);
  // What the controller sees at this control instant, after the delay.
  void measure(const Vec &q, const Vec &v, Vec &q_m, Vec &v_m);
  // The torque the actuators aim at for this period, from the controller's command.
  Vec command(const Vec &tau);
  // The torque on the arm over the next plant step of length h (0: the last sample's).
  Vec apply(double t, const Vec &q, const Vec &v, const Vec &target, double h, Plant &plant);
  // What the sensing read last, before the delay.
  using Row = Eigen::Ref<const Eigen::RowVectorXd>;
  Row read_q() const { return measured_q.row(instant - 1); }
  Row read_v() const { return measured_v.row(instant - 1); }

  long saturation_events = 0, rate_limit_events = 0;

 private:
  RowMat noise_, measured_q, measured_v;
  long instant = 0, commands = 0;
  Vec previous_, filtered_, observer_q_, observer_v_, sent_, last_, applied_;
  bool has_previous_ = false, has_filtered_ = false, observing_ = false, has_sent_ = false;
  bool has_last_ = false, has_applied_ = false;
};

// ------------------------------------------------------------------ the plant

struct Plant {
  Model model;
  Data data;
  Vec damping;
  bool damped = false, nq_is_nv = true;
  bool push = false;
  Vec3 force = Vec3::Zero();
  double start = 0.0, end = 0.0;
  Tool *tool = nullptr;

  explicit Plant(const Model &m_) : model(m_), data(model) {}

  Vec acceleration(double t, const Vec &q, const Vec &v, const Vec &tau);

  Vec integrate(const Vec &q, const Vec &dq);

  // Plant.advance: rk4_step_second_order under the held torque.
  void advance(double t, const Vec &q, const Vec &v, const Vec &tau, double h, Vec &q_next,
               Vec &v_next);
};

}  // namespace finemotion_step
