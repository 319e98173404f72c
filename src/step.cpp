// finemotion._step: the simulation loop of finemotion.simulate, compiled.
//
// The Python implementation (finemotion/loop.py, finemotion/simulation.py,
// finemotion/controllers/*.py, finemotion/stabilizers/*.py, finemotion/surfaces/*.py) is the
// reference, and each of those classes builds its compiled form (its `compiled()`: the typed
// structs bound below, from stabilizers.hpp and surfaces.hpp, checked by checks.hpp): this file
// follows it operation by operation (the laws in controller.cpp, the tool point and the plant
// in kinematics.cpp, the loop here), and tests/test_compiled.py holds the two equal.
// It covers RK4 runs, sampled or continuous, of the fine-motion, Slotine-Li and
// computed-torque controllers against a FreePlant (with or without a Push), on plane,
// sphere, cylinder and wave surfaces and their intersections; under sampled control, behind
// the controller's front end (frontend.cpp) and through the arm's hardware (hardware.cpp).
// finemotion/_compiled.py decides when it applies and turns its results and errors into the
// Python ones.
//
// Rigid-body dynamics are Pinocchio's, from the same library the `pin` wheel loads: the
// models are the Python objects' own, read through Boost.Python.

#include "step.hpp"

#include <pinocchio/algorithm/rnea.hpp>

#include <boost/python.hpp>

#include <nanobind/nanobind.h>
#include <nanobind/eigen/dense.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/variant.h>
#include <nanobind/stl/vector.h>

#include <optional>
#include <type_traits>
#include <variant>

#include <memory>

namespace nb = nanobind;
namespace bp = boost::python;

namespace finemotion_step {
namespace {

// ------------------------------------------------------------------ inputs

Model model_of(nb::handle obj) {
  bp::object o{bp::handle<>(bp::borrowed(obj.ptr()))};
  bp::extract<Model &> model(o);
  if (!model.check()) throw nb::type_error("expected a pinocchio.Model");
  return model();  // a copy: the run never shares a model with Python
}

// The typed compiled forms the Python classes' `compiled()` methods build. Their fields are
// set by name from Python; the Run checks every size and value against its models before it
// copies them, so that nothing the Python side holds can make it index out of bounds.

// What both adaptive laws (FineMotionController, SlotineLiController) adapt with.
struct Adaptation {
  Vec Kd, Gamma, theta0;
  bool consistent = false;
  double consistency_inverse_period = 0.0;
  bool robust = false;
  double dead_zone = 0.0, leakage = 0.0;
  bool e_modification = false;
};

struct FineMotionLaw {
  Adaptation adaptation;
  Vec alpha, lambda_d, damping0;
  std::vector<int> q1, q2;
  bool adapts = false, estimate = false;
  StabilizerLaw stabilizer = NoStabilizerLaw();
  std::vector<SurfaceLaw> surface;
  double delta = 0.0, max_condition = kInf;
  long frame = -1;
};

struct SlotineLiLaw {
  Adaptation adaptation;
  Vec Lambda;
};

struct ComputedTorqueLaw {
  Vec Kp, Kv, damping;
};

using ControllerLaw = std::variant<FineMotionLaw, SlotineLiLaw, ComputedTorqueLaw>;

// FrontEndLaw.compiled(): what the front end resolved to (finemotion/frontend.py).
struct FrontEndForm {
  bool observe = false, predict = false, reject = false, anti_windup = true;
  int delay_periods = 0;
  double period = 0.0, decay = 0.0, average = 0.0, friction_velocity = 0.05;
  Vec gains, limits, rate_step, coulomb, viscous;  // empty: none
};

// What the real-time step guards (finemotion.drive.Guard): the arm's own limits on what leaves,
// the gravity the arm adds itself, and the safety envelope.
struct GuardForm {
  Vec limits, rate_step, initial;  // empty limits / rate_step: none
  bool gravity = false;            // the arm compensates its gravity: send tau - g_model(q)
  double band = kInf, tracking = kInf, speed = kInf;
  int speed_ticks = 1;  // a speed beyond `speed` stops on this many ticks in a row
  std::vector<SurfaceLaw> surface;  // the envelope's surface (empty: no band check)
  double delta = 0.0;
  long frame = -1;
};

// HardwareLoop.compiled(): the effects a run's Hardware turned on (finemotion/hardware.py).
struct HardwareForm {
  Vec encoder_step, position_noise, torque_noise, rate_step, limits;  // empty: off
  std::string velocity = "exact";  // VELOCITY_ESTIMATES
  double period = 0.0, filter_gain = 0.0, observer_alpha = 0.0, observer_beta = 0.0;
  int delay_periods = 0;
  double lag = 0.0;
  Vec coulomb, viscous, stribeck;  // empty: no friction
  double stribeck_velocity = 0.01;
};

// A Push: a constant force at the tool point for start <= t < end.
struct PushForce {
  Vec3 force;
  double start, end;
  long frame;
  PushForce(const Vec &force_, double start_, double end_, long frame_)
      : force(point3(force_, "Push", "force")), start(positive(start_, "Push", "start", true)),
        end(finite(end_, "Push", "end")), frame(frame_) {
    if (!(end > start)) refuse("Push", "end must be after start, got " + shown(end));
  }
};

struct FreePlantLaw {
  Vec damping;
  std::optional<PushForce> push;
};

void check_frame(long frame, const Model &model, const char *owner) {
  if (frame < 0 || frame >= static_cast<long>(model.nframes))
    refuse(owner, "frame " + std::to_string(frame) + " is not a frame of the model (it has " +
                      std::to_string(model.nframes) + ")");
}

void check_adaptation(const Adaptation &a, const Model &model, const char *owner) {
  const long nv = model.nv, p = a.theta0.size();
  if (p != 10 * (static_cast<long>(model.njoints) - 1) + nv)
    refuse(owner, "theta0 has " + std::to_string(p) + " parameters, the model " +
                      std::to_string(10 * (model.njoints - 1) + nv) +
                      " (10 per body and a damping per joint)");
  finite_vector(a.theta0, p, owner, "theta0");
  finite_vector(a.Kd, nv, owner, "Kd");
  finite_vector(a.Gamma, p, owner, "Gamma");
  for (long i = 0; i < nv; ++i) positive(a.Kd[i], owner, "Kd");
  for (long i = 0; i < p; ++i) positive(a.Gamma[i], owner, "Gamma", true);
  positive(a.consistency_inverse_period, owner, "consistency_inverse_period", true);
  positive(a.dead_zone, owner, "dead_zone", true);
  positive(a.leakage, owner, "leakage", true);
}

void set_adaptation(Controller &c, const Adaptation &a) {
  c.Kd = a.Kd;
  c.Gamma = a.Gamma;
  c.theta0 = a.theta0;
  c.p = static_cast<int>(a.theta0.size());
  c.n10 = c.p - c.nv;
  c.adapting = (c.Gamma.array() > 0.0).cast<double>();
  c.consistent.on = a.consistent;
  c.consistent.n_bodies = c.n10 / 10;
  c.consistent.inverse_period = a.consistency_inverse_period;
  c.robust.on = a.robust;
  c.robust.dead_zone = a.dead_zone;
  c.robust.leakage = a.leakage;
  c.robust.e_modification = a.e_modification;
}

// The partition (q1, q2) of the velocity indices: m of them in q2, the rest in q1.
void check_partition(const FineMotionLaw &law, long nv, long m) {
  const char *owner = "FineMotionController";
  same_size(static_cast<long>(law.q2.size()), m, owner, "q2");
  same_size(static_cast<long>(law.q1.size()), nv - m, owner, "q1");
  std::vector<int> seen(nv, 0);
  for (const auto *part : {&law.q1, &law.q2})
    for (int i : *part) {
      if (i < 0 || i >= nv || seen[i]++)
        refuse(owner, "q1 and q2 must split the " + std::to_string(nv) +
                          " velocity indices, got index " + std::to_string(i));
    }
}

void set_fine_motion(Controller &c, const FineMotionLaw &law) {
  const char *owner = "FineMotionController";
  const long nv = c.model.nv, m = static_cast<long>(law.surface.size());
  if (m < 1 || m >= nv)
    refuse(owner, "the surface has " + std::to_string(m) + " components; the arm has " +
                      std::to_string(nv) + " joints (1 <= m < nv)");
  check_adaptation(law.adaptation, c.model, owner);
  check_partition(law, nv, m);
  finite_vector(law.alpha, nv - m, owner, "alpha");
  finite_vector(law.lambda_d, m, owner, "lambda_d");
  finite_vector(law.damping0, nv, owner, "damping0");
  positive(law.delta, owner, "delta", true);
  if (!(law.max_condition > 0.0)) refuse(owner, "max_condition must be > 0");
  check_frame(law.frame, c.model, owner);
  c.law = Law::FineMotion;
  set_adaptation(c, law.adaptation);
  c.m = static_cast<int>(m);
  c.alpha = law.alpha;
  c.lambda_d = law.lambda_d;
  c.q1 = law.q1;
  c.q2 = law.q2;
  c.i2 = c.q2[0];
  c.adapts = law.adapts;
  c.estimate = law.estimate;
  c.damping0 = law.damping0;
  c.stabilizer = Stabilizer{law.stabilizer};
  c.surface = Surface{law.surface};
  c.delta = law.delta;
  c.max_condition = law.max_condition;
  c.nz = c.p + c.stabilizer.state_size() * c.m;
}

void set_slotine_li(Controller &c, const SlotineLiLaw &law) {
  const char *owner = "SlotineLiController";
  check_adaptation(law.adaptation, c.model, owner);
  finite_vector(law.Lambda, c.model.nv, owner, "Lambda");
  c.law = Law::SlotineLi;
  set_adaptation(c, law.adaptation);
  c.Lambda = law.Lambda;
  c.nz = c.p;
}

void set_computed_torque(Controller &c, const ComputedTorqueLaw &law) {
  const char *owner = "ComputedTorqueController";
  const long nv = c.model.nv;
  finite_vector(law.Kp, nv, owner, "Kp");
  finite_vector(law.Kv, nv, owner, "Kv");
  finite_vector(law.damping, nv, owner, "damping");
  for (long i = 0; i < nv; ++i) positive(law.Kv[i], owner, "Kv");
  c.law = Law::ComputedTorque;
  c.p = c.n10 = c.m = c.nz = 0;
  c.Kp = law.Kp;
  c.Kv = law.Kv;
  c.Kp_over_Kv = c.Kp.cwiseQuotient(c.Kv);
  c.damping = law.damping;
}

// ------------------------------------------------------------------ the log

struct Log {
  long count = 0;
  Vec t, cond;
  RowMat q, v, z, theta, tau, S, e, lam, u;
  RowMat q_measured, v_measured, tau_applied;  // with hardware (RunLog.sensing), else empty

