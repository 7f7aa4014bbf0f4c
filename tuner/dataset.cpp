#include "tuner/dataset.hpp"

#include "drivers/synth_source.hpp"
#include "drivers/tum_source.hpp"
#include "tuner/optimizer.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <deque>
#include <filesystem>
#include <fstream>
#include <numeric>
#include <sstream>
#include <stdexcept>

namespace rgbdvo {

namespace fs = std::filesystem;

namespace {

double secondsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

bool parseNumber(const std::string& s, double* v) {
  if (s.empty()) return false;
  char* end = nullptr;
  *v = std::strtod(s.c_str(), &end);
  return end == s.c_str() + s.size() && std::isfinite(*v);
}

bool parseCount(const std::string& s, long long* v) {
  if (s.empty() || s.find_first_not_of("0123456789") != std::string::npos || s.size() > 18) return false;
  *v = std::stoll(s);
  return true;
}

}  // namespace

bool parseSynthSpec(const std::string& spec, std::string* name, int* frames, uint64_t* seed) {
  if (spec.rfind("synth:", 0) != 0) return false;
  std::vector<std::string> parts;
  std::stringstream ss(spec.substr(6));
  for (std::string p; std::getline(ss, p, ':');) parts.push_back(p);
  if (parts.empty() || parts[0].empty() || parts.size() > 3)
    throw std::invalid_argument("sequence '" + spec + "': expected synth:NAME[:FRAMES[:SEED]]");
  long long f = 0, s = 0;
  if (parts.size() > 1 && (!parseCount(parts[1], &f) || f < 1 || f > 1000000))
    throw std::invalid_argument("sequence '" + spec + "': FRAMES '" + parts[1] + "' must be an integer in [1, 1000000]");
  if (parts.size() > 2 && !parseCount(parts[2], &s))
    throw std::invalid_argument("sequence '" + spec + "': SEED '" + parts[2] + "' must be a non-negative integer");
  *name = parts[0];
  *frames = static_cast<int>(f);
  *seed = static_cast<uint64_t>(s);
  return true;
}

std::vector<DatasetEntry> readDatasetFile(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::invalid_argument("dataset file " + path + ": cannot be read");
  const fs::path base = fs::path(path).parent_path();
  std::vector<DatasetEntry> out;
  int line_no = 0;
  for (std::string line; std::getline(in, line);) {
    ++line_no;
    if (const size_t h = line.find('#'); h != std::string::npos) line.resize(h);
    std::istringstream ls(line);
    std::vector<std::string> tok;
    for (std::string t; ls >> t;) tok.push_back(t);
    if (tok.empty()) continue;
    const std::string where = path + ":" + std::to_string(line_no) + ": ";
    DatasetEntry e;
    e.spec = tok[0];
    if (e.spec.rfind("synth:", 0) == 0) {
      std::string n;
      int f;
      uint64_t s;
      try {
        parseSynthSpec(e.spec, &n, &f, &s);
      } catch (const std::invalid_argument& ex) {
        throw std::invalid_argument(where + ex.what());
      }
    } else if (fs::path(e.spec).is_relative()) {
      e.spec = (base / e.spec).lexically_normal().string();
    }
    for (size_t k = 1; k < tok.size(); ++k) {
      const std::string& t = tok[k];
      double v = 0;
      long long n = 0;
      if (t == "holdout") {
        e.holdout = true;
      } else if (t.rfind("weight=", 0) == 0 || (k == 1 && parseNumber(t, &v))) {
        const std::string w = t.rfind("weight=", 0) == 0 ? t.substr(7) : t;
        if (!parseNumber(w, &v) || !(v > 0))
          throw std::invalid_argument(where + "weight '" + w + "': expected a number > 0");
        e.weight = v;
      } else if (t.rfind("frames=", 0) == 0) {
        if (!parseCount(t.substr(7), &n) || n < 1 || n > 1000000)
          throw std::invalid_argument(where + "'" + t + "': expected frames=N with N in [1, 1000000]");
        e.max_frames = static_cast<int>(n);
      } else {
        throw std::invalid_argument(where + "unexpected '" + t + "' (expected WEIGHT, weight=W, frames=N or holdout)");
      }
    }
    out.push_back(e);
  }
  if (out.empty()) throw std::invalid_argument("dataset file " + path + ": no entries");
  return out;
}

int estimateFrames(const DatasetEntry& e) {
  std::string name;
  int frames = 0;
  uint64_t seed = 0;
  long long n = 0;
  if (parseSynthSpec(e.spec, &name, &frames, &seed)) {
    n = frames > 0 ? frames : 300;
  } else {
    std::error_code ec;
    for (fs::directory_iterator it(fs::path(e.spec) / "rgb", ec), end; !ec && it != end; it.increment(ec)) ++n;
  }
  if (e.max_frames > 0) n = std::min<long long>(n, e.max_frames);
  return static_cast<int>(std::max<long long>(n, 1));
}

std::vector<int> shardByCost(const std::vector<int>& cost, int ranks) {
  if (ranks < 1) throw std::invalid_argument("shard: ranks = " + std::to_string(ranks) + ": must be >= 1");
  std::vector<int> order(cost.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return cost[a] > cost[b]; });
  std::vector<long long> load(ranks, 0);
  std::vector<int> owner(cost.size(), 0);
  for (int i : order) {
    const int r = static_cast<int>(std::min_element(load.begin(), load.end()) - load.begin());
    owner[i] = r;
    load[r] += cost[i];
  }
  return owner;
}

