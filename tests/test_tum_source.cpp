// TUM folder replay: association as TUM's associate.py, associations files, the camera choice,
// every bad-input case (message names the file and line, no crash), and the real fr1_xyz folder.
#include "drivers/frame_source.hpp"
#include "drivers/image_file.hpp"
#include "drivers/tum_source.hpp"
#include "test_support.hpp"

#include <opencv2/imgcodecs.hpp>

#include <fcntl.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <vector>

using namespace rgbdvo;
namespace fs = std::filesystem;

namespace {

constexpr int kW = 64, kH = 48;

void writeText(const fs::path& p, const std::string& text) {
  fs::create_directories(p.parent_path());
  std::ofstream(p, std::ios::binary) << text;
}

std::string stampText(double t) {
  char b[64];
  std::snprintf(b, sizeof b, "%.6f", t);
  return b;
}

/// rgb image whose first channel is `tag` everywhere (so a test can tell which file it got).
void writeRgb(const fs::path& p, int tag, int w = kW, int h = kH) {
  fs::create_directories(p.parent_path());
  REQUIRE(cv::imwrite(p.string(), cv::Mat(h, w, CV_8UC3, cv::Scalar(tag % 256, 10, 20))));
}

/// 16-bit depth whose value is `tag` everywhere.
void writeDepth(const fs::path& p, int tag, int w = kW, int h = kH) {
  fs::create_directories(p.parent_path());
  REQUIRE(cv::imwrite(p.string(), cv::Mat(h, w, CV_16UC1, cv::Scalar(tag))));
}

/// Camera matching the small test images.
void writeCamera(const fs::path& dir, double depth_scale = 5000) {
  writeText(dir / "camera.yaml", "fx: 50\nfy: 50\ncx: 31.5\ncy: 23.5\nwidth: " + std::to_string(kW) +
                                     "\nheight: " + std::to_string(kH) + "\ndepth_scale: " + std::to_string(depth_scale) + "\n");
}

/// A TUM folder: rgb/<i>.png tagged i, depth/<j>.png tagged 1000 + j, lists with TUM's 3-line header.
fs::path makeFolder(const std::string& tag, const std::vector<double>& rgb_t, const std::vector<double>& depth_t) {
  const fs::path dir = rgbdvo::test::tempDir(tag);
  std::string rgb = "# color images\n# file: 'test.bag'\n# timestamp filename\n";
  std::string depth = "# depth maps\n# file: 'test.bag'\n# timestamp filename\n";
  for (size_t i = 0; i < rgb_t.size(); ++i) {
    rgb += stampText(rgb_t[i]) + " rgb/" + std::to_string(i) + ".png\n";
    writeRgb(dir / "rgb" / (std::to_string(i) + ".png"), static_cast<int>(i));
  }
  for (size_t j = 0; j < depth_t.size(); ++j) {
    depth += stampText(depth_t[j]) + " depth/" + std::to_string(j) + ".png\n";
    writeDepth(dir / "depth" / (std::to_string(j) + ".png"), 1000 + static_cast<int>(j));
  }
  writeText(dir / "rgb.txt", rgb);
  writeText(dir / "depth.txt", depth);
  writeCamera(dir);
  return dir;
}

struct Delivered {
  std::vector<SourceItem> items;  ///< everything before kEnd
};

Delivered drain(FrameSource& s, size_t limit = 100000) {
  Delivered d;
  for (size_t n = 0; n < limit; ++n) {
    SourceItem it = s.next();
    if (it.kind == SourceItem::Kind::kEnd || it.kind == SourceItem::Kind::kFailed) {
      REQUIRE(it.kind == SourceItem::Kind::kEnd);
      REQUIRE(s.next().kind == SourceItem::Kind::kEnd);  // stays at the end
      return d;
    }
    d.items.push_back(std::move(it));
  }
  FAIL("source did not end");
  return d;
}

std::string openError(const std::string& dir, const SourceOptions& opt = {}) {
  try {
    makeTumSource(dir, opt);
  } catch (const SourceError& e) {
    const std::string m = e.what();
    CHECK(m.find('\n') == std::string::npos);  // one line
    return m;
  }
  FAIL("expected SourceError opening " << dir);
  return {};
}

/// The message of the only bad frame of a one-frame folder whose images were tampered with.
std::string badFrameError(const fs::path& dir) {
  auto src = makeTumSource(dir.string(), {});
  const Delivered d = drain(*src);
  REQUIRE(d.items.size() == 1);
  CHECK(d.items[0].kind == SourceItem::Kind::kBadFrame);
  CHECK(d.items[0].frame.seq == 0);
  CHECK(d.items[0].frame.rgb.empty());
  CHECK(d.items[0].error.find('\n') == std::string::npos);
  return d.items[0].error;
}

int depthTag(const Frame& f) { return f.depth.at<uint16_t>(0, 0); }
int rgbTag(const Frame& f) { return f.rgb.at<cv::Vec3b>(0, 0)[0]; }

}  // namespace

