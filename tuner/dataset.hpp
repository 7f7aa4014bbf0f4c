/// Tuning over a dataset: which sequences, how each is loaded into an evaluation cache, and how
/// per-sequence errors become one fitness.
///
/// An entry is a TUM folder or a synthetic scenario `synth:NAME[:FRAMES[:SEED]]` (rendered in
/// memory, ground truth by construction), with a weight, an optional frame limit (the first N
/// frames) and a holdout flag (never searched on, reported at the end).
///
/// Aggregates over the search sequences, value_i = the sequence's metric (mean over VO seeds):
///  - kNorm:    sum_i w_i value_i / base_i / sum_i w_i, base_i = the baseline parameters' value on
///              sequence i under the same VO seeds, so that a long or hard sequence (larger
///              errors in metres) does not dominate; 1.0 = as good as the baseline.
///  - kMean:    sum_i w_i value_i / sum_i w_i, metres.
///  - kMax:     max_i value_i, metres (weights ignored).
///  - kNormMax: max_i value_i / base_i.
/// Any +inf value makes the aggregate +inf (a failed sequence fails the candidate).
#pragma once

#include "rgbdvo/drivers/frame_source.hpp"
#include "rgbdvo/tuner/eval_cache.hpp"
#include "rgbdvo/tuner/thread_pool.hpp"

#include <memory>
#include <string>
#include <vector>

namespace rgbdvo {

struct DatasetEntry {
  std::string spec;      ///< TUM folder, or synth:NAME[:FRAMES[:SEED]]
  double weight = 1.0;   ///< > 0
  int max_frames = 0;    ///< > 0: only the first max_frames frames
  bool holdout = false;  ///< never used by the search; scored at the end
};

/// Reads a dataset file. One entry per line: `SPEC [WEIGHT] [weight=W] [frames=N] [holdout]`;
/// '#' starts a comment; a relative folder is relative to the file's folder. Throws
/// std::invalid_argument "FILE:LINE: ..." naming the token and the expectation.
std::vector<DatasetEntry> readDatasetFile(const std::string& path);

/// Splits "synth:NAME[:FRAMES[:SEED]]"; false when `spec` does not start with "synth:". Throws
/// std::invalid_argument for a malformed FRAMES or SEED.
bool parseSynthSpec(const std::string& spec, std::string* name, int* frames, uint64_t* seed);

/// Frames of an entry estimated without loading it (TUM: files in rgb/; synth: its frame
/// count), capped by max_frames. Used to balance the sequences over processes.
int estimateFrames(const DatasetEntry& e);

/// Owner (0..ranks-1) of each item: largest cost first onto the least-loaded rank, ties to the
/// lower index. Deterministic: every process computes the same assignment.
std::vector<int> shardByCost(const std::vector<int>& cost, int ranks);

struct LoadedSequence {
  std::shared_ptr<const SequenceCache> cache;
  double build_s = 0;  ///< wall time of loading + detection (overlapped)
  double tables_s = 0; ///< wall time of the up-front distance tables
};

/// Loads an entry and builds its cache: frames are read on the calling thread and detected
/// (AKAZE at tau_lo with `detect`'s other knobs) on `pool` while the next ones load. Without
/// `keep_images` the images are dropped after detection (the Sequence keeps seq/utime only):
/// the cache then serves every compatible() candidate, and a full re-run is impossible.
/// Without `detect_floor` (the keyframe method, whose candidates are replays from the images)
/// nothing is detected: the cache holds the frames only.
/// Throws SourceError / std::runtime_error naming the entry.
LoadedSequence loadEntry(const DatasetEntry& e, const SourceOptions& so, const VoParams& detect, double tau_lo,
                         ThreadPool* pool, bool keep_images, bool detect_floor = true);

enum class Aggregate { kNorm, kMean, kMax, kNormMax };
const char* toString(Aggregate a);
/// "norm" | "mean" | "max" | "norm-max"; throws std::invalid_argument otherwise.
Aggregate parseAggregate(const std::string& s);
/// True for the aggregates that divide by the baseline.
bool needsBaseline(Aggregate a);

/// The aggregate of per-sequence values (see the header comment). `baselines` may be empty
/// unless needsBaseline(a); weights and baselines are in the order of `values`.
double aggregate(Aggregate a, const std::vector<double>& values, const std::vector<double>& weights,
                 const std::vector<double>& baselines);

}  // namespace rgbdvo
