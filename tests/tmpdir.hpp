#pragma once
// A scratch folder private to this test process, so that concurrent test runs (two build trees, ctest -j)
// never share files.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <string>

namespace granulate::test {
inline std::string temp_dir() {
  static const std::string dir = [] {
    const std::string d = testing::TempDir() + "/granulate-" + std::to_string(getpid());
    std::filesystem::create_directories(d);
    return d;
  }();
  return dir;
}
}  // namespace granulate::test
