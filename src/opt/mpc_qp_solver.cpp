// The public MpcQpSolver: a thin owner of its engine (engine.hpp), which holds
// the data, the iterate and the workspace. Every call forwards.
#include <memory>

#include "engine.hpp"
#include "quadgnc/opt/mpc_qp.hpp"

namespace quadgnc::opt {

template <int NX, int NU>
MpcQpSolver<NX, NU>::MpcQpSolver() : impl_(std::make_unique<detail::MpcQpEngine<NX, NU>>()) {}
template <int NX, int NU>
MpcQpSolver<NX, NU>::~MpcQpSolver() = default;
template <int NX, int NU>
MpcQpSolver<NX, NU>::MpcQpSolver(const MpcQpSolver& other)
    : impl_(std::make_unique<detail::MpcQpEngine<NX, NU>>(*other.impl_)) {}
template <int NX, int NU>
MpcQpSolver<NX, NU>& MpcQpSolver<NX, NU>::operator=(const MpcQpSolver& other) {
  if (this != &other) *impl_ = *other.impl_;
  return *this;
}
template <int NX, int NU>
MpcQpSolver<NX, NU>::MpcQpSolver(MpcQpSolver&&) noexcept = default;
template <int NX, int NU>
MpcQpSolver<NX, NU>& MpcQpSolver<NX, NU>::operator=(MpcQpSolver&&) noexcept = default;

template <int NX, int NU>
void MpcQpSolver<NX, NU>::setup(const MpcQpDims& dims, const MpcQpConfig& options) {
  impl_->setup(dims, options);
}
template <int NX, int NU>
void MpcQpSolver<NX, NU>::set_options(const MpcQpConfig& options) {
  impl_->set_options(options);
}
template <int NX, int NU>
void MpcQpSolver<NX, NU>::set_horizon(int n_active) {
  impl_->set_horizon(n_active);
}
template <int NX, int NU>
void MpcQpSolver<NX, NU>::set_initial_state(const StateVec& x0) {
  impl_->set_initial_state(x0);
}
template <int NX, int NU>
void MpcQpSolver<NX, NU>::set_dynamics(int k, const MatXX& A, const MatXU& B, const StateVec& c) {
  impl_->set_dynamics(k, A, B, c);
}
template <int NX, int NU>
void MpcQpSolver<NX, NU>::set_dynamics_all(const MatXX& A, const MatXU& B, const StateVec& c) {
  impl_->set_dynamics_all(A, B, c);
}
template <int NX, int NU>
void MpcQpSolver<NX, NU>::set_cost(int k, const MatXX& Q, const MatUU& R, const MatUX& S,
                                   const StateVec& q, const InputVec& r) {
  impl_->set_cost(k, Q, R, S, q, r);
}
template <int NX, int NU>
void MpcQpSolver<NX, NU>::set_cost_all(const MatXX& Q, const MatUU& R, const MatUX& S,
                                       const StateVec& q, const InputVec& r) {
  impl_->set_cost_all(Q, R, S, q, r);
}
template <int NX, int NU>
void MpcQpSolver<NX, NU>::set_linear_cost(int k, const StateVec& q, const InputVec& r) {
  impl_->set_linear_cost(k, q, r);
}
template <int NX, int NU>
void MpcQpSolver<NX, NU>::set_state_bounds(int k, const StateVec& lb, const StateVec& ub) {
  impl_->set_state_bounds(k, lb, ub);
}
template <int NX, int NU>
void MpcQpSolver<NX, NU>::set_state_bounds_all(const StateVec& lb, const StateVec& ub) {
  impl_->set_state_bounds_all(lb, ub);
}
template <int NX, int NU>
void MpcQpSolver<NX, NU>::set_input_bounds(int k, const InputVec& lb, const InputVec& ub) {
  impl_->set_input_bounds(k, lb, ub);
}
template <int NX, int NU>
void MpcQpSolver<NX, NU>::set_input_bounds_all(const InputVec& lb, const InputVec& ub) {
  impl_->set_input_bounds_all(lb, ub);
}
template <int NX, int NU>
void MpcQpSolver<NX, NU>::set_soft_state_weights(int k, const StateVec& weight) {
  impl_->set_soft_state_weights(k, weight);
}
template <int NX, int NU>
void MpcQpSolver<NX, NU>::set_general_rows(int k, const Eigen::Ref<const Eigen::MatrixXd>& D,
                                           const Eigen::Ref<const Eigen::MatrixXd>& E,
                                           const Eigen::Ref<const Eigen::VectorXd>& lg,
                                           const Eigen::Ref<const Eigen::VectorXd>& ug) {
  impl_->set_general_rows(k, D, E, lg, ug, nullptr);
}
template <int NX, int NU>
void MpcQpSolver<NX, NU>::set_general_rows(int k, const Eigen::Ref<const Eigen::MatrixXd>& D,
                                           const Eigen::Ref<const Eigen::MatrixXd>& E,
                                           const Eigen::Ref<const Eigen::VectorXd>& lg,
                                           const Eigen::Ref<const Eigen::VectorXd>& ug,
                                           const Eigen::Ref<const Eigen::VectorXd>& weight) {
  impl_->set_general_rows(k, D, E, lg, ug, &weight);
}
template <int NX, int NU>
void MpcQpSolver<NX, NU>::set_terminal_constraint(const MatTX& C, const VecT& d) {
  impl_->set_terminal_constraint(C, d);
}
template <int NX, int NU>
void MpcQpSolver<NX, NU>::set_terminal_target(const VecT& d) {
  impl_->set_terminal_target(d);
}
template <int NX, int NU>
void MpcQpSolver<NX, NU>::set_objective_constant(double c) {
  impl_->set_objective_constant(c);
}
template <int NX, int NU>
const MpcQpSummary& MpcQpSolver<NX, NU>::solve(int warm_shift) {
  return impl_->solve(warm_shift);
}

template <int NX, int NU>
const MpcQpSummary& MpcQpSolver<NX, NU>::summary() const noexcept {
  return impl_->summary();
}
template <int NX, int NU>
const MpcQpDims& MpcQpSolver<NX, NU>::dims() const noexcept {
  return impl_->dims();
}
template <int NX, int NU>
int MpcQpSolver<NX, NU>::horizon() const noexcept {
  return impl_->horizon();
}
template <int NX, int NU>
typename MpcQpSolver<NX, NU>::StateVec MpcQpSolver<NX, NU>::state(int k) const {
  return impl_->state(k);
}
template <int NX, int NU>
typename MpcQpSolver<NX, NU>::InputVec MpcQpSolver<NX, NU>::input(int k) const {
  return impl_->input(k);
}
template <int NX, int NU>
typename MpcQpSolver<NX, NU>::StateVec MpcQpSolver<NX, NU>::costate(int k) const {
  return impl_->costate(k);
}
template <int NX, int NU>
typename MpcQpSolver<NX, NU>::StateVec MpcQpSolver<NX, NU>::state_lower_multiplier(int k) const {
  return impl_->state_lower_multiplier(k);
}
template <int NX, int NU>
typename MpcQpSolver<NX, NU>::StateVec MpcQpSolver<NX, NU>::state_upper_multiplier(int k) const {
  return impl_->state_upper_multiplier(k);
}
template <int NX, int NU>
typename MpcQpSolver<NX, NU>::InputVec MpcQpSolver<NX, NU>::input_lower_multiplier(int k) const {
  return impl_->input_lower_multiplier(k);
}
template <int NX, int NU>
typename MpcQpSolver<NX, NU>::InputVec MpcQpSolver<NX, NU>::input_upper_multiplier(int k) const {
  return impl_->input_upper_multiplier(k);
}
template <int NX, int NU>
typename MpcQpSolver<NX, NU>::VecT MpcQpSolver<NX, NU>::terminal_multiplier() const {
  return impl_->terminal_multiplier();
}
template <int NX, int NU>
int MpcQpSolver<NX, NU>::general_rows(int k) const {
  return impl_->general_rows(k);
}
template <int NX, int NU>
Eigen::VectorXd MpcQpSolver<NX, NU>::general_lower_multiplier(int k) const {
  return impl_->general_multiplier(k, true);
}
template <int NX, int NU>
Eigen::VectorXd MpcQpSolver<NX, NU>::general_upper_multiplier(int k) const {
  return impl_->general_multiplier(k, false);
}
template <int NX, int NU>
double MpcQpSolver<NX, NU>::objective() const {
  return impl_->objective();
}
template <int NX, int NU>
int MpcQpSolver<NX, NU>::num_variables() const noexcept {
  return impl_->num_variables();
}
template <int NX, int NU>
int MpcQpSolver<NX, NU>::num_constraints() const {
  return impl_->num_constraints();
}
template <int NX, int NU>
const typename MpcQpSolver<NX, NU>::MatXX& MpcQpSolver<NX, NU>::A(int k) const {
  return impl_->A(k);
}
template <int NX, int NU>
const typename MpcQpSolver<NX, NU>::MatXU& MpcQpSolver<NX, NU>::B(int k) const {
  return impl_->B(k);
}

template class MpcQpSolver<3, 1>;
template class MpcQpSolver<9, 3>;
template class MpcQpSolver<Eigen::Dynamic, Eigen::Dynamic>;

}  // namespace quadgnc::opt
