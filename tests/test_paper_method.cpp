// The paper's method is kept bit for bit: `rgbdvo run --method paper` (and the paper's named
// sets) reproduce trajectories recorded with the code as it was before the keyframe method
// existed (tests/data/paper_reference/, written by that code's `rgbdvo run`).
#include "core/trajectory.hpp"
#include "test_support.hpp"

#include <cstdlib>

using namespace rgbdvo;

namespace {

const std::string kRefDir = std::string(RGBDVO_SOURCE_DIR) + "/tests/data/paper_reference/";

// Runs rgbdvo and returns the largest difference to the reference, in metres / quaternion units.
double maxDifference(const std::string& source, const std::string& args, const std::string& ref_name) {
  const auto dir = test::tempDir("paper_ref");
  const std::string out = (dir / "est.txt").string();
  const std::string cmd = test::binPath("rgbdvo") + " run --quiet --source '" + source + "' " + args +
                          " --trajectory '" + out + "' > /dev/null 2>&1";
  REQUIRE(std::system(cmd.c_str()) == 0);
  const Trajectory ref = readTumTrajectory(kRefDir + ref_name), est = readTumTrajectory(out);
  REQUIRE(ref.size() == est.size());
  double d = 0;
  for (size_t i = 0; i < ref.size(); ++i) {
    CHECK(ref[i].t_s == est[i].t_s);
    d = std::max(d, (ref[i].T_world_cam.matrix() - est[i].T_world_cam.matrix()).cwiseAbs().maxCoeff());
  }
  std::filesystem::remove_all(dir);
  return d;
}

}  // namespace

TEST_CASE("paper method: synthetic frames give the recorded trajectory") {
  // Poses are written with 9 significant digits; identical code gives identical text.
  CHECK(maxDifference("synth:textured", "--frames 40 --method paper --seed 1", "synth_textured40.manual.s1.txt") < 1e-8);
  CHECK(maxDifference("synth:textured", "--frames 40 --params manual --seed 1", "synth_textured40.manual.s1.txt") < 1e-8);
}

TEST_CASE("paper method: shared TUM frames give the recorded trajectories") {
  RGBDVO_REQUIRE_DATA(xyz, "tum_fr1_xyz");
  RGBDVO_REQUIRE_DATA(rpy, "tum_fr1_rpy");
  RGBDVO_REQUIRE_DATA(desk, "tum_fr1_desk_9f");
  // Recorded when every TUM folder got the ROS default camera; a folder named for a TUM sensor
  // now gets that sensor's pinhole, so the camera is given (the method is what is compared).
  CHECK(maxDifference("tum:" + xyz, "--method paper --camera ros_default --seed 1", "tum_fr1_xyz.manual.s1.txt") < 1e-8);
  CHECK(maxDifference("tum:" + rpy, "--params manual --camera ros_default --seed 1", "tum_fr1_rpy.manual.s1.txt") < 1e-8);
  CHECK(maxDifference("tum:" + desk, "--method paper --camera ros_default --seed 1", "tum_fr1_desk_9f.manual.s1.txt") < 1e-8);
  CHECK(maxDifference("tum:" + xyz, "--params op2 --camera ros_default --seed 3", "tum_fr1_xyz.op2.s3.txt") < 1e-8);
}
