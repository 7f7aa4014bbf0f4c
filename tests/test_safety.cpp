// A hostile but fair user: outputs that would destroy inputs or each other, closed pipes,
// signals at awkward moments, a silent LCM, YAML alias bombs and settings that make no sense.
#include "config/config.hpp"
#include "core/text.hpp"
#include "fake_source.hpp"
#include "test_support.hpp"
#include "tools/app/outputs.hpp"

#include <sched.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <regex>
#include <sstream>
#include <thread>

using namespace rgbdvo;
using namespace rgbdvo::test;
namespace fs = std::filesystem;

namespace {

// Runs `cmd` through sh under `timeout` (its own 2>&1 and pipes allowed).
Cmd shell(const std::string& cmd, int timeout_s = 120) {
  return runCaptured("timeout -s KILL " + std::to_string(timeout_s) + " sh -c '" + cmd + "' 2>&1");
}

std::string exe() { return binPath("rgbdvo"); }

void writeFile(const fs::path& p, const std::string& text) { std::ofstream(p, std::ios::binary) << text; }

int poseLines(const std::string& text) {
  int n = 0;
  std::istringstream is(text);
  for (std::string line; std::getline(is, line);)
    if (!line.empty() && line[0] != '#') ++n;
  return n;
}

}  // namespace

// ------------------------------------------------------------------------------- output safety

TEST_CASE("A run that fails before its first frame leaves existing outputs unchanged", "[safety][outputs]") {
  const auto dir = tempDir("safety_keep");
  fs::create_directories(dir / "empty");
  fs::create_directories(dir / "out");
  writeFile(dir / "out" / "keep.txt", "keep\n");
  writeFile(dir / "out" / "keep.csv", "keep csv\n");
  SECTION("an empty TUM folder") {
    const Cmd c = shell(exe() + " run --quiet --source tum:" + (dir / "empty").string() + " --trajectory " +
                        (dir / "out" / "keep.txt").string() + " --stats " + (dir / "out" / "keep.csv").string());
    INFO(c.out);
    CHECK(c.rc == 1);
  }
  SECTION("a TUM folder with bad lists") {
    fs::create_directories(dir / "bad");
    writeFile(dir / "bad" / "rgb.txt", "1.0 rgb/missing.png\n");
    writeFile(dir / "bad" / "depth.txt", "garbage line\n");
    const Cmd c = shell(exe() + " run --quiet --source tum:" + (dir / "bad").string() + " --trajectory " +
                        (dir / "out" / "keep.txt").string() + " --stats " + (dir / "out" / "keep.csv").string());
    INFO(c.out);
    CHECK(c.rc != 0);
  }
  CHECK(slurp(dir / "out" / "keep.txt") == "keep\n");
  CHECK(slurp(dir / "out" / "keep.csv") == "keep csv\n");
  CHECK(!fs::exists(dir / "out" / "keep.txt.partial"));
  CHECK(!fs::exists(dir / "out" / "keep.csv.partial"));
}

