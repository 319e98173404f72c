// The surfaces of finemotion/surfaces/, compiled: one struct per class of one component (an
// intersection is the list of its members' parts), each the compiled form the class's
// `compiled()` returns, constructed and checked from the class's own parameters. A struct
// gives its Python name, its constructor's arguments (`Args`, which step.cpp binds) and
// `evaluate` of its component, operation by operation as the Python class's `evaluate_rate`.
// Adding a surface: its struct here, its name in `SurfaceLaw`.

#pragma once

#include "checks.hpp"

#include <cmath>
#include <tuple>
#include <variant>
#include <vector>

namespace finemotion_step {

// What stopped a run, for finemotion/_compiled.py to raise the matching Python error.
struct RunError {
  std::string kind;  // "diverged", "singular", "indefinite", "surface"
  double value = std::nan("");  // speed, condition number or smallest pivot
  Vec q;
  double time = std::nan("");
  Vec pivots;
  Vec3 x = Vec3::Zero();
  int component = -1;
  std::string reason;

  RunError() = default;
  RunError(std::string kind_, double value_, Vec q_ = Vec())
      : kind(std::move(kind_)), value(value_), q(std::move(q_)) {}
};

[[noreturn]] inline void surface_singular(const Vec3 &x, int component, const char *reason) {
  RunError e("surface", std::nan(""));
  e.x = x;
  e.component = component;
  e.reason = reason;
  throw e;
}

// Each part: theta, its gradient (3) and, when xdot is given, Hess @ xdot (3).
struct PlaneLaw {
  static constexpr const char *name = "PlaneSurface";
  using Args = std::tuple<Vec, Vec>;
  Vec3 point, normal;
  PlaneLaw(const Vec &point_, const Vec &normal_)
      : point(point3(point_, name, "point")), normal(unit3(normal_, name, "normal")) {}
  void evaluate(const Vec3 &x, const Vec3 *xdot, int, double &theta, Vec3 &g, Vec3 &hx) const {
    theta = normal.dot(x - point);
    g = normal;
    if (xdot) hx.setZero();
  }
};

struct SphereLaw {
  static constexpr const char *name = "SphereSurface";
  using Args = std::tuple<Vec, double>;
  Vec3 center;
  double radius;
  SphereLaw(const Vec &center_, double radius_)
      : center(point3(center_, name, "center")), radius(positive(radius_, name, "radius")) {}
  void evaluate(const Vec3 &x, const Vec3 *xdot, int i, double &theta,
                Vec3 &g, Vec3 &hx) const {
    const Vec3 d = x - center;
    const double rho = std::sqrt(d.dot(d));
    if (rho < 1e-12) surface_singular(x, i, "the point is at the sphere's centre");
    const Vec3 u = d / rho;
    theta = rho - radius;
    g = u;
    if (xdot) hx = (Vec3(*xdot) - u * u.dot(*xdot)) / rho;
  }
};

struct CylinderLaw {
  static constexpr const char *name = "CylinderSurface";
  using Args = std::tuple<Vec, Vec, double>;
  Vec3 point;
  double radius;
  Eigen::Matrix3d projector;  // I - a a^T
  CylinderLaw(const Vec &point_, const Vec &axis, double radius_)
      : point(point3(point_, name, "point")), radius(positive(radius_, name, "radius")) {
    const Vec3 a = unit3(axis, name, "axis");
    projector = Eigen::Matrix3d::Identity() - a * a.transpose();
  }
  void evaluate(const Vec3 &x, const Vec3 *xdot, int i, double &theta,
                Vec3 &g, Vec3 &hx) const {
    const Vec3 d = projector * (x - point);
    const double rho = std::sqrt(d.dot(d));
    if (rho < 1e-12) surface_singular(x, i, "the point is on the cylinder's axis");
    const Vec3 u = d / rho;
    theta = rho - radius;
    g = u;
    if (xdot) hx = (Vec3(projector * (*xdot)) - u * u.dot(*xdot)) / rho;
  }
};

struct WaveLaw {
  static constexpr const char *name = "WaveSurface";
  using Args = std::tuple<double, double, double, double>;
  double amplitude, kx, ky, height;
  WaveLaw(double amplitude_, double wavelength_x, double wavelength_y, double height_)
      : amplitude(finite(amplitude_, name, "amplitude")),
        kx(2.0 * M_PI / positive(wavelength_x, name, "wavelength_x")),
        ky(2.0 * M_PI / positive(wavelength_y, name, "wavelength_y")),
        height(finite(height_, name, "height")) {}
  void evaluate(const Vec3 &x, const Vec3 *xdot, int, double &theta,
                Vec3 &g, Vec3 &hx) const {
    const double A = amplitude;
    const double sx = std::sin(kx * x[0]), cx = std::cos(kx * x[0]);
    const double sy = std::sin(ky * x[1]), cy = std::cos(ky * x[1]);
    theta = x[2] - height - A * sx * cy;
    g[0] = -A * kx * cx * cy;
    g[1] = A * ky * sx * sy;
    g[2] = 1.0;
    if (xdot) {
      Eigen::Matrix3d H;
      H << A * kx * kx * sx * cy, A * kx * ky * cx * sy, 0.0,  //
          A * kx * ky * cx * sy, A * ky * ky * sx * cy, 0.0,   //
          0.0, 0.0, 0.0;
      hx = H * (*xdot);
    }
  }
};

using SurfaceLaw = std::variant<PlaneLaw, SphereLaw, CylinderLaw, WaveLaw>;

struct Surface {
  std::vector<SurfaceLaw> parts;
  int dim() const { return static_cast<int>(parts.size()); }

  // theta (m), G (m, 3) and, when xdot is given, Hess @ xdot (m, 3).
  void evaluate(const Vec3 &x, const Vec3 *xdot, Vec &theta, Mat &G, Mat &HX) const {
    Vec3 g, hx;
    for (int i = 0; i < dim(); ++i) {
      std::visit([&](const auto &s) { s.evaluate(x, xdot, i, theta[i], g, hx); }, parts[i]);
      G.row(i) = g.transpose();
      if (xdot) HX.row(i) = hx.transpose();
    }
  }
};

}  // namespace finemotion_step
