// Nothing lost, nothing silent: checked writes on a full disk, exit codes a script can trust,
// settings validated before any source is opened, input files that cannot hang or flood us,
// and messages that never echo raw bytes.
#include "config/config.hpp"
#include "core/text.hpp"
#include "core/trajectory.hpp"
#include "fake_source.hpp"
#include "test_support.hpp"
#include "tools/app/runtime.hpp"
#include "tools/app/sinks.hpp"
#ifdef RGBDVO_HAVE_LCM
#include "lcm/bus.hpp"
#include "lcm/wire_check.hpp"
#include "rgbdvo/odometry_t.hpp"
#include "rgbdvo/tuning_event_t.hpp"
#include <lcm/lcm-cpp.hpp>
#endif

#include <sys/mount.h>
#include <sys/stat.h>
#include <sys/wait.h>

#include <cstdio>
#include <fstream>
#include <sstream>

using namespace rgbdvo;
using namespace rgbdvo::test;
namespace fs = std::filesystem;

namespace {

// Runs `cmd` under `timeout` (a regression that reads forever must fail, not hang the suite).
Cmd shell(const std::string& cmd, int timeout_s = 120) {
  return runCaptured("timeout -s KILL " + std::to_string(timeout_s) + " " + cmd + " 2>&1");
}

std::string exe() { return binPath("rgbdvo"); }

int poseLines(const std::string& text) {
  int n = 0;
  std::istringstream is(text);
  for (std::string line; std::getline(is, line);)
    if (!line.empty() && line[0] != '#') ++n;
  return n;
}

// "trajectory: PATH (N poses)" -> N, or -1.
long claimedPoses(const std::string& out) {
  const auto p = out.find("trajectory: ");
  if (p == std::string::npos) return -1;
  const auto q = out.find(" (", p);
  return q == std::string::npos ? -1 : std::stol(out.substr(q + 2));
}

// A tmpfs of `bytes` mounted on a fresh folder; unmounted when destroyed. ok() is false where
// mounting is not permitted (not root, no CAP_SYS_ADMIN): the caller then skips.
struct SmallTmpfs {
  fs::path dir;
  bool mounted = false;
  SmallTmpfs(const std::string& tag, size_t bytes) : dir(tempDir(tag) / "mnt") {
    fs::create_directories(dir);
    const std::string opts = "size=" + std::to_string(bytes);
    mounted = ::mount("tmpfs", dir.c_str(), "tmpfs", 0, opts.c_str()) == 0;
  }
  ~SmallTmpfs() {
    if (mounted) ::umount2(dir.c_str(), MNT_DETACH);
  }
  bool ok() const { return mounted; }
};

#define RGBDVO_REQUIRE_TMPFS(fsvar)                                            \
  if (!fsvar.ok()) {                                                           \
    WARN("skipped: cannot mount a small tmpfs here (needs root): " << errno); \
    return;                                                                    \
  }

std::string writeFile(const fs::path& p, const std::string& text) {
  std::ofstream(p, std::ios::binary) << text;
  return p.string();
}

}  // namespace

// ---------------------------------------------------------------------------------- full disk

TEST_CASE("A full disk ends the run with exit 1 naming the file and errno, and the summary counts only what is on disk", "[reliability]") {
  SECTION("--trajectory /dev/full") {
    const auto dir = tempDir("full_traj");
    writeSmallTumFolder(dir / "tum", 5);
    const Cmd c = shell(exe() + " run --quiet --source tum:" + (dir / "tum").string() + " --trajectory /dev/full");
    INFO(c.out);
    CHECK(c.rc == 1);
    CHECK(c.out.find("trajectory '/dev/full': write failed: No space left on device") != std::string::npos);
  }
  SECTION("--stats /dev/full") {
    const auto dir = tempDir("full_stats");
    writeSmallTumFolder(dir / "tum", 5);
    const Cmd c = shell(exe() + " run --quiet --source tum:" + (dir / "tum").string() + " --trajectory " +
                        (dir / "t.txt").string() + " --stats /dev/full");
    INFO(c.out);
    CHECK(c.rc == 1);
    CHECK(c.out.find("stats file '/dev/full': write failed: No space left on device") != std::string::npos);
  }
  SECTION("a 4 KiB tmpfs: exit 1, whole lines only, and the summary's count is the file's") {
    SmallTmpfs t("full_tmpfs", 4096);
    RGBDVO_REQUIRE_TMPFS(t);
    const auto dir = tempDir("full_tmpfs_src");
    writeSmallTumFolder(dir / "tum", 120);
    const fs::path traj = t.dir / "traj.txt";
    const Cmd c = shell(exe() + " run --quiet --source tum:" + (dir / "tum").string() + " --trajectory " + traj.string());
    INFO(c.out);
    CHECK(c.rc == 1);
    CHECK(c.out.find("trajectory '" + traj.string() + "': write failed: No space left on device") != std::string::npos);
    const std::string text = slurp(traj);
    REQUIRE(!text.empty());
    CHECK(text.back() == '\n');  // no torn last line
    const int lines = poseLines(text);
    CHECK(lines > 10);
    CHECK(lines < 120);
    CHECK(claimedPoses(c.out) == lines);
  }
}