TEST_CASE("An output equal to an input or to another output is refused with exit 2 naming both", "[safety][outputs]") {
  const auto dir = tempDir("safety_clash");
  writeSmallTumFolder(dir / "tum", 6);
  writeFile(dir / "tum" / "groundtruth.txt", "1.0 0 0 0 0 0 0 1\n1.1 0 0 0 0 0 0 1\n");
  const std::string gt_before = slurp(dir / "tum" / "groundtruth.txt");
  const std::string rgb_before = slurp(dir / "tum" / "rgb.txt");
  const std::string src = " run --quiet --source tum:" + (dir / "tum").string();
  const std::string t = (dir / "t.txt").string();
  struct Case {
    std::string args, names1, names2;
  };
  fs::create_symlink(dir / "tum" / "rgb.txt", dir / "link.txt");
  const std::vector<Case> cases = {
      {" --trajectory " + (dir / "tum" / "groundtruth.txt").string(), "--trajectory", "groundtruth.txt"},
      {" --trajectory " + t + " --stats " + (dir / "tum" / "rgb.txt").string(), "--stats", "rgb.txt"},
      {" --trajectory " + (dir / "tum" / "." / "depth.txt").string(), "--trajectory", "depth.txt"},
      {" --trajectory " + (dir / "link.txt").string(), "--trajectory", "rgb.txt"},
      {" --trajectory " + t + " --stats " + t, "--stats", "--trajectory"},
      {" --trajectory " + t + " --log-file " + t, "--log-file", "--trajectory"},
      {" --trajectory " + t + " --gt " + t, "--trajectory", "--gt"},
      {" --trajectory " + (dir / "tum" / "rgb" / "x.txt").string(), "--trajectory", "image folder"},
#ifdef RGBDVO_HAVE_LCM
      {" --trajectory " + t + " --lcm file://" + t + "?mode=w", "LCM log", "--trajectory"},
#endif
  };
  writeFile(dir / "t.txt", "previous\n");
  for (const Case& k : cases) {
    const Cmd c = shell(exe() + src + k.args);
    INFO(k.args << "\n" << c.out);
    CHECK(c.rc == 2);
    CHECK(c.out.find(k.names1) != std::string::npos);
    CHECK(c.out.find(k.names2) != std::string::npos);
  }
  CHECK(slurp(dir / "tum" / "groundtruth.txt") == gt_before);
  CHECK(slurp(dir / "tum" / "rgb.txt") == rgb_before);
  // Only the log file (appended to, by request) may have grown.
  CHECK(slurp(dir / "t.txt").rfind("previous\n", 0) == 0);
  CHECK(!fs::exists(dir / "tum" / "rgb" / "x.txt"));
}

TEST_CASE("Outputs are written under NAME.partial and renamed into place when the run ends", "[safety][outputs]") {
  const auto dir = tempDir("safety_partial");
  writeSmallTumFolder(dir / "tum", 8);
  writeFile(dir / "t.txt", "previous\n");
  const Cmd c = shell(exe() + " run --quiet --source tum:" + (dir / "tum").string() + " --trajectory " +
                      (dir / "t.txt").string() + " --stats " + (dir / "s.csv").string());
  INFO(c.out);
  CHECK(c.rc == 0);
  CHECK(poseLines(slurp(dir / "t.txt")) == 8);
  CHECK(!fs::exists(dir / "t.txt.partial"));
  CHECK(!fs::exists(dir / "s.csv.partial"));
  const std::string stats = slurp(dir / "s.csv");
  CHECK(std::count(stats.begin(), stats.end(), '\n') == 9);  // header + 8 rows
  // /dev/null twice is no clash (written in place, nothing kept there).
  const Cmd d = shell(exe() + " run --quiet --source tum:" + (dir / "tum").string() + " --trajectory /dev/null --stats /dev/null");
  INFO(d.out);
  CHECK(d.rc == 0);
}

TEST_CASE("OutputFiles resolves folders, symlinks and hard links", "[safety][outputs]") {
  const auto dir = tempDir("safety_resolve");
  fs::create_directories(dir / "a");
  writeFile(dir / "a" / "in.txt", "x\n");
  fs::create_hard_link(dir / "a" / "in.txt", dir / "hard.txt");
  CHECK(OutputFiles::resolve((dir / "a" / ".." / "a" / "in.txt").string()) == OutputFiles::resolve((dir / "a" / "in.txt").string()));
  OutputFiles o;
  o.addInput("--gt", (dir / "a" / "in.txt").string());
  o.addOutput("--trajectory", (dir / "hard.txt").string());
  CHECK_THROWS_WITH(o.check(), Catch::Contains("--trajectory") && Catch::Contains("--gt"));
  OutputFiles p;
  p.addOutput("--trajectory", (dir / "new.txt").string());
  CHECK(p.writePath((dir / "new.txt").string()) == (dir / "new.txt").string() + ".partial");
  writeFile(dir / "new.txt.partial", "x\n");
  p.discard();
  CHECK(!fs::exists(dir / "new.txt.partial"));
  CHECK(!fs::exists(dir / "new.txt"));
}

