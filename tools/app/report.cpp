#include "tools/app/report.hpp"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <sstream>

namespace rgbdvo {

std::string statusCounts(const RunSummary& s) {
  std::ostringstream os;
  bool first = true;
  for (const auto& [status, n] : s.by_status) {
    os << (first ? "" : ", ") << toString(status) << ' ' << n;
    first = false;
  }
  return first ? "none" : os.str();
}

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(std::ceil(q * static_cast<double>(v.size()))) - (q > 0 ? 1 : 0));
  std::nth_element(v.begin(), v.begin() + static_cast<long>(k), v.end());
  return v[k];
}

void printRunSummary(std::ostream& os, const RunSummary& s) {
  const RunCounters& c = s.counters;
  uint64_t failed = 0;
  for (const auto& [status, n] : s.by_status)
    if (status != VoStatus::kSuccess && status != VoStatus::kFirstFrame) failed += n;
  os << "frames:     " << c.processed << " processed of " << c.captured << " captured; " << failed
     << " failed; " << c.dropped << " dropped (VO behind); " << c.skipped << " skipped (bad input)";
  if (c.discarded_at_stop) os << "; " << c.discarded_at_stop << " discarded at stop";
  os << "\n";
  os << "status:     " << statusCounts(s) << "\n";
  const StageTimesMs m = s.medianStages();
  os << std::fixed << std::setprecision(2);
  os << "ms/frame:   median detect " << m.detect << ", depth " << m.depth << ", match " << m.match << ", ransac1 "
     << m.ransac1 << ", ransac2 " << m.ransac2 << ", refine " << m.refine << ", total " << m.total << "\n";
  std::vector<double> overhead;
  overhead.reserve(s.vo_timing.size());
  for (const auto& t : s.vo_timing) overhead.push_back(t.hooks_ms + t.sinks_ms);
  os << std::setprecision(3) << "vo thread:  hooks+sinks median " << quantile(overhead, 0.5) << " ms, p99 "
     << quantile(overhead, 0.99) << " ms per frame\n";
  std::vector<double> latency;
  latency.reserve(s.vo_timing.size());
  for (const auto& t : s.vo_timing) latency.push_back(t.latency_ms);
  os << "latency:    capture to published median " << quantile(latency, 0.5) << " ms, p99 " << quantile(latency, 0.99)
     << " ms\n";
  std::vector<double> kf_wait;
  for (const auto& t : s.vo_timing)
    if (t.kf_wait_ms >= 0) kf_wait.push_back(t.kf_wait_ms);
  if (!kf_wait.empty())
    os << "keyframes:  " << kf_wait.size() << " prepared on the second core (AKAZE, map anchoring); tracking waited for them median "
       << quantile(kf_wait, 0.5) << " ms, max " << quantile(kf_wait, 1.0) << " ms\n";
  os << std::setprecision(1) << "throughput: " << (s.wall_s > 0 ? static_cast<double>(c.processed) / s.wall_s : 0.0)
     << " frames/s over " << std::setprecision(2) << s.wall_s << " s\n";
  if (c.params_applied || c.params_rejected)
    os << "params:     " << c.params_applied << " sets applied, " << c.params_rejected << " rejected\n";
  os.unsetf(std::ios::floatfield);
}

}  // namespace rgbdvo
