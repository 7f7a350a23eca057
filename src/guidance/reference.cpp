#include "quadgnc/guidance/reference.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <numbers>
#include <sstream>

#include "quadgnc/error.hpp"

namespace quadgnc::guidance {

ReferenceTrajectory ReferenceTrajectory::hold(const Eigen::Vector3d& position_m) {
  return step(position_m, 0.0, position_m);
}

ReferenceTrajectory ReferenceTrajectory::step(const Eigen::Vector3d& initial_m, double time_s,
                                              const Eigen::Vector3d& position_m) {
  if (!std::isfinite(time_s)) throw InputError("reference.time_s", "must be finite");
  if (!initial_m.allFinite()) throw InputError("initial.position_m", "must be finite");
  if (!position_m.allFinite()) throw InputError("reference.position_m", "must be finite");
  ReferenceTrajectory r;
  r.type_ = Type::kStep;
  r.initial_m_ = initial_m;
  r.final_m_ = position_m;
  r.step_time_s_ = time_s;
  return r;
}

ReferenceTrajectory ReferenceTrajectory::waypoints(std::vector<double> times_s,
                                                   std::vector<Eigen::Vector3d> positions_m) {
  if (times_s.empty()) throw InputError("reference.times_s", "needs at least one waypoint");
  if (times_s.size() != positions_m.size()) {
    throw InputError("reference.positions_m", "must have as many points as reference.times_s (" +
                                                  std::to_string(times_s.size()) + ")");
  }
  for (std::size_t i = 0; i < times_s.size(); ++i) {
    if (!std::isfinite(times_s[i])) throw InputError("reference.times_s", "must be finite");
    if (!positions_m[i].allFinite()) throw InputError("reference.positions_m", "must be finite");
    if (i > 0 && !(times_s[i] > times_s[i - 1])) {
      throw InputError("reference.times_s",
                       "must be strictly increasing (element " + std::to_string(i) + ")");
    }
  }
  ReferenceTrajectory r;
  r.type_ = Type::kWaypoints;
  r.times_s_ = std::move(times_s);
  r.points_m_ = std::move(positions_m);
  return r;
}

ReferenceTrajectory ReferenceTrajectory::figure8(const Eigen::Vector3d& center_m,
                                                 double amplitude_m, double period_s) {
  if (!center_m.allFinite()) throw InputError("reference.center_m", "must be finite");
  if (!std::isfinite(amplitude_m) || amplitude_m < 0.0) {
    throw InputError("reference.amplitude_m", "must be finite and non-negative");
  }
  if (!std::isfinite(period_s) || !(period_s > 0.0)) {
    throw InputError("reference.period_s", "must be positive and finite");
  }
  ReferenceTrajectory r;
  r.type_ = Type::kFigure8;
  r.center_m_ = center_m;
  r.amplitude_m_ = amplitude_m;
  r.omega_radps_ = 2.0 * std::numbers::pi / period_s;
  return r;
}

ReferenceTrajectory ReferenceTrajectory::from_csv(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError("reference.file", "cannot open '" + path + "'");
  std::string line;
  int line_no = 0;
  std::vector<double> times;
  std::vector<Eigen::Vector3d> points;
  bool header = false;
  while (std::getline(in, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.find_first_not_of(" \t") == std::string::npos) continue;
    const std::string where = path + ":" + std::to_string(line_no);
    if (!header) {
      std::string compact;
      for (char c : line) {
        if (c != ' ' && c != '\t') compact += c;
      }
      if (compact != "t,x,y,z") {
        throw InputError(where, "the header must be 't,x,y,z', got '" + line + "'");
      }
      header = true;
      continue;
    }
    std::stringstream ss(line);
    std::string cell;
    double v[4];
    int n = 0;
    while (std::getline(ss, cell, ',')) {
      if (n >= 4) throw InputError(where, "expected 4 columns t,x,y,z");
      try {
        std::size_t used = 0;
        v[n] = std::stod(cell, &used);
        if (cell.find_first_not_of(" \t", used) != std::string::npos)
          throw std::invalid_argument("");
      } catch (const std::exception&) {
        throw InputError(where,
                         "column " + std::to_string(n + 1) + " is not a number: '" + cell + "'");
      }
      if (!std::isfinite(v[n])) {
        throw InputError(where, "column " + std::to_string(n + 1) + " must be finite");
      }
      ++n;
    }
    if (n != 4) throw InputError(where, "expected 4 columns t,x,y,z, got " + std::to_string(n));
    if (!times.empty() && !(v[0] > times.back())) {
      throw InputError(where, "time must be strictly increasing");
    }
    times.push_back(v[0]);
    points.emplace_back(v[1], v[2], v[3]);
  }
  if (!header) throw InputError(path, "empty file: expected the header 't,x,y,z'");
  if (times.empty()) throw InputError(path, "no data rows after the header");
  return waypoints(std::move(times), std::move(points));
}

model::ReferenceSample ReferenceTrajectory::evaluate(double t_s) const noexcept {
  model::ReferenceSample s;
  switch (type_) {
    case Type::kStep:
      s.p_local = t_s < step_time_s_ ? initial_m_ : final_m_;
      break;
    case Type::kWaypoints: {
      if (t_s <= times_s_.front()) {
        s.p_local = points_m_.front();
      } else if (t_s >= times_s_.back()) {
        s.p_local = points_m_.back();
      } else {
        const auto it = std::upper_bound(times_s_.begin(), times_s_.end(), t_s);
        const auto i = static_cast<std::size_t>(it - times_s_.begin());
        const double t0 = times_s_[i - 1];
        const double t1 = times_s_[i];
        const Eigen::Vector3d slope = (points_m_[i] - points_m_[i - 1]) / (t1 - t0);
        s.p_local = points_m_[i - 1] + slope * (t_s - t0);
        s.v_local = slope;
      }
      break;
    }
    case Type::kFigure8: {
      const double w = omega_radps_;
      const double A = amplitude_m_;
      const double sn = std::sin(w * t_s);
      const double cs = std::cos(w * t_s);
      // y = A sin wt cos wt = (A/2) sin 2wt
      s.p_local = center_m_ + Eigen::Vector3d(A * sn, A * sn * cs, 0.0);
      s.v_local = Eigen::Vector3d(A * w * cs, A * w * std::cos(2.0 * w * t_s), 0.0);
      s.a_local = Eigen::Vector3d(-A * w * w * sn, -2.0 * A * w * w * std::sin(2.0 * w * t_s), 0.0);
      break;
    }
  }
  return s;
}

Eigen::Vector3d ReferenceTrajectory::final_position_m() const noexcept {
  switch (type_) {
    case Type::kStep:
      return final_m_;
    case Type::kWaypoints:
      return points_m_.back();
    case Type::kFigure8:
      return center_m_;
  }
  return final_m_;
}

}  // namespace quadgnc::guidance
