// A hostile but fair user: outputs that would destroy inputs or each other, closed pipes,
// signals at awkward moments, a silent LCM, YAML alias bombs and settings that make no sense.
#include "config/config.hpp"
#include "core/text.hpp"
#include "fake_source.hpp"
#include "test_support.hpp"
#include "tools/app/outputs.hpp"

#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <thread>

using namespace rgbdvo;
using namespace rgbdvo::test;
namespace fs = std::filesystem;

namespace {

struct Cmd {
  int rc = -1;
  std::string out;  // stdout and stderr
};

// Runs `cmd` through sh under `timeout` (its own 2>&1 and pipes allowed).
Cmd shell(const std::string& cmd, int timeout_s = 120) {
  Cmd c;
  const std::string full = "timeout -s KILL " + std::to_string(timeout_s) + " sh -c '" + cmd + "' 2>&1";
  FILE* p = popen(full.c_str(), "r");
  if (!p) return c;
  char buf[4096];
  size_t n;
  while ((n = fread(buf, 1, sizeof buf, p)) > 0) c.out.append(buf, n);
  const int st = pclose(p);
  c.rc = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return c;
}

std::string exe() { return binPath("rgbdvo"); }

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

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
  const std::string run = exe() + " run --progress --realtime --source tum:" + (dir / "tum").string() + " --trajectory " +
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