TEST_CASE("TUM source associates rgb and depth greedily within 0.02 s as associate.py does") {
  const double b = 1305031102.0;  // TUM-sized stamps: utime rounding must survive them
  // rgb 0 and 1 both have depth 1 as their nearest stamp; the closer pair (rgb 1) takes it and
  // rgb 0 falls back to depth 0. rgb 2 has nothing within 0.02 s. rgb 3 pairs at 0.0199 s, while
  // depth 4 (0.0201 s from rgb 4) is out. rgb 5/depth 5 is exact.
  const std::vector<double> rgb_t = {b + 2.000, b + 2.016, b + 2.100, b + 2.2000, b + 2.3000, b + 2.400};
  const std::vector<double> depth_t = {b + 1.989, b + 2.010, b + 2.2199, b + 2.3201, b + 2.400};
  const fs::path dir = makeFolder("assoc", rgb_t, depth_t);
  auto src = makeTumSource(dir.string(), {});
  const Delivered d = drain(*src);
  // expected (rgb index, depth index), sorted by rgb time
  const std::vector<std::pair<int, int>> expected = {{0, 0}, {1, 1}, {3, 2}, {5, 4}};
  REQUIRE(d.items.size() == expected.size());
  for (size_t k = 0; k < expected.size(); ++k) {
    INFO("frame " << k);
    REQUIRE(d.items[k].kind == SourceItem::Kind::kFrame);
    const Frame& f = d.items[k].frame;
    CHECK(f.seq == k);
    CHECK(rgbTag(f) == expected[k].first);
    CHECK(depthTag(f) == 1000 + expected[k].second);
    CHECK(f.utime == std::llround(std::stod(stampText(rgb_t[expected[k].first])) * 1e6));
    CHECK(f.rgb.type() == CV_8UC3);
    CHECK(f.depth.type() == CV_16UC1);
    CHECK(f.rgb.size() == cv::Size(kW, kH));
  }
  CHECK(d.items[0].frame.utime == 1305031104000000LL);
  CHECK(src->describe().find("4 frames") != std::string::npos);
  CHECK(src->camera().fx == 50.0);  // the folder's camera.yaml
}

TEST_CASE("TUM source prefers an associations file and takes DIR/FILE.txt as one") {
  const fs::path dir = makeFolder("assocfile", {1.0, 1.1, 1.2}, {1.0, 1.1, 1.2});
  SECTION("associations.txt in the folder overrides the lists") {
    // Deliberately crossed pairs: the lists alone would pair 0-0, 1-1, 2-2.
    writeText(dir / "associations.txt", "1.000000 rgb/0.png 1.200000 depth/2.png\n1.200000 rgb/2.png 1.000000 depth/0.png\n");
    auto src = makeTumSource(dir.string(), {});
    const Delivered d = drain(*src);
    REQUIRE(d.items.size() == 2);
    CHECK(depthTag(d.items[0].frame) == 1002);
    CHECK(depthTag(d.items[1].frame) == 1000);
    CHECK(d.items[1].frame.utime == 1200000);
  }
  SECTION("associate.txt is found too") {
    writeText(dir / "associate.txt", "1.100000 rgb/1.png 1.000000 depth/0.png\n");
    const Delivered d = drain(*makeTumSource(dir.string(), {}));
    REQUIRE(d.items.size() == 1);
    CHECK(rgbTag(d.items[0].frame) == 1);
    CHECK(depthTag(d.items[0].frame) == 1000);
  }
  SECTION("a named file is used as the associations file, its folder as the root") {
    writeText(dir / "my_pairs.txt", "# t_rgb rgb t_depth depth\n1.200000 rgb/2.png 1.100000 depth/1.png\n");
    const Delivered d = drain(*makeTumSource((dir / "my_pairs.txt").string(), {}));
    REQUIRE(d.items.size() == 1);
    CHECK(rgbTag(d.items[0].frame) == 2);
    CHECK(depthTag(d.items[0].frame) == 1001);
  }
  SECTION("depth-first associations (associate.py depth.txt rgb.txt) are recognised") {
    writeText(dir / "associations.txt", "1.000000 depth/1.png 1.200000 rgb/2.png\n");
    const Delivered d = drain(*makeTumSource(dir.string(), {}));
    REQUIRE(d.items.size() == 1);
    CHECK(rgbTag(d.items[0].frame) == 2);
    CHECK(depthTag(d.items[0].frame) == 1001);
    CHECK(d.items[0].frame.utime == 1200000);  // the rgb stamp
  }
}

