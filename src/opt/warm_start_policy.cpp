// The warm-start policy: backoff after blocked warm starts and the choice
// between the check and the warm-started iteration (warm_start_policy.hpp).
#include "warm_start_policy.hpp"

#include <algorithm>

#include "constants.hpp"

namespace quadgnc::opt::detail {

void WarmStartPolicy::reset() {
  blocks_ = skip_left_ = 0;
  check_solved_ = false;
  check_ok_ = true;
  warm_requests_ = 0;
  cost_check_ = cost_warm_ = -1.0;
}

void WarmStartPolicy::begin_solve() {
  work_ = 0.0;
  path_check_ = path_warm_ = false;
}

bool WarmStartPolicy::skip_warm_start() {
  if (skip_left_ <= 0) return false;
  --skip_left_;
  return true;
}

bool WarmStartPolicy::choose_check(bool cold, bool unconstrained_check, bool warm_check) {
  bool check = unconstrained_check && cold;
  if (!cold && unconstrained_check && warm_check) {
    check = cost_check_ >= 0.0 && (cost_warm_ < 0.0 ? check_solved_ : cost_check_ <= cost_warm_);
    if (++warm_requests_ % (check_ok_ ? kPathProbe : kFailedCheckProbe) == 0) check = !check;
  }
  path_check_ = check;
  path_warm_ = !cold;
  check_solved_ = false;
  return check;
}

void WarmStartPolicy::end_solve(bool warm_started, bool warm_restarted, int backoff_limit) {
  if (path_check_) {
    cost_check_ = work_;
    check_ok_ = check_solved_;
  } else if (path_warm_) {
    cost_warm_ = work_;
  }
  if (warm_restarted) {
    // blocks_ in a row: 1 -> no skip, 2 -> 1, 3 -> 2, 4 -> 4, ... (capped)
    blocks_ = std::min(blocks_ + 1, kMaxBlocks);
    skip_left_ = blocks_ < 2 ? 0 : std::min(1 << (blocks_ - 2), backoff_limit);
  } else if (warm_started) {
    blocks_ = 0;
  }
}

}  // namespace quadgnc::opt::detail
