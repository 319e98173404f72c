// The pieces of finemotion._step (see step.cpp): the types, shared by its translation units.
//
// The heavy Pinocchio algorithms are in controller.cpp (the laws) and kinematics.cpp (the tool
// point, the plant), so that a build compiles them in parallel.

#pragma once

#include <pinocchio/multibody.hpp>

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
using Vec = Eigen::VectorXd;
using Mat = Eigen::MatrixXd;
using RowMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using Vec3 = Eigen::Vector3d;
using Matrix6x = pinocchio::Data::Matrix6x;
// Pinocchio's library holds its algorithms instantiated for these argument types: a call
// with them compiles to a call into the library (the one pin's bindings make), not to a
// new instantiation of the algorithm, which would take minutes to build.
using In = Eigen::Ref<const Vec>;

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kPseudoInertiaFloor = 1e-6;  // _consistent.PSEUDO_INERTIA_FLOOR

// ------------------------------------------------------------------ how a run ends

// What stopped a run, for finemotion/_compiled.py to raise the matching Python error.
struct RunError {
  std::string kind;  // "diverged", "singular", "indefinite", "surface"
  double value = kNaN;  // speed, condition number or smallest pivot
  Vec q;
  double time = kNaN;
  Vec pivots;
  Vec3 x = Vec3::Zero();
  int component = -1;
  std::string reason;

  RunError() = default;
  RunError(std::string kind_, double value_, Vec q_ = Vec())
      : kind(std::move(kind_)), value(value_), q(std::move(q_)) {}
};

// ------------------------------------------------------------------ surfaces

// One member of finemotion.surfaces (m = 1), as evaluate_rate computes it.
struct SurfacePart {
  int kind = 0;  // 0 plane, 1 sphere, 2 cylinder, 3 wave
  Vec3 point = Vec3::Zero(), normal = Vec3::Zero();
  double radius = 0.0, amplitude = 0.0, kx = 0.0, ky = 0.0, height = 0.0;
  Eigen::Matrix3d projector = Eigen::Matrix3d::Zero();
};

struct Surface {
  std::vector<SurfacePart> parts;
  int dim() const { return static_cast<int>(parts.size()); }

  // theta (m), G (m, 3) and, when xdot is given, Hess @ xdot (m, 3).
  void evaluate(const Vec3 &x, const Vec3 *xdot, Vec &theta, Mat &G, Mat &HX) const {
    for (int i = 0; i < dim(); ++i) {
      const SurfacePart &s = parts[i];
      switch (s.kind) {
        case 0: {
          theta[i] = s.normal.dot(x - s.point);
          G.row(i) = s.normal.transpose();
          if (xdot) HX.row(i).setZero();
          break;
        }
        case 1:
        case 2: {
          Vec3 d = x - s.point;
          if (s.kind == 2) d = (s.projector * d).eval();
          const double rho = std::sqrt(d.dot(d));
          if (rho < 1e-12) {
            RunError e("surface", kNaN);
            e.x = x;
            e.component = i;
            e.reason = s.kind == 1 ? "the point is at the sphere's centre"
                                   : "the point is on the cylinder's axis";
            throw e;
          }
          const Vec3 u = d / rho;
          theta[i] = rho - s.radius;
          G.row(i) = u.transpose();
          if (xdot) {
            const Vec3 along = s.kind == 1 ? Vec3(*xdot) : Vec3(s.projector * (*xdot));
            HX.row(i) = ((along - u * u.dot(*xdot)) / rho).transpose();
          }
          break;
        }
        default: {  // wave
          const double A = s.amplitude, kx = s.kx, ky = s.ky;
          const double sx = std::sin(kx * x[0]), cx = std::cos(kx * x[0]);
          const double sy = std::sin(ky * x[1]), cy = std::cos(ky * x[1]);
          theta[i] = x[2] - s.height - A * sx * cy;
          G(i, 0) = -A * kx * cx * cy;
          G(i, 1) = A * ky * sx * sy;
          G(i, 2) = 1.0;
          if (xdot) {
            Eigen::Matrix3d H;
            H << A * kx * kx * sx * cy, A * kx * ky * cx * sy, 0.0,  //
                A * kx * ky * cx * sy, A * ky * ky * sx * cy, 0.0,   //
                0.0, 0.0, 0.0;
            HX.row(i) = (H * (*xdot)).transpose();
          }
        }
      }
    }
  }
};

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

// ------------------------------------------------------------------ stabilizers

struct Stabilizer {
  int kind = 0;  // 0 none, 1 baumgarte, 2 pid, 3 sliding mode, 4 sampled sliding mode
  double kp = 0, ki = 0, kd = 0;               // baumgarte (kd = a + b, kp = a b), pid
  double a = 0, b = 0, nu = 0, inverse_layer = 0;  // sliding modes
  double compensation = 0, period = 0, inverse_period = 0;
  int delay = 0;
  int state_size = 0;  // per component

  // u (m) and the state's rate.
  void evaluate(const Vec &phi, const Vec &phi_dot, const Vec &state, Vec &u, Vec &rate) const {
    const long m = phi.size();
    switch (kind) {
      case 0:
        u = 0.0 * phi;
        rate = state;
        return;
      case 1:
        u = -kd * phi_dot - kp * phi;
        rate = state;
        return;
      case 2:
        u = -kp * phi - ki * state - kd * phi_dot;
        rate = phi;
        return;
      case 3: {
        u.resize(m);
        for (long i = 0; i < m; ++i) {
          const double s = (phi_dot[i] + nu * phi[i]) * inverse_layer;
          const double sat = s < -1.0 ? -1.0 : (s > 1.0 ? 1.0 : s);
          u[i] = -a * phi_dot[i] - b * sat;
        }
        rate = state;
        return;
      }
      default: {
        // (phi_dot_m[k-1], u[k-1], ..., u[k-1-d]) per component.
        Vec d_hat(m), p = phi, pd = phi_dot;
        for (long i = 0; i < m; ++i) {
          const double cause = state[(1 + delay) * m + i];
          const double value = (phi_dot[i] - state[i]) * inverse_period - cause;
          d_hat[i] = std::min(std::max(value, -b), b);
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
        rate = (fresh - state) * inverse_period;
      }
    }
  }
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

struct Controller {
  int kind = 0;  // 0 fine motion, 1 Slotine-Li, 2 computed torque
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
    if (kind == 0) return fine_motion(q, v, z, q_d, v_d, a_d, cmd, z_dot);
    if (kind == 1) return slotine_li(q, v, z, q_d, v_d, a_d, cmd, z_dot);
    return computed_torque(q, v, z, q_d, v_d, a_d, cmd, z_dot);
  }

  void computed_torque(const Vec &q, const Vec &v, const Vec &z, const Vec &q_d, const Vec &v_d,
                       const Vec &a_d, Command &cmd, Vec &z_dot);

  void slotine_li(const Vec &q, const Vec &v, const Vec &z, const Vec &q_d, const Vec &v_d,
                  const Vec &a_d, Command &cmd, Vec &z_dot);

  void fine_motion(const Vec &q, const Vec &v, const Vec &z, const Vec &q_d, const Vec &v_d,
                   const Vec &a_d, Command &cmd, Vec &z_dot);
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
