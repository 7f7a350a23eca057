#include "quadgnc/sim/wrench_schedule.hpp"

#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <string_view>

#include "quadgnc/error.hpp"
#include "quadgnc/sim/simulator.hpp"

namespace quadgnc::sim {

namespace {

constexpr std::array<std::string_view, 7> kColumns = {"t", "fx", "fy", "fz", "tx", "ty", "tz"};

std::string trim(std::string_view s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string_view::npos) return {};
  const auto e = s.find_last_not_of(" \t\r");
  return std::string(s.substr(b, e - b + 1));
}

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> out;
  std::size_t start = 0;
  while (true) {
    const auto comma = line.find(',', start);
    out.push_back(trim(std::string_view(line).substr(start, comma - start)));
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return out;
}

std::string where(const std::string& source, long line, std::string_view column = {}) {
  std::string w = source + " line " + std::to_string(line);
  if (!column.empty()) w += ", column " + std::string(column);
  return w;
}

}  // namespace

WrenchSchedule WrenchSchedule::parse(std::istream& in, const std::string& source) {
  std::string line;
  long line_no = 0;
  std::array<int, 7> index{};
  index.fill(-1);
  std::size_t field_count = 0;
  bool have_header = false;
  std::vector<WrenchSample> rows;
  while (std::getline(in, line)) {
    ++line_no;
    const std::string t = trim(line);
    if (t.empty() || t.front() == '#') continue;
    const std::vector<std::string> fields = split(t);
    if (!have_header) {
      field_count = fields.size();
      for (std::size_t j = 0; j < fields.size(); ++j) {
        const auto it = std::find(kColumns.begin(), kColumns.end(), fields[j]);
        if (it == kColumns.end()) continue;
        const auto c = static_cast<std::size_t>(it - kColumns.begin());
        if (index[c] >= 0) {
          throw InputError(where(source, line_no, fields[j]), "duplicated header column");
        }
        index[c] = static_cast<int>(j);
      }
      for (std::size_t c = 0; c < kColumns.size(); ++c) {
        if (index[c] < 0) {
          throw InputError(where(source, line_no), "header is missing column '" +
                                                       std::string(kColumns[c]) +
                                                       "' (need t,fx,fy,fz,tx,ty,tz)");
        }
      }
      have_header = true;
      continue;
    }
    if (fields.size() != field_count) {
      throw InputError(where(source, line_no), "expected " + std::to_string(field_count) +
                                                   " fields as in the header, got " +
                                                   std::to_string(fields.size()));
    }
    std::array<double, 7> v{};
    for (std::size_t c = 0; c < kColumns.size(); ++c) {
      const std::string& text = fields[static_cast<std::size_t>(index[c])];
      char* end = nullptr;
      errno = 0;
      const double x = text.empty() ? 0.0 : std::strtod(text.c_str(), &end);
      if (text.empty() || end != text.c_str() + text.size()) {
        throw InputError(where(source, line_no, kColumns[c]), "not a number ('" + text + "')");
      }
      if (!std::isfinite(x)) {
        throw InputError(where(source, line_no, kColumns[c]),
                         "must be finite (got '" + text + "')");
      }
      v[c] = x;
    }
    if (!rows.empty() && !(v[0] > rows.back().t_s)) {
      throw InputError(where(source, line_no, "t"), "time must be strictly increasing (" +
                                                        fields[static_cast<std::size_t>(index[0])] +
                                                        " after " +
                                                        std::to_string(rows.back().t_s) + ")");
    }
    rows.push_back({v[0], Eigen::Vector3d(v[1], v[2], v[3]), Eigen::Vector3d(v[4], v[5], v[6])});
  }
  if (!have_header) throw InputError(source, "empty file (no header and no data rows)");
  if (rows.empty()) throw InputError(source, "no data rows after the header");
  return WrenchSchedule(std::move(rows));
}

WrenchSchedule::WrenchSchedule(std::vector<WrenchSample> samples) : samples_(std::move(samples)) {
  if (samples_.empty()) throw InputError("wrench_schedule", "needs at least one sample");
  for (std::size_t i = 0; i < samples_.size(); ++i) {
    const auto& s = samples_[i];
    if (!std::isfinite(s.t_s) || !s.force_body_N.allFinite() || !s.torque_body_Nm.allFinite()) {
      throw InputError("wrench_schedule[" + std::to_string(i) + "]", "must be finite");
    }
    if (i > 0 && !(s.t_s > samples_[i - 1].t_s)) {
      throw InputError("wrench_schedule[" + std::to_string(i) + "].t_s",
                       "time must be strictly increasing");
    }
  }
}

const WrenchSample& WrenchSchedule::at(double t_s) const {
  const auto it = std::upper_bound(samples_.begin(), samples_.end(), t_s,
                                   [](double t, const WrenchSample& s) { return t < s.t_s; });
  return it == samples_.begin() ? *it : *(it - 1);
}

void replay(Simulator& sim, const WrenchSchedule& schedule, const ReplayConfig& o,
            const std::function<void(const Simulator&)>& on_output) {
  if (!std::isfinite(o.extra_duration_s) || o.extra_duration_s < 0.0) {
    throw InputError("replay.extra_duration_s", "must be finite and >= 0");
  }
  const double dt = sim.dt_s();
  const double ratio = o.output_period_s / dt;
  const long every = std::lround(ratio);
  if (!std::isfinite(ratio) || every < 1 || std::abs(ratio - static_cast<double>(every)) > 1e-9) {
    throw InputError(
        "replay.output_period_s",
        "must be a positive whole number of simulation steps (dt = " + std::to_string(dt) + " s)");
  }
  const double t0 = schedule.start_s();
  const double t_end = schedule.end_s() + o.extra_duration_s;
  const long steps = std::lround((t_end - t0) / dt);
  sim.reset(sim.state(), sim.rotor_forces_N(), t0);
  on_output(sim);
  const auto& rows = schedule.samples();
  std::size_t row = 0;
  for (long k = 0; k < steps; ++k) {
    const double t = t0 + static_cast<double>(k) * dt;
    while (row + 1 < rows.size() && rows[row + 1].t_s <= t + 1e-9 * dt) ++row;
    sim.step_wrench(rows[row].force_body_N, rows[row].torque_body_Nm);
    if ((k + 1) % every == 0 || k + 1 == steps) on_output(sim);
  }
}

}  // namespace quadgnc::sim
