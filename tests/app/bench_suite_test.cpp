// The bench harness behind `quadgnc bench`: one entry per requested standard
// problem, its first solve's status and size, and ordered timing statistics.
#include "quadgnc/app/bench_suite.hpp"

#include <gtest/gtest.h>

#include "quadgnc/error.hpp"

namespace quadgnc::app {
namespace {

TEST(BenchSuite, ReportsEveryRequestedProblem) {
  BenchConfig o;
  o.cold_repeats = 2;
  o.problems = {"tracking-figure8-N10"};
  const auto r = run_bench_suite(o);
  ASSERT_EQ(r.size(), 1u);
  EXPECT_EQ(r[0].status, quadgnc::opt::SolveStatus::kSolved);
  EXPECT_EQ(r[0].horizon, 10);
  EXPECT_EQ(r[0].variables, 10 * 12);
  EXPECT_GT(r[0].median_us, 0.0);
  EXPECT_GE(r[0].p99_us, r[0].median_us);
  EXPECT_GT(r[0].floor_median_us, 0.0);
  EXPECT_GE(r[0].floor_p99_us, r[0].floor_median_us);
  EXPECT_GT(r[0].first_us, 0.0);
  EXPECT_EQ(r[0].run_failures, 0);
}

TEST(BenchSuite, RejectsAnUnknownProblemAndNoRepeats) {
  BenchConfig o;
  o.problems = {"no-such-problem"};
  EXPECT_THROW((void)run_bench_suite(o), InputError);
  o.problems = {"tracking-figure8-N10"};
  o.cold_repeats = 0;
  EXPECT_THROW((void)run_bench_suite(o), InputError);
}

}  // namespace
}  // namespace quadgnc::app
