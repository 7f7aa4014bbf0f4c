// rgbdvo demo: the whole loop on the embedded default, in one process, no camera, no network:
// synth:textured -> runtime (capture thread, queue, VO thread) -> LCM memq:// publisher thread
// -> an in-process LCM subscriber that counts what arrives. Prints the run summary, ATE against
// the scenario's ground truth, and the subscriber's counts.
#include "config/config.hpp"
#include "drivers/frame_source.hpp"
#include "tools/app/cli.hpp"
#include "tools/app/report.hpp"
#include "tools/app/run_eval.hpp"
#include "tools/app/runtime.hpp"
#include "tools/app/sinks.hpp"
#ifdef RGBDVO_HAVE_LCM
#include "lcm/bus.hpp"
#endif

#include <atomic>
#include <chrono>
#include <iostream>
#include <thread>

using namespace rgbdvo;

namespace {
const char* kHelp = R"(usage: rgbdvo demo [--source SPEC] [--frames N] [--params P] [--trajectory OUT.txt]

Runs the odometry on the synthetic scene synth:textured (300 frames) through the real-time
runtime, publishes every pose and odometry message over LCM (memq://, in-process), receives
them with an in-process subscriber, and prints the run summary, the ATE against the scene's
ground truth, and what the subscriber counted.
  --source SPEC   another source (default synth:textured)
  --frames N      frames (default 300)
  --params P      manual | op1 | op2 | FILE (default: run's default, config/config.hpp kDefaultParams)
  --trajectory F  also write the TUM trajectory
)";
}  // namespace

static int demoCommand(const std::vector<std::string>& argv) {
  if (cli::wantsHelp(argv)) {
    std::cout << kHelp;
    return 0;
  }
  cli::Args a(argv, {}, {"source", "frames", "params", "trajectory"});
  const std::string spec = a.get("source", "synth:textured");
  const long long frames = a.getInt("frames", 300, 1, 10000000);
  if (frames < 1) throw cli::UsageError("--frames = " + std::to_string(frames) + ": expected >= 1");
  const VoParams params = a.has("params") ? resolveParams(a.get("params")) : RunConfig{}.params;

  SourceOptions so;
  so.frames = static_cast<int>(frames);
  std::unique_ptr<FrameSource> source = openSource(spec, so);
  const GroundTruth gt = sourceGroundTruth(spec, *source, so.frames, so.seed);
  const CameraIntrinsics camera = source->camera();
  RuntimeOptions ro;
  ro.max_frames = static_cast<uint64_t>(frames);
  Runtime rt(std::move(source), camera, params, ro);
  auto collector = std::make_shared<TrajectoryCollector>();
  rt.addSink(collector);
  rt.addSink(std::make_shared<LogSink>(std::cerr));
  if (a.has("trajectory")) rt.addSink(std::make_shared<TrajectorySink>(a.get("trajectory")));
  if (cli::stderrIsTty()) rt.addSink(std::make_shared<ProgressSink>(std::cerr, frames));

#ifdef RGBDVO_HAVE_LCM
  const std::string url = "memq://";
  auto bus = LcmBus::open(url);
  auto publisher = std::make_shared<LcmPublisher>(bus, LcmChannels{});
  rt.addSink(std::make_shared<LcmSink>(publisher));
  LcmListener listener(bus, LcmChannels{});
  std::atomic<bool> listening{true};
  std::thread subscriber([&] {
    while (listening.load()) listener.handle(50);
  });
#endif

  std::cout << "demo: " << rt.source().describe() << " -> VO -> LCM "
#ifdef RGBDVO_HAVE_LCM
            << url << " -> in-process subscriber"
#else
            << "(not in this build)"
#endif
            << "\n";
  const RunSummary s = rt.run();
  printRunSummary(std::cout, s);
  printAccuracy(std::cout, collector->trajectory(), gt);

#ifdef RGBDVO_HAVE_LCM
  publisher->flush(2.0);
  // The subscriber drains the memq queue on its own thread; give it a moment to catch up.
  const uint64_t expected = 2 * s.counters.processed;
  for (int i = 0; i < 100; ++i) {
    const ListenerStats st = listener.stats();
    if (st.n_pose + st.n_odometry >= expected) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  listening.store(false);
  subscriber.join();
  const ListenerStats st = listener.stats();
  const PublisherStats ps = publisher->stats();
  std::cout << "lcm:        published " << ps.published << " messages (" << ps.dropped_full << " dropped)\n";
  std::cout << "subscriber: " << st.n_pose << " poses, " << st.n_odometry << " odometry messages, seq "
            << (st.have_seq ? st.first_seq : -1) << ".." << (st.have_seq ? st.last_seq : -1) << ", " << st.gaps
            << " gaps (" << st.missing << " missing), " << st.decode_errors << " decode errors\n";
  if (st.n_odometry != s.counters.processed || st.n_pose != s.counters.processed)
    throw std::runtime_error("subscriber received " + std::to_string(st.n_odometry) + " odometry / " +
                             std::to_string(st.n_pose) + " pose messages for " + std::to_string(s.counters.processed) +
                             " frames");
#endif
  if (s.failed) throw std::runtime_error(s.failure);
  return 0;
}

static const bool kReg = cli::registerCommand("demo", "the whole loop on the synthetic default: VO -> LCM -> listener", demoCommand);
