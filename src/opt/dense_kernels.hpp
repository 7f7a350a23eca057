#pragma once
// Small dense and sparse kernels of the Riccati step and the active-set phase
// (private). At the sizes of an MPC stage (nx <= 12, nu <= 4) Eigen's generic
// blocked paths cost more than the arithmetic, so these are written out, each
// operation in a fixed order.
#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstring>
#include <limits>
#include <string>
#include <type_traits>

namespace quadgnc::opt::detail {

inline constexpr double kInf = std::numeric_limits<double>::infinity();

// y <- L^{-1} y and y <- L^{-T} y on the leading m x m block of a lower
// triangular L (the active-set phase's factor of G_AA), both over the
// contiguous columns of L: an axpy per column forward, a dot product per
// column backward (row by row, the inner loops would read L with stride m
// and chain dependent subtractions).
template <typename MatL>
void lower_solve(const MatL& L, int m, Eigen::VectorXd& y) {
  for (int b = 0; b < m; ++b) {
    y(b) /= L(b, b);
    const int rest = m - b - 1;
    y.segment(b + 1, rest) -= y(b) * L.col(b).segment(b + 1, rest);
  }
}
template <typename MatL>
void lower_tsolve(const MatL& L, int m, Eigen::VectorXd& y) {
  for (int a = m - 1; a >= 0; --a) {
    const int rest = m - a - 1;
    y(a) = (y(a) - L.col(a).segment(a + 1, rest).dot(y.segment(a + 1, rest))) / L(a, a);
  }
}
// The same stored bytes (equal values; a -0.0 for a 0.0 counts as a change,
// which only costs a factorisation). Both are plain contiguous matrices.
template <typename M1, typename M2>
bool same_bytes(const M1& a, const M2& b) {
  static_assert(std::is_same_v<typename M1::Scalar, double> &&
                std::is_same_v<typename M2::Scalar, double>);
  return a.size() == b.size() &&
         std::memcmp(a.data(), b.data(), sizeof(double) * static_cast<std::size_t>(a.size())) == 0;
}
// steady_clock now, in us (the active-set phase's time budget).
inline double steady_us() {
  return std::chrono::duration<double, std::micro>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

template <typename Derived>
bool all_finite(const Eigen::MatrixBase<Derived>& m) {
  return m.allFinite();
}

inline std::string stage_field(const char* field, int k) {
  return std::string(field) + "[" + std::to_string(k) + "]";
}

// X <- L^{-1} X and X <- L^{-T} X in place, L the lower triangle of a
// Cholesky factor of small fixed size, by row operations on X (Eigen's
// triangular solves with a matrix right-hand side take a generic blocked path
// that costs more than the whole Riccati step at these sizes).
// ByColumns: X is given as its transpose Xt (Xt <- Xt L^{-T}, Xt <- Xt L^{-1}),
// so that each row operation is a contiguous column update (nu x nx gains and
// sensitivities of a Riccati stage: their strided rows cost twice the
// instructions); every entry sees the same operations in the same order.
template <bool ByColumns, typename MatX>
auto line(MatX& X, Eigen::Index i) {
  if constexpr (ByColumns) {
    return X.col(i);
  } else {
    return X.row(i);
  }
}
template <bool ByColumns = false, typename MatL, typename MatX>
void chol_forward(const MatL& L, MatX& X) {
  const Eigen::Index n = L.rows();
  for (Eigen::Index i = 0; i < n; ++i) {
    for (Eigen::Index l = 0; l < i; ++l) line<ByColumns>(X, i) -= L(i, l) * line<ByColumns>(X, l);
    line<ByColumns>(X, i) /= L(i, i);
  }
}
template <bool ByColumns = false, typename MatL, typename MatX>
void chol_backward(const MatL& L, MatX& X) {
  const Eigen::Index n = L.rows();
  for (Eigen::Index i = n - 1; i >= 0; --i) {
    for (Eigen::Index l = i + 1; l < n; ++l)
      line<ByColumns>(X, i) -= L(l, i) * line<ByColumns>(X, l);
    line<ByColumns>(X, i) /= L(i, i);
  }
}
// y += M x and y += M' x over the nonzeros of M (A_k, B_k of a sparse stage).
template <typename NzT, typename X, typename Y>
void nz_mul_add(const NzT* nz, int cnt, const X& x, Y& y) {
  for (int t = 0; t < cnt; ++t) y(nz[t].i) += nz[t].v * x(nz[t].j);
}
template <typename NzT, typename X, typename Y>
void nz_tmul_add(const NzT* nz, int cnt, const X& x, Y& y) {
  for (int t = 0; t < cnt; ++t) y(nz[t].j) += nz[t].v * x(nz[t].i);
}
// Y = X M over the nonzeros of M (column-major order, as set_dynamics stores
// them): the first nonzero of a column assigns it, so Y needs no clearing.
template <typename NzT, typename MatX, typename MatY>
void nz_col_product(const NzT* nz, int cnt, const MatX& X, MatY& Y) {
  int t = 0;
  for (int j = 0; j < static_cast<int>(Y.cols()); ++j) {
    if (t < cnt && nz[t].j == j) {
      Y.col(j) = nz[t].v * X.col(nz[t].i);
      for (++t; t < cnt && nz[t].j == j; ++t) Y.col(j) += nz[t].v * X.col(nz[t].i);
    } else {
      Y.col(j).setZero();
    }
  }
}
// Y += X M over the nonzeros of M.
template <typename NzT, typename MatX, typename MatY>
void nz_col_add(const NzT* nz, int cnt, const MatX& X, MatY& Y) {
  for (int t = 0; t < cnt; ++t) Y.col(nz[t].j) += nz[t].v * X.col(nz[t].i);
}
// Y = X M for M = diag(d) + the off-diagonal nonzeros of a sparse A_k: the
// diagonal is one vectorised column scaling, not one column update per entry
// (A_k of an integrator chain has ones on it: half of its nonzeros).
template <typename Vec, typename NzT, typename MatX, typename MatY>
void diag_nz_col_product(const Vec& d, const NzT* off, int cnt, const MatX& X, MatY& Y) {
  Y.noalias() = X * d.asDiagonal();
  nz_col_add(off, cnt, X, Y);
}
// Y = C + X M for the same M (one pass over Y for C and the diagonal).
template <typename MatC, typename Vec, typename NzT, typename MatX, typename MatY>
void diag_nz_col_product_plus(const MatC& C, const Vec& d, const NzT* off, int cnt, const MatX& X,
                              MatY& Y) {
  Y.noalias() = C + X * d.asDiagonal();
  nz_col_add(off, cnt, X, Y);
}
// Symmetric n x n results formed on their lower triangle only (then mirrored
// up) split their columns at kLowerSplit: the columns from it on are updated
// on their last n - kLowerSplit rows, a fixed-size tail. 0: no split (a
// run-time size, or too small to gain), every column in full.
template <int kN>
constexpr int kLowerSplit = kN == Eigen::Dynamic || kN < 4 ? 0 : kN / 2;
// The same for a symmetric Y whose upper triangle is then mirrored from the
// lower one; the block above the right columns' tails is left as it was.
template <typename MatC, typename Vec, typename NzT, typename MatX, typename MatY>
void diag_nz_col_product_plus_lower(const MatC& C, const Vec& d, const NzT* off, int cnt,
                                    const MatX& X, MatY& Y) {
  constexpr int kN = MatY::RowsAtCompileTime;
  constexpr int kHalf = kLowerSplit<kN>;
  if constexpr (kHalf == 0) {
    diag_nz_col_product_plus(C, d, off, cnt, X, Y);
  } else {
    constexpr int kRest = kN - kHalf;
    Y.template leftCols<kHalf>().noalias() =
        C.template leftCols<kHalf>() +
        X.template leftCols<kHalf>() * d.template head<kHalf>().asDiagonal();
    Y.template bottomRightCorner<kRest, kRest>().noalias() =
        C.template bottomRightCorner<kRest, kRest>() +
        X.template bottomRightCorner<kRest, kRest>() * d.template tail<kRest>().asDiagonal();
    for (int t = 0; t < cnt; ++t) {
      const int j = off[t].j;
      if (j < kHalf) {
        Y.col(j) += off[t].v * X.col(off[t].i);
      } else {
        Y.col(j).template tail<kRest>() += off[t].v * X.col(off[t].i).template tail<kRest>();
      }
    }
  }
}
// A = L L' in place: L in the lower triangle (the strict upper one is left
// as it was and never read). False when a pivot is not positive (or NaN).
// At the input sizes of a Riccati step (1-4) this is a few dozen
// operations; Eigen's LLT also forms the matrix's l1 norm and takes its
// generic path.
template <typename Mat>
bool chol_factor(Mat& A) {
  const Eigen::Index n = A.rows();
  for (Eigen::Index j = 0; j < n; ++j) {
    double d = A(j, j);
    for (Eigen::Index l = 0; l < j; ++l) d -= A(j, l) * A(j, l);
    if (!(d > 0.0)) return false;
    d = std::sqrt(d);
    A(j, j) = d;
    for (Eigen::Index i = j + 1; i < n; ++i) {
      double v = A(i, j);
      for (Eigen::Index l = 0; l < j; ++l) v -= A(i, l) * A(j, l);
      A(i, j) = v / d;
    }
  }
  return true;
}
// X <- (L L')^{-1} X.
template <bool ByColumns = false, typename MatL, typename MatX>
void chol_solve(const MatL& L, MatX& X) {
  chol_forward<ByColumns>(L, X);
  chol_backward<ByColumns>(L, X);
}
// C += Xt Y for Xt of nx x nu (nu small) as nu column updates of length nx
// per column of C, which vectorise.
template <typename MatC, typename MatXt, typename MatY>
void add_prod(MatC& C, const MatXt& Xt, const MatY& Y) {
  for (Eigen::Index j = 0; j < C.cols(); ++j)
    for (Eigen::Index l = 0; l < Xt.cols(); ++l) C.col(j) += Xt.col(l) * Y(l, j);
}
// The lower triangle of C -= Yt Yt' (Yt of nx x nu), for a symmetric C
// whose upper triangle is then mirrored from it (split at kLowerSplit).
template <typename MatC, typename MatYt>
void sub_prod_self_lower(MatC& C, const MatYt& Yt) {
  constexpr int kN = MatC::RowsAtCompileTime;
  constexpr int kHalf = kLowerSplit<kN>;
  const Eigen::Index n = C.cols();
  const Eigen::Index split = kHalf == 0 ? n : kHalf;
  for (Eigen::Index j = 0; j < split; ++j)
    for (Eigen::Index l = 0; l < Yt.cols(); ++l) C.col(j) -= Yt.col(l) * Yt(j, l);
  if constexpr (kHalf != 0) {
    for (Eigen::Index j = split; j < n; ++j)
      for (Eigen::Index l = 0; l < Yt.cols(); ++l)
        C.col(j).template tail<kN - kHalf>() -= Yt.col(l).template tail<kN - kHalf>() * Yt(j, l);
  }
}
// y += M x (or M' x): over the nonzeros when the stage is sparse, else dense.
template <bool Transposed, typename NzT, typename Mat, typename X, typename Y>
void stage_mul_add(bool sparse, const NzT* nz, int cnt, const Mat& M, const X& x, Y& y) {
  if (sparse) {
    if constexpr (Transposed) {
      nz_tmul_add(nz, cnt, x, y);
    } else {
      nz_mul_add(nz, cnt, x, y);
    }
  } else if constexpr (Transposed) {
    y.noalias() += M.transpose().lazyProduct(x);
  } else {
    y.noalias() += M.lazyProduct(x);
  }
}

}  // namespace quadgnc::opt::detail
