// bench_dataset: the two costs of tuning over a dataset, and what they make of a search on R
// machines x C cores.
//
//   build/bin/bench_dataset costs --sequence SPEC [--sequence SPEC ...] [--frames N] [--thetas M] [--reps R]
//       Per sequence, on one thread (cv::setNumThreads(1)), thread CPU time and wall time:
//       loading (decode / render), AKAZE detection at tau_lo, the consecutive distance tables, and
//       one cached candidate run, per frame (median over the repetitions). Then the model below
//       from the measured per-frame costs.
//   build/bin/bench_dataset model --load-ms L --detect-ms D --table-ms T --run-ms C [--bytes-per-frame B]
//       The model alone, from given per-frame costs.
//
// Model (per process r holding F_r frames in S_r sequences of F frames, C cores, P particles,
// G generations, K VO seeds):
//   cache  = F_r * (max(load, detect / C) + table / C)        (loading overlaps detection)
//   search = G * ceil(P * K * S_r / C) * F * run              (one run = one task)
//   total  = max_r cache + search; the broadcast / gather per generation is ignored (measured on
//   loopback: well under a millisecond against seconds of evaluation).
// The PSO wall times themselves are measured with `rgbdvo tune` (tools/bench/bench_dataset_pso.sh).
#include "tools/app/cli.hpp"
#include "core/metrics.hpp"
#include "drivers/synth_source.hpp"
#include "tuner/dataset.hpp"
#include "tuner/objective.hpp"
#include "tuner/tuning.hpp"

#include <opencv2/core.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <iostream>
#include <random>

using namespace rgbdvo;

namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }
double threadCpu() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}
double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n == 0 ? 0 : (n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]));
}
double loadAverage() {
  std::ifstream in("/proc/loadavg");
  double l = 0;
  in >> l;
  return l;
}

struct Costs {  // milliseconds per frame (thread CPU)
  double load = 0, detect = 0, table = 0, run = 0;
  double bytes_per_frame = 0;
};

void model(const Costs& c) {
  std::printf("\nmodel (per-frame CPU ms: load %.2f, detect %.2f, table %.2f, candidate run %.3f; %.2f MB/frame):\n", c.load,
              c.detect, c.table, c.run, c.bytes_per_frame / 1e6);
  std::printf("%-44s %5s %5s %3s %10s %10s %10s %9s\n", "case", "R", "C", "K", "cache", "search", "total", "MB/proc");
  struct Case {
    const char* name;
    int seqs, frames, R, C, K;
  };
  const Case cases[] = {
      {"one 800-frame sequence, this machine", 1, 800, 1, 2, 1},
      {"four sequences of 150, this machine", 4, 150, 1, 2, 1},
      {"four sequences of 150, mpirun -n 2 (1 core each)", 4, 150, 2, 1, 1},
      {"40 x 1000 frames, one 2-core box", 40, 1000, 1, 2, 1},
      {"40 x 1000 frames, one 16-core box", 40, 1000, 1, 16, 1},
      {"40 x 1000 frames, 10 x 16 cores", 40, 1000, 10, 16, 1},
      {"40 x 1000 frames, 10 x 16 cores, 4 VO seeds", 40, 1000, 10, 16, 4},
      {"40 x 1000 frames, 40 x 16 cores, 4 VO seeds", 40, 1000, 40, 16, 4},
      {"paper: fr1_room-like 1362 frames, 1 x 12", 1, 1362, 1, 12, 1},
  };
  const int P = 40, G = 21;
  auto hms = [](double s) {
    char b[32];
    if (s < 120) std::snprintf(b, sizeof b, "%.0f s", s);
    else if (s < 7200) std::snprintf(b, sizeof b, "%.1f min", s / 60);
    else std::snprintf(b, sizeof b, "%.1f h", s / 3600);
    return std::string(b);
  };
  for (const auto& k : cases) {
    const int s_r = (k.seqs + k.R - 1) / k.R;  // sequences on the busiest process
    const double f_r = static_cast<double>(s_r) * k.frames;
    const double cache = f_r * (std::max(c.load, c.detect / k.C) + c.table / k.C) / 1e3;
    const double tasks = static_cast<double>(P) * k.K * s_r;
    const double search = G * std::ceil(tasks / k.C) * k.frames * c.run / 1e3;
    std::printf("%-44s %5d %5d %3d %10s %10s %10s %9.0f\n", k.name, k.R, k.C, k.K, hms(cache).c_str(), hms(search).c_str(),
                hms(cache + search).c_str(), f_r * c.bytes_per_frame / 1e6);
  }
  std::printf("(PSO 40 x 20 = 21 generations of 40; cores fully available; the 2-core figures assume no other load)\n");
}