LoadedSequence loadEntry(const DatasetEntry& e, const SourceOptions& so_in, const VoParams& detect, double tau_lo,
                         ThreadPool* pool, bool keep_images, bool detect_floor) {
  if (!detect_floor) keep_images = true;
  const auto t0 = std::chrono::steady_clock::now();
  auto seq = std::make_shared<Sequence>();
  std::unique_ptr<FrameSource> src;
  std::string synth_name;
  int synth_frames = 0;
  uint64_t synth_seed = 0;
  const bool synth = parseSynthSpec(e.spec, &synth_name, &synth_frames, &synth_seed);
  SourceOptions so = so_in;
  if (synth) {
    so.frames = synth_frames;
    if (e.max_frames > 0) so.frames = so.frames > 0 ? std::min(so.frames, e.max_frames) : e.max_frames;
    so.seed = synth_seed;
    src = makeSynthSource(synth_name, so);
    seq->name = e.spec;
  } else {
    src = makeTumSource(e.spec, so);
    seq->name = fs::path(e.spec).filename().string();
    if (seq->name.empty()) seq->name = fs::path(e.spec).parent_path().filename().string();
  }
  seq->dir = e.spec;
  seq->cam = src->camera();
  seq->images = keep_images;

  VoParams det = detect;
  det.tau_a = tau_lo;
  // Detection of frame i runs on the pool while frame i+1 loads; each task writes only its own
  // slot (a deque keeps references stable while it grows).
  std::deque<std::optional<FrameFeatures>> feats;
  {
    TaskGroup group(pool);
    while (e.max_frames <= 0 || static_cast<int>(seq->frames.size()) < e.max_frames) {
      SourceItem item = src->next();
      if (item.kind == SourceItem::Kind::kEnd) break;
      if (item.kind == SourceItem::Kind::kFailed)
        throw std::runtime_error("sequence " + e.spec + ": source failed after " + std::to_string(seq->frames.size()) +
                                 " frames: " + item.error);
      std::string bad = item.kind == SourceItem::Kind::kBadFrame
                            ? (item.error.empty() ? "bad frame" : item.error)
                            : validateFrame(item.frame, seq->cam.width, seq->cam.height);
      Frame placeholder;
      placeholder.seq = item.frame.seq;
      placeholder.utime = item.frame.utime;
      placeholder.source_name = item.frame.source_name;
      feats.emplace_back();
      if (bad.empty() && detect_floor) {
        auto frame = std::make_shared<const Frame>(keep_images ? item.frame : std::move(item.frame));
        std::optional<FrameFeatures>* slot = &feats.back();
        const CameraIntrinsics cam = seq->cam;
        group.run([slot, frame, cam, &det] { *slot = extractFeatures(*frame, cam, det); });
      }
      seq->frames.push_back(keep_images ? std::move(item.frame) : std::move(placeholder));
      seq->bad_reason.push_back(bad);
    }
    group.wait();
  }
  if (seq->frames.empty()) throw std::runtime_error("sequence " + e.spec + ": no frames");
  if (synth) {
    seq->gt = synthGroundTruth(synth_name, static_cast<int>(seq->frames.size()), synth_seed);
  } else {
    const fs::path gt = fs::path(e.spec) / "groundtruth.txt";
    if (fs::exists(gt)) seq->gt = readTumTrajectory(gt.string());
  }
  LoadedSequence out;
  out.build_s = secondsSince(t0);
  std::vector<std::optional<FrameFeatures>> fv(std::make_move_iterator(feats.begin()), std::make_move_iterator(feats.end()));
  out.cache = std::make_shared<const SequenceCache>(seq, std::move(fv), detect, tau_lo, pool);
  out.tables_s = out.cache->stats().tables_s;
  return out;
}

const char* toString(Aggregate a) {
  switch (a) {
    case Aggregate::kNorm: return "norm";
    case Aggregate::kMean: return "mean";
    case Aggregate::kMax: return "max";
    case Aggregate::kNormMax: return "norm-max";
  }
  return "?";
}

Aggregate parseAggregate(const std::string& s) {
  if (s == "norm") return Aggregate::kNorm;
  if (s == "mean") return Aggregate::kMean;
  if (s == "max") return Aggregate::kMax;
  if (s == "norm-max") return Aggregate::kNormMax;
  throw std::invalid_argument("aggregate '" + s + "': expected norm, mean, max or norm-max");
}

bool needsBaseline(Aggregate a) { return a == Aggregate::kNorm || a == Aggregate::kNormMax; }

double aggregate(Aggregate a, const std::vector<double>& values, const std::vector<double>& weights,
                 const std::vector<double>& baselines) {
  if (values.empty()) throw std::invalid_argument("aggregate: no values");
  if (weights.size() != values.size())
    throw std::invalid_argument("aggregate: " + std::to_string(weights.size()) + " weights for " +
                                std::to_string(values.size()) + " values");
  if (needsBaseline(a) && baselines.size() != values.size())
    throw std::invalid_argument("aggregate " + std::string(toString(a)) + ": " + std::to_string(baselines.size()) +
                                " baselines for " + std::to_string(values.size()) + " values");
  double num = 0, den = 0, mx = -kInf;
  for (size_t i = 0; i < values.size(); ++i) {
    if (!std::isfinite(values[i])) return kInf;
    const double v = needsBaseline(a) ? values[i] / baselines[i] : values[i];
    num += weights[i] * v;
    den += weights[i];
    mx = std::max(mx, v);
  }
  return (a == Aggregate::kMax || a == Aggregate::kNormMax) ? mx : num / den;
}

}  // namespace rgbdvo
