// finemotion._step: the simulation loop of finemotion.simulate, compiled.
//
// The Python implementation (finemotion/simulation.py, finemotion/controllers/*.py,
// finemotion/stabilizers/*.py, finemotion/surfaces/*.py) is the reference: this file
// follows it operation by operation (the laws in controller.cpp, the tool point and the plant
// in kinematics.cpp, the loop here), and tests/test_compiled.py holds the two equal.
// It covers RK4 runs, sampled or continuous, of the fine-motion, Slotine-Li and
// computed-torque controllers against a FreePlant (with or without a Push), on plane,
// sphere, cylinder and wave surfaces and their intersections. finemotion/_compiled.py
// decides when it applies and turns its results and errors into the Python ones.
//
// Rigid-body dynamics are Pinocchio's, from the same library the `pin` wheel loads: the
// models are the Python objects' own, read through Boost.Python.

#include "step.hpp"

#include <boost/python.hpp>

#include <nanobind/nanobind.h>
#include <nanobind/eigen/dense.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>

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

template <typename T>
T item(const nb::dict &d, const char *key) {
  if (!d.contains(key)) throw nb::key_error(key);
  return nb::cast<T>(d[key]);
}

Surface surface_of(const nb::list &spec) {
  Surface out;
  for (nb::handle h : spec) {
    nb::dict d = nb::cast<nb::dict>(h);
    SurfacePart s;
    const std::string kind = item<std::string>(d, "kind");
    if (kind == "plane") {
      s.kind = 0;
      s.point = item<Vec>(d, "point");
      s.normal = item<Vec>(d, "normal");
    } else if (kind == "sphere") {
      s.kind = 1;
      s.point = item<Vec>(d, "center");
      s.radius = item<double>(d, "radius");
    } else if (kind == "cylinder") {
      s.kind = 2;
      s.point = item<Vec>(d, "point");
      s.radius = item<double>(d, "radius");
      s.projector = item<Mat>(d, "projector");
    } else if (kind == "wave") {
      s.kind = 3;
      s.amplitude = item<double>(d, "amplitude");
      s.kx = item<double>(d, "kx");
      s.ky = item<double>(d, "ky");
      s.height = item<double>(d, "height");
    } else {
      throw nb::value_error(("unknown surface kind " + kind).c_str());
    }
    out.parts.push_back(s);
  }
  return out;
}

Stabilizer stabilizer_of(const nb::dict &d) {
  Stabilizer s;
  const std::string kind = item<std::string>(d, "name");
  if (kind == "none") {
    s.kind = 0;
  } else if (kind == "baumgarte") {
    s.kind = 1;
    const double a = item<double>(d, "a"), b = item<double>(d, "b");
    s.kd = a + b;
    s.kp = a * b;
  } else if (kind == "pid") {
    s.kind = 2;
    s.kp = item<double>(d, "kp");
    s.ki = item<double>(d, "ki");
    s.kd = item<double>(d, "kd");
    s.state_size = 1;
  } else if (kind == "sliding_mode") {
    s.kind = 3;
    s.a = item<double>(d, "a");
    s.b = item<double>(d, "b");
    s.nu = item<double>(d, "nu");
    s.inverse_layer = 1.0 / item<double>(d, "boundary_layer");
  } else if (kind == "sampled_sliding_mode") {
    s.kind = 4;
    s.a = item<double>(d, "a");
    s.b = item<double>(d, "b");
    s.nu = item<double>(d, "nu");
    s.period = item<double>(d, "period");
    s.inverse_period = 1.0 / s.period;
    s.inverse_layer = 1.0 / item<double>(d, "boundary_layer");
    s.compensation = item<double>(d, "compensation");
    s.delay = item<int>(d, "delay_periods");
    s.state_size = 2 + s.delay;
  } else {
    throw nb::value_error(("unknown stabilizer " + kind).c_str());
  }
  return s;
}

// ------------------------------------------------------------------ the log

struct Log {
  long count = 0;
  Vec t, cond;
  RowMat q, v, z, theta, tau, S, e, lam, u;

