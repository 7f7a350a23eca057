#include "quadgnc/error.hpp"
#include "quadgnc/flight/flight.hpp"

namespace quadgnc::flight {

std::unique_ptr<guidance::Guidance> make_mpc_guidance(const FlightConfig& config) {
  throw InputError("guidance.method",
                   std::string("\"") + to_string(config.guidance.method) + "\" is being wired");
}

}  // namespace quadgnc::flight
