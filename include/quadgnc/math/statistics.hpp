#pragma once
// Order statistics for summaries (solve times, campaign outcomes).
#include <vector>

namespace quadgnc::math {

/// The q-quantile (q in [0, 1]) of v with linear interpolation between order
/// statistics (type 7, as numpy's default); 0 for an empty v. Sorts a copy.
[[nodiscard]] double percentile(std::vector<double> v, double q);

}  // namespace quadgnc::math