  Log(long rows, int nq, int nv, int nz, int p, int k, int m)
      : t(rows), cond(rows), q(rows, nq), v(rows, nv), z(rows, nz), theta(rows, p),
        tau(rows, nv), S(rows, nv), e(rows, k), lam(rows, m), u(rows, m) {}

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

// ------------------------------------------------------------------ the run

class Run {
 public:
  Run(nb::handle plant_model, nb::handle controller_model, const nb::dict &spec)
      : plant_(model_of(plant_model)), controller_(model_of(controller_model)) {
    Controller &c = controller_;
    const std::string kind = item<std::string>(spec, "controller");
    c.kind = kind == "fine_motion" ? 0 : (kind == "slotine_li" ? 1 : 2);
    c.nq_is_nv = c.model.nq == c.model.nv;
    c.nv = c.model.nv;
    c.p = item<int>(spec, "p");
    c.n10 = c.p - c.nv;
    c.m = item<int>(spec, "m");
    c.nz = item<int>(spec, "nz");
    auto vec = [&](const char *key) { return item<Vec>(spec, key); };
    if (c.kind == 2) {
      c.Kp = vec("Kp");
      c.Kv = vec("Kv");
      c.Kp_over_Kv = c.Kp.cwiseQuotient(c.Kv);
      c.damping = vec("damping");
    } else {
      c.Kd = vec("Kd");
      c.Gamma = vec("Gamma");
      c.theta0 = vec("theta0");
      c.adapting = (c.Gamma.array() > 0.0).cast<double>();
      c.consistent.on = item<bool>(spec, "consistent");
      c.consistent.n_bodies = c.n10 / 10;
      c.consistent.inverse_period = item<double>(spec, "consistency_inverse_period");
      c.robust.on = item<bool>(spec, "robust");
      c.robust.dead_zone = item<double>(spec, "dead_zone");
      c.robust.leakage = item<double>(spec, "leakage");
      c.robust.e_modification = item<std::string>(spec, "leakage_kind") == "e";
    }
    if (c.kind == 1) c.Lambda = vec("Lambda");
    if (c.kind == 0) {
      c.alpha = vec("alpha");
      c.lambda_d = vec("lambda_d");
      c.q1 = item<std::vector<int>>(spec, "q1");
      c.q2 = item<std::vector<int>>(spec, "q2");
      c.i2 = c.q2[0];
      c.adapts = item<bool>(spec, "adapts");
      c.estimate = item<bool>(spec, "estimate");
      c.damping0 = vec("damping0");
      c.stabilizer = stabilizer_of(item<nb::dict>(spec, "stabilizer"));
      c.surface = surface_of(item<nb::list>(spec, "surface"));
      c.delta = item<double>(spec, "delta");
      c.max_condition = item<double>(spec, "max_condition");
      controller_tool_.reset(new Tool(c.model, item<long>(spec, "controller_frame")));
      c.tool = controller_tool_.get();
    }
    Plant &pl = plant_;
    pl.damping = vec("plant_damping");
    pl.damped = (pl.damping.array() != 0.0).any();
    pl.nq_is_nv = pl.model.nq == pl.model.nv;
    pl.push = item<bool>(spec, "push");
    if (pl.push) {
      pl.force = item<Vec>(spec, "push_force");
      pl.start = item<double>(spec, "push_start");
      pl.end = item<double>(spec, "push_end");
      plant_tool_.reset(new Tool(pl.model, item<long>(spec, "plant_frame")));
      pl.tool = plant_tool_.get();
    }
    max_velocity_ = item<double>(spec, "max_velocity");
  }

  // One control step, for the tests: (tau, lambda_hat, u_cs, S, e, condition, z_dot).
  nb::tuple step(const Vec &q, const Vec &v, const Vec &z, const Vec &q_d, const Vec &v_d,
                 const Vec &a_d) {
    Command cmd;
    Vec z_dot;
    try {
      controller_.step(q, v, z, q_d, v_d, a_d, cmd, z_dot);
    } catch (const RunError &e) {
      throw nb::value_error(("the step stopped: " + e.kind).c_str());
    }
    return nb::make_tuple(cmd.tau, cmd.lambda_hat, cmd.u_cs, cmd.S, cmd.e, cmd.condition, z_dot);
  }