  Log(long rows, int nq, int nv, int nz, int p, int k, int m, bool sensing = false)
      : t(rows), cond(rows), q(rows, nq), v(rows, nv), z(rows, nz), theta(rows, p),
        tau(rows, nv), S(rows, nv), e(rows, k), lam(rows, m), u(rows, m),
        q_measured(sensing ? rows : 0, nq), v_measured(sensing ? rows : 0, nv),
        tau_applied(sensing ? rows : 0, nv) {}

  // The logged rows, as RunLog.stack names them (t, q, v, z, theta, tau, S, e, lam, u, cond).
  void rows(nb::dict &out) const {
    const long k = count;
    out["t"] = Vec(t.head(k));
    out["q"] = RowMat(q.topRows(k));
    out["v"] = RowMat(v.topRows(k));
    out["z"] = RowMat(z.topRows(k));
    out["theta"] = RowMat(theta.topRows(k));
    out["tau"] = RowMat(tau.topRows(k));
    out["S"] = RowMat(S.topRows(k));
    out["e"] = RowMat(e.topRows(k));
    out["lam"] = RowMat(lam.topRows(k));
    out["u"] = RowMat(u.topRows(k));
    out["cond"] = Vec(cond.head(k));
    if (q_measured.rows()) {
      out["q_measured"] = RowMat(q_measured.topRows(k));
      out["v_measured"] = RowMat(v_measured.topRows(k));
      out["tau_applied"] = RowMat(tau_applied.topRows(k));
    }
  }

  // The last row's hardware columns: what the sensing read, the torque the arm received.
  void sensed(const Devices::Row &q_read, const Devices::Row &v_read, const Vec &applied) {
    const long i = count - 1;
    q_measured.row(i) = q_read;
    v_measured.row(i) = v_read;
    tau_applied.row(i) = applied.transpose();
  }

