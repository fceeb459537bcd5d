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

/** \brief \a v as printf's "%g" (values in error messages). */
std::string formatNumber(double v);

}  // namespace detail
}  // namespace pss
