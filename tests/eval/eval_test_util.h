// Shared helpers of the evaluation tests: the fixture directory made by eval_ref.py at build
// time, its expected.json, and tolerant comparisons.
#pragma once

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "dytanvo/eval/geometry.h"

namespace dytanvo::testing {

inline std::filesystem::path fixtureDir() { return EVAL_FIXTURE_DIR; }
inline std::filesystem::path fixture(const std::string& name) { return fixtureDir() / name; }

inline const nlohmann::json& expected() {
  static const nlohmann::json j = [] {
    std::ifstream in(fixture("expected.json"));
    return nlohmann::json::parse(in);
  }();
  return j;
}

// |actual - want| <= rel * |want| + abs_floor: relative where values are sizeable, absolute
// near zero (quaternion components, tiny errors).
inline ::testing::AssertionResult closeRel(double actual, double want, double rel = 1e-6, double abs_floor = 1e-12) {
  if (std::abs(actual - want) <= rel * std::abs(want) + abs_floor) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "actual " << actual << " vs expected " << want << " (diff "
                                       << actual - want << ")";
}

inline std::vector<PoseQuat> posesFromJson(const nlohmann::json& rows) {
  std::vector<PoseQuat> poses;
  for (const auto& r : rows) {
    PoseQuat p;
    p.position = {r[0].get<double>(), r[1].get<double>(), r[2].get<double>()};
    p.quat = {r[3].get<double>(), r[4].get<double>(), r[5].get<double>(), r[6].get<double>()};
    poses.push_back(p);
  }
  return poses;
}

inline void expectPosesClose(const std::vector<PoseQuat>& actual, const nlohmann::json& want, double abs_tol) {
  ASSERT_EQ(actual.size(), want.size());
  for (std::size_t i = 0; i < actual.size(); ++i) {
    for (int c = 0; c < 3; ++c) EXPECT_TRUE(closeRel(actual[i].position[c], want[i][c].get<double>(), 1e-6, abs_tol)) << "pose " << i << " t" << c;
    for (int c = 0; c < 4; ++c) EXPECT_TRUE(closeRel(actual[i].quat[c], want[i][3 + c].get<double>(), 1e-6, abs_tol)) << "pose " << i << " q" << c;
  }
}

// A scratch directory unique to the running test.
inline std::filesystem::path scratchDir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const std::filesystem::path dir = std::filesystem::temp_directory_path() /
                                    ("dytanvo_eval_" + std::string(info->test_suite_name()) + "_" + info->name());
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

inline void writeText(const std::filesystem::path& file, const std::string& text) { std::ofstream(file) << text; }

}  // namespace dytanvo::testing