  // A sample: the state, the controller's state and the estimate its law uses, the command.
  void write(double time, const Vec &q_, const Vec &v_, const Vec &z_, const Vec &theta_,
             const Command &c) {
    const long i = count++;
    t[i] = time;
    q.row(i) = q_.transpose();
    v.row(i) = v_.transpose();
    if (z.cols()) z.row(i) = z_.transpose();
    if (theta.cols()) theta.row(i) = theta_.transpose();
    tau.row(i) = c.tau.transpose();
    S.row(i) = c.S.transpose();
    if (e.cols()) e.row(i) = c.e.transpose();
    if (lam.cols()) lam.row(i) = c.lambda_hat.transpose();
    if (u.cols()) u.row(i) = c.u_cs.transpose();
    cond[i] = c.condition;
  }
};

// The controller of a law's compiled form: its gains, its state's size, its tool point.
void configure(Controller &c, const ControllerLaw &law, std::unique_ptr<Tool> &tool) {
  c.nq_is_nv = c.model.nq == c.model.nv;
  c.nv = c.model.nv;
  std::visit(
      [&](const auto &l) {
        using L = std::decay_t<decltype(l)>;
        if constexpr (std::is_same_v<L, FineMotionLaw>) {
          set_fine_motion(c, l);
          tool.reset(new Tool(c.model, l.frame));
          c.tool = tool.get();
        } else if constexpr (std::is_same_v<L, SlotineLiLaw>) {
          set_slotine_li(c, l);
        } else {
          set_computed_torque(c, l);
        }
      },
      law);
}

// The front end of a law's compiled form (FrontEndLaw.compiled()), on an arm with nq == nv.
void configure_front_end(FrontEnd &fe, const FrontEndForm &f, Controller &c,
                         std::unique_ptr<Tool> &tool) {
  const char *owner = "FrontEnd";
  const long nv = c.model.nv;
  if (c.model.nq != nv) refuse(owner, "the compiled front end needs an arm with nq == nv");
  fe.set_model(c.model);
  fe.nv = static_cast<int>(nv);
  fe.observe = f.observe;
  fe.predict = f.predict;
  fe.reject = f.reject;
  fe.anti_windup = f.anti_windup;
  if (f.delay_periods < 0 || f.delay_periods > 1000)
    refuse(owner, "delay_periods must be in [0, 1000], got " + std::to_string(f.delay_periods));
  fe.delay = f.delay_periods;
  fe.period = positive(f.period, owner, "period");
  fe.decay = at_most(positive(f.decay, owner, "decay", true), 1.0, owner, "decay");
  fe.average = at_most(positive(f.average, owner, "average", true), 1.0, owner, "average");
  fe.friction_velocity = positive(f.friction_velocity, owner, "friction_velocity");
  finite_vector(f.gains, 3, owner, "gains");
  fe.l_q = f.gains[0];
  fe.l_v = f.gains[1];
  fe.l_d = f.gains[2];
  fe.limited = f.limits.size() > 0;
  if (fe.limited) fe.limits = finite_vector(f.limits, nv, owner, "limits");
  fe.rated = f.rate_step.size() > 0;
  if (fe.rated) fe.rate_step = finite_vector(f.rate_step, nv, owner, "rate_step");
  fe.friction = f.coulomb.size() > 0;
  if (fe.friction) {
    fe.coulomb = finite_vector(f.coulomb, nv, owner, "coulomb");
    fe.viscous = finite_vector(f.viscous, nv, owner, "viscous");
  }
  fe.damping = fe.model.damping;
  fe.period_damping = (fe.period * fe.damping).asDiagonal();
  fe.history = (fe.delay + 1) * fe.nv;
  fe.state_size = 4 * fe.nv + 1 + 2 * fe.history;
  fe.keeps = c.law == Law::FineMotion;
  if (fe.keeps) {
    tool.reset(new Tool(fe.model, c.tool->frame));
    fe.tool = tool.get();
    fe.surface = &c.surface;
  }
}

// A run's hardware (HardwareLoop.compiled()) on the true arm `plant`, its observer on the
// controller's model.
void configure_devices(Devices &d, const HardwareForm &f, const Model &plant,
                       const Model &controller) {
  const char *owner = "Hardware";
  const long nv = plant.nv;
  if (plant.nq != nv) refuse(owner, "the compiled hardware needs an arm with nq == nv");
  d.nv = static_cast<int>(nv);
  d.period = positive(f.period, owner, "period");
  auto optional = [&](const Vec &x, const char *name, bool zero_ok) {
    if (!x.size()) return Vec();
    finite_vector(x, nv, owner, name);
    for (long i = 0; i < nv; ++i) positive(x[i], owner, name, zero_ok);
    return Vec(x);
  };
  d.encoder_step = optional(f.encoder_step, "encoder_step", false);
  d.position_sigma = optional(f.position_noise, "position_noise", true);
  d.torque_sigma = optional(f.torque_noise, "torque_noise", true);
  d.rate_step = optional(f.rate_step, "rate_step", false);
  d.limits = optional(f.limits, "limits", false);
  if (f.velocity == "exact") {
    d.velocity = Velocity::Exact;
  } else if (f.velocity == "difference") {
    d.velocity = Velocity::Difference;
  } else if (f.velocity == "filtered") {
    d.velocity = Velocity::Filtered;
    d.filter_gain = at_most(positive(f.filter_gain, owner, "filter_gain"), 1.0, owner, "filter_gain");
  } else if (f.velocity == "observer") {
    d.velocity = Velocity::Observer;
    d.alpha = at_most(positive(f.observer_alpha, owner, "observer_alpha"), 1.0, owner,
                      "observer_alpha");
    d.beta = at_most(positive(f.observer_beta, owner, "observer_beta"), 1.0, owner,
                     "observer_beta");
    if (controller.nq != plant.nq || controller.nv != nv)
      refuse(owner, "the observer's model must be the arm's size");
    d.set_model(controller);
  } else {
    refuse(owner, "velocity must be one of ('exact', 'difference', 'filtered', 'observer'), got '" +
                      f.velocity + "'");
  }
  if (f.delay_periods < 0 || f.delay_periods > 1000)
    refuse(owner, "delay_periods must be in [0, 1000], got " + std::to_string(f.delay_periods));
  d.delay = f.delay_periods;
  d.lag = positive(f.lag, owner, "lag", true);
  d.friction = f.coulomb.size() > 0;
  if (d.friction) {
    d.coulomb = optional(f.coulomb, "coulomb", true);
    d.viscous = optional(f.viscous, "viscous", true);
    d.stribeck = optional(f.stribeck, "stribeck", true);
    for (long i = 0; i < nv; ++i)
      if (!(d.stribeck[i] >= d.coulomb[i])) refuse(owner, "stribeck must be >= coulomb");
    d.stribeck_velocity = positive(f.stribeck_velocity, owner, "stribeck_velocity");
    d.dry = (d.stribeck.array() > 0.0).any();
  }
}

// ------------------------------------------------------------------ the run

class Run {
 public:
  Run(nb::handle plant_model, nb::handle controller_model, const FreePlantLaw &plant,
      const ControllerLaw &law, double max_velocity, const std::optional<FrontEndForm> &front,
      const std::optional<HardwareForm> &hardware)
      : plant_(model_of(plant_model)), controller_(model_of(controller_model)) {
    Controller &c = controller_;
    if (c.model.nq != plant_.model.nq || c.model.nv != plant_.model.nv)
      refuse("Run", "the controller's model (nq " + std::to_string(c.model.nq) + ", nv " +
                        std::to_string(c.model.nv) + ") and the plant's (nq " +
                        std::to_string(plant_.model.nq) + ", nv " +
                        std::to_string(plant_.model.nv) + ") differ");
    configure(c, law, controller_tool_);
    Plant &pl = plant_;
    pl.damping = finite_vector(plant.damping, pl.model.nv, "FreePlant", "damping");
    pl.damped = (pl.damping.array() != 0.0).any();
    pl.nq_is_nv = pl.model.nq == pl.model.nv;
    pl.push = plant.push.has_value();
    if (pl.push) {
      check_frame(plant.push->frame, pl.model, "Push");
      pl.force = plant.push->force;
      pl.start = plant.push->start;
      pl.end = plant.push->end;
      plant_tool_.reset(new Tool(pl.model, plant.push->frame));
      pl.tool = plant_tool_.get();
    }
    max_velocity_ = positive(max_velocity, "Run", "max_velocity");
    if (front.has_value()) {
      configure_front_end(front_, *front, c, front_tool_);
      has_front_ = true;
    }
    if (hardware.has_value()) {
      configure_devices(devices_, *hardware, pl.model, c.model);
      has_devices_ = true;
    }
  }

