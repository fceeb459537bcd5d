#include <pss/common/detail/util.h>
#include "pss/common/weight_kernels.h"

#include "pss/common/exceptions.h"

#include <algorithm>
#include <cctype>

namespace pss {

double WeightKernel::value(double r) const {
  if (!(r < 1.0)) return 0.0;
  return visitKernel(kind_, [r](auto k) { return k.value(r * r); });
}

double WeightKernel::derivative(double r) const {
  if (!(r < 1.0)) return 0.0;
  return visitKernel(kind_, [r](auto k) { return k.derivative(r); });
}

double WeightKernel::secondDerivative(double r) const {
  if (!(r < 1.0)) return 0.0;
  return visitKernel(kind_, [r](auto k) { return k.secondDerivative(r); });
}

double WeightKernel::boundaryOffCenter() const {
  // tau_0 = E_w|y| over the half-plane y > 0 of a dense uniform sampling, for a point on
  // the boundary line: int int theta(r) y / int int theta(r) over the unit half-disc.
  // Evaluated once by midpoint quadrature in polar coordinates (1e-4 accurate).
  const int n = 400;
  double num = 0.0, den = 0.0;
  for (int i = 0; i < n; ++i) {
    const double r = (i + 0.5) / n;
    const double w = value(r) * r;  // area element r dr dphi
    den += w * M_PI;                // int_0^pi dphi
    num += w * r * 2.0;             // int_0^pi r sin(phi) dphi
  }
  return num / den;
}

Kernel kernelFromString(const std::string& name) {
  std::string s = name;
  s = detail::toLower(s);
  if (s == "poly4") return Kernel::Poly4;
  if (s == "wendland") return Kernel::Wendland;
  if (s == "gaussian") return Kernel::Gaussian;
  throw InvalidInputError("kernelFromString: unknown kernel '" + name +
                          "' (expected poly4, wendland or gaussian)");
}

const char* toString(Kernel kind) {
  switch (kind) {
    case Kernel::Poly4: return "poly4";
    case Kernel::Wendland: return "wendland";
    case Kernel::Gaussian: return "gaussian";
  }
  return "unknown";
}

}  // namespace pss
