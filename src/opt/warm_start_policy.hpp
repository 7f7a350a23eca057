#pragma once
// Which start a solve takes (private): the warm-start backoff and the
// warm_check choice between the equality-constrained check and the
// warm-started iteration (MpcQpConfig::warm_backoff_limit, warm_check).
//
// The policy is deterministic: it counts work (Newton solves, a
// factorisation weighted kFactorizeWork) instead of timing it, so the same
// sequence of problems takes the same paths on every machine.

namespace quadgnc::opt::detail {

class WarmStartPolicy {
 public:
  /// Forgets the history (setup()).
  void reset();

  /// Start of a solve: the work count restarts, no path taken yet.
  void begin_solve();

  /// A warm request that could warm start: true when the backoff imposes a
  /// cold start instead (it then consumes one of the imposed cold starts).
  /// From the second blocked warm start in a row, the next 1, 2, 4, ... warm
  /// requests (at most the limit given to end_solve) start cold.
  [[nodiscard]] bool skip_warm_start();

  /// Chooses whether this solve takes the check (the equality-constrained
  /// optimum and the active-set phase). A cold solve takes it when the check
  /// is on. A warm request with warm_check takes the path whose last use cost
  /// less work (or the check when only the check has been used and it solved
  /// the problem), and the other path every kPathProbe-th warm request
  /// (kFailedCheckProbe-th after a check that failed), so that a change of
  /// regime is noticed.
  [[nodiscard]] bool choose_check(bool cold, bool unconstrained_check, bool warm_check);

  /// Work done by this solve, in Newton solves.
  void add_work(double w) { work_ += w; }
  /// The check ended the solve (its point was accepted).
  void check_solved() { check_solved_ = true; }

  /// End of a solve that reached the iteration's end: records the work of
  /// the path taken and updates the backoff (a restarted warm start counts
  /// as blocked, a warm start that was not blocked resets the count).
  void end_solve(bool warm_started, bool warm_restarted, int backoff_limit);

  // State, for tests.
  [[nodiscard]] int blocked_in_a_row() const { return blocks_; }
  [[nodiscard]] int cold_starts_left() const { return skip_left_; }
  [[nodiscard]] double work() const { return work_; }

 private:
  int blocks_ = 0;                               // blocked warm starts in a row (probes included)
  int skip_left_ = 0;                            // cold starts still imposed by the backoff
  bool check_solved_ = false;                    // this solve (or the last one) ended in the check
  bool check_ok_ = true;                         // the last solve that took the check ended there
  bool path_check_ = false, path_warm_ = false;  // the path of this solve
  int warm_requests_ = 0;
  // Work of this solve and of the last use of each path (-1: none yet).
  double work_ = 0.0, cost_check_ = -1.0, cost_warm_ = -1.0;
};

}  // namespace quadgnc::opt::detail
