#include "quadgnc/app/report.hpp"

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "quadgnc/app/flight_output.hpp"
#include "quadgnc/error.hpp"

#ifndef QUADGNC_PLOTLY_JS
#define QUADGNC_PLOTLY_JS "report/node_modules/plotly.js-dist-min/plotly.min.js"
#endif

namespace quadgnc::app {
namespace {

using nlohmann::json;

json finite_or_null(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

json vec_or_null(const Eigen::Vector3d& v) {
  return json::array({finite_or_null(v.x()), finite_or_null(v.y()), finite_or_null(v.z())});
}

/// Three per-axis series [[x...], [y...], [z...]] of a vector member.
template <class Get>
json axes(const std::vector<flight::SampleRecord>& samples, Get get) {
  json out = json::array({json::array(), json::array(), json::array()});
  for (const auto& s : samples) {
    const Eigen::Vector3d v = get(s);
    for (int i = 0; i < 3; ++i) out[i].push_back(finite_or_null(v[i]));
  }
  return out;
}

template <class Get>
json series(const std::vector<flight::SampleRecord>& samples, Get get) {
  json out = json::array();
  for (const auto& s : samples) out.push_back(finite_or_null(get(s)));
  return out;
}

/// JSON text safe inside <script>: "</" cannot end the element.
std::string script_safe(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (std::size_t i = 0; i < text.size(); ++i) {
    out += text[i];
    if (text[i] == '<' && i + 1 < text.size() && text[i + 1] == '/') out += '\\';
  }
  return out;
}

// The page: summary table, one div per figure, then the plotting script.
constexpr const char* kHead = R"html(<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>quadgnc flight report</title>
<style>
body { font-family: system-ui, sans-serif; margin: 1em 2em; color: #222; }
h1 { font-size: 1.4em; margin-bottom: 0.2em; }
.sub { color: #666; margin-top: 0; }
.fig { width: 100%; max-width: 1100px; height: 620px; margin: 1em 0; }
.fig.small { height: 380px; }
.fig.tall { height: 700px; }
table { border-collapse: collapse; font-size: 0.9em; }
td { padding: 1px 10px; border-bottom: 1px solid #eee; }
td:first-child { color: #555; }
#check { color: #888; font-size: 0.8em; }
</style>
<script>window.quadgncErrors = 0; window.onerror = function () { window.quadgncErrors++; };</script>
<script>
)html";

constexpr const char* kBody = R"html(
</script>
</head>
<body>
<h1 id="title">quadgnc flight report</h1>
<p class="sub" id="subtitle"></p>
<table id="summary"></table>
<div id="traj3d" class="fig tall"></div>
<div id="position" class="fig"></div>
<div id="velocity" class="fig"></div>
<div id="acceleration" class="fig"></div>
<div id="attitude" class="fig"></div>
<div id="thrust" class="fig small"></div>
<div id="torques" class="fig"></div>
<div id="rotors" class="fig small"></div>
<div id="solve" class="fig small"></div>
<pre id="check">pending</pre>
<script type="application/json" id="data">
)html";

constexpr const char* kScript = R"html(
</script>
<script>
(function () {
  var D = JSON.parse(document.getElementById('data').textContent);
  var t = D.t, AX = ['x (north)', 'y (west)', 'z (up)'];
  var C = { flown: '#1f77b4', ref: '#ff7f0e', bound: '#d62728', limit: '#9467bd',
            emc: '#2ca02c' };
  var cfg = { responsive: true, displaylogo: false };
  document.getElementById('title').textContent = 'quadgnc flight report: ' + D.name;
  document.getElementById('subtitle').textContent =
      'method ' + D.method + ', ' + t.length + ' samples of ' + D.limits.sample_time_s +
      ' s; local frame x north, y west, z up. Dashed red: guidance bounds / vehicle limits.';
  var tbl = document.getElementById('summary');
  Object.keys(D.summary).forEach(function (k) {
    var v = D.summary[k];
    var row = tbl.insertRow();
    row.insertCell().textContent = k;
    row.insertCell().textContent =
        (typeof v === 'number') ? String(Math.round(v * 1e6) / 1e6) : JSON.stringify(v);
  });
  function ax(i) { return i === 0 ? '' : String(i + 1); }
  function hline(val, name, i, color) {
    if (val === null || val === undefined || !isFinite(val)) return null;
    return { x: [t[0], t[t.length - 1]], y: [val, val], name: name, mode: 'lines',
             xaxis: 'x' + ax(i), yaxis: 'y' + ax(i), legendgroup: name, showlegend: false,
             line: { dash: 'dash', color: color || C.bound, width: 1.5 } };
  }
  function grid(rows, title, ylabels) {
    var L = { title: { text: title }, grid: { rows: rows, columns: 1, pattern: 'independent' },
              margin: { t: 50, r: 20, b: 45, l: 70 }, legend: { orientation: 'h', y: -0.08 } };
    for (var i = 0; i < rows; ++i) {
      L['yaxis' + ax(i)] = { title: { text: ylabels[i] } };
      L['xaxis' + ax(i)] = { matches: i ? 'x' : undefined };
    }
    L['xaxis' + ax(rows - 1)].title = { text: 't [s]' };
    return L;
  }
  function perAxis(id, title, unit, flown, ref, lo, hi, refName, extra, extraName) {
    var tr = [];
    for (var i = 0; i < 3; ++i) {
      if (extra) {  // own right-hand axis: the bounds would flatten it
        tr.push({ x: t, y: extra[i], name: extraName, mode: 'lines', xaxis: 'x' + ax(i),
                  yaxis: 'y' + (i + 4), legendgroup: 'extra', showlegend: i === 0,
                  line: { color: C.emc, width: 1.5 } });
      }
      tr.push({ x: t, y: flown[i], name: 'flown', mode: 'lines', xaxis: 'x' + ax(i),
                yaxis: 'y' + ax(i), legendgroup: 'flown', showlegend: i === 0,
                line: { color: C.flown } });
      tr.push({ x: t, y: ref[i], name: refName, mode: 'lines', xaxis: 'x' + ax(i),
                yaxis: 'y' + ax(i), legendgroup: 'ref', showlegend: i === 0,
                line: { color: C.ref, dash: 'dot' } });
      [hline(lo ? lo[i] : null, 'bound', i), hline(hi ? hi[i] : null, 'bound', i)]
          .forEach(function (b) { if (b) tr.push(b); });
    }
    var L = grid(3, title, AX.map(function (a) { return a + ' [' + unit + ']'; }));
    if (extra) {
      L.margin.r = 70;
      for (var j = 0; j < 3; ++j) {
        L['yaxis' + (j + 4)] = { overlaying: 'y' + ax(j), side: 'right', showgrid: false,
                                 zeroline: false, color: C.emc,
                                 title: { text: extraName + ' [' + unit + ']' } };
      }
    }
    return Plotly.newPlot(id, tr, L, cfg);
  }
  var B = D.bounds, Lm = D.limits, plots = [];

  // 3D trajectory: trace 0 is the flown path (read back by the check line).
  var tr3 = [
    { type: 'scatter3d', mode: 'lines', name: 'flown', x: D.p[0], y: D.p[1], z: D.p[2],
      line: { color: C.flown, width: 5 } },
    { type: 'scatter3d', mode: 'lines', name: 'reference', x: D.p_ref[0], y: D.p_ref[1],
      z: D.p_ref[2], line: { color: C.ref, width: 3, dash: 'dash' } },
    { type: 'scatter3d', mode: 'markers', name: 'start', x: [D.p[0][0]], y: [D.p[1][0]],
      z: [D.p[2][0]], marker: { color: 'green', size: 5 } }
  ];
  if (D.target) {
    tr3.push({ type: 'scatter3d', mode: 'markers', name: 'target', x: [D.target[0]],
               y: [D.target[1]], z: [D.target[2]],
               marker: { color: C.bound, size: 6, symbol: 'diamond' } });
  }
  plots.push(Plotly.newPlot('traj3d', tr3, {
    title: { text: '3D trajectory (drag to rotate)' }, margin: { t: 40, l: 0, r: 0, b: 0 },
    scene: { xaxis: { title: { text: 'x north [m]' } }, yaxis: { title: { text: 'y west [m]' } },
             zaxis: { title: { text: 'z up [m]' } }, aspectmode: 'data',
             camera: { eye: { x: 1.9, y: -1.1, z: 0.7 } } } }, cfg));

  plots.push(perAxis('position', 'Position vs reference', 'm', D.p, D.p_ref, B.position_min_m,
                     B.position_max_m, 'reference'));
  var vneg = B.velocity_max_mps.map(function (v) { return v === null ? null : -v; });
  plots.push(perAxis('velocity', 'Velocity vs reference', 'm/s', D.v, D.v_ref, vneg,
                     B.velocity_max_mps, 'reference'));
  plots.push(perAxis('acceleration',
                     D.summary.disturbance_estimation
                         ? 'Acceleration: flown (sample mean) vs commanded a_0; EMC D_hat (right)'
                         : 'Acceleration: flown (mean over each sample) vs commanded a_0',
                     'm/s²', D.a,
                     D.a_ref, B.accel_min_mps2, B.accel_max_mps2, 'commanded',
                     D.summary.disturbance_estimation ? D.d_hat : null, 'EMC D_hat'));

  // Roll, pitch (with references and +-tilt_max), tilt.
  var att = [], names = ['roll', 'pitch', 'tilt'];
  var fl = [D.roll, D.pitch, D.tilt], rf = [D.roll_ref, D.pitch_ref, null];
  for (var i = 0; i < 3; ++i) {
    att.push({ x: t, y: fl[i], name: 'flown', mode: 'lines', xaxis: 'x' + ax(i),
               yaxis: 'y' + ax(i), legendgroup: 'flown', showlegend: i === 0,
               line: { color: C.flown } });
    if (rf[i]) {
      att.push({ x: t, y: rf[i], name: 'reference', mode: 'lines', xaxis: 'x' + ax(i),
                 yaxis: 'y' + ax(i), legendgroup: 'ref', showlegend: i === 0,
                 line: { color: C.ref, dash: 'dot' } });
    }
    [hline(Lm.tilt_max_deg, 'tilt_max', i), i < 2 ? hline(-Lm.tilt_max_deg, 'tilt_max', i) : null]
        .forEach(function (b) { if (b) att.push(b); });
  }
  plots.push(Plotly.newPlot('attitude', att,
                            grid(3, 'Attitude (thesis eq. 5.12) and tilt limit',
                                 ['roll [deg]', 'pitch [deg]', 'tilt [deg]']), cfg));

  var th = [{ x: t, y: D.thrust, name: 'total thrust', mode: 'lines', line: { color: C.flown } }];
  [hline(Lm.thrust_min_n, 'controller thrust_min', 0, C.limit),
   hline(Lm.thrust_max_n, 'controller thrust_max', 0, C.limit),
   hline(Lm.vehicle_thrust_max_n, 'n x rotor_force_max', 0)].forEach(function (b) {
    if (b) { b.showlegend = true; th.push(b); }
  });
  plots.push(Plotly.newPlot('thrust', th, { title: { text: 'Total thrust' },
    yaxis: { title: { text: 'thrust [N]' } }, xaxis: { title: { text: 't [s]' } },
    margin: { t: 50, r: 20, b: 45, l: 70 } }, cfg));

  var tq = [];
  for (var j = 0; j < 3; ++j) {
    tq.push({ x: t, y: D.tau[j], name: 'tau_' + 'xyz'[j], mode: 'lines', xaxis: 'x' + ax(j),
              yaxis: 'y' + ax(j), showlegend: false, line: { color: C.flown } });
  }
  if (D.summary.disturbance_estimation) {
    tq.push({ x: t, y: D.d_hat_yaw_torque, name: 'EMC yaw torque disturbance I_zz D_psi',
              mode: 'lines', xaxis: 'x3', yaxis: 'y3', line: { color: C.emc } });
  }
  plots.push(Plotly.newPlot('torques', tq, grid(3, 'Body torques',
                            ['tau_x [N m]', 'tau_y [N m]', 'tau_z [N m]']), cfg));

  var rt = D.f.map(function (f, k) {
    return { x: t, y: f, name: 'f' + (k + 1), mode: 'lines' };
  });
  [hline(Lm.rotor_force_min_n, 'rotor_force_min', 0),
   hline(Lm.rotor_force_max_n, 'rotor_force_max', 0)].forEach(function (b) {
    if (b) { b.showlegend = true; rt.push(b); }
  });
  plots.push(Plotly.newPlot('rotors', rt, { title: { text: 'Rotor forces' },
    yaxis: { title: { text: 'force [N]' } }, xaxis: { title: { text: 't [s]' } },
    margin: { t: 50, r: 20, b: 45, l: 70 } }, cfg));

  var st = [{ x: t, y: D.solve_time_us, name: 'solve time', mode: 'lines+markers',
              marker: { size: 3 }, line: { color: C.flown } }];
  [hline(Lm.sample_time_us, 'sample time Ts', 0),
   Lm.solver_time_limit_us > 0 ? hline(Lm.solver_time_limit_us, 'solver budget', 0, C.limit)
                               : null].forEach(function (b) {
    if (b) { b.showlegend = true; st.push(b); }
  });
  plots.push(Plotly.newPlot('solve', st, { title: { text: 'Guidance solve time per step' },
    yaxis: { title: { text: 'solve time [µs]' }, type: 'log' },
    xaxis: { title: { text: 't [s]' } }, margin: { t: 50, r: 20, b: 45, l: 70 } }, cfg));

  function report(extra) {
    var gd = document.getElementById('traj3d'), tr = gd.data && gd.data[0];
    var n = tr ? tr.x.length : 0, fin = 'none';
    if (n > 0) {
      fin = [tr.x[n - 1], tr.y[n - 1], tr.z[n - 1]].map(function (v) {
        return Number(v).toFixed(3);
      }).join(',');
    }
    var drawn = document.querySelectorAll('.js-plotly-plot').length;
    document.getElementById('check').textContent = 'points=' + n + ' final=' + fin +
        ' errors=' + window.quadgncErrors + ' plots=' + drawn + (extra || '');
  }
  Promise.all(plots).then(function () { report(''); }, function (e) {
    window.quadgncErrors++;
    report(' failure=' + String(e));
  });
})();
</script>
</body>
</html>
)html";

/// The plotly.min.js text to inline (InputError("report") if missing).
std::string read_plotly(const std::string& plotly_js_path) {
  std::ifstream js(plotly_js_path, std::ios::binary);
  if (!js) {
    throw InputError("report", "plotly.js not found at '" + plotly_js_path +
                                   "': run scripts/install-deps.sh (npm ci in report/) or set "
                                   "QUADGNC_PLOTLY_JS to a plotly.min.js");
  }
  std::ostringstream lib;
  lib << js.rdbuf();
  if (lib.str().find("</script") != std::string::npos) {
    throw InputError("report",
                     "'" + plotly_js_path + "' contains '</script' and cannot be inlined");
  }
  return lib.str();
}

/// head, plotly, body, the data as JSON, script: one self-contained page.
void write_page(const std::string& path, const char* head, const std::string& plotly,
                const char* body, const json& data, const char* script) {
  std::ofstream out(path, std::ios::binary);
  if (!out) throw InputError("--out", "cannot write '" + path + "'");
  out << head << plotly << body << script_safe(data.dump()) << script;
  if (!out) throw InputError("--out", "failed while writing '" + path + "'");
}

// The campaign page: summary table, dispersion histograms and scatter plots.
constexpr const char* kCampaignHead = R"html(<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>quadgnc Monte-Carlo report</title>
<style>
body { font-family: system-ui, sans-serif; margin: 1em 2em; color: #222; }
h1 { font-size: 1.4em; margin-bottom: 0.2em; }
.sub { color: #666; margin-top: 0; }
.row { display: flex; flex-wrap: wrap; }
.fig { width: 540px; height: 380px; margin: 0.5em; }
table { border-collapse: collapse; font-size: 0.9em; }
td { padding: 1px 10px; border-bottom: 1px solid #eee; }
td:first-child { color: #555; }
#check { color: #888; font-size: 0.8em; }
</style>
<script>window.quadgncErrors = 0; window.onerror = function () { window.quadgncErrors++; };</script>
<script>
)html";

constexpr const char* kCampaignBody = R"html(
</script>
</head>
<body>
<h1 id="title">quadgnc Monte-Carlo report</h1>
<p class="sub" id="subtitle"></p>
<table id="summary"></table>
<h2>Distributions</h2>
<div class="row" id="hists"></div>
<h2>Outcome against the dispersions</h2>
<div class="row" id="scatters"></div>
<pre id="check">pending</pre>
<script type="application/json" id="data">
)html";

constexpr const char* kCampaignScript = R"html(
</script>
<script>
(function () {
  var D = JSON.parse(document.getElementById('data').textContent);
  var S = D.summary, R = D.runs, cfg = { responsive: true, displaylogo: false };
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
})();
</script>
</body>
</html>
)html";

}  // namespace

std::string default_plotly_js_path() {
  if (const char* env = std::getenv("QUADGNC_PLOTLY_JS"); env != nullptr && *env != '\0') {
    return env;
  }
  return QUADGNC_PLOTLY_JS;
}

json report_data(const flight::FlightConfig& config, const flight::FlightResult& result) {
  const auto& s = result.samples;
  const auto& b = config.guidance.bounds;
  const auto& pc = config.control.position;
  json d;
  d["name"] = result.summary.scenario.empty() ? config.name : result.summary.scenario;
  d["method"] = flight::to_string(config.guidance.method);
  d["t"] = series(s, [](const auto& r) { return r.t_s; });
  d["p"] = axes(s, [](const auto& r) { return r.p_local; });
  d["p_ref"] = axes(s, [](const auto& r) { return r.p_ref_local; });
  d["v"] = axes(s, [](const auto& r) { return r.v_local; });
  d["v_ref"] = axes(s, [](const auto& r) { return r.v_ref_local; });
  d["a"] = axes(s, [](const auto& r) { return r.a_local; });
  d["a_ref"] = axes(s, [](const auto& r) { return r.a_ref_local; });
  d["roll"] = series(s, [](const auto& r) { return r.roll_deg; });
  d["pitch"] = series(s, [](const auto& r) { return r.pitch_deg; });
  d["roll_ref"] = series(s, [](const auto& r) { return r.roll_ref_deg; });
  d["pitch_ref"] = series(s, [](const auto& r) { return r.pitch_ref_deg; });
  d["tilt"] = series(s, [](const auto& r) { return r.tilt_deg; });
  d["thrust"] = series(s, [](const auto& r) { return r.thrust_N; });
  d["tau"] = axes(s, [](const auto& r) { return r.torque_body_Nm; });
  d["d_hat"] = axes(s, [](const auto& r) { return r.disturbance_accel_local_mps2; });
  d["d_hat_yaw_torque"] = series(s, [](const auto& r) { return r.disturbance_yaw_torque_Nm; });
  d["solve_time_us"] = series(s, [](const auto& r) { return r.solve_time_us; });
  const int n = config.vehicle.rotor_count;
  json f = json::array();
  for (int i = 0; i < n; ++i) {
    f.push_back(series(
        s, [i](const auto& r) { return i < r.rotor_force_N.size() ? r.rotor_force_N[i] : 0.0; }));
  }
  d["f"] = f;
  d["bounds"] = {{"position_min_m", vec_or_null(b.position_min_m)},
                 {"position_max_m", vec_or_null(b.position_max_m)},
                 {"velocity_max_mps", vec_or_null(b.velocity_max_mps)},
                 {"accel_min_mps2", vec_or_null(b.accel_min_mps2)},
                 {"accel_max_mps2", vec_or_null(b.accel_max_mps2)}};
  constexpr double kDeg = 180.0 / 3.14159265358979323846;
  d["limits"] = {
      {"rotor_force_min_n", config.vehicle.rotor_force_min_N},
      {"rotor_force_max_n", config.vehicle.rotor_force_max_N},
      {"vehicle_thrust_max_n", n * config.vehicle.rotor_force_max_N},
      {"thrust_min_n", pc.thrust_min_N},
      {"thrust_max_n", pc.thrust_max_N},
      {"tilt_max_deg", pc.tilt_max_rad * kDeg},
      {"sample_time_s", config.simulation.sample_time_s},
      {"sample_time_us", config.simulation.sample_time_s * 1e6},
      {"solver_time_limit_us", config.guidance.mpc.solver_time_limit_us},
  };
  const bool has_target =
      config.target.given || config.guidance.method != flight::GuidanceMethod::kTracking;
  d["target"] = has_target ? vec_or_null(result.target_m) : json(nullptr);
  d["summary"] = summary_json(result);
  return d;
}

void write_report(const std::string& path, const flight::FlightConfig& config,
                  const flight::FlightResult& result, const std::string& plotly_js_path) {
  write_page(path, kHead, read_plotly(plotly_js_path), kBody, report_data(config, result), kScript);
}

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
  write_page(path, kCampaignHead, read_plotly(plotly_js_path), kCampaignBody, data,
             kCampaignScript);
}

}  // namespace quadgnc::app