TEST_CASE("Sinks on a full tmpfs stop the runtime with the file's name and keep whole lines", "[reliability]") {
  SmallTmpfs t("full_sinks", 4096);
  RGBDVO_REQUIRE_TMPFS(t);
  FakeSourceOptions o;
  o.frames = 200;
  Runtime rt(std::make_unique<FakeSource>(o), o.camera, VoParams{}, {});
  const fs::path stats = t.dir / "stats.csv";
  auto sink = std::make_shared<StatsCsvSink>(stats.string());
  rt.addSink(sink);
  const RunSummary s = rt.run();
  CHECK(s.failed);
  CHECK(s.failure == "stats file '" + stats.string() + "': write failed: No space left on device");
  const std::string text = slurp(stats);
  REQUIRE(!text.empty());
  CHECK(text.back() == '\n');
  CHECK(static_cast<uint64_t>(std::count(text.begin(), text.end(), '\n')) == sink->rowsWritten() + 1);  // + header
  CHECK(sink->rowsWritten() < 200);
}

#ifdef RGBDVO_HAVE_LCM
TEST_CASE("An LCM file:// log on a full disk fails the run, and the log holds whole events only", "[reliability][lcm]") {
  SECTION("/dev/full through rgbdvo run") {
    const auto dir = tempDir("full_lcm");
    writeSmallTumFolder(dir / "tum", 5);
    const Cmd c = shell(exe() + " run --quiet --source tum:" + (dir / "tum").string() + " --trajectory " +
                        (dir / "t.txt").string() + " --lcm 'file:///dev/full?mode=w'");
    INFO(c.out);
    CHECK(c.rc == 1);
    CHECK(c.out.find("LCM log '/dev/full': write failed: No space left on device") != std::string::npos);
  }
  SECTION("a 4 KiB tmpfs") {
    SmallTmpfs t("full_lcm_tmpfs", 4096);
    RGBDVO_REQUIRE_TMPFS(t);
    const fs::path log = t.dir / "run.lcmlog";
    FakeSourceOptions o;
    o.frames = 200;
    Runtime rt(std::make_unique<FakeSource>(o), o.camera, VoParams{}, {});
    auto pub = std::make_shared<LcmPublisher>(LcmBus::open("file://" + log.string() + "?mode=w"), LcmChannels{});
    rt.addSink(std::make_shared<LcmSink>(pub));
    const RunSummary s = rt.run();
    CHECK(s.failed);
    CHECK(s.failure == "LCM log '" + log.string() + "': write failed: No space left on device");
    const PublisherStats ps = pub->stats();
    CHECK(ps.publish_errors > 0);
    // Every event in the file decodes; their number is what the publisher counted as sent.
    lcm::LogFile f(log.string(), "r");
    REQUIRE(f.good());
    uint64_t events = 0;
    while (const lcm::LogEvent* ev = f.readNextEvent()) {
      if (ev->channel == "RGBDVO_ODOMETRY") {
        rgbdvo::odometry_t m;
        CHECK(m.decode(ev->data, 0, ev->datalen) == ev->datalen);
      }
      ++events;
    }
    CHECK(events == ps.published);
    CHECK(static_cast<uintmax_t>(fs::file_size(log)) <= 4096);
  }
}
#endif

