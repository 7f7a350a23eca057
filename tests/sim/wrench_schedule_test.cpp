#include "quadgnc/sim/wrench_schedule.hpp"

#include <gtest/gtest.h>

#include <sstream>

#include "quadgnc/error.hpp"
#include "quadgnc/sim/simulator.hpp"

namespace qs = quadgnc::sim;

namespace {
std::string error_of(const std::string& text) {
  std::istringstream in(text);
  try {
    (void)qs::WrenchSchedule::parse(in, "w.csv");
  } catch (const quadgnc::InputError& e) {
    return e.what();
  }
  return "no error";
}
}  // namespace

TEST(WrenchSchedule, ParsesAnyColumnOrderAndHoldsRows) {
  std::istringstream in(
      "# log\r\nextra,tz,ty,tx,fz,fy,fx,t\r\n9,6,5,4,3,2,1,0\r\n\r\n9,0,0,0,0,0,-1,0.5\r\n");
  const auto s = qs::WrenchSchedule::parse(in, "w.csv");
  ASSERT_EQ(s.samples().size(), 2u);
  EXPECT_EQ(s.samples()[0].force_body_N, Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ(s.samples()[0].torque_body_Nm, Eigen::Vector3d(4, 5, 6));
  EXPECT_EQ(s.at(0.49).force_body_N.x(), 1.0);
  EXPECT_EQ(s.at(0.5).force_body_N.x(), -1.0);
  EXPECT_EQ(s.at(-1.0).force_body_N.x(), 1.0);
  EXPECT_EQ(s.end_s(), 0.5);
}

TEST(WrenchSchedule, ErrorsNameLineAndColumn) {
  EXPECT_EQ(error_of("t,fx,fy,fz,tx,ty,tz\n0,0,0,0,0,0,0\n1,0,x,0,0,0,0\n"),
            "w.csv line 3, column fy: not a number ('x')");
  EXPECT_NE(error_of("t,fx,fy,fz,tx,ty\n").find("line 1: header is missing column 'tz'"),
            std::string::npos);
  EXPECT_NE(error_of("t,fx,fy,fz,tx,ty,tz\n0,0,0,0,inf,0,0\n").find("line 2, column tx"),
            std::string::npos);
  EXPECT_NE(error_of("t,fx,fy,fz,tx,ty,tz\n1,0,0,0,0,0,0\n1,0,0,0,0,0,0\n")
                .find("line 3, column t: time must be strictly increasing"),
            std::string::npos);
  EXPECT_NE(error_of("").find("empty file"), std::string::npos);
  EXPECT_NE(error_of("t,t,fx,fy,fz,tx,ty,tz\n").find("duplicated"), std::string::npos);
  EXPECT_NE(error_of("t,fx,fy,fz,tx,ty,tz\n0,0\n").find("line 2: expected 7 fields"),
            std::string::npos);
}

TEST(WrenchSchedule, ReplayOutputsOnTheGrid) {
  qs::SimulatorConfig o;
  o.gravity = false;
  qs::Simulator sim(quadgnc::model::borea(), o);
  const qs::WrenchSchedule s({{0.0, Eigen::Vector3d(1.49, 0, 0), Eigen::Vector3d::Zero()},
                              {0.1, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()}});
  std::vector<double> t, vx;
  qs::replay(sim, s, {0.05, 0.01}, [&](const qs::Simulator& sm) {
    t.push_back(sm.time_s());
    vx.push_back(sm.state().v_local.x());
  });
  ASSERT_EQ(t.size(), 16u);
  EXPECT_NEAR(t.back(), 0.15, 1e-12);
  EXPECT_NEAR(vx.back(), 0.1, 1e-12);  // 1 m/s^2 for 0.1 s, then coasting
  EXPECT_THROW(qs::replay(sim, s, {0.0, 0.0105}, [](const qs::Simulator&) {}), quadgnc::InputError);
}
