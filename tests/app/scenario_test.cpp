#include "quadgnc/app/scenario.hpp"

#include <gtest/gtest.h>

#include <string>

#include "quadgnc/error.hpp"

namespace quadgnc::app {
namespace {

const char* kValid = R"(
name = "hop"
[target]
position_m = [1, 2, 3]
[guidance]
method = "polynomial"
)";

/// The InputError message of parsing `text`, or "" if it parsed.
std::string error_of(const std::string& text) {
  try {
    (void)parse_scenario(text, "test.toml");
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(Scenario, ValidScenarioParsesWithDefaults) {
  const flight::FlightConfig c = parse_scenario(kValid, "test.toml");
  EXPECT_EQ(c.name, "hop");
  EXPECT_DOUBLE_EQ(c.vehicle.mass_kg, 1.49);
  EXPECT_DOUBLE_EQ(c.target.position_m.y(), 2.0);
  EXPECT_DOUBLE_EQ(c.simulation.sample_time_s, 0.1);
  EXPECT_DOUBLE_EQ(c.guidance.bounds.accel_min_mps2.z(), -9.81);
}

TEST(Scenario, MissingTargetIsNamed) {
  const std::string msg = error_of("[guidance]\nmethod = 'polynomial'\n");
  EXPECT_NE(msg.find("target.position_m"), std::string::npos) << msg;
}

TEST(Scenario, NegativeMassIsNamed) {
  const std::string msg = error_of(std::string(kValid) + "[vehicle]\nmass_kg = -1\n");
  EXPECT_NE(msg.find("vehicle.mass_kg"), std::string::npos) << msg;
  EXPECT_NE(msg.find("positive"), std::string::npos) << msg;
}

TEST(Scenario, WrongVectorLengthIsNamed) {
  const std::string msg = error_of("[target]\nposition_m = [1, 2]\n");
  EXPECT_NE(msg.find("target.position_m"), std::string::npos) << msg;
  EXPECT_NE(msg.find("3-vector"), std::string::npos) << msg;
}

TEST(Scenario, NanIsNamed) {
  const std::string msg = error_of("[target]\nposition_m = [1, nan, 3]\n");
  EXPECT_NE(msg.find("target.position_m"), std::string::npos) << msg;
  EXPECT_NE(msg.find("finite"), std::string::npos) << msg;
}

TEST(Scenario, UnknownKeyIsNamed) {
  const std::string msg = error_of(std::string(kValid) + "[simulation]\nduraton_s = 3\n");
  EXPECT_NE(msg.find("simulation.duraton_s"), std::string::npos) << msg;
  EXPECT_NE(msg.find("unknown key"), std::string::npos) << msg;
  EXPECT_NE(error_of(std::string(kValid) + "colour = 'red'\n").find("colour"), std::string::npos);
}

TEST(Scenario, ImpossibleBoundsAreNamed) {
  const std::string msg =
      error_of(std::string(kValid) + "[guidance.bounds]\naccel_min_mps2 = 2\naccel_max_mps2 = 1\n");
  EXPECT_NE(msg.find("guidance.bounds.accel_min_mps2"), std::string::npos) << msg;
  const std::string below =
      error_of("[target]\nposition_m = [1, 2, -3]\n[guidance]\nmethod = 'polynomial'\n");
  EXPECT_NE(below.find("target.position_m"), std::string::npos) << below;
}

TEST(Scenario, SampleTimeMustBeWholePhysicsSteps) {
  const std::string msg = error_of(
      std::string(kValid) + "[simulation]\nsample_time_s = 0.0105\nphysics_rate_hz = 1000\n");
  EXPECT_NE(msg.find("simulation.sample_time_s"), std::string::npos) << msg;
}

TEST(Scenario, ScalarOrVectorBounds) {
  const flight::FlightConfig c =
      parse_scenario(std::string(kValid) +
                         "[guidance.bounds]\nvelocity_max_mps = 1.91\naccel_max_mps2 = [1, 2, 3]\n",
                     "test.toml");
  EXPECT_DOUBLE_EQ(c.guidance.bounds.velocity_max_mps.y(), 1.91);
  EXPECT_DOUBLE_EQ(c.guidance.bounds.accel_max_mps2.z(), 3.0);
}

TEST(Scenario, EmcAndModelErrorKeys) {
  const flight::FlightConfig d = parse_scenario(kValid, "test.toml");
  EXPECT_TRUE(d.control.emc.enabled);  // the thesis flies EMC
  EXPECT_DOUBLE_EQ(d.control.emc.translation_bandwidth_radps, 3.0);
  EXPECT_DOUBLE_EQ(d.model_errors.mass_error, 0.0);
  const flight::FlightConfig c =
      parse_scenario(std::string(kValid) +
                         "[control]\ndisturbance_estimation = false\nemc_bandwidth_radps = 2.5\n"
                         "emc_yaw_bandwidth_radps = 1.5\n[disturbances]\nmass_error = 0.1\n"
                         "inertia_error = -0.2\nforce_local_n = [0.5, 0, 0]\n",
                     "test.toml");
  EXPECT_FALSE(c.control.emc.enabled);
  EXPECT_DOUBLE_EQ(c.control.emc.translation_bandwidth_radps, 2.5);
  EXPECT_DOUBLE_EQ(c.control.emc.yaw_bandwidth_radps, 1.5);
  EXPECT_DOUBLE_EQ(c.model_errors.mass_error, 0.1);
  EXPECT_DOUBLE_EQ(c.model_errors.inertia_error, -0.2);
  EXPECT_NEAR(c.true_vehicle().mass_kg, 1.1 * c.vehicle.mass_kg, 1e-12);
  EXPECT_NEAR(c.true_vehicle().inertia_kgm2(2, 2), 0.8 * c.vehicle.inertia_kgm2(2, 2), 1e-15);
}

TEST(Scenario, BadEmcAndModelErrorValuesAreNamed) {
  const std::string base(kValid);
  const struct {
    const char* text;
    const char* field;
  } cases[] = {
      {"[control]\ndisturbance_estimation = 1\n", "control.disturbance_estimation"},
      {"[control]\nemc_bandwidth_radps = 0\n", "control.emc_bandwidth_radps"},
      {"[control]\nemc_bandwidth_radps = 80\n", "control.emc_bandwidth_radps"},
      {"[control]\nemc_yaw_bandwidth_radps = -1\n", "control.emc_yaw_bandwidth_radps"},
      {"[disturbances]\nmass_error = -0.95\n", "disturbances.mass_error"},
      {"[disturbances]\nmass_error = nan\n", "disturbances.mass_error"},
      {"[disturbances]\nmass_error = 'ten'\n", "disturbances.mass_error"},
      {"[disturbances]\nmass_error = 2.0\n", "disturbances.mass_error"},  // cannot hover
      {"[disturbances]\ninertia_error = 11\n", "disturbances.inertia_error"},
  };
  for (const auto& c : cases) {
    const std::string msg = error_of(base + c.text);
    EXPECT_NE(msg.find(c.field), std::string::npos) << c.text << " -> " << msg;
  }
}

}  // namespace
}  // namespace quadgnc::app