TEST_CASE("TUM source camera: folder camera.yaml by default with options overriding it and the ROS default otherwise") {
  const fs::path dir = makeFolder("camera", {1.0}, {1.0});
  CHECK(makeTumSource(dir.string(), {})->camera().fx == 50.0);
  SourceOptions preset;
  preset.camera_preset = "tum_fr1";
  auto src = makeTumSource(dir.string(), preset);
  CHECK(src->camera().fx == Approx(517.3));
  // The 64x48 test frames do not fit the 640x480 preset: a counted bad frame, not a crash.
  const Delivered d = drain(*src);
  REQUIRE(d.items.size() == 1);
  CHECK(d.items[0].kind == SourceItem::Kind::kBadFrame);
  CHECK(d.items[0].error.find("rgb/0.png: frame 64x48 does not match camera 640x480") != std::string::npos);

  const fs::path cam = dir / "other_camera.yaml";
  writeText(cam, "camera:\n  preset: ros_default\n  depth_scale: 1000\n");
  SourceOptions file;
  file.camera_file = cam.string();
  CHECK(makeTumSource(dir.string(), file)->camera().depth_scale == 1000.0);

  fs::remove(dir / "camera.yaml");
  const CameraIntrinsics def = makeTumSource(dir.string(), {})->camera();
  CHECK(def.fx == 525.0);
  CHECK(def.cx == 319.5);
  CHECK(def.depth_scale == 5000.0);

  // A folder named for one of TUM's sensors gets that sensor's pinhole, without distortion terms.
  const std::vector<std::pair<std::string, double>> named = {
      {"rgbd_dataset_freiburg1_xyz", 517.3}, {"tum_fr2_desk", 520.9}, {"FR3-office", 535.4},
      {"fr12_x", 525.0}, {"freiburg1_vs_freiburg2", 525.0}, {"afr1", 525.0}};
  for (const auto& [tag, fx] : named) {
    const fs::path nd = makeFolder(tag, {1.0}, {1.0});
    fs::remove(nd / "camera.yaml");
    auto s = makeTumSource(nd.string(), {});
    INFO(tag << ": " << s->describe());
    CHECK(s->camera().fx == Approx(fx));
    CHECK_FALSE(s->camera().hasDistortion());
    CHECK((s->describe().find("pinhole (the folder's name)") != std::string::npos) == (fx != 525.0));
  }

  SourceOptions both = file;
  both.camera_preset = "tum_fr1";
  CHECK(openError(dir.string(), both).find("both a preset") != std::string::npos);
  SourceOptions bad;
  bad.camera_preset = "kinect9";
  CHECK(openError(dir.string(), bad).find("camera preset 'kinect9'") != std::string::npos);
  writeText(dir / "camera.yaml", "fx: -3\n");
  CHECK(openError(dir.string()).find("camera.fx = -3") != std::string::npos);
}