  // One plant step under a held torque, for the tests: (q, v).
  nb::tuple advance(double t, const Vec &q, const Vec &v, const Vec &tau, double h) {
    Vec q_next, v_next;
    plant_.advance(t, q, v, tau, h, q_next, v_next);
    return nb::make_tuple(q_next, v_next);
  }

  // The run: the loops of simulation._Loop.run_sampled and run_continuous.
  // `desired` holds (q_d, v_d, a_d) per row: sampled, at times[::substeps]; continuous, at
  // times and then at times[:-1] + dt / 2.
  nb::dict run(const Vec &times, const Vec &q0, const Vec &v0, const Vec &z0, double h,
               int substeps, bool sampled, const RowMat &q_d, const RowMat &v_d,
               const RowMat &a_d) {
    const long n = times.size() - 1;
    const Controller &c = controller_;
    Log log(n + 1, plant_.model.nq, c.nv, c.nz, c.p, c.kind == 0 ? c.nv - c.m : c.nv,
            c.kind == 0 ? c.m : 0);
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
    const long k = log.count;
    out["t"] = Vec(log.t.head(k));
    out["q"] = RowMat(log.q.topRows(k));
    out["v"] = RowMat(log.v.topRows(k));
    out["z"] = RowMat(log.z.topRows(k));
    out["theta"] = RowMat(log.theta.topRows(k));
    out["tau"] = RowMat(log.tau.topRows(k));
    out["S"] = RowMat(log.S.topRows(k));
    out["e"] = RowMat(log.e.topRows(k));
    out["lam"] = RowMat(log.lam.topRows(k));
    out["u"] = RowMat(log.u.topRows(k));
    out["cond"] = Vec(log.cond.head(k));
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
    return out;
  }

 private:
  Plant plant_;
  Controller controller_;
  std::unique_ptr<Tool> controller_tool_, plant_tool_;
  double max_velocity_ = 1e3;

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

  void run_sampled(const Vec &times, Vec q, Vec v, Vec z, double h, int substeps,
                   const RowMat &q_d, const RowMat &v_d, const RowMat &a_d, Log &log) {
    const long n = times.size() - 1;
    Controller &c = controller_;
    Command cmd;
    Vec z_dot, q_next, v_next;
    auto desired = [&](long row, Command &out_cmd, Vec &out_rate, const Vec &q_, const Vec &v_,
                       const Vec &z_) {
      c.step(q_, v_, z_, q_d.row(row).transpose(), v_d.row(row).transpose(),
             a_d.row(row).transpose(), out_cmd, out_rate);
    };
    desired(0, cmd, z_dot, q, v, z);
    const double period = substeps * h;
    for (long k = 0; k < n; ++k) {
      const double t = times[k];
      const Vec z_now = z;
      if (k % substeps == 0) {
        if (k) desired(k / substeps, cmd, z_dot, q, v, z);
        z = z + period * z_dot;
      }
      plant_.advance(t, q, v, cmd.tau, h, q_next, v_next);
      log.write(t, q, v, z_now, controller_.theta_hat(z_now), cmd);
      check(times[k + 1], v_next);
      q.swap(q_next);
      v.swap(v_next);
    }
    if (n % substeps == 0) {
      Vec ignored;
      desired(n / substeps, cmd, ignored, q, v, z);
    }
    log.write(times[n], q, v, z, controller_.theta_hat(z), cmd);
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

// The tool point and the surface along a logged run: x, xdot, x_desired, theta and G.
nb::dict measure(nb::handle robot_model, long frame, const nb::list &surface_spec,
                 const RowMat &q, const RowMat &v, const RowMat &q_desired) {
  Tool tool(model_of(robot_model), frame);
  const bool with_surface = nb::len(surface_spec) > 0;
  const Surface surface = with_surface ? surface_of(surface_spec) : Surface();
  const long n = q.rows();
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
  nb::class_<Run>(m, "Run")
      .def(nb::init<nb::handle, nb::handle, const nb::dict &>())
      .def("step", &Run::step)
      .def("advance", &Run::advance)
      .def("run", &Run::run);
  m.def("measure", &measure);
}
