// Fuzz target: the wrench CSV of `quadgnc simulate` (sim::WrenchSchedule).
// Accepted schedules must satisfy the documented invariants: at least one
// row, strictly increasing finite times, finite values.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <sstream>
#include <string>

#include "quadgnc/error.hpp"
#include "quadgnc/sim/wrench_schedule.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::istringstream in(std::string(reinterpret_cast<const char*>(data), size));
  try {
    const auto schedule = quadgnc::sim::WrenchSchedule::parse(in, "fuzz.csv");
    const auto& s = schedule.samples();
    if (s.empty()) std::abort();
    for (std::size_t i = 0; i < s.size(); ++i) {
      if (!std::isfinite(s[i].t_s) || !s[i].force_body_N.allFinite() ||
          !s[i].torque_body_Nm.allFinite())
        std::abort();
      if (i > 0 && !(s[i].t_s > s[i - 1].t_s)) std::abort();
    }
    (void)schedule.at(s.front().t_s - 1.0);
    (void)schedule.at(s.back().t_s + 1.0);
  } catch (const quadgnc::InputError&) {
  }
  return 0;
}