TEST_CASE("TUM source: every bad list gives a one-line SourceError naming the file and line") {
  SECTION("missing folder") {
    CHECK(openError("/nonexistent/rgbdvo_tum_test").find("tum:/nonexistent/rgbdvo_tum_test: no such folder") != std::string::npos);
    CHECK(openError("").find("no folder given") != std::string::npos);
  }
  SECTION("missing rgb.txt or depth.txt") {
    const fs::path dir = makeFolder("nolist", {1.0}, {1.0});
    fs::remove(dir / "depth.txt");
    CHECK(openError(dir.string()).find("no depth.txt, expected a TUM folder with rgb.txt and depth.txt") != std::string::npos);
    fs::remove(dir / "rgb.txt");
    CHECK(openError(dir.string()).find("no rgb.txt") != std::string::npos);
  }
  SECTION("malformed line") {
    std::vector<double> t;
    for (int i = 0; i < 20; ++i) t.push_back(1.0 + 0.03 * i);
    const fs::path dir = makeFolder("malformed", t, t);
    // TUM's 3 header lines, then entries: line 17 is the 14th entry.
    std::string rgb = "# color images\n# file: 'x.bag'\n# timestamp filename\n";
    for (int i = 0; i < 20; ++i) rgb += (i == 13 ? std::string("1.39 rgb/13.png extra") : stampText(t[i]) + " rgb/" + std::to_string(i) + ".png") + "\n";
    writeText(dir / "rgb.txt", rgb);
    const std::string m = openError(dir.string());
    CHECK(m.find("rgb.txt:17: expected '<timestamp> <path>'") != std::string::npos);
    CHECK(m.find(dir.string()) != std::string::npos);  // names the file with its folder
    writeText(dir / "rgb.txt", "1.0 rgb/0.png\n");
    for (const std::string bad : {"abc rgb/0.png", "1.0", "nan rgb/0.png", "1e999 rgb/0.png", "1.0x rgb/0.png"}) {
      INFO(bad);
      writeText(dir / "depth.txt", "# depth\n" + bad + "\n");
      CHECK(openError(dir.string()).find("depth.txt:2: expected '<timestamp> <path>'") != std::string::npos);
    }
  }
  SECTION("timestamps going backwards or repeating") {
    const fs::path dir = makeFolder("backwards", {1.0}, {1.0});
    std::string rgb;
    for (int line = 1; line <= 11; ++line) rgb += (line == 11 ? "3.4" : std::to_string(line * 0.1)) + " rgb/0.png\n";
    writeText(dir / "rgb.txt", rgb + "3.2 rgb/0.png\n");
    CHECK(openError(dir.string()).find("rgb.txt:12: timestamp 3.2 goes backwards (previous 3.4)") != std::string::npos);
    writeText(dir / "rgb.txt", "1.0 rgb/0.png\n");
    writeText(dir / "depth.txt", "1.0 depth/0.png\n# comment\n1.0 depth/0.png\n");
    CHECK(openError(dir.string()).find("depth.txt:3: timestamp 1.0 repeats line 1") != std::string::npos);
    writeText(dir / "depth.txt", "1.0 depth/0.png\n");
    writeText(dir / "associations.txt", "2.0 rgb/0.png 2.0 depth/0.png\n1.5 rgb/0.png 1.5 depth/0.png\n");
    CHECK(openError(dir.string()).find("associations.txt:2: timestamp 1.5 goes backwards (previous 2.0)") != std::string::npos);
  }
  SECTION("malformed associations line") {
    const fs::path dir = makeFolder("badassoc", {1.0}, {1.0});
    writeText(dir / "associations.txt", "1.0 rgb/0.png 1.0 depth/0.png\n1.1 rgb/0.png depth/0.png\n");
    CHECK(openError(dir.string()).find("associations.txt:2: expected '<t_rgb> <rgb path> <t_depth> <depth path>'") != std::string::npos);
  }
  SECTION("empty lists and lists that never meet") {
    const fs::path dir = makeFolder("empty", {1.0}, {1.0});
    writeText(dir / "rgb.txt", "# color images\n\n   \n");
    CHECK(openError(dir.string()).find("rgb.txt: no entries") != std::string::npos);
    writeText(dir / "rgb.txt", "");
    CHECK(openError(dir.string()).find("rgb.txt: no entries") != std::string::npos);
    writeText(dir / "rgb.txt", "5.0 rgb/0.png\n");
    CHECK(openError(dir.string()).find("no rgb/depth pair within 0.02 s") != std::string::npos);
    writeText(dir / "associations.txt", "# nothing\n");
    CHECK(openError(dir.string()).find("associations.txt: no entries") != std::string::npos);
  }
  SECTION("weird files: binary garbage, a folder where a list should be") {
    const fs::path dir = makeFolder("weird", {1.0}, {1.0});
    std::string junk;
    for (int i = 0; i < 4096; ++i) junk += static_cast<char>((i * 7919) % 256);
    writeText(dir / "rgb.txt", junk);
    CHECK(openError(dir.string()).find("rgb.txt:") != std::string::npos);
    fs::remove(dir / "rgb.txt");
    fs::create_directories(dir / "rgb.txt");
    CHECK(openError(dir.string()).find("rgb.txt: is a directory") != std::string::npos);
  }
}

