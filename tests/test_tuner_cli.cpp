// `rgbdvo tune` end to end on the 9-frame fr1_desk fixture: outputs, best.yaml loads, usage errors.
#include "test_support.hpp"

#include "config/config.hpp"

#include <cstdlib>
#include <fstream>
#include <sstream>
#include <csignal>
#include <sys/wait.h>
#include <unistd.h>

using namespace rgbdvo;

namespace {
int run(const std::string& cmd) {
  const int rc = std::system((cmd + " > /dev/null 2>&1").c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}
int lines(const std::filesystem::path& p) {
  std::ifstream in(p);
  int n = 0;
  for (std::string l; std::getline(in, l);) ++n;
  return n;
}
}  // namespace

TEST_CASE("rgbdvo tune writes the evaluation log, iterations, summary and a best.yaml that loads", "[cli][data]") {
  RGBDVO_REQUIRE_DATA(dir, "tum_fr1_desk_9f");
  const auto out = test::tempDir("tune_cli");
  for (const std::string method : {"pso", "ea", "random"}) {
    CAPTURE(method);
    const auto o = out / method;
    const std::string cmd = test::binPath("rgbdvo") + " tune --method " + method + " --params all --sequence " + dir +
                            " --particles 4 --iterations 2 --stall 0 --threads 2 --report-seeds 2 --no-plot --quiet --out " +
                            o.string();
    REQUIRE(run(cmd) == 0);
    for (const char* f : {"evaluations.csv", "iterations.csv", "summary.txt", "best.yaml"}) CHECK(std::filesystem::exists(o / f));
    CHECK(lines(o / "iterations.csv") == 1 + 3);  // header + iterations 0..2
    if (method != "ea") CHECK(lines(o / "evaluations.csv") == 1 + 4 * 3);
    const VoParams p = loadParamsFile((o / "best.yaml").string());
    CHECK(validate(p).empty());
    CHECK(p.tau_a >= 1e-4);
    CHECK(p.tau_a <= 1e-2);
    std::ifstream s(o / "summary.txt");
    std::stringstream ss;
    ss << s.rdbuf();
    CHECK_THAT(ss.str(), Catch::Contains("tuned") && Catch::Contains("manual") && Catch::Contains("op2"));
  }
  SECTION("the same seed gives the same evaluation log") {
    const std::string base = test::binPath("rgbdvo") + " tune --params tau_a --sequence " + dir +
                             " --particles 4 --iterations 1 --report-seeds 0 --no-plot --quiet --threads ";
    REQUIRE(run(base + "1 --out " + (out / "a").string()) == 0);
    REQUIRE(run(base + "2 --out " + (out / "b").string()) == 0);
    // Columns up to fitness (the seconds column differs); compare the first 5 fields per line.
    auto fields = [](const std::filesystem::path& p) {
      std::ifstream in(p);
      std::vector<std::string> v;
      for (std::string l; std::getline(in, l);) {
        size_t pos = 0;
        for (int k = 0; k < 5 && pos != std::string::npos; ++k) pos = l.find(',', pos + 1);
        v.push_back(l.substr(0, pos));
      }
      return v;
    };
    CHECK(fields(out / "a" / "evaluations.csv") == fields(out / "b" / "evaluations.csv"));
  }
}

TEST_CASE("rgbdvo tune says when its winner is not better than the base (warning in best.yaml and summary.txt, exit 0) and prints frame times",
          "[cli][data]") {
  RGBDVO_REQUIRE_DATA(dir, "tum_fr1_desk_9f");
  const auto out = test::tempDir("tune_cli_worse");
  // A tau_A box far above the keyframe default (0.00115): few keypoints, a worse trajectory than the base.
  const std::string cmd = test::binPath("rgbdvo") + " tune --params tau_a --tau-lo 0.008 --tau-hi 0.01 --sequence " + dir +
                          " --particles 2 --iterations 1 --threads 2 --report-seeds 2 --no-plot --quiet --out " + out.string();
  REQUIRE(run(cmd) == 0);
  auto slurp = [](const std::filesystem::path& p) {
    std::ifstream in(p);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
  };
  const std::string yaml = slurp(out / "best.yaml"), sum = slurp(out / "summary.txt");
  CHECK_THAT(yaml, Catch::Contains("# warning: the tuned set is not better than the base (keyframe)"));
  CHECK_THAT(sum, Catch::Contains("warning: the tuned set is not better than the base (keyframe)"));
  CHECK_THAT(sum, Catch::Contains(" ms") && Catch::Contains("  frame "));
  CHECK(validate(loadParamsFile((out / "best.yaml").string())).empty());
  // --frame-budget-ms and --budget-mode are checked.
  const std::string bin = test::binPath("rgbdvo") + " tune --sequence " + dir + " --out " + (out / "x").string();
  CHECK(run(bin + " --frame-budget-ms 0") == 2);
  CHECK(run(bin + " --budget-mode soft") == 2);
}

TEST_CASE("rgbdvo tune rejects bad usage with exit code 2 and a missing folder with 1", "[cli]") {
  const std::string bin = test::binPath("rgbdvo") + " tune";
  CHECK(run(bin + " --out /tmp/x") == 2);                                  // no --sequence
  CHECK(run(bin + " --sequence /x --out /tmp/x --method sa") == 2);       // unknown method
  CHECK(run(bin + " --sequence /x --out /tmp/x --objective psnr") == 2);  // unknown objective
  CHECK(run(bin + " --sequence /x --out /tmp/x --params some") == 2);
  CHECK(run(bin + " --sequence /x --out /tmp/x --threads 0") == 2);
  const auto out = test::tempDir("tune_cli_missing");
  CHECK(run(bin + " --sequence /nonexistent/tum --out " + out.string()) == 1);
}

TEST_CASE("rgbdvo tune locks its output folder: a second run refuses naming the holder, a dead holder's lock is taken over",
          "[cli][data]") {
  RGBDVO_REQUIRE_DATA(dir, "tum_fr1_desk_9f");
  const auto out = test::tempDir("tune_cli_lock");
  const auto o = out / "run";
  const std::string args = " tune --params tau_a --sequence " + dir + " --report-seeds 0 --no-plot --quiet --threads 1 ";
  // A search long enough to be caught running.
  const pid_t holder = fork();
  REQUIRE(holder >= 0);
  if (holder == 0) {
    const std::string cmd = "exec " + test::binPath("rgbdvo") + args + "--particles 40 --iterations 1000 --stall 0 --out " +
                            o.string() + " > /dev/null 2>&1";
    execl("/bin/sh", "sh", "-c", cmd.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  // The holder writes its pid into OUT/.lock once it holds the lock.
  std::string written;
  for (int i = 0; i < 600 && written.empty(); ++i) {
    std::ifstream in(o / ".lock");
    std::getline(in, written);
    if (written.empty()) usleep(50 * 1000);
  }
  REQUIRE(written == std::to_string(holder));
  const auto log = out / "second.log";
  const int rc = std::system((test::binPath("rgbdvo") + args + "--particles 4 --iterations 1 --out " + o.string() + " > " +
                              log.string() + " 2>&1")
                                 .c_str());
  CHECK(WIFEXITED(rc));
  CHECK(WEXITSTATUS(rc) == 2);
  {
    std::ifstream in(log);
    std::stringstream ss;
    ss << in.rdbuf();
    CHECK_THAT(ss.str(), Catch::Contains("pid " + std::to_string(holder)) && Catch::Contains("in use"));
  }
  CHECK(run(test::binPath("rgbdvo") + " tune --resume " + o.string()) == 2);
  kill(holder, SIGKILL);
  int status = 0;
  waitpid(holder, &status, 0);
  // The lock file still names the dead holder; the next run takes it over.
  {
    std::ifstream in(o / ".lock");
    std::string pid;
    std::getline(in, pid);
    CHECK(pid == std::to_string(holder));
  }
  CHECK(run(test::binPath("rgbdvo") + args + "--particles 4 --iterations 1 --out " + o.string()) == 0);
  CHECK(std::filesystem::exists(o / "best.yaml"));
  std::ifstream in(o / ".lock");
  std::string pid;
  std::getline(in, pid);
  CHECK(pid != std::to_string(holder));
}
