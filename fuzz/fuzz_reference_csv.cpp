// Fuzz target: the "t,x,y,z" reference CSV of tracking guidance
// (guidance::ReferenceTrajectory::from_csv, which reads a file: the input is
// written to a per-process temporary file). An accepted reference must
// evaluate to finite values everywhere.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

#include "quadgnc/error.hpp"
#include "quadgnc/guidance/reference.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::string path =
      "/tmp/quadgnc-fuzz-reference-" + std::to_string(getpid()) + ".csv";
  {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  }
  try {
    const auto ref = quadgnc::guidance::ReferenceTrajectory::from_csv(path);
    for (double t : {-1.0, 0.0, 0.5, 1.0, 10.0, 1e6}) {
      const auto s = ref.evaluate(t);
      if (!s.p_local.allFinite() || !s.v_local.allFinite() || !s.a_local.allFinite()) std::abort();
    }
  } catch (const quadgnc::InputError&) {
  }
  return 0;
}
