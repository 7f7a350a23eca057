#include "quadgnc/model/embedded_models.hpp"

#include <cmath>
#include <string>

#include "quadgnc/error.hpp"

namespace quadgnc::model {

namespace {

void check_ts(double Ts_s) {
  if (!std::isfinite(Ts_s) || Ts_s <= 0.0) {
    throw InputError("Ts_s",
                     "sample time must be positive and finite (got " + std::to_string(Ts_s) + ")");
  }
}

// Discretise xdot = Ac x + Bc u + Gc w + cc for a nilpotent Ac.
template <int NX, int NU, int NW, int NY>
void discretise(DiscreteModel<NX, NU, NW, NY>& m, const Eigen::Matrix<double, NX, NX>& Ac,
                const Eigen::Matrix<double, NX, NU>& Bc, const Eigen::Matrix<double, NX, NW>& Gc,
                const Eigen::Matrix<double, NX, 1>& cc, double Ts, Discretisation method) {
  using Mat = Eigen::Matrix<double, NX, NX>;
  m.Ts_s = Ts;
  if (method == Discretisation::kForwardEuler) {
    m.A = Mat::Identity() + Ac * Ts;
    m.B = Bc * Ts;
    m.G = Gc * Ts;
    m.c = cc * Ts;
    return;
  }
  // exp(Ac Ts) = sum_k (Ac Ts)^k / k!, Gamma = sum_k Ac^k Ts^(k+1) / (k+1)!;
  // Ac^NX = 0 for a nilpotent NX x NX matrix, so NX terms are exact.
  Mat A = Mat::Identity();
  Mat Gamma = Mat::Identity() * Ts;
  Mat term = Mat::Identity();  // (Ac Ts)^k / k!
  for (int k = 1; k < NX; ++k) {
    term = term * Ac * (Ts / k);
    A += term;
    Gamma += term * (Ts / (k + 1));
  }
  m.A = A;
  m.B = Gamma * Bc;
  m.G = Gamma * Gc;
  m.c = Gamma * cc;
}

}  // namespace

VerticalModel make_vertical_model(double Ts_s, double g, Discretisation method) {
  check_ts(Ts_s);
  if (!std::isfinite(g)) throw InputError("gravity_mps2", "must be finite");
  Eigen::Matrix3d Ac = Eigen::Matrix3d::Zero();
  Ac(0, 1) = 1.0;  // zdot = v
  Ac(1, 2) = 1.0;  // vdot = ... + D
  const Eigen::Vector3d Bc(0.0, 1.0, 0.0);
  Eigen::Matrix<double, 3, 2> Gc = Eigen::Matrix<double, 3, 2>::Zero();
  Gc(2, 0) = 1.0;  // w1 -> D
  Gc(1, 1) = 1.0;  // w2 -> v
  const Eigen::Vector3d cc(0.0, -g, 0.0);
  VerticalModel m;
  discretise(m, Ac, Bc, Gc, cc, Ts_s, method);
  m.C << 1.0, 0.0, 0.0;
  return m;
}

SpinModel make_spin_model(double Ts_s, Discretisation method) {
  check_ts(Ts_s);
  Eigen::Matrix3d Ac = Eigen::Matrix3d::Zero();
  Ac(0, 1) = 1.0;
  Ac(1, 2) = 1.0;
  const Eigen::Vector3d Bc(0.0, 1.0, 0.0);
  Eigen::Matrix<double, 3, 2> Gc = Eigen::Matrix<double, 3, 2>::Zero();
  Gc(1, 0) = 1.0;  // w1 -> Gamma
  Gc(2, 1) = 1.0;  // w2 -> D_psi
  SpinModel m;
  discretise(m, Ac, Bc, Gc, Eigen::Vector3d::Zero().eval(), Ts_s, method);
  m.C << 1.0, 0.0, 0.0;
  return m;
}

HorizontalModel make_horizontal_model(double Ts_s, double alpha, Discretisation method) {
  check_ts(Ts_s);
  if (!std::isfinite(alpha)) throw InputError("alpha_mps2", "must be finite");
  enum { X, V, Q, W, D1, D2, D3 };
  Eigen::Matrix<double, 7, 7> Ac = Eigen::Matrix<double, 7, 7>::Zero();
  Ac(X, V) = 1.0;
  Ac(V, Q) = alpha;
  Ac(V, D3) = 1.0;
  Ac(Q, W) = 1.0;
  Ac(W, D1) = 1.0;
  Ac(D1, D2) = 1.0;
  Eigen::Matrix<double, 7, 1> Bc = Eigen::Matrix<double, 7, 1>::Zero();
  Bc(W) = 1.0;
  Eigen::Matrix<double, 7, 5> Gc = Eigen::Matrix<double, 7, 5>::Zero();
  Gc(D1, 0) = 1.0;  // w1 -> D1
  Gc(W, 1) = 1.0;   // w2 -> Omega
  Gc(D2, 2) = 1.0;  // w3 -> D2
  Gc(D3, 3) = 1.0;  // w4 -> D3
  Gc(V, 4) = 1.0;   // w5 -> v
  HorizontalModel m;
  discretise(m, Ac, Bc, Gc, Eigen::Matrix<double, 7, 1>::Zero().eval(), Ts_s, method);
  m.C.setZero();
  m.C(0, X) = 1.0;
  m.C(1, Q) = 1.0;
  return m;
}

}  // namespace quadgnc::model
