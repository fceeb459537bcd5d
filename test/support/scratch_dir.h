#pragma once
/** \file scratch_dir.h
 *  \brief A gtest fixture with a fresh temporary directory per test, removed afterwards, for
 *  the tests that write files (the io tests). Header only: the tests link gtest, the support
 *  library does not. */
#include <gtest/gtest.h>

#include <stdlib.h>

#include <filesystem>
#include <string>

namespace pss {
namespace test {

class ScratchDirTest : public ::testing::Test {
protected:
  /** \brief The directory name's prefix under the system temporary directory. */
  virtual const char* prefix() const { return "pss_test"; }
  void SetUp() override {
    std::string tmpl = (std::filesystem::temp_directory_path() / (std::string(prefix()) + "_XXXXXX")).string();
    ASSERT_NE(::mkdtemp(&tmpl[0]), nullptr);
    dir_ = tmpl;
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  /** \brief A file in the directory. */
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  /** \brief Files in the directory whose name contains ".tmp." (left-over temporaries). */
  int temporaries() const {
    int n = 0;
    for (const auto& e : std::filesystem::directory_iterator(dir_))
      if (e.path().filename().string().find(".tmp.") != std::string::npos) ++n;
    return n;
  }
  std::filesystem::path dir_;
};

}  // namespace test
}  // namespace pss
