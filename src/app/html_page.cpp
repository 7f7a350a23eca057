#include "html_page.hpp"

#include <cmath>
#include <fstream>
#include <sstream>

#include "quadgnc/error.hpp"

namespace quadgnc::app::html {
namespace {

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

std::string html_escape(const std::string& text) {
  std::string out;
  for (const char c : text) {
    switch (c) {
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '&':
        out += "&amp;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

constexpr const char* kStyle = R"css(
body { font-family: system-ui, sans-serif; margin: 1em 2em; color: #222; }
h1 { font-size: 1.4em; margin-bottom: 0.2em; }
.sub { color: #666; margin-top: 0; }
.fig { width: 100%; max-width: 1100px; height: 620px; margin: 1em 0; }
.fig.small { height: 380px; }
.fig.tall { height: 700px; }
table { border-collapse: collapse; font-size: 0.9em; }
td, th { padding: 1px 10px; border-bottom: 1px solid #eee; text-align: left; }
td:first-child { color: #555; }
#check { color: #888; font-size: 0.8em; }
)css";

// Plot helpers every page uses (window.QG): subplot axis names, a column of
// subplots sharing t, a dashed horizontal limit line (null when the limit is
// infinite, so pages can pass bounds through unfiltered).
constexpr const char* kCommonJs = R"js(
window.QG = (function () {
  var BOUND = '#d62728';
  function ax(i) { return i === 0 ? '' : String(i + 1); }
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
  function hline(t0, t1, val, name, i, color) {
    if (val === null || val === undefined || !isFinite(val)) return null;
    return { x: [t0, t1], y: [val, val], name: name, mode: 'lines', xaxis: 'x' + ax(i),
             yaxis: 'y' + ax(i), legendgroup: name, showlegend: false,
             line: { dash: 'dash', color: color || BOUND, width: 1.5 } };
  }
  return { ax: ax, grid: grid, hline: hline, BOUND: BOUND,
           AX: ['x (north)', 'y (west)', 'z (up)'],
           cfg: { responsive: true, displaylogo: false } };
})();
)js";

}  // namespace

nlohmann::json finite_or_null(double v) {
  return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr);
}

void write_page(const std::string& path, const Page& page, const std::string& plotly_js_path) {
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
  std::ofstream out(path, std::ios::binary);
  if (!out) throw InputError("--out", "cannot write '" + path + "'");
  // onerror is installed before plotly so that any script error is counted.
  out << "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>"
      << html_escape(page.title) << "</title>\n<style>" << kStyle << page.extra_style
      << "</style>\n<script>window.quadgncErrors = 0; window.onerror = function () { "
         "window.quadgncErrors++; };</script>\n<script>\n"
      << lib.str() << "\n</script>\n</head>\n<body>\n"
      << page.body << "\n<script type=\"application/json\" id=\"data\">\n"
      << script_safe(page.data.dump()) << "\n</script>\n<script>\n"
      << kCommonJs << page.script << "\n</script>\n</body>\n</html>\n";
  if (!out) throw InputError("--out", "failed while writing '" + path + "'");
}

}  // namespace quadgnc::app::html
