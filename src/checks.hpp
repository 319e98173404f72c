// The checks the extension makes on everything it receives (see step.cpp): a value or a size
// that Python could get wrong is refused here with std::invalid_argument (a ValueError in
// Python) before it can reach an Eigen index or a division.

#pragma once

#include <Eigen/Core>

#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <vector>

namespace finemotion_step {

using Vec = Eigen::VectorXd;
using Mat = Eigen::MatrixXd;
using Vec3 = Eigen::Vector3d;

inline std::string shown(double x) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.17g", x);
  return buffer;
}

[[noreturn]] inline void refuse(const std::string &owner, const std::string &what) {
  throw std::invalid_argument(owner + ": " + what);
}

inline double finite(double x, const char *owner, const char *name) {
  if (!std::isfinite(x)) refuse(owner, std::string(name) + " must be finite, got " + shown(x));
  return x;
}

// x > 0 (or >= 0 with allow_zero), finite.
inline double positive(double x, const char *owner, const char *name, bool allow_zero = false) {
  finite(x, owner, name);
  if (allow_zero ? !(x >= 0.0) : !(x > 0.0))
    refuse(owner, std::string(name) + (allow_zero ? " must be >= 0" : " must be > 0") +
                      ", got " + shown(x));
  return x;
}

inline double at_most(double x, double bound, const char *owner, const char *name) {
  if (!(x <= bound))
    refuse(owner, std::string(name) + " must be <= " + shown(bound) + ", got " + shown(x));
  return x;
}

inline const Vec &finite_vector(const Vec &v, long size, const char *owner, const char *name) {
  if (v.size() != size)
    refuse(owner, std::string(name) + " must have " + std::to_string(size) + " entries, got " +
                      std::to_string(v.size()));
  for (long i = 0; i < v.size(); ++i)
    if (!std::isfinite(v[i]))
      refuse(owner, std::string(name) + "[" + std::to_string(i) + "] must be finite, got " +
                        shown(v[i]));
  return v;
}

inline Vec3 point3(const Vec &v, const char *owner, const char *name) {
  return Vec3(finite_vector(v, 3, owner, name));
}

inline Vec3 unit3(const Vec &v, const char *owner, const char *name) {
  const Vec3 u = point3(v, owner, name);
  if (!(std::abs(u.norm() - 1.0) <= 1e-9))
    refuse(owner, std::string(name) + " must be a unit vector, its norm is " + shown(u.norm()));
  return u;
}

inline void same_size(long got, long expected, const char *owner, const char *name) {
  if (got != expected)
    refuse(owner, std::string(name) + " has " + std::to_string(got) + " entries, expected " +
                      std::to_string(expected));
}

}  // namespace finemotion_step
