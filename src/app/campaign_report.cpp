#include <string>

#include "html_page.hpp"
#include "quadgnc/app/montecarlo.hpp"
#include "quadgnc/app/report.hpp"

namespace quadgnc::app {
namespace {

using html::finite_or_null;
using nlohmann::json;

// The campaign page: summary table, dispersion histograms and scatter plots.
constexpr const char* kCampaignStyle =
    ".row { display: flex; flex-wrap: wrap; }\n"
    ".row .fig { width: 540px; height: 380px; margin: 0.5em; }\n";

constexpr const char* kCampaignBody = R"html(<h1 id="title">quadgnc Monte-Carlo report</h1>
<p class="sub" id="subtitle"></p>
<table id="summary"></table>
<h2>Distributions</h2>
<div class="row" id="hists"></div>
<h2>Outcome against the dispersions</h2>
<div class="row" id="scatters"></div>
<pre id="check">pending</pre>)html";

constexpr const char* kCampaignScript = R"html((function () {
  var D = JSON.parse(document.getElementById('data').textContent);
  var S = D.summary, R = D.runs, cfg = QG.cfg;
  document.getElementById('title').textContent = 'quadgnc Monte-Carlo report: ' + S.scenario;
  document.getElementById('subtitle').textContent =
      S.runs + ' runs, seed ' + S.seed + ', ' + S.threads + ' threads, ' +
      S.wall_time_s.toFixed(1) + ' s wall. Success: ' + S.success_criterion +
      '. Green: success, red: failure.';
  var tbl = document.getElementById('summary');
  ['success_rate', 'successes', 'errors', 'diverged', 'runs_with_fallback', 'final_error_m',
   'max_tilt_deg', 'max_rotor_force_n', 'solve_median_us', 'solve_max_us', 'saturation_time_s',
   'dispersions', 'runs_per_s'].forEach(function (k) {
    var v = S[k], row = tbl.insertRow();
    row.insertCell().textContent = k;
    row.insertCell().textContent =
        (typeof v === 'number') ? String(Math.round(v * 1e6) / 1e6) : JSON.stringify(v);
  });
  var colors = R.success.map(function (s) { return s ? '#2ca02c' : '#d62728'; });
  var plots = [];
  function div(parent) {
    var d = document.createElement('div');
    d.className = 'fig';
    document.getElementById(parent).appendChild(d);
    return d;
  }
  function hist(key, label, limit) {
    var shapes = limit === undefined ? [] : [{ type: 'line', x0: limit, x1: limit, y0: 0, y1: 1,
        yref: 'paper', line: { color: '#d62728', dash: 'dash' } }];
    plots.push(Plotly.newPlot(div('hists'), [{ type: 'histogram', x: R[key],
        marker: { color: '#1f77b4' } }], { title: { text: label }, shapes: shapes,
        xaxis: { title: { text: label } }, yaxis: { title: { text: 'runs' } },
        margin: { t: 40, r: 20, b: 45, l: 55 } }, cfg));
  }
  function scatter(xk, xl, yk, yl) {
    plots.push(Plotly.newPlot(div('scatters'), [{ type: 'scatter', mode: 'markers', x: R[xk],
        y: R[yk], text: R.run.map(function (r) { return 'run ' + r; }),
        marker: { color: colors, size: 5 } }], { title: { text: yl + ' vs ' + xl },
        xaxis: { title: { text: xl } }, yaxis: { title: { text: yl } },
        margin: { t: 40, r: 20, b: 45, l: 60 } }, cfg));
  }
  var crit = S.success_criterion.match(/< ([0-9.eE+-]+) m/);
  hist('final_error_m', 'final position error [m]', crit ? Number(crit[1]) : undefined);
  hist('max_tilt_deg', 'peak tilt [deg]');
  hist('max_rotor_force_n', 'peak rotor force [N]');
  hist('solve_max_us', 'max solve time per run [µs]');
  hist('mass_kg', 'true mass [kg]');
  hist('wind_n', 'wind force [N]');
  scatter('mass_kg', 'true mass [kg]', 'final_error_m', 'final error [m]');
  scatter('wind_n', 'wind force [N]', 'final_error_m', 'final error [m]');
  scatter('ixx_kgm2', 'true Ixx [kg m²]', 'max_tilt_deg', 'peak tilt [deg]');
  scatter('wind_n', 'wind force [N]', 'max_tilt_deg', 'peak tilt [deg]');
  scatter('mass_kg', 'true mass [kg]', 'max_rotor_force_n', 'peak rotor force [N]');
  scatter('dp0_m', '|initial position offset| [m]', 'final_error_m', 'final error [m]');
  Promise.all(plots).then(function () {
    document.getElementById('check').textContent = 'runs=' + R.run.length + ' errors=' +
        window.quadgncErrors + ' plots=' + document.querySelectorAll('.js-plotly-plot').length;
  }, function (e) {
    window.quadgncErrors++;
    document.getElementById('check').textContent = 'errors=' + window.quadgncErrors +
        ' failure=' + String(e);
  });
})();)html";

}  // namespace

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
                    .extra_style = kCampaignStyle,
                    .body = kCampaignBody,
                    .data = data,
                    .script = kCampaignScript},
                   plotly_js_path);
}

}  // namespace quadgnc::app