TEST_CASE("TUM source: every bad image is a counted kBadFrame with its message and the stream goes on") {
  SECTION("missing image file, then a good frame (seq consumed)") {
    const fs::path dir = makeFolder("missingimg", {1.0, 1.1}, {1.0, 1.1});
    fs::remove(dir / "rgb" / "0.png");
    const Delivered d = drain(*makeTumSource(dir.string(), {}));
    REQUIRE(d.items.size() == 2);
    CHECK(d.items[0].kind == SourceItem::Kind::kBadFrame);
    CHECK(d.items[0].error.find("rgb/0.png: no such file (listed at rgb.txt:4 / depth.txt:4)") != std::string::npos);
    CHECK(d.items[0].frame.utime == 1000000);
    CHECK(d.items[1].kind == SourceItem::Kind::kFrame);
    CHECK(d.items[1].frame.seq == 1);
  }
  SECTION("missing depth file listed in an associations file") {
    const fs::path dir = makeFolder("missingdepth", {1.0}, {1.0});
    writeText(dir / "associations.txt", "# pairs\n1.0 rgb/0.png 1.0 depth/nope.png\n");
    CHECK(badFrameError(dir).find("depth/nope.png: no such file (listed at associations.txt:2)") != std::string::npos);
  }
  SECTION("corrupt PNG") {
    const fs::path dir = makeFolder("corrupt", {1.0}, {1.0});
    writeText(dir / "depth" / "0.png", "\x89PNG\r\n\x1a\n this is not a png");
    CHECK(badFrameError(dir).find("depth/0.png: corrupt PNG (libpng: ") != std::string::npos);
  }
  SECTION("truncated PNG and an empty file") {
    const fs::path dir = makeFolder("truncated", {1.0}, {1.0});
    std::ifstream in(dir / "rgb" / "0.png", std::ios::binary);
    const std::string png((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    REQUIRE(png.size() > 60);
    writeText(dir / "rgb" / "0.png", png.substr(0, png.size() / 2));
    CHECK(badFrameError(dir).find("rgb/0.png: corrupt PNG (libpng: Read Error) (listed at rgb.txt:4 / depth.txt:4)") !=
          std::string::npos);
    writeText(dir / "rgb" / "0.png", "");
    CHECK(badFrameError(dir).find("rgb/0.png: cannot decode image") != std::string::npos);
  }
  SECTION("8-bit depth") {
    const fs::path dir = makeFolder("depth8", {1.0}, {1.0});
    REQUIRE(cv::imwrite((dir / "depth" / "0.png").string(), cv::Mat(kH, kW, CV_8UC1, cv::Scalar(7))));
    CHECK(badFrameError(dir).find("depth/0.png: 8-bit depth, expected 16-bit (CV_16UC1)") != std::string::npos);
  }
  SECTION("16-bit but three channels") {
    const fs::path dir = makeFolder("depth3", {1.0}, {1.0});
    REQUIRE(cv::imwrite((dir / "depth" / "0.png").string(), cv::Mat(kH, kW, CV_16UC3, cv::Scalar(7, 7, 7))));
    CHECK(badFrameError(dir).find("depth/0.png: depth has 3 channel(s)") != std::string::npos);
  }
  SECTION("rgb/depth size mismatch") {
    const fs::path dir = makeFolder("size", {1.0}, {1.0});
    writeDepth(dir / "depth" / "0.png", 5, kW / 2, kH / 2);
    CHECK(badFrameError(dir).find("depth/0.png: depth 32x24 does not match rgb 64x48") != std::string::npos);
  }
  SECTION("a folder where an image should be") {
    const fs::path dir = makeFolder("imgdir", {1.0}, {1.0});
    fs::remove(dir / "rgb" / "0.png");
    fs::create_directories(dir / "rgb" / "0.png");
    CHECK(badFrameError(dir).find("rgb/0.png: not a regular file") != std::string::npos);
  }
}

TEST_CASE("TUM source reads the real fr1_xyz folder: 144 associated 640x480 frames") {
  RGBDVO_REQUIRE_DATA(dir, "tum_fr1_xyz");
  auto src = makeTumSource(dir, {});
  const CameraIntrinsics cam = src->camera();
  CHECK(cam.fx == Approx(517.3));  // the folder's name: TUM's fr1 pinhole
  CHECK_FALSE(cam.hasDistortion());
  CHECK(cam.depth_scale == 5000.0);
  std::vector<std::string> names;
  std::vector<int64_t> utimes;
  size_t good = 0;
  for (SourceItem it = src->next(); it.kind != SourceItem::Kind::kEnd; it = src->next()) {
    REQUIRE(it.kind == SourceItem::Kind::kFrame);
    CHECK(it.frame.seq == names.size());
    if (names.empty()) {
      CHECK(it.frame.rgb.size() == cv::Size(640, 480));
      CHECK(it.frame.depth.type() == CV_16UC1);
    }
    good += it.frame.rgb.cols == 640 && it.frame.rgb.rows == 480 && it.frame.depth.size() == it.frame.rgb.size();
    names.push_back(it.frame.source_name);
    utimes.push_back(it.frame.utime);
  }
  REQUIRE(names.size() == 144);
  CHECK(good == 144);
  CHECK(utimes.front() == 1305031102175304LL);
  CHECK(names.front() == "rgb/1305031102.175304.png + depth/1305031102.160407.png");

  // The same folder without its associations file: our own association of rgb.txt/depth.txt must
  // reproduce associations.txt pair for pair (the README says it was made with the 0.02 s greedy rule).
  const fs::path tmp = rgbdvo::test::tempDir("fr1_lists");
  fs::copy_file(fs::path(dir) / "rgb.txt", tmp / "rgb.txt");
  fs::copy_file(fs::path(dir) / "depth.txt", tmp / "depth.txt");
  fs::create_directory_symlink(fs::absolute(fs::path(dir) / "rgb"), tmp / "rgb");
  fs::create_directory_symlink(fs::absolute(fs::path(dir) / "depth"), tmp / "depth");
  auto lists = makeTumSource(tmp.string(), {});
  CHECK(lists->describe().find("associated from rgb.txt (150) and depth.txt (150)") != std::string::npos);
  std::vector<std::string> names2;
  for (SourceItem it = lists->next(); it.kind != SourceItem::Kind::kEnd; it = lists->next()) {
    CHECK(it.kind == SourceItem::Kind::kFrame);
    names2.push_back(it.frame.source_name);
  }
  CHECK(names2 == names);
}

TEST_CASE("TUM source reads the fr1_desk associate.txt and 7-Scenes with a millimetre camera file") {
  SECTION("fr1_desk_9f") {
    RGBDVO_REQUIRE_DATA(dir, "tum_fr1_desk_9f");
    const Delivered d = drain(*makeTumSource(dir, {}));
    REQUIRE(d.items.size() == 9);
    for (const auto& it : d.items) CHECK(it.kind == SourceItem::Kind::kFrame);
  }
  SECTION("7scenes_redkitchen") {
    RGBDVO_REQUIRE_DATA(dir, "7scenes_redkitchen");
    const fs::path cam = rgbdvo::test::tempDir("7scenes_cam") / "camera_7scenes.yaml";
    writeText(cam, "fx: 585\nfy: 585\ncx: 320\ncy: 240\nwidth: 640\nheight: 480\ndepth_scale: 1000\n");
    SourceOptions opt;
    opt.camera_file = cam.string();
    auto src = makeTumSource(dir, opt);
    CHECK(src->camera().depth_scale == 1000.0);
    CHECK(src->describe().find("60 frames") != std::string::npos);
    const SourceItem first = src->next();
    REQUIRE(first.kind == SourceItem::Kind::kFrame);
    CHECK(first.frame.rgb.type() == CV_8UC3);  // JPEG colour
    CHECK(first.frame.depth.type() == CV_16UC1);
    CHECK(first.frame.utime == 0);
    const SourceItem second = src->next();
    REQUIRE(second.kind == SourceItem::Kind::kFrame);
    CHECK(second.frame.utime == 33333);
  }
}

namespace {

using test::dataRoot;
using test::slurp;
using test::tempDir;

// What `fn` writes to file descriptor 2 (where libpng's default handlers print).
template <typename Fn>
std::string stderrOf(Fn fn) {
  const fs::path capture = tempDir("stderr") / "err.txt";
  std::fflush(stderr);
  const int saved = ::dup(2);
  const int fd = ::open(capture.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  ::dup2(fd, 2);
  ::close(fd);
  fn();
  std::fflush(stderr);
  ::dup2(saved, 2);
  ::close(saved);
  return slurp(capture);
}

void requireSamePixels(const std::string& path, ImageRead mode) {
  std::string why;
  const cv::Mat ours = readImageFile(path, mode, &why);
  const cv::Mat cv = cv::imread(path, mode == ImageRead::kColour ? cv::IMREAD_COLOR : cv::IMREAD_UNCHANGED);
  INFO(path << " " << why);
  REQUIRE(!cv.empty());
  REQUIRE(ours.type() == cv.type());
  REQUIRE(ours.size() == cv.size());
  REQUIRE(cv::norm(ours, cv, cv::NORM_INF) == 0.0);
}

}  // namespace

TEST_CASE("image files: the PNG reader gives cv::imread's pixels for every layout") {
  const fs::path dir = tempDir("imagefile");
  cv::Mat rgb(37, 53, CV_8UC3), grey8(37, 53, CV_8UC1), grey16(37, 53, CV_16UC1), rgba(37, 53, CV_8UC4), rgb16(37, 53, CV_16UC3);
  cv::RNG rng(7);
  for (cv::Mat* m : {&rgb, &grey8, &grey16, &rgba, &rgb16}) rng.fill(*m, cv::RNG::UNIFORM, 0, 65535);
  const std::vector<std::pair<std::string, cv::Mat>> files = {
      {"rgb.png", rgb}, {"grey8.png", grey8}, {"grey16.png", grey16}, {"rgba.png", rgba}, {"rgb16.png", rgb16}, {"rgb.jpg", rgb}};
  for (const auto& [name, m] : files) {
    REQUIRE(cv::imwrite((dir / name).string(), m));
    for (ImageRead mode : {ImageRead::kColour, ImageRead::kUnchanged}) requireSamePixels((dir / name).string(), mode);
  }
  // Real sensor frames when the shared data is there (TUM colour and 16-bit depth, 7-Scenes):
  // every 7th PNG met, 12 at most.
  int met = 0, compared = 0;
  if (fs::is_directory(dataRoot()))
    for (const auto& e : fs::recursive_directory_iterator(dataRoot())) {
      if (e.path().extension() != ".png" || ++met % 7 != 0) continue;
      requireSamePixels(e.path().string(), ImageRead::kColour);
      requireSamePixels(e.path().string(), ImageRead::kUnchanged);
      if (++compared == 12) break;
    }
  WARN("shared-data PNG files compared: " << compared);
}

TEST_CASE("image files: a corrupt PNG gives libpng's reason and nothing on stderr") {
  const fs::path dir = tempDir("imagefile_bad");
  cv::Mat rgb(48, 64, CV_8UC3);
  cv::RNG(3).fill(rgb, cv::RNG::UNIFORM, 0, 255);
  std::vector<uchar> png;
  REQUIRE(cv::imencode(".png", rgb, png));
  const auto write = [&](const std::string& name, const std::string& bytes) {
    std::ofstream(dir / name, std::ios::binary) << bytes;
    return (dir / name).string();
  };
  const std::string whole(png.begin(), png.end());
  std::string crc = whole;
  crc[whole.size() / 2] ^= 0x5a;  // inside IDAT: its CRC no longer matches
  struct Case {
    std::string path, reason;
  };
  const std::vector<Case> cases = {
      {write("truncated.png", whole.substr(0, whole.size() / 2)), "corrupt PNG (libpng: Read Error)"},
      {write("crc.png", crc), "corrupt PNG (libpng: "},
      {write("header.png", whole.substr(0, 8) + "garbage garbage garbage"), "corrupt PNG (libpng: "},
      {write("empty.png", ""), "cannot decode image"},
  };
  for (const Case& c : cases) {
    for (ImageRead mode : {ImageRead::kColour, ImageRead::kUnchanged}) {
      std::string why;
      cv::Mat m;
      const std::string err = stderrOf([&] { m = readImageFile(c.path, mode, &why); });
      INFO(c.path << ": " << why << " / stderr: " << err);
      CHECK(m.empty());
      CHECK(why.find(c.reason) == 0);
      CHECK(err.empty());
    }
  }
  std::string why;
  CHECK(readImageFile((dir / "absent.png").string(), ImageRead::kColour, &why).empty());
  CHECK(why == "cannot open: No such file or directory");
}