#ifdef RGBDVO_HAVE_LCM
TEST_CASE("A malformed tuning_event_t (negative array count) is a counted decode error, not a crash", "[reliability][lcm]") {
  // Found by fuzz_lcm_decode: lcm-gen's decode resizes its arrays to n_extra, and throws
  // std::length_error out of the LCM callback when n_extra < 0.
  rgbdvo::tuning_event_t t{};
  t.message = "x";
  std::string bytes(static_cast<size_t>(t.getEncodedSize()), '\0');
  REQUIRE(t.encode(&bytes[0], 0, static_cast<int>(bytes.size())) == static_cast<int>(bytes.size()));
  // n_extra follows the 8-byte hash and utime, kind, job_id, trigger_seq, window_first/last_seq,
  // evaluations, duration_ms, theta_old[5], theta_new[5] (big endian).
  const size_t at = 8 + 8 + 1 + 8 + 8 + 8 + 8 + 4 + 8 + 40 + 40;
  bytes[at] = '\xff';
  bytes[at + 1] = '\xfe';  // n_extra = -2
  auto bus = LcmBus::open("memq://");
  LcmListener listener(bus, LcmChannels{});
  bus->lcm().publish("RGBDVO_TUNING", bytes.data(), static_cast<unsigned>(bytes.size()));
  bus->lcm().publish("RGBDVO_TUNING", bytes.data(), static_cast<unsigned>(bytes.size()));
  for (int i = 0; i < 2; ++i) CHECK(listener.handle(1000) > 0);
  const ListenerStats st = listener.stats();
  CHECK(st.decode_errors == 2);
  CHECK(st.n_tuning == 0);
}
#endif

#ifdef RGBDVO_HAVE_LCM
namespace {

template <class Msg>
std::string encodeMsg(const Msg& m) {
  std::string bytes(static_cast<size_t>(m.getEncodedSize()), '\0');
  REQUIRE(m.encode(&bytes[0], 0, static_cast<int>(bytes.size())) == static_cast<int>(bytes.size()));
  return bytes;
}

void putInt32BigEndian(std::string& bytes, size_t at, int32_t v) {
  const uint32_t u = static_cast<uint32_t>(v);
  for (int i = 0; i < 4; ++i) bytes[at + static_cast<size_t>(i)] = static_cast<char>((u >> (24 - 8 * i)) & 0xff);
}

// Every byte count of a good encoding: the whole is accepted with its exact size (trailing bytes
// ignored, as LCM decoders do), every truncation and a foreign fingerprint are refused.
template <class Msg>
void checkWalkMatchesEncoder(const Msg& m) {
  const std::string bytes = encodeMsg(m);
  INFO(Msg::getTypeName() << ", " << bytes.size() << " bytes");
  lcmwire::WireCheck c = lcmwire::checkWire<Msg>(bytes.data(), bytes.size());
  CHECK(c.ok);
  CHECK(c.why.empty());
  CHECK(c.size == bytes.size());
  const std::string longer = bytes + "trailing";
  c = lcmwire::checkWire<Msg>(longer.data(), longer.size());
  CHECK(c.ok);
  CHECK(c.size == bytes.size());
  size_t refused = 0;
  for (size_t n = 0; n < bytes.size(); ++n) refused += lcmwire::checkWire<Msg>(bytes.data(), n).ok ? 0 : 1;
  CHECK(refused == bytes.size());
  std::string foreign = bytes;
  foreign[3] = static_cast<char>(foreign[3] ^ 0x10);
  c = lcmwire::checkWire<Msg>(foreign.data(), foreign.size());
  CHECK_FALSE(c.ok);
  CHECK(c.why == std::string(Msg::getTypeName()) + ": fingerprint at byte 0 is not " + Msg::getTypeName() + "'s");
  Msg back;
  c = lcmwire::decodeChecked(bytes.data(), bytes.size(), back);
  CHECK(c.ok);
  CHECK(encodeMsg(back) == bytes);
}

}  // namespace