int costs(const cli::Args& a) {
  const std::vector<std::string> specs = a.all("sequence");
  if (specs.empty()) throw cli::UsageError("costs: --sequence SPEC required");
  const int frames = static_cast<int>(a.getInt("frames", 0));
  const int n_thetas = static_cast<int>(a.getInt("thetas", 6));
  const int reps = static_cast<int>(a.getInt("reps", 3));
  cv::setNumThreads(1);
  const VoParams base = namedParams("op2");
  const SearchSpace space = tuningSpace("all");
  std::printf("bench_dataset costs: one thread, cv::setNumThreads(1), %d thetas x %d repetitions, load average %.1f\n",
              n_thetas, reps, loadAverage());
  Costs total;
  double total_frames = 0;
  for (const auto& spec : specs) {
    // Loading alone (images kept), then detection per frame, then the tables: each timed apart
    // (rgbdvo tune overlaps loading with detection, see tuner/dataset.hpp loadEntry).
    double c0 = threadCpu();
    auto w0 = Clock::now();
    std::shared_ptr<Sequence> seq;
    {
      std::string name;
      int f = 0;
      uint64_t sd = 0;
      if (parseSynthSpec(spec, &name, &f, &sd)) {
        SourceOptions so;
        so.frames = frames > 0 ? (f > 0 ? std::min(f, frames) : frames) : f;
        so.seed = sd;
        auto src = openSource("synth:" + name, so);
        seq = std::make_shared<Sequence>();
        seq->name = spec;
        seq->cam = src->camera();
        for (SourceItem it = src->next(); it.kind == SourceItem::Kind::kFrame; it = src->next()) {
          seq->frames.push_back(it.frame);
          seq->bad_reason.push_back(validateFrame(it.frame, seq->cam.width, seq->cam.height));
        }
        seq->gt = synthGroundTruth(name, static_cast<int>(seq->frames.size()), sd);
      } else {
        seq = std::make_shared<Sequence>(loadTumSequence(spec, {}, frames));
      }
    }
    const double load_cpu = threadCpu() - c0, load_wall = since(w0);
    const int n = static_cast<int>(seq->frames.size());
    c0 = threadCpu();
    w0 = Clock::now();
    VoParams det = base;
    det.tau_a = kTuneTauLo;
    std::vector<std::optional<FrameFeatures>> feats(n);
    for (int i = 0; i < n; ++i)
      if (seq->bad_reason[i].empty()) feats[i] = extractFeatures(seq->frames[i], seq->cam, det);
    const double det_cpu = threadCpu() - c0, det_wall = since(w0);
    c0 = threadCpu();
    w0 = Clock::now();
    SequenceCache cache(seq, std::move(feats), base, kTuneTauLo);
    const double tab_cpu = threadCpu() - c0, tab_wall = since(w0);
    const auto st = cache.stats();
    std::printf("\n%s: %d frames, %d keypoints at tau_A %g (%.0f per frame), cache %.1f MB\n", spec.c_str(), n,
                st.keypoints_total, kTuneTauLo, st.keypoints_total / static_cast<double>(n), st.bytes / 1e6);
    std::printf("  load      %8.2f ms/frame CPU (%.2f wall)\n", 1e3 * load_cpu / n, 1e3 * load_wall / n);
    std::printf("  detect    %8.2f ms/frame CPU (%.2f wall)\n", 1e3 * det_cpu / n, 1e3 * det_wall / n);
    std::printf("  tables    %8.2f ms/frame CPU (%.2f wall)\n", 1e3 * tab_cpu / n, 1e3 * tab_wall / n);

    std::mt19937_64 rng(1);
    std::vector<std::pair<std::string, VoParams>> thetas{{"op2", base}};
    for (int k = 0; k < n_thetas; ++k) thetas.emplace_back("random" + std::to_string(k), space.apply(base, randomPoint(space.dims(), rng)));
    std::vector<double> run_ms;
    for (int r = 0; r < reps; ++r)
      for (const auto& [name, p] : thetas) {
        const double t = threadCpu();
        cache.run(p, false);
        run_ms.push_back(1e3 * (threadCpu() - t) / n);
      }
    std::printf("  candidate %8.3f ms/frame CPU (median of %zu runs)\n", median(run_ms), run_ms.size());
    const double build = load_cpu + det_cpu + tab_cpu;
    const double search = 840 * median(run_ms) * n / 1e3;
    std::printf("  40 x 20 PSO on this sequence, one core: cache %.1f s, 840 candidates %.1f s: the search is %.0f%% of the total\n",
                build, search, 100 * search / (build + search));
    total.load += 1e3 * load_cpu;
    total.detect += 1e3 * det_cpu;
    total.table += 1e3 * tab_cpu;
    total.run += median(run_ms) * n;
    total.bytes_per_frame += static_cast<double>(st.bytes);
    total_frames += n;
  }
  Costs per;
  per.load = total.load / total_frames;
  per.detect = total.detect / total_frames;
  per.table = total.table / total_frames;
  per.run = total.run / total_frames;
  per.bytes_per_frame = total.bytes_per_frame / total_frames;
  std::printf("\nload average at the end %.1f\n", loadAverage());
  model(per);
  return 0;
}

int modelOnly(const cli::Args& a) {
  Costs c;
  c.load = a.getDouble("load-ms", 10);
  c.detect = a.getDouble("detect-ms", 150);
  c.table = a.getDouble("table-ms", 40);
  c.run = a.getDouble("run-ms", 0.2);
  c.bytes_per_frame = a.getDouble("bytes-per-frame", 0.7e6);
  model(c);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    if (argc < 2) {
      std::fprintf(stderr, "usage: bench_dataset costs --sequence SPEC [...] | model --run-ms C ... (see the source header)\n");
      return 2;
    }
    const std::string mode = argv[1];
    const cli::Args a(std::vector<std::string>(argv + 2, argv + argc), {},
                      {"frames", "thetas", "reps", "load-ms", "detect-ms", "table-ms", "run-ms", "bytes-per-frame"},
                      {"sequence"});
    if (mode == "costs") return costs(a);
    if (mode == "model") return modelOnly(a);
    std::fprintf(stderr, "bench_dataset: unknown mode '%s' (costs | model)\n", mode.c_str());
    return 2;
  } catch (const cli::UsageError& e) {
    std::fprintf(stderr, "bench_dataset: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_dataset: error: %s\n", e.what());
    return 1;
  }
}