TEST_CASE("eval --plot onto its own ground truth or estimate is refused with exit 2", "[safety][outputs]") {
  const auto dir = tempDir("safety_eval_plot");
  const std::string traj = "# t tx ty tz qx qy qz qw\n1.0 0 0 0 0 0 0 1\n1.1 0.1 0 0 0 0 0 1\n1.2 0.2 0 0 0 0 0 1\n";
  writeFile(dir / "g.txt", traj);
  writeFile(dir / "e.txt", traj);
  for (const std::string victim : {"g.txt", "e.txt"}) {
    const Cmd c = shell(exe() + " eval --gt " + (dir / "g.txt").string() + " --est " + (dir / "e.txt").string() +
                        " --plot " + (dir / victim).string());
    INFO(c.out);
    CHECK(c.rc == 2);
    CHECK(c.out.find("--plot") != std::string::npos);
    CHECK(slurp(dir / victim) == traj);
  }
}

// ------------------------------------------------------------------------------ pipes, signals

TEST_CASE("A closed stderr pipe does not stop the run: exit 0, every pose, the drop noted in the log file", "[safety][signals]") {
  const auto dir = tempDir("safety_pipe");
  writeSmallTumFolder(dir / "tum", 75);
  // Not paced (--realtime would drop frames where the VO is slow, as under ASan): every frame
  // gets a pose. The run takes over a second, long after head has gone.
  const std::string run = exe() + " run --progress --source tum:" + (dir / "tum").string() + " --trajectory " +
                          (dir / "t.txt").string() + " --log-file " + (dir / "run.log").string();
  // head -2 exits after the start-up lines; every later progress line hits a closed pipe.
  const Cmd c = shell("( " + run + "; echo $? > " + (dir / "rc").string() + " ) 2>&1 | head -2");
  INFO(c.out);
  CHECK(slurp(dir / "rc") == "0\n");
  CHECK(poseLines(slurp(dir / "t.txt")) == 75);
  const std::string log = slurp(dir / "run.log");
  INFO(log);
  CHECK(log.find("a console write failed") != std::string::npos);
  CHECK(log.find("console writes dropped") != std::string::npos);
}

namespace {
// Starts `run` in the background, sends `sig` when `when` (shell code) has run, waits; the
// run's exit code is written to DIR/rc.
Cmd signalRun(const fs::path& dir, const std::string& run, const std::string& when, const std::string& sig) {
  return shell(run + " > " + (dir / "out.txt").string() + " 2>&1 & p=$!; " + when + "; kill -" + sig +
               " $p; wait $p; echo $? > " + (dir / "rc").string());
}
// Shell code: wait (at most ~10 s) until process $p catches SIGTERM (its handler is installed).
const std::string kWaitForHandler =
    "i=0; while [ $i -lt 2000 ]; do m=$(awk \"/^SigCgt/{print \\$2}\" /proc/$p/status 2>/dev/null); "
    "[ -n \"$m\" ] && [ $(( 0x$m & 0x4000 )) -ne 0 ] && break; i=$((i+1)); sleep 0.005; done";
// Shell code, first line of every udpm script: only lo exists in the namespace `unshare -rn`
// made; anywhere else the script stops before any route or multicast join.
const std::string kOnlyLoopback =
    "[ \"$(ip -o link show | wc -l)\" -eq 1 ] || { echo 'not in a private network namespace: refusing udpm' >&2; exit 98; }\n";
}  // namespace

TEST_CASE("SIGHUP stops a run like SIGTERM: exit 0 and whole outputs", "[safety][signals]") {
  const auto dir = tempDir("safety_hup");
  writeSmallTumFolder(dir / "tum", 150);
  const std::string run = exe() + " run --quiet --realtime --source tum:" + (dir / "tum").string() + " --trajectory " +
                          (dir / "t.txt").string() + " --stats " + (dir / "s.csv").string();
  signalRun(dir, run, "sleep 1.5", "HUP");
  const std::string out = slurp(dir / "out.txt");
  INFO(out);
  CHECK(slurp(dir / "rc") == "0\n");
  CHECK(out.find("SIGHUP: stopped after") != std::string::npos);
  const int poses = poseLines(slurp(dir / "t.txt"));
  CHECK(poses > 0);
  CHECK(poses < 150);
  CHECK(!fs::exists(dir / "t.txt.partial"));
  const std::string stats = slurp(dir / "s.csv");
  CHECK(std::count(stats.begin(), stats.end(), '\n') == poses + 1);
}