TEST_CASE("The LCM wire check walks every rgbdvo type as the generated encoder lays it out", "[reliability][lcm]") {
  rgbdvo::pose_t p{};
  p.utime = 42;
  p.orientation[0] = 1;
  checkWalkMatchesEncoder(p);
  rgbdvo::odometry_t o{};
  o.seq = 7;
  o.t_total_ms = 3.5f;
  checkWalkMatchesEncoder(o);
  rgbdvo::tuning_event_t t{};
  checkWalkMatchesEncoder(t);  // n_extra 0, empty message
  t.n_extra = 2;
  t.extra_names = {"akaze_octaves", ""};
  t.extra_old = {4, 120};
  t.extra_new = {3, 90};
  t.message = "applied";
  checkWalkMatchesEncoder(t);
  rgbdvo::info_t info{};
  checkWalkMatchesEncoder(info);
  info.version = "0.1.0";
  info.source = "synth:textured";
  info.params = "d_e1_m=0.05 gamma_o1=0.5";
  info.frames = "body";
  checkWalkMatchesEncoder(info);
}

TEST_CASE("A tuning_event_t whose string length is negative, 0 or past the end is refused before lcm-gen's decode", "[reliability][lcm]") {
  // Found by fuzz_lcm_decode: lcm-gen's decode checks a string length only against what is left
  // and then assigns length - 1 bytes, so INT_MIN overflows (undefined behaviour; in a Release
  // build a 2 GiB read past the buffer) and 0 or -1 ask for ~SIZE_MAX bytes.
  rgbdvo::tuning_event_t t{};
  t.kind = rgbdvo::tuning_event_t::KIND_FINISHED;
  t.n_extra = 1;
  t.extra_names = {"max_hamming"};
  t.extra_old = {120};
  t.extra_new = {90};
  t.message = "applied";
  const std::string good = encodeMsg(t);
  // The first extra name's length follows the hash and utime, kind, job_id, trigger_seq,
  // window_first/last_seq, evaluations, duration_ms, theta_old[5], theta_new[5], n_extra; the
  // message's length is the last field but its bytes.
  const size_t name_at = 8 + 8 + 1 + 8 + 8 + 8 + 8 + 4 + 8 + 40 + 40 + 2;
  const size_t message_at = good.size() - t.message.size() - 1 - 4;
  const int32_t left_after_message_len = static_cast<int32_t>(good.size() - message_at - 4);
  struct Case {
    size_t at;
    int32_t len;
    const char* field;
  };
  const Case cases[] = {
      {message_at, INT32_MIN, "message"}, {message_at, -1, "message"},
      {message_at, 0, "message"},         {message_at, left_after_message_len + 1, "message"},
      {message_at, INT32_MAX, "message"}, {name_at, INT32_MIN, "extra_names[]"},
      {name_at, -7, "extra_names[]"},
  };
  auto bus = LcmBus::open("memq://");
  LcmListener listener(bus, LcmChannels{});
  uint64_t sent = 0;
  for (const Case& k : cases) {
    std::string bad = good;
    putInt32BigEndian(bad, k.at, k.len);
    INFO(k.field << " length " << k.len);
    const lcmwire::WireCheck c = lcmwire::checkWire<rgbdvo::tuning_event_t>(bad.data(), bad.size());
    CHECK_FALSE(c.ok);
    CHECK(c.why.rfind(std::string("tuning_event_t: ") + k.field + " at byte " + std::to_string(k.at) +
                          " has string length " + std::to_string(k.len) + ", must be 1..",
                      0) == 0);
    bus->lcm().publish("RGBDVO_TUNING", bad.data(), static_cast<unsigned>(bad.size()));
    CHECK(listener.handle(1000) > 0);
    ++sent;
    const ListenerStats st = listener.stats();
    CHECK(st.decode_errors == sent);
    CHECK(st.n_tuning == 0);
    CHECK(st.last_decode_error == c.why);
  }
  // The same message with its lengths intact is decoded.
  bus->lcm().publish("RGBDVO_TUNING", good.data(), static_cast<unsigned>(good.size()));
  CHECK(listener.handle(1000) > 0);
  const ListenerStats st = listener.stats();
  CHECK(st.decode_errors == sent);
  CHECK(st.n_tuning == 1);
  CHECK(st.tuning_message == "applied");
}
#endif

