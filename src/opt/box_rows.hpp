#pragma once
// The box rows of one group of bounds (all states or all inputs): data,
// iterate and Newton workspace of the bound constraints (private).
#include <Eigen/Dense>
#include <algorithm>
#include <vector>

#include "constants.hpp"

namespace quadgnc::opt::detail {

// Data and results are flat (the layout of the variable); the iteration works
// on a compact list of the finite bound sides of the active horizon, built at
// the start of each solve (hard rows first, then soft), so every
// per-iteration loop is branch-free over rows that exist and a bound at
// +-infinity costs nothing. Row j: sg (y - b) + s - t = 0 with sg = +1
// (lower, b = lb) or -1 (upper, b = ub), t, l >= 0; soft rows add s >= 0 with
// multiplier e >= 0 and w - l - e = 0 (hard rows keep s = 0).
struct Boxes {
  Eigen::VectorXd lb, ub, w;        // flat bounds, soft weight (0 = hard)
  Eigen::VectorXd ll, lu;           // flat multipliers (results, warm start)
  Eigen::VectorXd D, g;             // flat diagonal / gradient of the Newton system
  int m = 0, nh = 0;                // active rows, hard rows [0, nh)
  std::vector<int> idx;             // variable index (flat) of each row
  std::vector<unsigned char> drop;  // per variable: bit 0 lower, bit 1 upper side redundant
  Eigen::VectorXd sg, b, cw, wd;    // sign, bound, weight, box width
  Eigen::VectorXd t, l, s, e;       // slacks and multipliers
  Eigen::VectorXd dt, dl, ds, de;   // steps
  Eigen::VectorXd r, rb, a, d;      // residuals rho_a, rho_b; Newton dl = a - sg d dy
  Eigen::VectorXd pt, ps;           // affine products (Mehrotra corrector)
  Eigen::VectorXd kt, kl;           // slacks and multipliers kept across a crossover try
  std::vector<unsigned char> act;   // per row: active in the crossover

  void resize(int n);
  void build(int begin, int end);  // compact rows of flat range [begin, end)
  void scatter_multipliers(int begin, int end);
  // sg (y_i - b) of row j at the flat point y (>= 0: the row is met).
  [[nodiscard]] double slack(const Eigen::VectorXd& y, int j) const {
    return sg(j) * (y(idx[j]) - b(j));
  }
};

// Least slack of a bound row at a starting point: the floor, but at most half
// the box width so that both sides of a narrow box start inside it. A box of
// zero width (lb == ub) has no inside; its rows start at the floor (0 would
// divide the barrier terms by zero).
inline double slack_floor(double floor, double width) {
  return width > 0.0 ? std::min(floor, kNarrowBoxSlackShare * width) : floor;
}

}  // namespace quadgnc::opt::detail
