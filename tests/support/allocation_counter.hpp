#pragma once
// Counts heap allocations made through global operator new on this thread.
// Used to prove that hot paths (solver iterations, control step, simulator
// step) allocate nothing after setup:
//
//   quadgnc::test::AllocationScope scope;
//   solver.solve(...);
//   EXPECT_EQ(scope.count(), 0);
#include <cstddef>

namespace quadgnc::test {

/// Number of operator-new calls made on this thread since program start.
std::size_t allocation_count() noexcept;

/// Allocations made on this thread while the scope is alive.
class AllocationScope {
 public:
  AllocationScope() noexcept : start_(allocation_count()) {}
  [[nodiscard]] std::size_t count() const noexcept { return allocation_count() - start_; }

 private:
  std::size_t start_;
};

}  // namespace quadgnc::test