TEST_CASE("SIGTERM early in start-up gives exit 0 and whole, empty outputs", "[safety][signals]") {
  const auto dir = tempDir("safety_early_term");
  writeSmallTumFolder(dir / "tum", 30);
  // A FIFO as the log file holds the run in main(), in its first open, until a reader comes: the
  // signal then arrives before any setting is read and before the outputs exist.
  const fs::path fifo = dir / "log.fifo";
  REQUIRE(::mkfifo(fifo.c_str(), 0600) == 0);
  const std::string run = exe() + " run --quiet --realtime --source tum:" + (dir / "tum").string() + " --trajectory " +
                          (dir / "t.txt").string() + " --stats " + (dir / "s.csv").string();
  const std::vector<std::pair<std::string, std::string>> variants = {
      {run, kWaitForHandler},
      {run + " --log-file " + fifo.string(), kWaitForHandler + "; sleep 0.3; (cat " + fifo.string() + " > /dev/null &)"},
  };
  for (const auto& [cmd, when] : variants) {
    fs::remove(dir / "t.txt");
    fs::remove(dir / "s.csv");
    signalRun(dir, cmd, when, "TERM");
    const std::string out = slurp(dir / "out.txt");
    INFO(cmd << "\n" << out);
    CHECK(slurp(dir / "rc") == "0\n");
    // Whole files: the header, then whole lines only (none when the stop came before frame 1).
    const std::string t = slurp(dir / "t.txt"), s = slurp(dir / "s.csv");
    REQUIRE(!t.empty());
    CHECK(t.rfind("# timestamp", 0) == 0);
    CHECK(t.back() == '\n');
    REQUIRE(!s.empty());
    CHECK(s.rfind("seq,utime", 0) == 0);
    CHECK(std::count(s.begin(), s.end(), '\n') == poseLines(t) + 1);
    CHECK(!fs::exists(dir / "t.txt.partial"));
  }
}

// ------------------------------------------------------------------------------ LCM, listen

namespace {
bool haveUnshare() {
  static const bool ok = shell("unshare -rn sh -c \"ip link set lo up && ip route add 224.0.0.0/4 dev lo\"").rc == 0;
  return ok;
}
}  // namespace

TEST_CASE("listen on udpm stops on SIGTERM or SIGINT with its summary and exit 0", "[safety][signals][lcm]") {
  if (!haveUnshare()) {
    WARN("skipped: `unshare -rn` is unavailable here (udpm is never tried on the host network)");
    return;
  }
  const auto dir = tempDir("safety_listen");
  for (const std::string sig : {"TERM", "INT"}) {
    // Inside a private network namespace with a multicast route on lo; the signal comes once
    // the handler is installed and LCM waits in select().
    writeFile(dir / "listen.sh",
              kOnlyLoopback + "ip link set lo up && ip route add 224.0.0.0/4 dev lo || exit 99\n" + exe() +
                  " listen --quiet --lcm udpm://239.255.76.67:7667?ttl=0 > " + (dir / "out.txt").string() +
                  " 2>&1 & p=$!\n" + kWaitForHandler + "\nsleep 0.5; kill -" + sig + " $p; wait $p; echo $? > " +
                  (dir / "rc").string() + "\n");
    fs::remove(dir / "rc");
    const Cmd c = shell("unshare -rn sh " + (dir / "listen.sh").string(), 60);
    const std::string out = slurp(dir / "out.txt");
    INFO(sig << ": " << c.out << out);
    CHECK(slurp(dir / "rc") == "0\n");
    CHECK(out.find("summary: pose=0") != std::string::npos);
    CHECK(out.find("end=signal") != std::string::npos);
    CHECK(out.find("receive failed") == std::string::npos);
  }
}

