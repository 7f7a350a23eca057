#pragma once
// The one exception type of quadgnc: bad input from a user (a scenario
// field, a CLI option, a CSV row, problem data). The message names the field
// and says why it was rejected, e.g.
//   "vehicle.mass_kg: must be positive and finite (got -1)".
// Solver outcomes (infeasible, iteration limit, ...) are statuses, never
// exceptions.
#include <stdexcept>
#include <string>

namespace quadgnc {

class InputError : public std::invalid_argument {
 public:
  InputError(const std::string& field, const std::string& reason)
      : std::invalid_argument(field + ": " + reason), field_(field) {}
  [[nodiscard]] const std::string& field() const noexcept { return field_; }

 private:
  std::string field_;
};

}  // namespace quadgnc
