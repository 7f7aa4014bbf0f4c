#include "drivers/synth_source.hpp"

#include "config/config.hpp"
#include "drivers/synth_sequence.hpp"

#include <exception>

namespace rgbdvo {

namespace {

class SynthSource : public FrameSource {
 public:
  SynthSource(const std::string& name, const synth::SequenceOptions& o) : seq_(name, o) {}

  SourceItem next() override {
    SourceItem item;
    if (next_ >= seq_.size()) {
      item.kind = SourceItem::Kind::kEnd;
      return item;
    }
    try {
      item.frame = seq_.frame(next_);
      item.kind = SourceItem::Kind::kFrame;
    } catch (const std::exception& e) {
      item.kind = SourceItem::Kind::kFailed;
      item.error = "synth:" + seq_.scenario().info().name + " frame " + std::to_string(next_) + ": " + e.what();
    }
    ++next_;
    return item;
  }

  CameraIntrinsics camera() const override { return seq_.camera(); }
  int64_t frameCount() const override { return seq_.size(); }

  std::string describe() const override {
    const CameraIntrinsics& c = seq_.camera();
    return "synth:" + seq_.scenario().info().name + " (seed " + std::to_string(seq_.options().seed) + ", " + std::to_string(seq_.size()) + " frames, " +
           std::to_string(c.width) + "x" + std::to_string(c.height) + ")";
  }

 private:
  synth::Sequence seq_;
  int next_ = 0;
};

}  // namespace

std::unique_ptr<FrameSource> makeSynthSource(const std::string& scenario, const SourceOptions& opt) {
  synth::SequenceOptions o;
  o.frames = opt.frames;
  o.seed = opt.seed;
  try {
    if (!opt.camera_file.empty()) o.camera = loadCameraFile(opt.camera_file);
    else if (!opt.camera_preset.empty()) o.camera = CameraIntrinsics::preset(opt.camera_preset);
    synth::scenarioInfo(scenario);  // unknown names fail before the scene is built
    return std::make_unique<SynthSource>(scenario, o);
  } catch (const SourceError&) {
    throw;
  } catch (const std::exception& e) {
    throw SourceError("source 'synth:" + scenario + "': " + e.what());
  }
}

std::vector<std::string> synthScenarioNames() { return synth::scenarioNames(); }

Trajectory synthGroundTruth(const std::string& scenario, int frames, uint64_t seed) {
  const synth::Scenario s(scenario, seed);
  return s.groundTruth(frames > 0 ? frames : s.info().default_frames);
}

synth::FrameRange synthHardSegment(const std::string& scenario) { return synth::scenarioInfo(scenario).hard; }

}  // namespace rgbdvo