TEST_CASE("CheckedLineWriter cuts a torn line and reports the same error afterwards", "[reliability]") {
  SmallTmpfs t("checked_writer", 4096);
  RGBDVO_REQUIRE_TMPFS(t);
  const fs::path p = t.dir / "lines.txt";
  CheckedLineWriter w(p.string(), "test file");
  const std::string line(99, 'x');  // 100 bytes with the newline: 4096 is not a multiple
  std::string error;
  try {
    for (int i = 0; i < 1000; ++i) w.writeLine(line);
  } catch (const std::runtime_error& e) {
    error = e.what();
  }
  CHECK(error == "test file '" + p.string() + "': write failed: No space left on device");
  CHECK(w.linesWritten() == 40);
  CHECK(fs::file_size(p) == 4000);
  CHECK_THROWS_WITH(w.writeLine("more"), error);
  CHECK_THROWS_WITH(w.flush(), error);
}

// -------------------------------------------------------------------------------- exit codes

TEST_CASE("A run in which no frame produced a pose exits 1", "[reliability]") {
  const auto dir = tempDir("no_pose");
  writeSmallTumFolder(dir / "tum", 6);
  for (const auto& e : fs::directory_iterator(dir / "tum" / "rgb")) std::ofstream(e.path(), std::ios::trunc) << "not a png";
  const std::string traj = (dir / "t.txt").string();
  const Cmd c = shell(exe() + " run --quiet --source tum:" + (dir / "tum").string() + " --trajectory " + traj);
  INFO(c.out);
  CHECK(c.rc == 1);
  CHECK(c.out.find("no frame produced a pose (6 captured, 6 skipped as bad input, 0 processed)") != std::string::npos);
  CHECK(c.out.find("trajectory: " + traj + " (0 poses)") != std::string::npos);
}

TEST_CASE("Cameras that are not finite or out of range are refused before any frame (exit 2)", "[reliability]") {
  const auto dir = tempDir("bad_camera");
  writeSmallTumFolder(dir / "tum", 3);
  const std::string base = "fx: 131.25\nfy: 131.25\ncx: 79.5\ncy: 59.5\nwidth: 160\nheight: 120\n";
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"fx_inf", "fx: .inf\nfy: 131.25\ncx: 79.5\ncy: 59.5\nwidth: 160\nheight: 120\n"},
      {"fx_tiny", "fx: 1e-300\nfy: 131.25\ncx: 79.5\ncy: 59.5\nwidth: 160\nheight: 120\n"},
      {"fx_nan", "fx: nan\nfy: 131.25\ncx: 79.5\ncy: 59.5\nwidth: 160\nheight: 120\n"},
      {"depth_inf", base + "depth_scale: inf\n"},
      {"dist_nan", base + "distortion: [0, .nan, 0, 0, 0]\n"},
      {"dist_inf", base + "distortion: [0, 0, 1e999, 0, 0]\n"},
      {"width_huge", "fx: 131.25\nfy: 131.25\ncx: 79.5\ncy: 59.5\nwidth: 1e12\nheight: 120\n"},
      {"width_nan", "fx: 131.25\nfy: 131.25\ncx: 79.5\ncy: 59.5\nwidth: nan\nheight: 120\n"},
      {"width_frac", "fx: 131.25\nfy: 131.25\ncx: 79.5\ncy: 59.5\nwidth: 160.5\nheight: 120\n"},
  };
  for (const auto& [tag, text] : cases) {
    const std::string cam = writeFile(dir / (tag + ".yaml"), text);
    const Cmd c = shell(exe() + " run --quiet --source tum:" + (dir / "tum").string() + " --camera " + cam +
                        " --trajectory " + (dir / "t.txt").string());
    INFO(tag << ": " << c.out);
    CHECK(c.rc == 2);
    CHECK(c.out.find(cam) != std::string::npos);
    CHECK(c.out.find("-2147483648") == std::string::npos);
    CHECK(c.out.find("frames:") == std::string::npos);  // no frame was read
  }
  // The direct API too (a camera made in code).
  CameraIntrinsics c;
  c.fx = 1e-300;
  CHECK_FALSE(c.validate().empty());
  c = CameraIntrinsics{};
  c.distortion[2] = std::nan("");
  CHECK(c.validate().find("distortion[2]") != std::string::npos);
}

// ------------------------------------------------------------------------- silent conversions

