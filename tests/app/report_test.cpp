#include "quadgnc/app/report.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "quadgnc/app/scenario.hpp"
#include "quadgnc/error.hpp"

namespace quadgnc::app {
namespace {

/// A two-sample flight record, enough to check the report's data and page.
flight::FlightResult tiny_result() {
  flight::FlightResult r;
  for (int k = 0; k < 2; ++k) {
    flight::SampleRecord s;
    s.t_s = 0.1 * k;
    s.p_local = Eigen::Vector3d(1.0 * k, 2.0, 3.0);
    s.rotor_force_N = model::RotorVector::Constant(4, 3.5);
    r.samples.push_back(s);
  }
  r.summary.scenario = "tiny</script><b>";
  r.target_m = Eigen::Vector3d(1.0, 2.0, 3.0);
  return r;
}

TEST(Report, DataHoldsSeriesBoundsAndLimits) {
  flight::FlightConfig c = parse_scenario("[target]\nposition_m = [1, 2, 3]\n", "t.toml");
  const auto d = report_data(c, tiny_result());
  ASSERT_EQ(d["t"].size(), 2u);
  EXPECT_DOUBLE_EQ(d["p"][0][1].get<double>(), 1.0);
  EXPECT_DOUBLE_EQ(d["p"][2][1].get<double>(), 3.0);
  EXPECT_EQ(d["f"].size(), 4u);
  // Infinite bounds are null (not drawn); finite ones are kept.
  EXPECT_TRUE(d["bounds"]["position_max_m"][0].is_null());
  EXPECT_DOUBLE_EQ(d["bounds"]["position_min_m"][2].get<double>(), 0.0);
  EXPECT_DOUBLE_EQ(d["bounds"]["accel_min_mps2"][2].get<double>(), -9.81);
  EXPECT_DOUBLE_EQ(d["limits"]["vehicle_thrust_max_n"].get<double>(), 36.0);
  EXPECT_NEAR(d["limits"]["tilt_max_deg"].get<double>(), 35.0, 1e-12);
  EXPECT_DOUBLE_EQ(d["target"][1].get<double>(), 2.0);
}

TEST(Report, PageInlinesPlotlyAndEscapesData) {
  const auto dir = std::filesystem::temp_directory_path() / "quadgnc_report_test";
  std::filesystem::create_directories(dir);
  const std::string js = (dir / "fake-plotly.js").string();
  std::ofstream(js) << "window.FAKE_PLOTLY = 1;";
  const std::string html = (dir / "report.html").string();
  flight::FlightConfig c = parse_scenario("[target]\nposition_m = [1, 2, 3]\n", "t.toml");
  write_report(html, c, tiny_result(), js);
  std::stringstream ss;
  ss << std::ifstream(html).rdbuf();
  const std::string page = ss.str();
  EXPECT_NE(page.find("window.FAKE_PLOTLY = 1;"), std::string::npos);
  EXPECT_EQ(page.find("<script src"), std::string::npos);
  // The scenario name cannot close the data element early.
  EXPECT_EQ(page.find("tiny</script>"), std::string::npos);
  EXPECT_NE(page.find("tiny<\\/script>"), std::string::npos);
  EXPECT_NE(page.find("id=\"check\""), std::string::npos);
  std::filesystem::remove_all(dir);
}

TEST(Report, MissingPlotlyIsAClearError) {
  flight::FlightConfig c = parse_scenario("[target]\nposition_m = [1, 2, 3]\n", "t.toml");
  try {
    write_report("/tmp/never.html", c, tiny_result(), "/nonexistent/plotly.min.js");
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "report");
    EXPECT_NE(std::string(e.what()).find("/nonexistent/plotly.min.js"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("install-deps.sh"), std::string::npos);
  }
}

}  // namespace
}  // namespace quadgnc::app