  // The controller state's size: theta_hat and the stabilizer's state (and the front end's).
  int state_size() const { return controller_.nz + (has_front_ ? front_.state_size : 0); }

  // One control step, for the tests: (tau, lambda_hat, u_cs, S, e, condition, z_dot).
  nb::tuple step(const Vec &q, const Vec &v, const Vec &z, const Vec &q_d, const Vec &v_d,
                 const Vec &a_d) {
    check_state("step", q, v, z);
    same_size(q_d.size(), plant_.model.nq, "step", "q_d");
    same_size(v_d.size(), plant_.model.nv, "step", "v_d");
    same_size(a_d.size(), plant_.model.nv, "step", "a_d");
    Command cmd;
    Vec z_dot;
    try {
      control(q, v, z, q_d, v_d, a_d, cmd, z_dot);
    } catch (const RunError &e) {
      throw nb::value_error(("the step stopped: " + e.kind).c_str());
    }
    return nb::make_tuple(cmd.tau, cmd.lambda_hat, cmd.u_cs, cmd.S, cmd.e, cmd.condition, z_dot);
  }

  // One plant step under a held torque, for the tests: (q, v).
  nb::tuple advance(double t, const Vec &q, const Vec &v, const Vec &tau, double h) {
    finite(t, "advance", "t");
    positive(h, "advance", "h");
    same_size(q.size(), plant_.model.nq, "advance", "q");
    same_size(v.size(), plant_.model.nv, "advance", "v");
    same_size(tau.size(), plant_.model.nv, "advance", "tau");
    Vec q_next, v_next;
    plant_.advance(t, q, v, tau, h, q_next, v_next);
    return nb::make_tuple(q_next, v_next);
  }

  // The run: the loops of finemotion.loop.run_sampled and simulate's continuous RK4 loop.
  // `desired` holds (q_d, v_d, a_d) per row: sampled, at times[::substeps]; continuous, at
  // times and then at times[:-1] + dt / 2.
  // With hardware, `noise` holds the noises of every control instant (Devices::start).
  nb::dict run(const Vec &times, const Vec &q0, const Vec &v0, const Vec &z0, double h,
               int substeps, bool sampled, const RowMat &q_d, const RowMat &v_d,
               const RowMat &a_d, const RowMat &noise) {
    const long n = times.size() - 1;
    if (n < 1) refuse("run", "times must hold at least two instants");
    for (long k = 0; k < n; ++k)
      if (!(times[k + 1] > times[k])) refuse("run", "times must increase");
    positive(h, "run", "h");
    if (substeps < 1) refuse("run", "substeps must be >= 1, got " + std::to_string(substeps));
    check_state("run", q0, v0, z0);
    const long rows = sampled ? n / substeps + 1 : 2 * n + 1;
    const long nq = plant_.model.nq, nv = plant_.model.nv;
    if (q_d.rows() != rows || v_d.rows() != rows || a_d.rows() != rows || q_d.cols() != nq ||
        v_d.cols() != nv || a_d.cols() != nv)
      refuse("run", "the desired motion must have " + std::to_string(rows) + " rows of (" +
                        std::to_string(nq) + ", " + std::to_string(nv) + ", " +
                        std::to_string(nv) + ") entries");
    const Controller &c = controller_;
    if ((has_front_ || has_devices_) && !sampled)
      refuse("run", "a front end or hardware needs sampled control");
    if (has_front_ && std::abs(front_.period - substeps * h) > 1e-12 * front_.period)
      refuse("run", "the front end's period " + shown(front_.period) + " s is not the loop's " +
                        shown(substeps * h) + " s");
    if (has_devices_) {
      if (std::abs(devices_.period - substeps * h) > 1e-12 * devices_.period)
        refuse("run", "the hardware's period " + shown(devices_.period) +
                          " s is not the loop's " + shown(substeps * h) + " s");
      devices_.start(rows, noise);
    }
    const bool fine = c.law == Law::FineMotion;
    Log log(n + 1, plant_.model.nq, c.nv, state_size(), c.p, fine ? c.nv - c.m : c.nv,
            fine ? c.m : 0, has_devices_);
    RunError error;
    bool failed = false;
    {
      nb::gil_scoped_release release;
      try {
        if (sampled)
          run_sampled(times, q0, v0, z0, h, substeps, q_d, v_d, a_d, log);
        else
          run_continuous(times, q0, v0, z0, h, q_d, v_d, a_d, log);
      } catch (const RunError &e) {
        error = e;
        failed = true;
      }
    }
    nb::dict out;
    log.rows(out);
    if (failed) {
      nb::dict e;
      e["kind"] = error.kind;
      e["time"] = error.time;
      e["value"] = error.value;
      e["q"] = error.q;
      e["pivots"] = error.pivots;
      e["x"] = Vec(error.x);
      e["component"] = error.component;
      e["reason"] = error.reason;
      out["error"] = e;
    } else {
      out["error"] = nb::none();
    }
    if (has_devices_) {
      out["saturation_events"] = devices_.saturation_events;
      out["rate_limit_events"] = devices_.rate_limit_events;
    }
    return out;
  }

 private:
  Plant plant_;
  Controller controller_;
  std::unique_ptr<Tool> controller_tool_, plant_tool_, front_tool_;
  FrontEnd front_;
  Devices devices_;
  bool has_front_ = false, has_devices_ = false;
  double max_velocity_ = 1e3;

