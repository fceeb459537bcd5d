#pragma once
/** \file expect_invalid.h
 *  \brief A gtest check that a call throws pss::InvalidInputError whose message names the bad
 *  value (the errors of the library name the function and the value, architecture.md). */
#include <pss/common/exceptions.h>

#include <gtest/gtest.h>

#include <string>

namespace pss {
namespace test {

/** \brief Expects \a f to throw pss::InvalidInputError with \a needle in its message. */
template <typename F>
void expectInvalid(F&& f, const std::string& needle) {
  try {
    f();
    ADD_FAILURE() << "no exception, expected one naming '" << needle << "'";
  } catch (const pss::InvalidInputError& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
  }
}

}  // namespace test
}  // namespace pss
