#include "tuner/window.hpp"

#include <stdexcept>
#include <string>

namespace rgbdvo {

AkazeKey akazeKey(const VoParams& p) {
  return {p.akaze_octaves, p.akaze_sublevels, p.akaze_diffusivity, p.akaze_decimate};
}

VoParams withAkaze(VoParams p, const AkazeKey& k) {
  p.akaze_octaves = k[0];
  p.akaze_sublevels = k[1];
  p.akaze_diffusivity = k[2];
  p.akaze_decimate = k[3];
  return p;
}

FrameWindow::FrameWindow(size_t capacity) : capacity_(capacity) {
  if (capacity < 2)
    throw std::invalid_argument("window = " + std::to_string(capacity) + ": must be >= 2 frames");
}

void FrameWindow::push(WindowFrame f) {
  if (!f.detection && !f.frame) return;
  std::lock_guard<std::mutex> lk(mu_);
  if (!frames_.empty() && f.seq <= frames_.back().seq) frames_.clear();  // stream restarted
  frames_.push_back(std::move(f));
  while (frames_.size() > capacity_) frames_.pop_front();
}

std::vector<WindowFrame> FrameWindow::snapshot() const {
  std::lock_guard<std::mutex> lk(mu_);
  return {frames_.begin(), frames_.end()};
}

size_t FrameWindow::size() const {
  std::lock_guard<std::mutex> lk(mu_);
  return frames_.size();
}

void FrameWindow::clear() {
  std::lock_guard<std::mutex> lk(mu_);
  frames_.clear();
}

}  // namespace rgbdvo
