#pragma once
/** \file exceptions.h
 *  \brief Exceptions of the PSS library. All derive from pcl::PCLException, so PCL users can
 *  catch them where they already catch PCL's. Messages start with the function name and
 *  name the offending parameter or value. */
#include <pcl/exceptions.h>

#include <string>

namespace pss {

/** \brief Misuse: a parameter out of range, an empty or degenerate input, a missing field. */
class InvalidInputError : public pcl::PCLException {
public:
  explicit InvalidInputError(const std::string& message) : pcl::PCLException(message) {}
};

/** \brief A failure reading or writing a file. */
class IOError : public pcl::PCLException {
public:
  explicit IOError(const std::string& message) : pcl::PCLException(message) {}
};

}  // namespace pss
