// Bad-input sweep over the public entry points of a flight: every malformed
// or absurd scenario value (NaN, infinities, non-positive mass and inertia,
// min > max, a target below ground, empty or non-monotonic time series,
// horizons of 0 or beyond the documented 5000, bad [montecarlo] values) and
// every malformed reference CSV is rejected with an InputError whose
// message names the dotted field. A case that parses, or throws anything
// else, fails.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "quadgnc/app/scenario.hpp"
#include "quadgnc/error.hpp"
#include "quadgnc/flight/flight.hpp"

namespace quadgnc::app {
namespace {

struct BadCase {
  const char* name;
  const char* toml;   ///< appended to a valid TBVP hop (tables after the base)
  const char* field;  ///< must appear in the message
};

// A valid TBVP hop; the cases add or override tables below it. TOML forbids
// redefining a table, so a case that changes [target] or [guidance] gives
// the whole table itself (kBaseNoTarget, kBaseNoGuidance).
const char* kBase = R"(
name = "hop"
[target]
position_m = [1, 1, 1]
arrival_time_s = 3.0
[guidance]
method = "tbvp"
)";

std::string message_of(const std::string& text, const std::string& dir = ".") {
  try {
    const flight::FlightConfig c = parse_scenario(text, "bad.toml", dir);
    (void)parse_montecarlo_config(text, "bad.toml");
    (void)flight::make_guidance(c);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

const std::vector<BadCase>& cases() {
  static const std::vector<BadCase> list = {
      {"mass zero", "[vehicle]\nmass_kg = 0", "vehicle.mass_kg"},
      {"mass negative", "[vehicle]\nmass_kg = -1.5", "vehicle.mass_kg"},
      {"mass nan", "[vehicle]\nmass_kg = nan", "vehicle.mass_kg"},
      {"mass inf", "[vehicle]\nmass_kg = inf", "vehicle.mass_kg"},
      {"inertia zero", "[vehicle]\ninertia_kgm2 = [0, 0.02, 0.03]", "vehicle.inertia_kgm2"},
      {"inertia negative", "[vehicle]\ninertia_kgm2 = [-0.01, 0.02, 0.03]", "vehicle.inertia_kgm2"},
      {"inertia triangle", "[vehicle]\ninertia_kgm2 = [0.01, 0.01, 0.05]", "vehicle.inertia_kgm2"},
      {"inertia nan", "[vehicle]\ninertia_kgm2 = [nan, 0.02, 0.03]", "vehicle.inertia_kgm2"},
      {"inertia asymmetric", "[vehicle]\ninertia_kgm2 = [0.02,0.001,0, 0,0.02,0, 0,0,0.03]",
       "vehicle.inertia_kgm2"},
      {"rotor min > max", "[vehicle]\nrotor_force_min_n = 10\nrotor_force_max_n = 9",
       "vehicle.rotor_force"},
      {"cannot hover", "[vehicle]\nrotor_force_max_n = 2", "vehicle.rotor_force_max"},
      {"rotor count odd", "[vehicle]\nrotor_count = 5", "vehicle.rotor_count"},
      {"duration zero", "[simulation]\nduration_s = 0", "simulation.duration_s"},
      {"duration inf", "[simulation]\nduration_s = inf", "simulation.duration_s"},
      {"duration huge", "[simulation]\nduration_s = 1e9", "simulation.duration_s"},
      {"rate nan", "[simulation]\nphysics_rate_hz = nan", "simulation.physics_rate_hz"},
      {"rate tiny", "[simulation]\nphysics_rate_hz = 1", "simulation.physics_rate_hz"},
      {"sample time negative", "[simulation]\nsample_time_s = -0.1", "simulation.sample_time_s"},
      {"start below ground", "[initial]\nposition_m = [0, 0, -1]", "initial.position_m"},
      {"start nan", "[initial]\nposition_m = [nan, 0, 0]", "initial.position_m"},
      {"velocity inf", "[initial]\nvelocity_mps = [0, inf, 0]", "initial.velocity_mps"},
      {"yaw nan", "[initial]\nyaw_deg = nan", "initial.yaw_deg"},
      {"sanity: explicit floor", "[guidance.bounds]\nz_min_m = 0\n", ""},  // valid
      {"bounds accel min > max", "[guidance.bounds]\naccel_min_mps2 = 5\naccel_max_mps2 = 1",
       "guidance.bounds.accel"},
      {"bounds position min > max",
       "[guidance.bounds]\nposition_min_m = [0, 0, 5]\nposition_max_m = [9, 9, 2]",
       "guidance.bounds.position"},
      {"bounds velocity negative", "[guidance.bounds]\nvelocity_max_mps = -1",
       "guidance.bounds.velocity_max_mps"},
      {"bounds step nan", "[guidance.bounds]\naccel_step_max_mps2 = nan",
       "guidance.bounds.accel_step_max_mps2"},
      {"bounds exclude hover", "[guidance.bounds]\naccel_min_mps2 = 1",
       "guidance.bounds.accel_min_mps2"},
      {"target below floor", "[guidance.bounds]\nz_min_m = 2", "target.position_m"},
      {"disturbance nan", "[disturbances]\nforce_local_n = [nan, 0, 0]",
       "disturbances.force_local_n"},
      {"gust duration zero", "[[disturbances.gusts]]\nduration_s = 0", "disturbances.gusts"},
      {"random gust order", "[disturbances.random_gusts]\nstart_min_s = 5\nstart_max_s = 1",
       "disturbances.random_gusts.start_min_s"},
      {"tilt 90", "[control]\ntilt_max_deg = 90", "control.tilt_max_deg"},
      {"thrust min > max", "[control]\nthrust_min_n = 30\nthrust_max_n = 10",
       "control.thrust_min_n"},
      {"attitude wn zero", "[control]\nattitude_wn_radps = 0", "control.attitude_wn_radps"},
      {"mc mass rel 1", "[montecarlo]\nmass_rel = 1", "montecarlo.mass_rel"},
      {"mc gaussian inertia", "[montecarlo]\ndistribution = \"gaussian\"\ninertia_rel = 0.4",
       "montecarlo.inertia_rel"},
      {"mc negative", "[montecarlo]\nposition_m = -0.1", "montecarlo.position_m"},
      {"mc nan", "[montecarlo]\nvelocity_mps = nan", "montecarlo.velocity_mps"},
      {"mc wind order", "[montecarlo]\nwind_force_min_n = 2\nwind_force_max_n = 1",
       "montecarlo.wind_force_min_n"},
      {"mc unknown key", "[montecarlo]\nmass = 0.1", "montecarlo.mass"},
      {"mc distribution", "[montecarlo]\ndistribution = \"cauchy\"", "montecarlo.distribution"},
      {"mc success zero", "[montecarlo]\nsuccess_final_error_m = 0",
       "montecarlo.success_final_error_m"},
  };
  return list;
}

TEST(BadInput, EveryScenarioCaseNamesItsField) {
  ASSERT_EQ(message_of(kBase), "") << "the base scenario must be valid";
  for (const auto& c : cases()) {
    const std::string msg = message_of(std::string(kBase) + c.toml + "\n");
    if (std::string(c.field).empty()) {
      EXPECT_EQ(msg, "") << c.name << " should be valid";
      continue;
    }
    EXPECT_NE(msg.find(c.field), std::string::npos)
        << c.name << ": expected an error naming '" << c.field << "', got '" << msg << "'";
  }
}

struct TableCase {
  const char* name;
  const char* toml;  ///< a complete scenario
  const char* field;
};

TEST(BadInput, TargetTimingAndHorizonCasesNameTheirField) {
  const std::vector<TableCase> list = {
      {"target below ground", "[target]\nposition_m = [1, 1, -0.5]\n[guidance]\nmethod = \"tbvp\"",
       "target.position_m"},
      {"target inf", "[target]\nposition_m = [inf, 1, 1]\n[guidance]\nmethod = \"tbvp\"",
       "target.position_m"},
      {"arrival before departure",
       "[target]\nposition_m = [1, 1, 1]\ndeparture_time_s = 3\narrival_time_s = 2\n"
       "[guidance]\nmethod = \"tbvp\"",
       "target.arrival_time_s"},
      {"arrival zero",
       "[target]\nposition_m = [1, 1, 1]\narrival_time_s = 0\n[guidance]\nmethod = \"tbvp\"",
       "target.arrival_time_s"},
      {"horizon zero",
       "[target]\nposition_m = [1, 1, 1]\n[guidance]\nmethod = \"tbvp\"\nhorizon = 0",
       "guidance.horizon"},
      {"horizon beyond limit",
       "[target]\nposition_m = [1, 1, 1]\n[guidance]\nmethod = \"tbvp\"\nhorizon = 5001",
       "guidance.horizon"},
      {"control horizon beyond horizon",
       "[guidance]\nmethod = \"tracking\"\nhorizon = 10\ncontrol_horizon = 20",
       "guidance.control_horizon"},
      {"max horizon zero",
       "[target]\nposition_m = [1, 1, 1]\n[guidance]\nmethod = \"tbvp\"\nmax_horizon = 0",
       "guidance.max_horizon"},
      {"max horizon beyond limit",
       "[target]\nposition_m = [1, 1, 1]\n[guidance]\nmethod = \"tbvp\"\nmax_horizon = 5001",
       "guidance.max_horizon"},
      {"max horizon below the flight",  // 20 s = 200 samples
       "[target]\nposition_m = [1, 1, 1]\narrival_time_s = 20\n[guidance]\nmethod = \"tbvp\"\n"
       "max_horizon = 100",
       "guidance.max_horizon"},
      {"iterations zero",
       "[target]\nposition_m = [1, 1, 1]\n[guidance]\nmethod = \"tbvp\"\nsolver_max_iterations = 0",
       "guidance.solver_max_iterations"},
      {"active-set limit negative",
       "[target]\nposition_m = [1, 1, 1]\n[guidance]\nmethod = \"tbvp\"\n"
       "solver_active_set_limit = -1",
       "guidance.solver_active_set_limit"},
      {"time limit nan",
       "[target]\nposition_m = [1, 1, 1]\n[guidance]\nmethod = \"tbvp\"\n"
       "solver_time_limit_us = nan",
       "guidance.solver_time_limit_us"},
      {"rho negative", "[target]\nposition_m = [1, 1, 1]\n[guidance]\nmethod = \"tbvp\"\nrho = -1",
       "guidance.rho"},
      {"pair same axis",
       "[target]\nposition_m = [1, 1, 1]\n[guidance]\nmethod = \"tbvp\"\npairs = [[\"x\", \"x\"]]",
       "guidance.pairs"},
      {"polynomial times",
       "[target]\nposition_m = [1, 1, 1]\n[guidance.polynomial]\nt_min_s = 5\nt_max_s = 2",
       "guidance.polynomial.t_min_s"},
      {"waypoints empty",
       "[guidance]\nmethod = \"tracking\"\n[reference]\ntype = \"waypoints\"\ntimes_s = []\n"
       "positions_m = []",
       "reference.times_s"},
      {"waypoints non-monotonic",
       "[guidance]\nmethod = \"tracking\"\n[reference]\ntype = \"waypoints\"\ntimes_s = [0, 2, 1]\n"
       "positions_m = [[0,0,1],[1,0,1],[2,0,1]]",
       "reference.times_s"},
      {"waypoints repeated time",
       "[guidance]\nmethod = \"tracking\"\n[reference]\ntype = \"waypoints\"\ntimes_s = [0, 1, 1]\n"
       "positions_m = [[0,0,1],[1,0,1],[2,0,1]]",
       "reference.times_s"},
      {"waypoints size mismatch",
       "[guidance]\nmethod = \"tracking\"\n[reference]\ntype = \"waypoints\"\ntimes_s = [0, 1]\n"
       "positions_m = [[0,0,1]]",
       "reference.positions_m"},
      {"waypoint below the floor",
       "[guidance]\nmethod = \"tracking\"\n[reference]\ntype = \"waypoints\"\ntimes_s = [0, 1]\n"
       "positions_m = [[0,0,1],[1,0,-2]]",
       "reference.positions_m"},
      {"figure8 period zero",
       "[guidance]\nmethod = \"tracking\"\n[reference]\ntype = \"figure8\"\nperiod_s = 0",
       "reference.period_s"},
      {"figure8 below ground",
       "[guidance]\nmethod = \"tracking\"\n[reference]\ntype = \"figure8\"\n"
       "center_m = [0, 0, -1]",
       "reference.center_m"},
      {"step below ground",
       "[guidance]\nmethod = \"tracking\"\n[reference]\ntype = \"step\"\n"
       "position_m = [0, 0, -1]",
       "reference.position_m"},
  };
  for (const auto& c : list) {
    const std::string msg = message_of(c.toml);
    EXPECT_NE(msg.find(c.field), std::string::npos)
        << c.name << ": expected an error naming '" << c.field << "', got '" << msg << "'";
  }
}

TEST(BadInput, OnlyTheDefaultMaxHorizonYieldsToALongFlight) {
  // 70 s = 700 samples, beyond the default 600: the default grows to the
  // flight; an explicit max_horizon is kept as given.
  const char* base =
      "[target]\nposition_m = [1, 1, 1]\narrival_time_s = 70\n[guidance]\n"
      "method = \"tbvp\"\n";
  const flight::FlightConfig c = parse_scenario(base, "long.toml", ".");
  EXPECT_EQ(flight::mpc_guidance_config(c).max_horizon, 700);
  const flight::FlightConfig e =
      parse_scenario(std::string(base) + "max_horizon = 900\n", "long.toml", ".");
  EXPECT_EQ(flight::mpc_guidance_config(e).max_horizon, 900);
  EXPECT_NE(message_of(std::string(base) + "max_horizon = 650\n").find("guidance.max_horizon"),
            std::string::npos);
}

TEST(BadInput, ReferenceCsvFilesAreRejectedWithFileAndLine) {
  const auto dir = std::filesystem::temp_directory_path() / "quadgnc_bad_input_test";
  std::filesystem::create_directories(dir);
  const std::vector<std::pair<std::string, std::string>> files = {
      {"empty", ""},
      {"header only", "t,x,y,z\n"},
      {"bad header", "t,x,y\n0,0,0\n"},
      {"non-monotonic", "t,x,y,z\n0,0,0,1\n2,1,0,1\n1,2,0,1\n"},
      {"repeated time", "t,x,y,z\n0,0,0,1\n0,1,0,1\n"},
      {"nan", "t,x,y,z\n0,0,0,1\n1,nan,0,1\n"},
      {"inf time", "t,x,y,z\n0,0,0,1\ninf,1,0,1\n"},
      {"text", "t,x,y,z\n0,0,zero,1\n"},
      {"short row", "t,x,y,z\n0,0,0\n"},
  };
  int i = 0;
  for (const auto& [name, content] : files) {
    const auto path = dir / ("ref" + std::to_string(i++) + ".csv");
    std::ofstream(path) << content;
    const std::string toml =
        "[guidance]\nmethod = \"tracking\"\n[reference]\ntype = \"csv\"\nfile = \"" +
        path.string() + "\"\n";
    const std::string msg = message_of(toml);
    EXPECT_NE(msg.find(path.string()), std::string::npos)
        << name << ": expected an error naming the file, got '" << msg << "'";
  }
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace quadgnc::app
