#pragma once
// Header and size checks of PCD and PLY files before PCL's readers see them (file_checks.cpp).
// PCL's readers trust their headers: a file they would read otherwise than these checks, or
// whose declared sizes the file cannot hold, is refused here with one IOError naming the
// problem (loadCloud).
#include <cstdint>
#include <string>

namespace pss {
namespace io {
namespace detail {

/** \brief Checks the header and body sizes of the PCD file \a path; its POINTS go to
 *  \a declared_points. \throws IOError naming the problem */
void checkPcdFile(const std::string& path, std::uint64_t& declared_points);

/** \brief Checks the header and (up to the vertices) body sizes of the PLY file \a path; its
 *  vertex count goes to \a declared_points, a range_grid's count to \a grid_points (else 0).
 *  \throws IOError naming the problem */
void checkPlyFile(const std::string& path, std::uint64_t& declared_points, std::uint64_t& grid_points);

}  // namespace detail
}  // namespace io
}  // namespace pss