TEST_CASE("Integers are parsed as integers and range-checked before conversion", "[reliability]") {
  const auto dir = tempDir("ints");
  auto params = [&](const std::string& text) { return loadParamsFile(writeFile(dir / "p.yaml", text)); };
  auto runcfg = [&](const std::string& text) { return loadRunConfig(writeFile(dir / "r.yaml", text)); };
  CHECK_THROWS_WITH(params("akaze_octaves: 4.6\n"), Catch::Contains("p.yaml:1: akaze_octaves = '4.6': expected an integer"));
  CHECK_THROWS_WITH(params("akaze_octaves: 0x4\n"), Catch::Contains("expected an integer"));
  CHECK_THROWS_WITH(params("akaze_octaves: 99\n"), Catch::Contains("must be an integer in [1, 8]"));
  CHECK_THROWS_WITH(params("seed: 1e19\n"), Catch::Contains("seed = '1e19'"));
  CHECK_THROWS_WITH(params("seed: 18446744073709551616\n"), Catch::Contains("must be an integer in [0, 18000000000000000000]"));
  CHECK_THROWS_WITH(params("seed: 18000000000000000001\n"), Catch::Contains("must be an integer in [0, 18000000000000000000]"));
  CHECK(params("seed: 18000000000000000000\n").seed == 18000000000000000000ULL);
  CHECK(params("seed: 10000000000000000001\n").seed != params("seed: 10000000000000000000\n").seed);
  CHECK_THROWS_WITH(runcfg("runtime:\n  queue_capacity: 1.9\n"), Catch::Contains("r.yaml:2: runtime.queue_capacity = '1.9': expected an integer"));
  CHECK_THROWS_WITH(runcfg("runtime:\n  queue_capacity: 0x10\n"), Catch::Contains("expected an integer"));
  CHECK_THROWS_WITH(runcfg("runtime:\n  queue_capacity: 99999999999999999999\n"), Catch::Contains("must be an integer in [1, 1000]"));
  CHECK_THROWS_WITH(runcfg("online_tuner:\n  window: nan\n"), Catch::Contains("expected an integer"));
  CHECK(runcfg("runtime:\n  queue_capacity: 16\n").queue_capacity == 16);
  CHECK_THROWS_WITH(runcfg("online_tuner:\n  budget_ms: .inf\n"), Catch::Contains("expected a finite number"));

  writeSmallTumFolder(dir / "tum", 3);
  const std::string run = exe() + " run --quiet --source tum:" + (dir / "tum").string() + " --trajectory " + (dir / "t.txt").string();
  for (const char* opt : {"--frames 4294967299", "--queue 99999999999999", "--queue 0", "--seed 1e19",
                                 "--seed -1", "--seed 18446744073709551616", "--frames 3.5", "--queue 0x10"}) {
    const Cmd c = shell(run + " " + opt);
    INFO(opt << ": " << c.out);
    CHECK(c.rc == 2);
    CHECK(c.out.find("frames:") == std::string::npos);
  }
}

TEST_CASE("Duplicate YAML keys are refused with both lines", "[reliability]") {
  const auto dir = tempDir("dupkeys");
  CHECK_THROWS_WITH(loadParamsFile(writeFile(dir / "p.yaml", "tau_a: 0.001\ngamma_o1: 0.5\ntau_a: 0.002\n")),
                    Catch::Contains("p.yaml:3: duplicate key 'tau_a' (first at line 1)"));
  CHECK_THROWS_WITH(loadCameraFile(writeFile(dir / "c.yaml", "camera:\n  fx: 500\n  fx: 600\n")),
                    Catch::Contains("c.yaml:3: duplicate key 'fx' (first at line 2)"));
  CHECK_THROWS_WITH(loadRunConfig(writeFile(dir / "r.yaml", "runtime:\n  realtime: true\nruntime:\n  queue_capacity: 2\n")),
                    Catch::Contains("r.yaml:3: duplicate key 'runtime' (first at line 1)"));
  const Cmd c = shell(exe() + " run --config " + (dir / "r.yaml").string() + " --source synth:textured --trajectory " +
                      (dir / "t.txt").string());
  CHECK(c.rc == 2);
}

// ------------------------------------------------------------------------ input files, messages

