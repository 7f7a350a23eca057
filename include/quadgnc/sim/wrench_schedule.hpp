#pragma once
// A body-frame wrench schedule for open-loop replay (`quadgnc simulate
// --wrench FILE.csv`), and the replay loop.
//
// CSV format: a header line naming the columns t, fx, fy, fz, tx, ty, tz (any
// order; other columns are ignored; names are case-sensitive), then one row
// per sample: t in s, force at the centre of mass in the body frame (N),
// torque about it in the body frame (N m). Each row is held until the next
// (zero-order hold). Blank lines and lines starting with '#' are skipped;
// CRLF line ends are accepted. Rejected, with InputError whose field names
// the source, line and column ("log.csv line 4, column fy"): a missing or
// duplicated header column, a row with the wrong number of fields, a
// non-numeric, NaN or infinite value, a time not strictly increasing, and a
// file with no data rows.
#include <Eigen/Core>
#include <functional>
#include <istream>
#include <string>
#include <vector>

namespace quadgnc::sim {

class Simulator;

struct WrenchSample {
  double t_s = 0.0;
  Eigen::Vector3d force_body_N = Eigen::Vector3d::Zero();
  Eigen::Vector3d torque_body_Nm = Eigen::Vector3d::Zero();
};

class WrenchSchedule {
 public:
  /// Parses CSV text; source names the input in error messages.
  [[nodiscard]] static WrenchSchedule parse(std::istream& in, const std::string& source);

  explicit WrenchSchedule(std::vector<WrenchSample> samples);  ///< validates as parse()

  [[nodiscard]] const std::vector<WrenchSample>& samples() const noexcept { return samples_; }
  [[nodiscard]] double start_s() const noexcept { return samples_.front().t_s; }
  [[nodiscard]] double end_s() const noexcept { return samples_.back().t_s; }
  /// The sample active at time t: the last one with t_s <= t (the first one
  /// before the start).
  [[nodiscard]] const WrenchSample& at(double t_s) const;

 private:
  std::vector<WrenchSample> samples_;
};

struct ReplayConfig {
  double extra_duration_s = 0.0;  ///< simulate this long beyond the last row
  double output_period_s = 0.01;  ///< must be a whole number of simulator steps
};

/// Replays the schedule on sim from its current state, starting at the
/// schedule's first time (the simulator's clock is reset to it, state kept).
/// The wrench used over a step [t_k, t_k + dt) is the row active at t_k (row
/// times are thus rounded up to the integration grid). on_output is called at
/// the start and every output_period_s, and at the end if it is not on the
/// output grid. Throws InputError ("replay.output_period_s",
/// "replay.extra_duration_s") for bad options.
void replay(Simulator& sim, const WrenchSchedule& schedule, const ReplayConfig& options,
            const std::function<void(const Simulator&)>& on_output);

}  // namespace quadgnc::sim