TEST_CASE("Losing the LCM network mid-run is logged when it starts and when it recovers, and exits 1", "[safety][lcm]") {
  if (!haveUnshare()) {
    WARN("skipped: `unshare -rn` is unavailable here (udpm is never tried on the host network)");
    return;
  }
  const auto dir = tempDir("safety_lcm_lost");
  writeSmallTumFolder(dir / "tum", 90);
  // 90 frames at 30 Hz: the multicast route goes away once 10 poses are written (LCM is then
  // publishing) and comes back 0.6 s later, with frames still to come.
  writeFile(dir / "run.sh", kOnlyLoopback + "ip link set lo up && ip route add 224.0.0.0/4 dev lo || exit 99\n" + exe() +
                                " run --quiet --realtime --source tum:" + (dir / "tum").string() + " --trajectory " +
                                (dir / "t.txt").string() + " --lcm udpm://239.255.76.67:7667?ttl=0 > " +
                                (dir / "out.txt").string() + " 2>&1 & p=$!\n"
                                "i=0; while [ \"$(grep -vc \"^#\" " + (dir / "t.txt.partial").string() +
                                " 2>/dev/null)\" -lt 10 ] 2>/dev/null || [ ! -e " + (dir / "t.txt.partial").string() +
                                " ]; do i=$((i+1)); [ $i -gt 2000 ] && break; sleep 0.01; done\n"
                                "ip route del 224.0.0.0/4 dev lo; sleep 0.6; ip route add 224.0.0.0/4 dev lo\n"
                                "wait $p; echo $? > " + (dir / "rc").string() + "\n");
  const Cmd c = shell("unshare -rn sh " + (dir / "run.sh").string(), 60);
  const std::string out = slurp(dir / "out.txt");
  INFO(c.out << out);
  CHECK(slurp(dir / "rc") == "1\n");
  const size_t failed = out.find("publishing failed");
  CHECK(failed != std::string::npos);
  CHECK(out.find("publishing recovered after", failed == std::string::npos ? 0 : failed) != std::string::npos);
  CHECK(out.find("messages could not be published") != std::string::npos);
  // Paced: a slow VO (ASan) drops frames; every processed one has its pose.
  std::smatch m;
  REQUIRE(std::regex_search(out, m, std::regex("frames: +([0-9]+) processed of 90 captured")));
  CHECK(std::stoi(m[1]) > 10);
  CHECK(poseLines(slurp(dir / "t.txt")) == std::stoi(m[1]));
}

// ------------------------------------------------------------------------------ bounded parsing

TEST_CASE("A YAML alias bomb is refused at once, naming its line", "[safety][config]") {
  const auto dir = tempDir("safety_bomb");
  // 442 bytes: ten levels, each a list of nine aliases of the level before (9^10 leaves).
  std::string bomb = "a0: &a0 [x, x, x, x, x, x, x, x, x]\n";
  for (int i = 1; i < 10; ++i) {
    const std::string prev = "*a" + std::to_string(i - 1);
    bomb += "a" + std::to_string(i) + ": &a" + std::to_string(i) + " [";
    for (int k = 0; k < 9; ++k) bomb += (k ? ", " : "") + prev;
    bomb += "]\n";
  }
  writeFile(dir / "bomb.yaml", bomb);
  writeSmallTumFolder(dir / "tum", 3);
  const auto t0 = std::chrono::steady_clock::now();
  // The old walk took about 10 minutes here: the 60 s timeout turns that into a failure.
  const Cmd c = shell(exe() + " run --quiet --params " + (dir / "bomb.yaml").string() + " --source tum:" +
                          (dir / "tum").string() + " --trajectory " + (dir / "t.txt").string(),
                      60);
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  INFO(c.out);
  CHECK(c.rc == 2);
  CHECK(c.out.find("bomb.yaml:2: YAML alias") != std::string::npos);
  CHECK(s < 10);
  // The other readers go through the same loader.
  CHECK_THROWS_WITH(loadCameraFile((dir / "bomb.yaml").string()), Catch::Contains("YAML alias"));
  CHECK_THROWS_WITH(loadRunConfig((dir / "bomb.yaml").string()), Catch::Contains("YAML alias"));
}