  void check_state(const char *owner, const Vec &q, const Vec &v, const Vec &z) const {
    same_size(q.size(), plant_.model.nq, owner, "q");
    same_size(v.size(), plant_.model.nv, owner, "v");
    same_size(z.size(), state_size(), owner, "z");
  }

  // Controller.step: the law, through its front end if it has one.
  void control(const Vec &q, const Vec &v, const Vec &z, const Vec &q_d, const Vec &v_d,
               const Vec &a_d, Command &cmd, Vec &z_dot) {
    if (has_front_)
      front_.step(controller_, q, v, z, q_d, v_d, a_d, cmd, z_dot);
    else
      controller_.step(q, v, z, q_d, v_d, a_d, cmd, z_dot);
  }

  const Vec &theta_hat(const Vec &z) { return controller_.theta_hat(z); }

  void check(double t, const Vec &v) const {
    // np.abs(v).max(): a NaN anywhere makes the speed NaN.
    double speed = 0.0;
    for (long i = 0; i < v.size(); ++i) {
      const double s = std::abs(v[i]);
      if (std::isnan(s)) {
        speed = s;
        break;
      }
      if (s > speed) speed = s;
    }
    if (!(speed <= max_velocity_)) {
      RunError e("diverged", speed);
      e.time = t;
      throw e;
    }
  }

  // finemotion.loop.run_sampled: at each control instant the hardware's measurement (the true
  // state without hardware), the step on it, the command through the actuators; the arm
  // stepped under the torque they apply.
  void run_sampled(const Vec &times, Vec q, Vec v, Vec z, double h, int substeps,
                   const RowMat &q_d, const RowMat &v_d, const RowMat &a_d, Log &log) {
    const long n = times.size() - 1;
    Command cmd;
    Vec z_dot, q_next, v_next, q_m, v_m, target, tau;
    auto instant = [&](long row, Vec &rate) {
      const Vec q_d_row = q_d.row(row).transpose(), v_d_row = v_d.row(row).transpose(),
                a_d_row = a_d.row(row).transpose();
      if (has_devices_) {
        devices_.measure(q, v, q_m, v_m);
        control(q_m, v_m, z, q_d_row, v_d_row, a_d_row, cmd, rate);
        target = devices_.command(cmd.tau);
      } else {
        control(q, v, z, q_d_row, v_d_row, a_d_row, cmd, rate);
        target = cmd.tau;
      }
    };
    auto applied = [&](double t, double step) {
      tau = has_devices_ ? devices_.apply(t, q, v, target, step, plant_) : target;
    };
    auto logged = [&](double t, const Vec &z_row) {
      log.write(t, q, v, z_row, theta_hat(z_row), cmd);
      if (has_devices_) log.sensed(devices_.read_q(), devices_.read_v(), tau);
    };
    instant(0, z_dot);
    const double period = substeps * h;
    for (long k = 0; k < n; ++k) {
      const double t = times[k];
      const Vec z_now = z;
      if (k % substeps == 0) {
        if (k) instant(k / substeps, z_dot);
        z = z + period * z_dot;
      }
      applied(t, h);
      plant_.advance(t, q, v, tau, h, q_next, v_next);
      logged(t, z_now);
      check(times[k + 1], v_next);
      q.swap(q_next);
      v.swap(v_next);
    }
    if (n % substeps == 0) {
      Vec ignored;
      instant(n / substeps, ignored);
    }
    applied(times[n], 0.0);
    logged(times[n], z);
  }

  void run_continuous(const Vec &times, Vec q, Vec v, Vec z, double h, const RowMat &q_d,
                      const RowMat &v_d, const RowMat &a_d, Log &log) {
    const long n = times.size() - 1;
    const int nq = plant_.model.nq, nv = plant_.model.nv;
    Controller &c = controller_;
    Command cmd;
    Vec z_dot;
    auto control = [&](long row, const Vec &q_, const Vec &v_, const Vec &z_, Command &out_cmd,
                       Vec &out_rate) {
      c.step(q_, v_, z_, q_d.row(row).transpose(), v_d.row(row).transpose(),
             a_d.row(row).transpose(), out_cmd, out_rate);
    };
    // rate(t, y) = (v, a, z_dot) at a stage, as tangent pieces.
    auto rate = [&](double t, long row, const Vec &q_, const Vec &v_, const Vec &z_, Vec &dq,
                    Vec &dv, Vec &dz) {
      Command stage;
      control(row, q_, v_, z_, stage, dz);
      dv = plant_.acceleration(t, q_, v_, stage.tau);
      dq = v_;
    };
    control(0, q, v, z, cmd, z_dot);
    const double half = 0.5 * h;
    for (long k = 0; k < n; ++k) {
      const double t = times[k];
      if (k) control(k, q, v, z, cmd, z_dot);
      const Vec a1 = plant_.acceleration(t, q, v, cmd.tau);
      log.write(t, q, v, z, controller_.theta_hat(z), cmd);
      const long mid = n + 1 + k;
      Vec dq2, dv2, dz2, dq3, dv3, dz3, dq4, dv4, dz4;
      rate(t + half, mid, plant_.integrate(q, half * v), v + half * a1, z + half * z_dot, dq2,
           dv2, dz2);
      rate(t + half, mid, plant_.integrate(q, half * dq2), v + half * dv2, z + half * dz2, dq3,
           dv3, dz3);
      rate(times[k + 1], k + 1, plant_.integrate(q, h * dq3), v + h * dv3, z + h * dz3, dq4, dv4,
           dz4);
      const double sixth = h / 6.0;
      q = plant_.integrate(q, sixth * (v + 2.0 * (dq2 + dq3) + dq4));
      const Vec v_next = v + sixth * (a1 + 2.0 * (dv2 + dv3) + dv4);
      z = z + sixth * (z_dot + 2.0 * (dz2 + dz3) + dz4);
      v = v_next;
      (void)nq;
      (void)nv;
      check(times[k + 1], v);
    }
    control(n, q, v, z, cmd, z_dot);
    log.write(times[n], q, v, z, controller_.theta_hat(z), cmd);
  }
};

// ------------------------------------------------------------------ the real-time step

// Why a tick stopped (finemotion.drive.STOPS, in this order).
enum Stop : int {
  kRunning = 0,
  kReading = 1,   // a reading that is not finite
  kCommand = 2,   // the law's torque is not finite
  kBand = 3,      // the tool left the band by more than the envelope's margin
  kTracking = 4,  // the tool is farther from its point than the envelope's bound
  kSpeed = 5,     // a joint faster than the envelope's bound
  kLaw = 6,       // the law stopped (singular constraint, indefinite model, no gradient)
  kEnd = 7,       // past the last tick
};

// The control step of a real arm's loop, one tick per call, every buffer allocated here at
// construction: the law (and its front end) on what the arm reported, the envelope checked
// first, the command guarded (finite, the arm's gravity taken out, clipped to the arm's
// limits) into `command`, the state moved one period on, the tick logged.
class Realtime {
 public:
  Realtime(nb::handle controller_model, const ControllerLaw &law,
           const std::optional<FrontEndForm> &front, const GuardForm &guard, const Vec &z0,
           double period, const RowMat &q_d, const RowMat &v_d, const RowMat &a_d,
           const RowMat &x_d)
      : controller_(model_of(controller_model)), guard_model_(controller_.model),
        guard_data_(guard_model_), envelope_tool_(nullptr) {
    Controller &c = controller_;
    configure(c, law, law_tool_);
    const long nq = c.model.nq, nv = c.model.nv;
    period_ = positive(period, "Realtime", "period");
    rows_ = q_d.rows();
    if (rows_ < 1 || v_d.rows() != rows_ || a_d.rows() != rows_ || x_d.rows() != rows_ ||
        q_d.cols() != nq || v_d.cols() != nv || a_d.cols() != nv || x_d.cols() != 3)
      refuse("Realtime", "the desired motion must have one row per tick of (" +
                             std::to_string(nq) + ", " + std::to_string(nv) + ", " +
                             std::to_string(nv) + ", 3) entries");
    q_d_ = q_d;
    v_d_ = v_d;
    a_d_ = a_d;
    x_d_ = x_d;
    long nz = c.nz;
    if (front.has_value()) {
      set_front_end(*front);
      nz += front_.state_size;
    }
    same_size(z0.size(), nz, "Realtime", "z0");
    z_ = z0;
    // The guard.
    guard_ = guard;
    if (guard.speed_ticks < 1) refuse("Guard", "speed_ticks must be >= 1");
    if (guard.limits.size()) finite_vector(guard.limits, nv, "Guard", "limits");
    if (guard.rate_step.size()) finite_vector(guard.rate_step, nv, "Guard", "rate_step");
    finite_vector(guard.initial, nv, "Guard", "initial");
    last_ = guard.initial;
    if (!guard.surface.empty()) {
      check_frame(guard.frame, c.model, "Guard");
      envelope_tool_.reset(new Tool(c.model, guard.frame));
      envelope_surface_ = Surface{guard.surface};
    }
    const bool fine = c.law == Law::FineMotion;
    log_.reset(new Log(rows_, static_cast<int>(nq), static_cast<int>(nv), static_cast<int>(nz),
                       c.p, fine ? c.nv - c.m : c.nv, fine ? c.m : 0));
    sent_ = RowMat::Constant(rows_, nv, kNaN);
    band_ = Vec::Constant(rows_, kNaN);
    distance_ = Vec::Constant(rows_, kNaN);
    command_ = Vec::Zero(nv);
    z_dot_ = Vec::Zero(nz);
    q_in_ = Vec::Constant(nq, kNaN);
    v_in_ = Vec::Constant(nv, kNaN);
  }

