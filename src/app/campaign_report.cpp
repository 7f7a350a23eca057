#include <string>

#include "html_page.hpp"
#include "quadgnc/app/montecarlo.hpp"
#include "quadgnc/app/report.hpp"
#include "report_assets.hpp"

namespace quadgnc::app {

using html::finite_or_null;
using nlohmann::json;

json campaign_report_data(const json& summary, const CampaignResult& result) {
  json d;
  d["summary"] = summary;
  json cols = json::object();
  auto col = [&](const char* name, auto get) {
    json v = json::array();
    for (const auto& r : result.runs) v.push_back(finite_or_null(get(r)));
    cols[name] = v;
  };
  col("run", [](const MonteCarloRun& r) { return double(r.run); });
  col("mass_kg", [](const MonteCarloRun& r) { return r.mass_kg; });
  col("ixx_kgm2", [](const MonteCarloRun& r) { return r.inertia_diag_kgm2.x(); });
  col("iyy_kgm2", [](const MonteCarloRun& r) { return r.inertia_diag_kgm2.y(); });
  col("izz_kgm2", [](const MonteCarloRun& r) { return r.inertia_diag_kgm2.z(); });
  col("wind_n", [](const MonteCarloRun& r) { return r.draw.wind_force_local_N.norm(); });
  col("dp0_m", [](const MonteCarloRun& r) { return r.draw.position_offset_m.norm(); });
  col("dv0_mps", [](const MonteCarloRun& r) { return r.draw.velocity_offset_mps.norm(); });
  col("final_error_m", [](const MonteCarloRun& r) { return r.summary.final_position_error_m; });
  col("max_tilt_deg", [](const MonteCarloRun& r) { return r.summary.max_tilt_deg; });
  col("max_rotor_force_n", [](const MonteCarloRun& r) { return r.summary.max_rotor_force_N; });
  col("solve_max_us", [](const MonteCarloRun& r) { return r.summary.solve_time.max_us; });
  col("solve_median_us", [](const MonteCarloRun& r) { return r.summary.solve_time.median_us; });
  col("success", [](const MonteCarloRun& r) { return r.success ? 1.0 : 0.0; });
  d["runs"] = cols;
  return d;
}

void write_campaign_report(const std::string& path, const json& data,
                           const std::string& plotly_js_path) {
  html::write_page(path,
                   {.title = "quadgnc Monte-Carlo report",
                    .extra_style = assets::kCampaignCss,
                    .body = assets::kCampaignHtml,
                    .data = data,
                    .script = assets::kCampaignJs},
                   plotly_js_path);
}

}  // namespace quadgnc::app