TEST_CASE("A stray flow indicator, which yaml-cpp 0.7 reads as endless empty documents, is refused", "[safety][config]") {
  const auto dir = tempDir("safety_stray");
  writeSmallTumFolder(dir / "tum", 3);
  // The fuzzer's ",a 1": the event parser reports an empty document at the same place for ever.
  for (const std::string& text : {std::string(",a 1\n"), std::string(",\n"), std::string("a: 1\n]\n")}) {
    writeFile(dir / "stray.yaml", text);
    const Cmd c = shell(exe() + " run --quiet --params " + (dir / "stray.yaml").string() + " --source tum:" +
                            (dir / "tum").string() + " --trajectory " + (dir / "t.txt").string(),
                        60);
    INFO(text << " -> rc " << c.rc << ": " << c.out);
    CHECK(c.rc == 2);
    CHECK(c.out.find("stray.yaml:") != std::string::npos);
  }
  writeFile(dir / "stray.yaml", ",a 1\n");
  CHECK_THROWS_WITH(loadParamsFile((dir / "stray.yaml").string()), Catch::Contains("stray.yaml:1:1: not valid YAML: the parser cannot read past"));
  CHECK_THROWS_WITH(loadRunConfig((dir / "stray.yaml").string()), Catch::Contains("not valid YAML"));
  // Documents after the first still load as before (the first is read).
  writeFile(dir / "two.yaml", "tau_a: 0.002\n---\ntau_a: 0.003\n");
  CHECK(loadParamsFile((dir / "two.yaml").string()).tau_a == 0.002);
}

// ------------------------------------------------------------------------------ settings

namespace {
RunConfig runcfg(const fs::path& dir, const std::string& text) {
  writeFile(dir / "r.yaml", text);
  return loadRunConfig((dir / "r.yaml").string());
}
}  // namespace

TEST_CASE("LCM channel names: empty, blank or shared ones are refused naming file, line and key", "[safety][config]") {
  const auto dir = tempDir("safety_channels");
  CHECK_THROWS_WITH(runcfg(dir, "lcm:\n  pose_channel: \"\"\n"), Catch::Contains("r.yaml:2: lcm.pose_channel = '': expected a channel name"));
  CHECK_THROWS_WITH(runcfg(dir, "lcm:\n  tuning_channel: \"A B\"\n"), Catch::Contains("r.yaml:2: lcm.tuning_channel = 'A B'"));
  CHECK_THROWS_WITH(runcfg(dir, "lcm:\n  info_channel: \" \"\n"), Catch::Contains("lcm.info_channel = ' '"));
  CHECK_THROWS_WITH(runcfg(dir, "lcm:\n  pose_channel: X\n  odometry_channel: X\n"),
                    Catch::Contains("r.yaml:3: lcm.odometry_channel = 'X': the same as lcm.pose_channel (") &&
                        Catch::Contains("r.yaml:2), expected a channel of its own"));
  CHECK_THROWS_WITH(runcfg(dir, "lcm:\n  tuning_channel: RGBDVO_POSE\n"),
                    Catch::Contains("r.yaml:2: lcm.tuning_channel = 'RGBDVO_POSE': the same as lcm.pose_channel (default)"));
  const RunConfig ok = runcfg(dir, "lcm:\n  pose_channel: P\n  odometry_channel: O\n");
  CHECK(ok.pose_channel == "P");
  CHECK(ok.odometry_channel == "O");
  // From the command line too: exit 2 before any source is opened.
  writeFile(dir / "r.yaml", "lcm:\n  pose_channel: \"\"\n");
  const Cmd c = shell(exe() + " run --config " + (dir / "r.yaml").string() + " --source synth:textured --frames 2 --trajectory " +
                      (dir / "t.txt").string());
  INFO(c.out);
  CHECK(c.rc == 2);
  CHECK(c.out.find("lcm.pose_channel") != std::string::npos);
}

