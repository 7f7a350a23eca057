#include "quadgnc/guidance/standard_problems.hpp"

#include <cmath>
#include <numbers>

#include "quadgnc/error.hpp"

namespace quadgnc::guidance {

std::vector<std::string> StandardProblem::Names() {
  return {"tbvp-thesis-N150",     "tracking-thesis-N150", "tracking-thesis-N150-P10",
          "tracking-figure8-N30", "tracking-figure8-N10", "tbvp-tilt-N150"};
}

StandardProblem::StandardProblem(const std::string& name) : name_(name) {
  if (name == "tbvp-thesis-N150" || name == "tbvp-tilt-N150") {
    kind_ = Kind::kTbvp;
    initial_ = make_formulation(
        name == "tbvp-thesis-N150" ? MpcPreset::kThesisTbvp : MpcPreset::kTilt, 150);
    initial_.p_target_m = {10.0, 10.0, 10.0};
  } else if (name == "tracking-thesis-N150" || name == "tracking-thesis-N150-P10") {
    kind_ = Kind::kStep;
    initial_ = make_formulation(MpcPreset::kThesisTracking, 150);
    if (name == "tracking-thesis-N150-P10") initial_.control_horizon = 10;
  } else if (name == "tracking-figure8-N30" || name == "tracking-figure8-N10") {
    kind_ = Kind::kFigure8;
    initial_ =
        make_formulation(MpcPreset::kThesisTracking, name == "tracking-figure8-N30" ? 30 : 10);
    initial_.p0_m = {0.0, 0.0, 2.0};
  } else {
    throw InputError("problem", "unknown standard problem \"" + name + "\"");
  }
  sample_references(initial_);
}

void StandardProblem::sample_references(MpcFormulation& f) const {
  if (kind_ == Kind::kTbvp) return;
  const int N = f.horizon;
  const double w = 2.0 * std::numbers::pi / 20.0;
  for (int k = 0; k <= N; ++k) {
    const double t = f.t0_s + k * f.Ts_s;
    if (kind_ == Kind::kStep) {
      // t_k < 3 s, decided on the sample index to avoid rounding at 3 s.
      const bool before = std::llround(t / f.Ts_s) < std::llround(3.0 / f.Ts_s);
      f.pref_m[k] = before ? Eigen::Vector3d::Zero() : Eigen::Vector3d(10.0, 10.0, 10.0);
      f.vref_mps[k].setZero();
    } else {
      const double s = std::sin(w * t), c = std::cos(w * t);
      f.pref_m[k] = {4.0 * s, 4.0 * s * c, 2.0};
      f.vref_mps[k] = {4.0 * w * c, 4.0 * w * (c * c - s * s), 0.0};
    }
    if (k < N) f.aref_mps2[k].setZero();
  }
}

bool StandardProblem::advance(MpcFormulation& f, const Eigen::Vector3d& a0) const {
  const double T = f.Ts_s;
  f.p0_m += T * f.v0_mps + 0.5 * T * T * a0;
  f.v0_mps += T * a0;
  f.a_prev_mps2 = a0;
  f.t0_s += T;
  if (kind_ == Kind::kTbvp) {
    if (f.horizon <= 1) return false;
    f.horizon -= 1;
    return true;
  }
  sample_references(f);
  return true;
}

}  // namespace quadgnc::guidance