  // One tick on what the arm reported: 0, or why it stopped (Stop); `command` holds the
  // torque to send when it returns 0, and is left as it was otherwise.
  int step(nb::DRef<const Vec> q_m, nb::DRef<const Vec> v_m) {
    const Controller &c = controller_;
    if (q_m.size() != c.model.nq || v_m.size() != c.model.nv)
      refuse("Realtime.step", "q has " + std::to_string(q_m.size()) + " entries and v " +
                                  std::to_string(v_m.size()) + ", expected " +
                                  std::to_string(c.model.nq) + " and " +
                                  std::to_string(c.model.nv));
    q_in_ = q_m;
    v_in_ = v_m;
    return tick();
  }

  // `step` on the reading written into `q_in` and `v_in` (no argument to convert: the tick
  // makes no Python object).
  int tick() {
    Controller &c = controller_;
    const long k = tick_;
    if (k >= rows_) return stop(kEnd, static_cast<double>(k));
    if (!q_in_.allFinite() || !v_in_.allFinite()) return stop(kReading, kNaN);
    q_ = q_in_;
    v_ = v_in_;
    const double speed = v_.cwiseAbs().maxCoeff();
    fast_ = speed <= guard_.speed ? 0 : fast_ + 1;
    if (fast_ >= guard_.speed_ticks) return stop(kSpeed, speed);
    if (envelope_tool_) {
      const Vec3 x = envelope_tool_->position(q_);
      const int m = envelope_surface_.dim();
      Vec theta(m);
      Mat G(m, 3), unused(m, 3);
      try {
        envelope_surface_.evaluate(x, nullptr, theta, G, unused);
      } catch (const RunError &e) {
        law_error_ = e.kind;
        return stop(kLaw, kNaN);
      }
      const double band = (theta.array() - guard_.delta).abs().maxCoeff();
      const double distance = (x - x_d_.row(k).transpose()).norm();
      band_[k] = band;
      distance_[k] = distance;
      if (!(band <= guard_.band)) return stop(kBand, band);
      if (!(distance <= guard_.tracking)) return stop(kTracking, distance);
    }
    const Vec q_d = q_d_.row(k).transpose(), v_d = v_d_.row(k).transpose(),
              a_d = a_d_.row(k).transpose();
    try {
      if (has_front_)
        front_.step(c, q_, v_, z_, q_d, v_d, a_d, cmd_, z_dot_);
      else
        c.step(q_, v_, z_, q_d, v_d, a_d, cmd_, z_dot_);
    } catch (const RunError &e) {
      law_error_ = e.kind;
      return stop(kLaw, e.value);
    }
    if (!cmd_.tau.allFinite()) return stop(kCommand, kNaN);
    Vec out = cmd_.tau;
    if (guard_.gravity)
      out -= pinocchio::computeGeneralizedGravity(guard_model_, guard_data_, In(q_));
    bool clipped = false;
    if (guard_.limits.size()) {
      const Vec limited = out.cwiseMax(-guard_.limits).cwiseMin(guard_.limits);
      clipped = clipped || limited != out;
      out = limited;
    }
    if (guard_.rate_step.size()) {
      const Vec limited =
          out.cwiseMax(last_ - guard_.rate_step).cwiseMin(last_ + guard_.rate_step);
      clipped = clipped || limited != out;
      out = limited;
    }
    if (clipped) ++clips_;
    command_ = out;
    last_ = out;
    sent_.row(k) = out.transpose();
    log_->write(k * period_, q_, v_, z_, c.theta_hat(z_), cmd_);
    z_ += period_ * z_dot_;
    tick_ = k + 1;
    return kRunning;
  }

  // The torque to send, (nv,): a view of the step's own buffer.
  nb::ndarray<nb::numpy, const double, nb::ndim<1>> command(nb::handle self) const {
    return nb::ndarray<nb::numpy, const double, nb::ndim<1>>(
        command_.data(), {static_cast<size_t>(command_.size())}, self);
  }

