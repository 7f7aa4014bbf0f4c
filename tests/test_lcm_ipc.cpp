// LCM between processes: udpm inside a private network namespace (`unshare -rn` with the
// loopback multicast route, never the host network), lcm-logger / lcm-logplayer round trips,
// and the Python example listener decoding what C++ published. Where unshare is unavailable the
// udpm parts fall back to file:// logs and say so.
#ifdef RGBDVO_HAVE_LCM  // the whole file: a build with -DRGBDVO_WITH_LCM=OFF has no LCM tests
#include "fake_source.hpp"
#include "test_support.hpp"
#include "core/body_frame.hpp"

#include "rgbdvo/odometry_t.hpp"
#include "rgbdvo/pose_t.hpp"

#include <lcm/lcm-cpp.hpp>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sys/wait.h>

using namespace rgbdvo::test;

namespace {

Cmd shell(const std::string& cmd) { return runCaptured(cmd + " 2>&1"); }

std::string readFile(const std::filesystem::path& p) {
  std::ifstream f(p);
  return std::string((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
}

bool haveUnshare() {
  static const bool ok = shell("unshare -rn sh -c 'ip link set lo up && ip route add 224.0.0.0/4 dev lo'").rc == 0;
  return ok;
}

// Runs `body` (sh) inside a private network namespace with loopback multicast. $U is the URL.
Cmd inNamespace(const std::filesystem::path& dir, const std::string& body) {
  const auto script = dir / "ns.sh";
  std::ofstream(script) << "set -e\n"
                        // Fail-safe: only lo exists in the namespace unshare -rn made.
                        << "[ \"$(ip -o link show | wc -l)\" -eq 1 ] || { echo 'not in a private network namespace: refusing udpm' >&2; exit 98; }\n"
                        << "ip link set lo up\nip route add 224.0.0.0/4 dev lo\n"
                        << "U='udpm://239.255.76.67:7667?ttl=0'\n"
                        << "BIN='" << RGBDVO_BIN_DIR << "'\n"
                        // Wait until a listener has printed its "listening on" line.
                        << "ready() { for i in $(seq 100); do grep -q '^listening on' \"$1\" 2>/dev/null && return 0; sleep 0.05; done; return 1; }\n"
                        << body << "\n";
  return shell("timeout 120 unshare -rn sh " + script.string());
}

std::string python() {
  const std::filesystem::path py = std::filesystem::path(RGBDVO_BIN_DIR) / ".." / "pyenv" / "bin" / "python";
  return std::filesystem::exists(py) ? py.string() : std::string();
}
std::string listenPy() { return std::string(RGBDVO_SOURCE_DIR) + "/tools/listen.py"; }

// The value of key=... in a summary line ("" if absent).
std::string field(const std::string& text, const std::string& key) {
  const auto p = text.rfind("summary:");
  if (p == std::string::npos) return "";
  const auto k = text.find(" " + key + "=", p);
  if (k == std::string::npos) return "";
  const auto v = k + key.size() + 2;
  return text.substr(v, text.find_first_of(" \n", v) - v);
}

constexpr int kFrames = 40;
// 40 small frames as a TUM folder written once per test process (no shared data needed).
std::string tumFolder() {
  static const std::string dir = [] {
    const auto d = tempDir("ipc_tum");
    writeSmallTumFolder(d, kFrames);
    return d.string();
  }();
  return dir;
}
std::string runCmd() { return "\"$BIN/rgbdvo\" run --source tum:" + tumFolder() + " --quiet"; }
std::string runCmdHost() { return binPath("rgbdvo") + " run --source tum:" + tumFolder() + " --quiet"; }

}  // namespace

TEST_CASE("udpm between two processes in a private namespace: every frame arrives once, seq consecutive") {
  if (!haveUnshare()) {
    WARN("skipped: `unshare -rn` is unavailable here; the file:// log tests below cover delivery instead");
    return;
  }
  const auto dir = tempDir("udpm2p");
  const Cmd c = inNamespace(dir, "\"$BIN/rgbdvo\" listen --lcm \"$U\" --count 40 --duration 60 > " + (dir / "l.txt").string() +
                                     " &\nready " + (dir / "l.txt").string() + "\n" + runCmd() + " --trajectory " +
                                     (dir / "t.txt").string() + " --lcm \"$U\" > " + (dir / "run.txt").string() + "\nwait\n");
  const std::string l = readFile(dir / "l.txt");
  INFO(c.out << "\n--- listener:\n" << l << "\n--- run:\n" << readFile(dir / "run.txt"));
  REQUIRE(c.rc == 0);
  CHECK(field(l, "odometry") == std::to_string(kFrames));
  CHECK(field(l, "pose") == std::to_string(kFrames));
  CHECK(field(l, "first_seq") == "0");
  CHECK(field(l, "last_seq") == std::to_string(kFrames - 1));
  CHECK(field(l, "gaps") == "0");
  CHECK(field(l, "out_of_order") == "0");
  CHECK(field(l, "decode_errors") == "0");
}

TEST_CASE("Without a multicast route, rgbdvo run --lcm udpm fails at start naming the missing route") {
  if (!haveUnshare()) {
    WARN("skipped: `unshare -rn` is unavailable here (never tried on the host network)");
    return;
  }
  const auto dir = tempDir("udpm_noroute");
  // A namespace with loopback down and no route: what a robot without multicast looks like.
  // Every udpm URL in this file is used only inside `unshare -rn` (a private network namespace):
  // here the join fails for want of a route, in inNamespace() it stays on that namespace's lo.
  const Cmd c = shell("timeout 60 unshare -rn '" + binPath("rgbdvo") + "' run --source tum:" + tumFolder() + " --frames 3 --trajectory " +
                      (dir / "t.txt").string() + " --lcm 'udpm://239.255.76.67:7667?ttl=0'");
  INFO(c.out);
  CHECK(c.rc == 1);
  CHECK(c.out.find("no multicast route") != std::string::npos);
  CHECK(c.out.find("ip route add 224.0.0.0/4 dev lo") != std::string::npos);
  const Cmd bad = shell("timeout 60 unshare -rn '" + binPath("rgbdvo") + "' listen --lcm 'udpm://garbage:7667'");
  INFO(bad.out);
  CHECK(bad.rc == 1);
  CHECK(bad.out.find("Bad multicast IP address \"garbage\"") != std::string::npos);
}

TEST_CASE("An lcm-logger log of a run replays through lcm-logplayer into rgbdvo listen and decodes") {
  const auto dir = tempDir("logger");
  const std::string log = (dir / "run.lcmlog").string();
  if (!haveUnshare()) {
    WARN("`unshare -rn` unavailable: recording with the file:// provider instead of lcm-logger over udpm");
    const Cmd rec = shell(runCmdHost() + " --trajectory " +
                          (dir / "t.txt").string() + " --lcm 'file://" + log + "?mode=w'");
    REQUIRE(rec.rc == 0);
  } else if (shell("command -v lcm-logger && command -v lcm-logplayer").rc != 0) {
    FAIL("lcm-logger / lcm-logplayer not found (Debian package liblcm-bin)");
  } else {
    const std::string l = (dir / "l.txt").string();
    const Cmd c = inNamespace(
        dir, "lcm-logger -q -f --lcm-url=\"$U\" " + log + " & LOGGER=$!\nsleep 0.5\n" + runCmd() + " --trajectory " +
                 (dir / "t.txt").string() + " --lcm \"$U\" > /dev/null\nsleep 0.5\nkill -INT $LOGGER\nwait $LOGGER || true\n" +
                 "\"$BIN/rgbdvo\" listen --lcm \"$U\" --count 40 --duration 60 > " + l + " &\nready " + l +
                 "\nlcm-logplayer -s 4 --lcm-url=\"$U\" " + log + "\nwait\n");
    const std::string lt = readFile(l);
    INFO(c.out << "\n--- listener:\n" << lt);
    REQUIRE(c.rc == 0);
    CHECK(field(lt, "odometry") == "40");
    CHECK(field(lt, "pose") == "40");
    CHECK(field(lt, "last_seq") == "39");
    CHECK(field(lt, "gaps") == "0");
  }
  // Whatever recorded it, the log decodes message by message with our types.
  lcm::LogFile f(log, "r");
  REQUIRE(f.good());
  int poses = 0, odos = 0, bad = 0;
  int64_t expect = 0;
  while (const lcm::LogEvent* ev = f.readNextEvent()) {
    if (ev->channel == "RGBDVO_POSE") {
      rgbdvo::pose_t p;
      (p.decode(ev->data, 0, ev->datalen) == ev->datalen ? poses : bad)++;
    } else if (ev->channel == "RGBDVO_ODOMETRY") {
      rgbdvo::odometry_t m;
      if (m.decode(ev->data, 0, ev->datalen) != ev->datalen) {
        ++bad;
        continue;
      }
      CHECK(m.seq == expect);
      expect = m.seq + 1;
      ++odos;
    }
  }
  CHECK(poses == 40);
  CHECK(odos == 40);
  CHECK(bad == 0);
  // And the recorded log itself plays into rgbdvo listen through the file provider.
  const Cmd fl = shell(binPath("rgbdvo") + " listen --quiet --lcm 'file://" + log + "?mode=r&speed=0'");
  INFO(fl.out);
  CHECK(field(fl.out, "odometry") == "40");
}

TEST_CASE("The Python listener (PyPI lcm + lcm-gen --python types) decodes what C++ published") {
  const std::string py = python();
  if (py.empty()) {
    if (std::getenv("CI")) FAIL("no Python venv with lcm at build/pyenv: `bash tools/dev.sh test` creates it");
    WARN("skipped: no build/pyenv (create it: python3 -m venv build/pyenv && build/pyenv/bin/pip install 'lcm==1.5.*')");
    return;
  }
  const auto dir = tempDir("python");
  const std::string types = std::string(RGBDVO_BIN_DIR) + "/../lcm_gen/python";
  SECTION("from a log file") {
    const std::string log = (dir / "py.lcmlog").string(), traj = (dir / "t.txt").string();
    REQUIRE(shell(runCmdHost() + " --trajectory " + traj +
                  " --lcm 'file://" + log + "?mode=w'").rc == 0);
    const Cmd c = shell(py + " " + listenPy() + " --quiet --types " + types + " --lcm 'file://" + log + "?mode=r&speed=0'");
    INFO(c.out);
    CHECK(c.rc == 0);
    CHECK(field(c.out, "pose") == "40");
    CHECK(field(c.out, "odometry") == "40");
    CHECK(field(c.out, "last_seq") == "39");
    CHECK(field(c.out, "gaps") == "0");
    CHECK(field(c.out, "decode_errors") == "0");
    CHECK(field(c.out, "unmatched_odometry") == "0");
    // The last pose Python decoded is the last line of the C++ trajectory file.
    std::ifstream t(traj);
    std::string line, last;
    while (std::getline(t, line))
      if (!line.empty() && line[0] != '#') last = line;
    double ts, x, y, z;
    REQUIRE(std::sscanf(last.c_str(), "%lf %lf %lf %lf", &ts, &x, &y, &z) == 4);
    const std::string pos = field(c.out, "last_pos");
    double px, pyy, pz;
    REQUIRE(std::sscanf(pos.c_str(), "%lf,%lf,%lf", &px, &pyy, &pz) == 3);
    // LCM carries the body pose (the default T_body_camera: body x = camera z, body y = -camera x,
    // body z = -camera y); the trajectory file stays in the camera frame.
    const Eigen::Vector3d body = rgbdvo::opticalToBody().linear() * Eigen::Vector3d(x, y, z);
    CHECK(px == Approx(body.x()).margin(1e-6));
    CHECK(pyy == Approx(body.y()).margin(1e-6));
    CHECK(pz == Approx(body.z()).margin(1e-6));
  }
  SECTION("live over udpm in a private namespace") {
    if (!haveUnshare()) {
      WARN("skipped: `unshare -rn` unavailable (the log-file section covers decoding)");
      return;
    }
    const std::string l = (dir / "pl.txt").string();
    const Cmd c = inNamespace(dir, py + " " + listenPy() + " --types " + types + " --lcm \"$U\" --count 40 --duration 60 > " + l +
                                       " &\nready " + l + "\n" + runCmd() + " --trajectory " + (dir / "t2.txt").string() +
                                       " --lcm \"$U\" > /dev/null\nwait\n");
    const std::string out = readFile(l);
    INFO(c.out << "\n--- python:\n" << out);
    REQUIRE(c.rc == 0);
    CHECK(field(out, "odometry") == "40");
    CHECK(field(out, "pose") == "40");
    CHECK(field(out, "gaps") == "0");
    CHECK(field(out, "decode_errors") == "0");
  }
}
#endif  // RGBDVO_HAVE_LCM
