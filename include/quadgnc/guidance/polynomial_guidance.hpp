#pragma once
// Polynomial guidance in the loop (thesis 6.1, algorithm 1): one plan from
// the state at departure to the target in hover, with the free final time of
// polynomial.hpp (or a fixed one when the arrival time is given), then the
// profile is flown open loop as the reference the controller tracks.
#include <optional>

#include "quadgnc/guidance/guidance.hpp"
#include "quadgnc/guidance/polynomial.hpp"

namespace quadgnc::guidance {

struct PolynomialGuidanceConfig {
  Eigen::Vector3d target_m = Eigen::Vector3d::Zero();
  double departure_time_s = 0.0;
  /// If set, t_f = arrival - departure (the search interval collapses to it).
  std::optional<double> arrival_time_s;
  PolynomialConfig options;
  double yaw_rad = 0.0;
};

class PolynomialGuidance final : public Guidance {
 public:
  /// Throws InputError naming "target.arrival_time_s" when arrival <= departure.
  explicit PolynomialGuidance(const PolynomialGuidanceConfig& config);

  [[nodiscard]] std::string_view method() const noexcept override { return "polynomial"; }
  GuidanceStep update(const GuidanceInput& in) override;
  [[nodiscard]] model::ReferenceSample reference_at(double t_s) const noexcept override;

  /// The plan, once made (at the first update at or after departure).
  [[nodiscard]] const std::optional<PolynomialPlan>& plan() const noexcept { return plan_; }
  /// Plans from `in` immediately (used by `quadgnc plan`).
  const PolynomialPlan& make_plan(const GuidanceInput& in);

 private:
  PolynomialGuidanceConfig config_;
  std::optional<PolynomialPlan> plan_;
  double plan_start_s_ = 0.0;
  Eigen::Vector3d hold_m_ = Eigen::Vector3d::Zero();
  bool holding_initialised_ = false;
};

}  // namespace quadgnc::guidance