  // The reading's buffers `tick` steps on, (nq,) and (nv,): writable views.
  nb::ndarray<nb::numpy, double, nb::ndim<1>> input(nb::handle self, bool velocity) {
    Vec &buffer = velocity ? v_in_ : q_in_;
    return nb::ndarray<nb::numpy, double, nb::ndim<1>>(
        buffer.data(), {static_cast<size_t>(buffer.size())}, self);
  }

  // The rate limit goes on from this command (the one sent before the first tick).
  void start_from(nb::DRef<const Vec> command) {
    same_size(command.size(), controller_.model.nv, "Realtime.start_from", "command");
    if (!command.allFinite()) refuse("Realtime.start_from", "the command must be finite");
    last_ = command;
  }

  long ticks() const { return tick_; }
  long clips() const { return clips_; }
  double stop_value() const { return stop_value_; }
  std::string law_error() const { return law_error_; }
  int state_size() const { return static_cast<int>(z_.size()); }
  Vec state() const { return z_; }

  // The ticks logged: the rows RunLog.stack gives (t, q, v, z, theta, tau, S, e, lam, u, cond),
  // and what left (sent), the band and the distance the envelope measured.
  nb::dict logs() const {
    const Log &log = *log_;
    const long k = log.count;
    nb::dict out;
    log.rows(out);
    out["sent"] = RowMat(sent_.topRows(k));
    out["band"] = Vec(band_.head(k));
    out["distance"] = Vec(distance_.head(k));
    return out;
  }

 private:
  Controller controller_;
  Model guard_model_;
  Data guard_data_;
  std::unique_ptr<Tool> law_tool_, envelope_tool_, front_tool_;
  FrontEnd front_;
  bool has_front_ = false;
  Surface envelope_surface_;
  GuardForm guard_;
  RowMat q_d_, v_d_, a_d_, x_d_, sent_;
  Vec z_, z_dot_, q_, v_, q_in_, v_in_, command_, last_, band_, distance_;
  Command cmd_;
  std::unique_ptr<Log> log_;
  long rows_ = 0, tick_ = 0, clips_ = 0, fast_ = 0;
  double period_ = 0.0, stop_value_ = kNaN;
  std::string law_error_;

  int stop(int why, double value) {
    stop_value_ = value;
    return why;
  }

  void set_front_end(const FrontEndForm &f) {
    configure_front_end(front_, f, controller_, front_tool_);
    if (std::abs(front_.period - period_) > 1e-12 * period_)
      refuse("FrontEnd", "the front end's period " + shown(front_.period) +
                             " s is not the loop's " + shown(period_) + " s");
    has_front_ = true;
  }
};

// The tool point and the surface along a logged run: x, xdot, x_desired, theta and G.
nb::dict measure(nb::handle robot_model, long frame, const std::vector<SurfaceLaw> &parts,
                 const RowMat &q, const RowMat &v, const RowMat &q_desired) {
  const Model model = model_of(robot_model);
  check_frame(frame, model, "measure");
  const long n = q.rows();
  if (q.cols() != model.nq || v.cols() != model.nv || q_desired.cols() != model.nq ||
      v.rows() != n || q_desired.rows() != n)
    refuse("measure", "q, v and q_desired must be (T, nq), (T, nv), (T, nq) with one T");
  Tool tool(model, frame);
  const bool with_surface = !parts.empty();
  const Surface surface{parts};
  const int m = surface.dim();
  RowMat x(n, 3), xdot(n, 3), x_desired(n, 3), theta(n, m), G(n, 3 * m);
  bool singular = false;
  {
    nb::gil_scoped_release release;
    Vec3 xi, xdi;
    Vec th(m);
    Mat g(m, 3), unused(m, 3);
    for (long i = 0; i < n; ++i) {
      x_desired.row(i) = tool.position(q_desired.row(i).transpose()).transpose();
      tool.velocity(q.row(i).transpose(), v.row(i).transpose(), xi, xdi);
      x.row(i) = xi.transpose();
      xdot.row(i) = xdi.transpose();
      if (with_surface && !singular) {
        try {
          surface.evaluate(xi, nullptr, th, g, unused);
        } catch (const RunError &) {
          singular = true;  // the Python surface says where and why
          continue;
        }
        theta.row(i) = th.transpose();
        for (int j = 0; j < m; ++j) G.block(i, 3 * j, 1, 3) = g.row(j);
      }
    }
  }
  nb::dict out;
  out["x"] = x;
  out["xdot"] = xdot;
  out["x_desired"] = x_desired;
  out["theta"] = theta;
  out["G"] = G;
  out["surface_failed"] = singular;
  return out;
}

// Binds each struct of a family (a std::variant of them) under its Python name, with the
// constructor its `Args` give: adding a struct to the variant binds it.
template <class T, class... A>
void bind_one(nb::module_ &m, std::tuple<A...> *) {
  nb::class_<T>(m, T::name).def(nb::init<A...>());
}

template <class... T>
void bind_all(nb::module_ &m, std::variant<T...> *) {
  (bind_one<T>(m, static_cast<typename T::Args *>(nullptr)), ...);
}

}  // namespace
}  // namespace finemotion_step

