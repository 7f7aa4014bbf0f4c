/// Wall-clock milliseconds, for the stage times results carry (FrameResult::times and friends).
#pragma once

#include <chrono>

namespace rgbdvo {

/// Milliseconds from t0 to now on the steady clock.
inline double msSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace rgbdvo