TEST_CASE("Ground truth must be a regular file: a directory, /dev/zero or a FIFO is refused at once", "[reliability]") {
  const auto dir = tempDir("gt_kinds");
  writeSmallTumFolder(dir / "tum", 3);
  const std::string fifo = (dir / "gt.fifo").string();
  REQUIRE(::mkfifo(fifo.c_str(), 0600) == 0);
  for (const std::string& gt : {(dir / "tum").string(), std::string("/dev/zero"), fifo}) {
    const Cmd c = shell(exe() + " run --quiet --source tum:" + (dir / "tum").string() + " --gt " + gt +
                            " --trajectory " + (dir / "t.txt").string(),
                        30);
    INFO(gt << ": " << c.out);
    CHECK(c.rc == 2);
    CHECK(c.out.find("--gt " + gt + ": ") != std::string::npos);
  }
  CHECK_THROWS_WITH(readTumTrajectory("/dev/zero"), Catch::Contains("not a regular file"));
  CHECK_THROWS_WITH(readTumTrajectory(fifo), Catch::Contains("not a regular file"));
  CHECK_THROWS_WITH(readTumTrajectory(dir.string()), Catch::Contains("is a directory"));
  // A regular file holding one endless line is cut at the bound, with its line number.
  const std::string longline = writeFile(dir / "long.txt", "1 0 0 0 0 0 0 1\n" + std::string(200000, '7'));
  CHECK_THROWS_WITH(readTumTrajectory(longline), Catch::Contains("long.txt:2: line longer than 65536 bytes"));
  // A ground truth that does not parse is an error, not "no ground truth".
  const std::string bad = writeFile(dir / "bad.txt", "1 2 3\n");
  const Cmd c = shell(exe() + " run --quiet --source tum:" + (dir / "tum").string() + " --gt " + bad + " --trajectory " +
                      (dir / "t.txt").string());
  CHECK(c.rc == 1);
  CHECK(c.out.find("bad.txt:1: expected 'timestamp tx ty tz qx qy qz qw'") != std::string::npos);
}

TEST_CASE("Input lists: endless lines, non-regular files and symlink loops are reported, not skipped", "[reliability]") {
  const auto dir = tempDir("lists");
  writeSmallTumFolder(dir / "tum", 3);
  SECTION("a symlink-loop associate.txt is an error, not a fallback to rgb.txt") {
    fs::create_symlink("associate.txt", dir / "tum" / "associate.txt");
    CHECK_THROWS_WITH(openSource("tum:" + (dir / "tum").string()), Catch::Contains("associate.txt") && Catch::Contains("symlink loop"));
  }
  SECTION("a FIFO rgb.txt") {
    fs::remove(dir / "tum" / "rgb.txt");
    REQUIRE(::mkfifo((dir / "tum" / "rgb.txt").c_str(), 0600) == 0);
    CHECK_THROWS_WITH(openSource("tum:" + (dir / "tum").string()), Catch::Contains("rgb.txt: is not a regular file"));
  }
  SECTION("an endless line") {
    std::ofstream(dir / "tum" / "rgb.txt", std::ios::app) << std::string(100000, 'a');
    CHECK_THROWS_WITH(openSource("tum:" + (dir / "tum").string()), Catch::Contains("line longer than 65536 bytes"));
  }
}

