#pragma once
/** \file detail/util.h
 *  \brief Small helpers shared by the modules and the tools (internal: not part of the API
 *  contract, may change without notice). */
#include <string>

namespace pss {
namespace detail {

/** \brief The OpenMP thread count for an option value: \a threads when positive, else all
 *  (omp_get_max_threads(), which honours OMP_NUM_THREADS). */
int threadCount(int threads);

/** \brief \a s in ASCII lower case (names of options, kernels, file extensions). */
std::string toLower(std::string s);

/** \brief The extension of the last path component of \a path with its dot, in ASCII lower
 *  case (".ply"), or "" when it has none. */
std::string lowerExtension(const std::string& path);

/** \brief \a v as printf's "%g" (values in error messages). */
std::string formatNumber(double v);

}  // namespace detail
}  // namespace pss
