/// End-of-run text: counts by status, drops, median stage times, throughput.
#pragma once

#include "rgbdvo/tools/app/runtime.hpp"

#include <ostream>
#include <string>

namespace rgbdvo {

/// "SUCCESS 148, FIRST_FRAME 1, RANSAC_FAILED 1" (processed frames per status; "none" if empty).
std::string statusCounts(const RunSummary& s);

/// Several "key: value" lines: frames, status counts, dropped/skipped, median ms per stage,
/// VO-thread overhead (hooks + sinks), throughput.
void printRunSummary(std::ostream& os, const RunSummary& s);

/// Value at quantile q in [0, 1] (nearest rank) of `v` (copied); 0 for an empty vector.
double quantile(std::vector<double> v, double q);

}  // namespace rgbdvo
