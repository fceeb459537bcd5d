#pragma once
/** \file sanitized.h
 *  \brief Whether this test binary is built with AddressSanitizer (run_sanitizers.sh). The
 *  slowest end-to-end matrices (tile size x rank count of pss_tiles) then run only their
 *  corners: the sanitizers look for memory and undefined-behaviour errors, which the corners
 *  reach, and the main pass runs every case. */

namespace pss {
namespace test {

#if defined(__SANITIZE_ADDRESS__)
constexpr bool kSanitized = true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
constexpr bool kSanitized = true;
#else
constexpr bool kSanitized = false;
#endif
#else
constexpr bool kSanitized = false;
#endif

}  // namespace test
}  // namespace pss