TEST_CASE("Messages name the file and key for non-scalars and directories, and escape raw bytes", "[reliability]") {
  const auto dir = tempDir("messages");
  CHECK_THROWS_WITH(loadRunConfig(writeFile(dir / "a.yaml", "source: [a]\n")),
                    Catch::Contains("a.yaml:1: source: expected a string, not a list or map"));
  CHECK_THROWS_WITH(loadRunConfig(writeFile(dir / "b.yaml", "lcm:\n  url: [1]\n")),
                    Catch::Contains("b.yaml:2: lcm.url: expected a string"));
  fs::create_directories(dir / "pdir");
  CHECK_THROWS_WITH(loadRunConfig(writeFile(dir / "c.yaml", "params: pdir\n")), Catch::Contains("is a directory"));
  CHECK_THROWS_WITH(loadParamsFile("/dev/zero"), Catch::Contains("/dev/zero: is not a regular file"));
  // Raw bytes from a list (a path with escape sequences, a NUL) reach the terminal escaped: in
  // the warning for the frame, and in a fatal error naming the source.
  writeSmallTumFolder(dir / "tum", 3);
  std::string rgb = slurp(dir / "tum" / "rgb.txt");
  const std::string raw = std::string("rgb/\x1b[31m\xff\x01", 11) + std::string(1, '\0') + "x.png";
  const auto second = rgb.find('\n', rgb.find('\n', rgb.find('\n') + 1) + 1);  // end of the 2nd entry (after a comment)
  const auto space = rgb.rfind(' ', second);
  rgb.replace(space + 1, second - space - 1, raw);
  writeFile(dir / "tum" / "rgb.txt", rgb);
  const Cmd c = shell(exe() + " run --quiet --source tum:" + (dir / "tum").string() + " --trajectory " + (dir / "t.txt").string());
  INFO(c.out);
  CHECK(c.rc == 0);
  CHECK(c.out.find("rgb/\\x1b[31m\\xff\\x01\\x00x.png") != std::string::npos);
  for (char ch : c.out) CHECK((ch == '\n' || (static_cast<unsigned char>(ch) >= 0x20 && ch != 0x7f)));
  const Cmd d = shell(exe() + " run --quiet --source \"$(printf 'tum:/nonexistent\\033[2J\\007')\" --trajectory " + (dir / "t.txt").string());
  INFO(d.out);
  CHECK(d.rc == 1);
  CHECK(d.out.find("tum:/nonexistent\\x1b[2J\\x07: no such folder") != std::string::npos);
  for (char ch : d.out) CHECK((ch == '\n' || (static_cast<unsigned char>(ch) >= 0x20 && ch != 0x7f)));
  CHECK(escapeForMessage(std::string("a\x01\x1b\xff\n", 5)) == "a\\x01\\x1b\\xff\\n");
  CHECK(escapeForMessage("h\xc3\xa9llo") == "h\xc3\xa9llo");  // valid UTF-8 kept
  CHECK(escapeForMessage(std::string(500, 'x'), 100).find("...(400 more bytes)") != std::string::npos);
}

// --------------------------------------------------------------------------- late usage errors

TEST_CASE("Bad online_tuner values and an unwritable --trajectory exit 2 before the source is opened", "[reliability]") {
  const auto dir = tempDir("early");
  // A source that would fail to open: if it were opened first, its error would be the message.
  const std::string src = " --source tum:" + (dir / "nonexistent").string();
  const std::string traj = " --trajectory " + (dir / "t.txt").string();
  const std::vector<std::string> configs = {"online_tuner:\n  tau_lo: 0.005\n  tau_hi: 0.001\n",
                                            "online_tuner:\n  knob: bogus\n", "online_tuner:\n  cpu: -3\n",
                                            "online_tuner:\n  fitness: nonesuch\n"};
  for (size_t i = 0; i < configs.size(); ++i) {
    const std::string cfg = writeFile(dir / ("o" + std::to_string(i) + ".yaml"), configs[i]);
    const Cmd c = shell(exe() + " run --quiet --online --config " + cfg + src + traj);
    INFO(configs[i] << c.out);
    CHECK(c.rc == 2);
    CHECK(c.out.find("online_tuner") != std::string::npos);
    CHECK(c.out.find("nonexistent") == std::string::npos);
    CHECK_FALSE(fs::exists(dir / "t.txt"));
  }
  const Cmd c = shell(exe() + " run --quiet" + src + " --trajectory " + (dir / "no" / "such" / "t.txt").string());
  INFO(c.out);
  CHECK(c.rc == 2);
  CHECK(c.out.find("trajectory '" + (dir / "no" / "such" / "t.txt").string() + "': cannot open for writing") != std::string::npos);
  // A source that fails after the outputs were opened leaves no empty output behind, and never
  // removes what is not a regular file.
  const Cmd d = shell(exe() + " run --quiet" + src + traj + " --stats /dev/null");
  CHECK(d.rc == 1);
  CHECK_FALSE(fs::exists(dir / "t.txt"));
  CHECK(fs::exists("/dev/null"));
  // Config errors exit 2 whatever their section (parameters, camera, runtime, lcm).
  for (const char* text : {"params:\n  tau_a: 5\n", "camera:\n  fx: -1\n", "runtime:\n  realtime: maybe\n", "runtime:\n  queue_capacity: 0\n", "T_body_camera:\n  ? [translation]\n  : [0, 0, 0]\n", "lcm:\n  url: [1]\n",
                                  "bogus: 1\n"}) {
    const std::string cfg = writeFile(dir / "x.yaml", text);
    const Cmd e = shell(exe() + " run --quiet --config " + cfg + src + traj);
    INFO(text << e.out);
    CHECK(e.rc == 2);
  }
}
