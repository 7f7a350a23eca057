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
      // Obstacles: the base flies from (0, 0, 0) to (1, 1, 1).
      {"target inside a pillar",
       "[[obstacles]]\ntype = \"cylinder\"\ncenter_m = [1, 1.2]\nradius_m = 0.5",
       "target.position_m: is inside obstacles[0]"},
      {"target within the margin of a pillar",
       "[[obstacles]]\ntype = \"cylinder\"\ncenter_m = [2, 1]\nradius_m = 0.5",
       "target.position_m: is too near obstacles[0]"},
      {"start inside a sphere",
       "[[obstacles]]\ntype = \"sphere\"\ncenter_m = [0, 0, 0]\nradius_m = 0.2",
       "initial.position_m: is inside obstacles[0]"},
      {"start outside the geofence",
       "[geofence]\npolygon_m = [[0.5, 0.5], [3, 0.5], [3, 3], [0.5, 3]]",
       "initial.position_m: is outside the geofence"},
      {"target above the geofence", "[geofence]\nz_max_m = 0.9", "target.position_m: is outside"},
      {"sanity: clear obstacles",
       "[[obstacles]]\ntype = \"cylinder\"\ncenter_m = [5, 5]\nradius_m = 0.5\n"
       "[geofence]\npolygon_m = [[-2, -2], [3, -2], [3, 3], [-2, 3]]\nz_max_m = 4",
       ""},                                                                           // valid
      {"sanity: margin zero", "[guidance.bounds]\n[vehicle]\nradius_m = 0.1\n", ""},  // valid
      {"obstacle type missing", "[[obstacles]]\ncenter_m = [5, 5]\nradius_m = 1",
       "obstacles[0].type"},
      {"obstacle type unknown", "[[obstacles]]\ntype = \"cone\"", "obstacles[0].type"},
      {"obstacle unknown key",
       "[[obstacles]]\ntype = \"sphere\"\ncenter_m = [5, 5, 5]\nradius_m = 1\nheight_m = 2",
       "obstacles[0].height_m"},
      {"cylinder radius missing", "[[obstacles]]\ntype = \"cylinder\"\ncenter_m = [5, 5]",
       "obstacles[0].radius_m"},
      {"cylinder radius zero",
       "[[obstacles]]\ntype = \"cylinder\"\ncenter_m = [5, 5]\nradius_m = 0",
       "obstacles[0].radius_m"},
      {"cylinder centre 3d",
       "[[obstacles]]\ntype = \"cylinder\"\ncenter_m = [5, 5, 1]\nradius_m = 1",
       "obstacles[0].center_m"},
      {"cylinder heights swapped",
       "[[obstacles]]\ntype = \"cylinder\"\ncenter_m = [5, 5]\nradius_m = 1\nz_min_m = 3\n"
       "z_max_m = 2",
       "obstacles[0].z_max_m"},
      {"cylinder z_min nan",
       "[[obstacles]]\ntype = \"cylinder\"\ncenter_m = [5, 5]\nradius_m = 1\nz_min_m = nan",
       "obstacles[0].z_min_m"},
      {"box min above max", "[[obstacles]]\ntype = \"box\"\nmin_m = [5, 5, 0]\nmax_m = [6, 4, 1]",
       "obstacles[0].max_m"},
      {"box max missing", "[[obstacles]]\ntype = \"box\"\nmin_m = [5, 5, 0]", "obstacles[0].max_m"},
      {"box yaw inf",
       "[[obstacles]]\ntype = \"box\"\nmin_m = [5, 5, 0]\nmax_m = [6, 6, 1]\nyaw_deg = inf",
       "obstacles[0].yaw_deg"},
      {"sphere centre 2d", "[[obstacles]]\ntype = \"sphere\"\ncenter_m = [5, 5]\nradius_m = 1",
       "obstacles[0].center_m"},
      {"prism not convex",
       "[[obstacles]]\ntype = \"prism\"\nvertices_m = [[5, 5], [7, 6], [5, 7], [6, 6]]\n"
       "z_max_m = 2",
       "obstacles[0].vertices_m"},
      {"prism two vertices",
       "[[obstacles]]\ntype = \"prism\"\nvertices_m = [[5, 5], [7, 6]]\nz_max_m = 2",
       "obstacles[0].vertices_m"},
      {"prism vertex 3d",
       "[[obstacles]]\ntype = \"prism\"\nvertices_m = [[5, 5, 0], [7, 6, 0], [5, 7, 0]]",
       "obstacles[0].vertices_m"},
      {"second obstacle named",
       "[[obstacles]]\ntype = \"sphere\"\ncenter_m = [5, 5, 5]\nradius_m = 1\n"
       "[[obstacles]]\ntype = \"sphere\"\ncenter_m = [5, 5, 5]\nradius_m = -1",
       "obstacles[1].radius_m"},
      {"obstacles not a table array", "obstacles = 3", "obstacles"},
      {"obstacles table unknown key", "[obstacles]\nlist = 3", "obstacles.list"},
      {"forest count missing", "[obstacles.forest]\nregion_min_m = [2, 2]\nregion_max_m = [9, 9]",
       "obstacles.forest.count"},
      {"forest region missing", "[obstacles.forest]\ncount = 3", "obstacles.forest.region_min_m"},
      {"forest region inverted",
       "[obstacles.forest]\ncount = 3\nregion_min_m = [9, 2]\nregion_max_m = [2, 9]",
       "obstacles.forest.region_max_m"},
      {"forest radii inverted",
       "[obstacles.forest]\ncount = 3\nregion_min_m = [2, 2]\nregion_max_m = [9, 9]\n"
       "radius_min_m = 0.5\nradius_max_m = 0.4",
       "obstacles.forest.radius_max_m"},
      {"forest does not fit",
       "[obstacles.forest]\ncount = 200\nregion_min_m = [2, 2]\nregion_max_m = [9, 9]",
       "obstacles.forest.count"},
      {"forest unknown key",
       "[obstacles.forest]\ncount = 3\nregion_min_m = [2, 2]\nregion_max_m = [9, 9]\nradius = 1",
       "obstacles.forest.radius"},
      {"two forests",
       "[[obstacles]]\ntype = \"forest\"\ncount = 1\nregion_min_m = [5, 5]\nregion_max_m = [9, 9]\n"
       "[obstacles.forest]\ncount = 1\nregion_min_m = [5, 5]\nregion_max_m = [9, 9]",
       "second forest"},
      {"geofence empty", "[geofence]\n", "geofence"},
      {"geofence crossing itself", "[geofence]\npolygon_m = [[-3, -3], [3, 3], [3, -3], [-3, 3]]",
       "geofence.polygon_m"},
      {"geofence two vertices", "[geofence]\npolygon_m = [[-3, -3], [3, 3]]", "geofence.polygon_m"},
      {"geofence ceiling negative", "[geofence]\nz_max_m = -1", "geofence.z_max_m"},
      {"vehicle radius negative", "[vehicle]\nradius_m = -0.1", "vehicle.radius_m"},
      {"forest seed without a forest", "[montecarlo]\nforest_seed = true",
       "montecarlo.forest_seed"},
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
      {"obstacle margin negative",
       "[target]\nposition_m = [1, 1, 1]\n[guidance]\nmethod = \"tbvp\"\nobstacle_margin_m = -0.1",
       "guidance.obstacle_margin_m"},
      {"obstacle margin nan",
       "[target]\nposition_m = [1, 1, 1]\n[guidance]\nmethod = \"tbvp\"\nobstacle_margin_m = nan",
       "guidance.obstacle_margin_m"},
      {"target within a larger margin",
       "[target]\nposition_m = [1, 1, 1]\n[guidance]\nmethod = \"tbvp\"\nobstacle_margin_m = 2\n"
       "[[obstacles]]\ntype = \"sphere\"\ncenter_m = [1, 1, 3.5]\nradius_m = 0.5",
       "target.position_m: is too near obstacles[0]"},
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