NB_MODULE(_step, m) {
  using namespace finemotion_step;
  // Runs held by Python objects alive at interpreter exit are not leaks worth a report.
  nb::set_leak_warnings(false);
  m.doc() = "The simulation loop of finemotion.simulate, compiled (see finemotion._compiled).";
  m.attr("PINOCCHIO_VERSION") = PINOCCHIO_VERSION;
  m.attr("EIGEN_VERSION") = std::to_string(EIGEN_WORLD_VERSION) + "." +
                            std::to_string(EIGEN_MAJOR_VERSION) + "." +
                            std::to_string(EIGEN_MINOR_VERSION);
  bind_all(m, static_cast<StabilizerLaw *>(nullptr));
  bind_all(m, static_cast<SurfaceLaw *>(nullptr));
  nb::class_<Adaptation>(m, "Adaptation")
      .def(nb::init<>())
      .def_rw("Kd", &Adaptation::Kd)
      .def_rw("Gamma", &Adaptation::Gamma)
      .def_rw("theta0", &Adaptation::theta0)
      .def_rw("consistent", &Adaptation::consistent)
      .def_rw("consistency_inverse_period", &Adaptation::consistency_inverse_period)
      .def_rw("robust", &Adaptation::robust)
      .def_rw("dead_zone", &Adaptation::dead_zone)
      .def_rw("leakage", &Adaptation::leakage)
      .def_rw("e_modification", &Adaptation::e_modification);
  nb::class_<FineMotionLaw>(m, "FineMotionController")
      .def(nb::init<>())
      .def_rw("adaptation", &FineMotionLaw::adaptation)
      .def_rw("alpha", &FineMotionLaw::alpha)
      .def_rw("lambda_d", &FineMotionLaw::lambda_d)
      .def_rw("damping0", &FineMotionLaw::damping0)
      .def_rw("q1", &FineMotionLaw::q1)
      .def_rw("q2", &FineMotionLaw::q2)
      .def_rw("adapts", &FineMotionLaw::adapts)
      .def_rw("estimate", &FineMotionLaw::estimate)
      .def_rw("stabilizer", &FineMotionLaw::stabilizer)
      .def_rw("surface", &FineMotionLaw::surface)
      .def_rw("delta", &FineMotionLaw::delta)
      .def_rw("max_condition", &FineMotionLaw::max_condition)
      .def_rw("frame", &FineMotionLaw::frame);
  nb::class_<SlotineLiLaw>(m, "SlotineLiController")
      .def(nb::init<>())
      .def_rw("adaptation", &SlotineLiLaw::adaptation)
      .def_rw("Lambda", &SlotineLiLaw::Lambda);
  nb::class_<ComputedTorqueLaw>(m, "ComputedTorqueController")
      .def(nb::init<>())
      .def_rw("Kp", &ComputedTorqueLaw::Kp)
      .def_rw("Kv", &ComputedTorqueLaw::Kv)
      .def_rw("damping", &ComputedTorqueLaw::damping);
  nb::class_<PushForce>(m, "Push").def(nb::init<const Vec &, double, double, long>());
  nb::class_<FreePlantLaw>(m, "FreePlant")
      .def(nb::init<>())
      .def_rw("damping", &FreePlantLaw::damping)
      .def_rw("push", &FreePlantLaw::push);
  nb::class_<Run>(m, "Run")
      .def(nb::init<nb::handle, nb::handle, const FreePlantLaw &, const ControllerLaw &, double,
                    const std::optional<FrontEndForm> &, const std::optional<HardwareForm> &>(),
           nb::arg("plant_model"), nb::arg("controller_model"), nb::arg("plant"), nb::arg("law"),
           nb::arg("max_velocity"), nb::arg("front") = nb::none(),
           nb::arg("hardware") = nb::none())
      .def_prop_ro("state_size", &Run::state_size)
      .def("step", &Run::step)
      .def("advance", &Run::advance)
      .def("run", &Run::run, nb::arg("times"), nb::arg("q0"), nb::arg("v0"), nb::arg("z0"),
           nb::arg("h"), nb::arg("substeps"), nb::arg("sampled"), nb::arg("q_d"), nb::arg("v_d"),
           nb::arg("a_d"), nb::arg("noise") = RowMat());
  nb::class_<FrontEndForm>(m, "FrontEnd")
      .def(nb::init<>())
      .def_rw("observe", &FrontEndForm::observe)
      .def_rw("predict", &FrontEndForm::predict)
      .def_rw("reject", &FrontEndForm::reject)
      .def_rw("anti_windup", &FrontEndForm::anti_windup)
      .def_rw("delay_periods", &FrontEndForm::delay_periods)
      .def_rw("period", &FrontEndForm::period)
      .def_rw("decay", &FrontEndForm::decay)
      .def_rw("average", &FrontEndForm::average)
      .def_rw("friction_velocity", &FrontEndForm::friction_velocity)
      .def_rw("gains", &FrontEndForm::gains)
      .def_rw("limits", &FrontEndForm::limits)
      .def_rw("rate_step", &FrontEndForm::rate_step)
      .def_rw("coulomb", &FrontEndForm::coulomb)
      .def_rw("viscous", &FrontEndForm::viscous);
  nb::class_<HardwareForm>(m, "Hardware")
      .def(nb::init<>())
      .def_rw("encoder_step", &HardwareForm::encoder_step)
      .def_rw("position_noise", &HardwareForm::position_noise)
      .def_rw("torque_noise", &HardwareForm::torque_noise)
      .def_rw("rate_step", &HardwareForm::rate_step)
      .def_rw("limits", &HardwareForm::limits)
      .def_rw("velocity", &HardwareForm::velocity)
      .def_rw("period", &HardwareForm::period)
      .def_rw("filter_gain", &HardwareForm::filter_gain)
      .def_rw("observer_alpha", &HardwareForm::observer_alpha)
      .def_rw("observer_beta", &HardwareForm::observer_beta)
      .def_rw("delay_periods", &HardwareForm::delay_periods)
      .def_rw("lag", &HardwareForm::lag)
      .def_rw("coulomb", &HardwareForm::coulomb)
      .def_rw("viscous", &HardwareForm::viscous)
      .def_rw("stribeck", &HardwareForm::stribeck)
      .def_rw("stribeck_velocity", &HardwareForm::stribeck_velocity);
  nb::class_<GuardForm>(m, "Guard")
      .def(nb::init<>())
      .def_rw("limits", &GuardForm::limits)
      .def_rw("rate_step", &GuardForm::rate_step)
      .def_rw("initial", &GuardForm::initial)
      .def_rw("gravity", &GuardForm::gravity)
      .def_rw("band", &GuardForm::band)
      .def_rw("tracking", &GuardForm::tracking)
      .def_rw("speed", &GuardForm::speed)
      .def_rw("speed_ticks", &GuardForm::speed_ticks)
      .def_rw("surface", &GuardForm::surface)
      .def_rw("delta", &GuardForm::delta)
      .def_rw("frame", &GuardForm::frame);
  nb::class_<Realtime>(m, "Realtime")
      .def(nb::init<nb::handle, const ControllerLaw &, const std::optional<FrontEndForm> &,
                    const GuardForm &, const Vec &, double, const RowMat &, const RowMat &,
                    const RowMat &, const RowMat &>())
      .def("step", &Realtime::step)
      .def("tick", &Realtime::tick)
      .def_prop_ro("q_in", [](nb::handle self) {
        return nb::cast<Realtime &>(self).input(self, false);
      })
      .def_prop_ro("v_in", [](nb::handle self) {
        return nb::cast<Realtime &>(self).input(self, true);
      })
      .def("start_from", &Realtime::start_from)
      .def_prop_ro("command", [](nb::handle self) {
        return nb::cast<const Realtime &>(self).command(self);
      })
      .def_prop_ro("ticks", &Realtime::ticks)
      .def_prop_ro("clips", &Realtime::clips)
      .def_prop_ro("stop_value", &Realtime::stop_value)
      .def_prop_ro("law_error", &Realtime::law_error)
      .def_prop_ro("state_size", &Realtime::state_size)
      .def_prop_ro("state", &Realtime::state)
      .def("logs", &Realtime::logs);
  m.def("measure", &measure);
}
