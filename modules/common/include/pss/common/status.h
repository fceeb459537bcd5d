#pragma once
/** \file status.h
 *  \brief Per-point outcome of a numerical query (evaluation, projection, intersection). */
#include <cstdint>

namespace pss {

/** \brief Outcome of one query point. Anything but Ok means the result is NaN in clouds. */
enum class PointStatus : std::uint8_t {
  Ok = 0,         ///< converged; result valid
  OutOfDomain,    ///< x (or an iterate) outside the union of supports, or too few samples
  OffCenter,      ///< not on the bounded surface: fails the off-center limit ||c'(x)|| < 1 - eps (seed eq. 8.10), or the weight limit of covariance frames (SurfaceOptions::min_valid_weight)
  NoConvergence,  ///< iteration limit reached without meeting the tolerance
  Degenerate,     ///< eigen-gap too small or vanishing gradient: frame undefined
  InvalidInput    ///< the query point itself is NaN or Inf
};

/** \brief A short lower-case name for messages and logs. */
inline const char* toString(PointStatus s) {
  switch (s) {
    case PointStatus::Ok: return "ok";
    case PointStatus::OutOfDomain: return "out of domain";
    case PointStatus::OffCenter: return "off center";
    case PointStatus::NoConvergence: return "no convergence";
    case PointStatus::Degenerate: return "degenerate";
    case PointStatus::InvalidInput: return "invalid input";
  }
  return "unknown";
}

}  // namespace pss