TEST_CASE("T_body_camera with absurd values is refused", "[safety][config]") {
  const auto dir = tempDir("safety_extrinsic");
  CHECK_THROWS_WITH(runcfg(dir, "T_body_camera:\n  translation: [1e300, 0, 0]\n  rpy_deg: [0, 0, 0]\n"),
                    Catch::Contains("r.yaml:2: T_body_camera.translation[0] = 1e+300: must be in [-1e+06, 1e+06]"));
  CHECK_THROWS_WITH(runcfg(dir, "T_body_camera:\n  translation: [0, 0, 0]\n  rpy_deg: [0, -2e6, 0]\n"),
                    Catch::Contains("T_body_camera.rpy_deg[1]"));
  CHECK_THROWS_WITH(runcfg(dir, "T_body_camera:\n  translation: [0, .nan, 0]\n  rpy_deg: [0, 0, 0]\n"),
                    Catch::Contains("expected a finite number"));
  CHECK_NOTHROW(runcfg(dir, "T_body_camera:\n  translation: [0.1, 0, 0.3]\n  rpy_deg: [-90, 0, -90]\n"));
}

TEST_CASE("online_tuner.cpu beyond the CPUs this process may use is refused", "[safety][config]") {
  const auto dir = tempDir("safety_cpu");
  cpu_set_t set;
  CPU_ZERO(&set);
  REQUIRE(::sched_getaffinity(0, sizeof set, &set) == 0);
  int usable = -1, unusable = -1;
  for (int c = 0; c < CPU_SETSIZE; ++c) {
    if (CPU_ISSET(c, &set) && usable < 0) usable = c;
    if (!CPU_ISSET(c, &set) && unusable < 0) unusable = c;
  }
  REQUIRE(usable >= 0);
  REQUIRE(unusable >= 0);
  CHECK_THROWS_WITH(runcfg(dir, "online_tuner:\n  cpu: " + std::to_string(unusable) + "\n"),
                    Catch::Contains("r.yaml:2: online_tuner.cpu = '" + std::to_string(unusable) + "': this process may run on CPUs"));
  CHECK_THROWS_WITH(runcfg(dir, "online_tuner:\n  cpu: 1.5\n"), Catch::Contains("expected auto, none or a CPU number"));
  CHECK(runcfg(dir, "online_tuner:\n  cpu: " + std::to_string(usable) + "\n").online_cpu == std::to_string(usable));
  CHECK(runcfg(dir, "online_tuner:\n  cpu: none\n").online_cpu == "none");
}

TEST_CASE("A camera file gives fy, or says fy: fx", "[safety][config]") {
  const auto dir = tempDir("safety_fy");
  const std::string rest = "cx: 79.5\ncy: 59.5\nwidth: 160\nheight: 120\n";
  writeFile(dir / "c.yaml", "fx: 131.25\n" + rest);
  CHECK_THROWS_WITH(loadCameraFile((dir / "c.yaml").string()), Catch::Contains("c.yaml:1: camera.fy missing"));
  writeFile(dir / "c.yaml", "fx: 131.25\nfy: fx\n" + rest);
  CHECK(loadCameraFile((dir / "c.yaml").string()).fy == 131.25);
  writeFile(dir / "c.yaml", "fy: fx\nfx: 140\n" + rest);
  CHECK(loadCameraFile((dir / "c.yaml").string()).fy == 140);
  writeFile(dir / "c.yaml", "fy: 131.25\n" + rest);
  CHECK_THROWS_WITH(loadCameraFile((dir / "c.yaml").string()), Catch::Contains("camera.fx missing"));
  // A preset gives both; overriding its fx alone would leave the preset's fy.
  writeFile(dir / "c.yaml", "preset: tum_fr1\n");
  CHECK(loadCameraFile((dir / "c.yaml").string()).fy == CameraIntrinsics::preset("tum_fr1").fy);
  writeFile(dir / "c.yaml", "preset: tum_fr1\nfx: 500\n");
  CHECK_THROWS_WITH(loadCameraFile((dir / "c.yaml").string()), Catch::Contains("camera.fy missing"));
  // The same rule under a run config's camera: section.
  CHECK_THROWS_WITH(runcfg(dir, "camera:\n  fx: 131.25\n  cx: 79.5\n  cy: 59.5\n"), Catch::Contains("camera.fy missing"));
  // The shipped run configuration still loads.
  CHECK_NOTHROW(loadRunConfig(std::string(RGBDVO_SOURCE_DIR) + "/config/rgbdvo.yaml"));
}

