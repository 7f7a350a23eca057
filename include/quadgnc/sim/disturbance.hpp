#pragma once
// Disturbance force and torque inputs of the simulator (thesis f_dl, tau_d).
//
// Model: a constant part plus up to kMaxGusts "1-cosine" gusts, each
//   g(t) = A/2 (1 - cos(2 pi (t - t0) / T))   for t0 <= t <= t0 + T, else 0,
// with a force amplitude A_F in the local frame (N) and a torque amplitude
// A_tau in the body frame (N m). The 1-cosine shape is the classic discrete
// gust (smooth, zero slope at both ends, peak A at t0 + T/2). A `sudden`
// gust is a step instead: g(t) = A for t0 <= t < t0 + T (a gust front, the
// worst case for a loop: full force with no warning; scenario [[faults.gust]]).
// add_random_gusts() draws gusts from a seeded generator at set-up, so runs
// are reproducible. Evaluation (force_local_N, torque_body_Nm) allocates nothing.
#include <Eigen/Core>
#include <array>
#include <cstdint>

namespace quadgnc::sim {

struct Gust {
  double start_s = 0.0;
  double duration_s = 1.0;                                   ///< > 0
  Eigen::Vector3d force_local_N = Eigen::Vector3d::Zero();   ///< peak amplitude
  Eigen::Vector3d torque_body_Nm = Eigen::Vector3d::Zero();  ///< peak amplitude
  bool sudden = false;                                       ///< step instead of 1-cosine
  /// Shape factor in [0, 1] at time t.
  [[nodiscard]] double shape(double t_s) const;
};

struct RandomGustConfig {
  std::uint64_t seed = 1;
  int count = 4;
  double start_min_s = 0.0, start_max_s = 10.0;
  double duration_min_s = 0.5, duration_max_s = 2.0;
  double force_max_N = 1.0;    ///< each local component uniform in [-max, max]
  double torque_max_Nm = 0.0;  ///< each body component uniform in [-max, max]
};

class Disturbances {
 public:
  static constexpr int kMaxGusts = 16;

  Eigen::Vector3d constant_force_local_N = Eigen::Vector3d::Zero();
  Eigen::Vector3d constant_torque_body_Nm = Eigen::Vector3d::Zero();

  /// Throws InputError ("gust.duration_s", "gust.start_s", "gusts") when the
  /// gust is malformed or the table is full.
  void add_gust(const Gust& gust);
  /// Adds options.count gusts drawn from a std::mt19937_64(seed).
  void add_random_gusts(const RandomGustConfig& options);
  void clear_gusts() noexcept { count_ = 0; }
  [[nodiscard]] int gust_count() const noexcept { return count_; }
  [[nodiscard]] const Gust& gust(int i) const { return gusts_.at(static_cast<std::size_t>(i)); }

  [[nodiscard]] Eigen::Vector3d force_local_N(double t_s) const;
  [[nodiscard]] Eigen::Vector3d torque_body_Nm(double t_s) const;

 private:
  std::array<Gust, kMaxGusts> gusts_{};
  int count_ = 0;
};

}  // namespace quadgnc::sim