// ------------------------------------------------------------------------------ loud failures

TEST_CASE("A log file on /dev/full: the failed write is reported and the run exits 1", "[safety][outputs]") {
  const auto dir = tempDir("safety_devfull");
  writeSmallTumFolder(dir / "tum", 3);
  const Cmd c = shell(exe() + " run --quiet --source tum:" + (dir / "tum").string() + " --trajectory " + (dir / "t.txt").string() +
                      " --log-file /dev/full");
  INFO(c.out);
  CHECK(c.rc == 1);
  CHECK(c.out.find("log file '/dev/full': write failed: No space left on device") != std::string::npos);
}

TEST_CASE("A VO that never gets a first keyframe says why and counts those frames failed", "[safety][vo]") {
  const auto dir = tempDir("safety_no_ref");
  writeSmallTumFolder(dir / "tum", 6);
  // No frame can have 10000 keypoints with depth: no candidate ever becomes the first keyframe.
  writeFile(dir / "p.yaml", "method: keyframe\ntrack_flow: 1\nkeyframe_delay: 1\nmin_inliers: 10000\n");
  const Cmd c = shell(exe() + " run --params " + (dir / "p.yaml").string() + " --source tum:" + (dir / "tum").string() +
                      " --trajectory " + (dir / "t.txt").string() + " --stats " + (dir / "s.csv").string());
  INFO(c.out);
  CHECK(c.rc == 1);  // more than one frame and none tracked
  // The first frame publishes the initial pose; the five after it have no reference.
  CHECK(c.out.find("6 processed of 6 captured; 5 failed") != std::string::npos);
  const std::string stats = slurp(dir / "s.csv");
  INFO(stats);
  std::istringstream is(stats);
  std::string line;
  std::getline(is, line);  // header
  int rows = 0, explained = 0;
  while (std::getline(is, line)) {
    ++rows;
    if (line.find("INSUFFICIENT_FEATURES") != std::string::npos &&
        line.find("no first keyframe yet: frame ") != std::string::npos && line.find("need 10000") != std::string::npos)
      ++explained;
  }
  CHECK(rows == 6);
  CHECK(explained == 5);
}

TEST_CASE("eval refuses an estimate with unsorted or repeated stamps in one line", "[safety][eval]") {
  const auto dir = tempDir("safety_eval_order");
  std::string gt;
  for (int i = 0; i < 6; ++i) gt += std::to_string(1 + i * 0.1) + " " + std::to_string(0.01 * i) + " 0 0 0 0 0 1\n";
  writeFile(dir / "gt.txt", gt);
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"1.0 0 0 0 0 0 0 1\n1.1 0 0 0 0 0 0 1\n1.1 0 0 0 0 0 0 1\n1.2 0 0 0 0 0 0 1\n", "pose 3 has timestamp 1.100000, the same as pose 2 (1.100000)"},
      {"1.0 0 0 0 0 0 0 1\n1.2 0 0 0 0 0 0 1\n1.1 0 0 0 0 0 0 1\n1.3 0 0 0 0 0 0 1\n", "pose 3 has timestamp 1.100000, before pose 2 (1.200000)"},
  };
  for (const auto& [est, expected] : cases) {
    writeFile(dir / "est.txt", est);
    const Cmd c = shell(exe() + " eval --gt " + (dir / "gt.txt").string() + " --est " + (dir / "est.txt").string());
    INFO(c.out);
    CHECK(c.rc == 1);
    CHECK(c.out.find(expected) != std::string::npos);
    CHECK(c.out.find("expected strictly increasing timestamps") != std::string::npos);
    CHECK(std::count(c.out.begin(), c.out.end(), '\n') == 1);
  }
  writeFile(dir / "est.txt", "1.0 0 0 0 0 0 0 1\n1.1 0 0 0 0 0 0 1\n1.2 0 0 0 0 0 0 1\n");
  CHECK(shell(exe() + " eval --gt " + (dir / "gt.txt").string() + " --est " + (dir / "est.txt").string()).rc == 0);
}
