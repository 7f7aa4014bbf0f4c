// Kabsch and the paper's two-loop RANSAC, on point sets with known motion.
#include "core/kabsch.hpp"

#include <catch2/catch.hpp>
#include <random>

using namespace rgbdvo;

namespace {

Eigen::Isometry3d randomMotion(std::mt19937_64& rng, double max_angle_rad, double max_t_m) {
  std::uniform_real_distribution<double> u(-1, 1);
  Eigen::Vector3d axis(u(rng), u(rng), u(rng));
  axis.normalize();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(max_angle_rad * u(rng), axis).toRotationMatrix();
  T.translation() = Eigen::Vector3d(u(rng), u(rng), u(rng)) * max_t_m;
  return T;
}

std::vector<Eigen::Vector3d> cloud(std::mt19937_64& rng, int n) {
  std::uniform_real_distribution<double> xy(-1.5, 1.5), z(0.6, 4.0);
  std::vector<Eigen::Vector3d> p(n);
  for (auto& v : p) v = Eigen::Vector3d(xy(rng), xy(rng), z(rng));
  return p;
}

double angleDeg(const Eigen::Isometry3d& A, const Eigen::Isometry3d& B) {
  return Eigen::AngleAxisd((A.linear().transpose() * B.linear())).angle() * 180.0 / M_PI;
}

}  // namespace

TEST_CASE("Kabsch recovers a known rigid motion under noise", "[kabsch]") {
  std::mt19937_64 rng(7);
  std::normal_distribution<double> noise(0.0, 0.002);
  int recovered = 0;
  const int trials = 100;
  for (int t = 0; t < trials; ++t) {
    const Eigen::Isometry3d T = randomMotion(rng, 0.3, 0.3);
    auto src = cloud(rng, 200);
    std::vector<Eigen::Vector3d> dst;
    for (const auto& p : src) dst.push_back(T * p + Eigen::Vector3d(noise(rng), noise(rng), noise(rng)));
    Eigen::Isometry3d est;
    REQUIRE(kabsch(src, dst, {}, &est));
    if ((est.translation() - T.translation()).norm() < 2e-3 && angleDeg(est, T) < 0.1) ++recovered;
  }
  CHECK(recovered == trials);

  SECTION("exact data gives the motion to machine precision") {
    const Eigen::Isometry3d T = randomMotion(rng, 1.0, 1.0);
    auto src = cloud(rng, 3);
    std::vector<Eigen::Vector3d> dst;
    for (const auto& p : src) dst.push_back(T * p);
    Eigen::Isometry3d est;
    REQUIRE(kabsch(src, dst, {}, &est));
    CHECK((est.matrix() - T.matrix()).norm() < 1e-9);
    CHECK(est.linear().determinant() == Approx(1.0));
  }
  SECTION("collinear points are rejected") {
    std::vector<Eigen::Vector3d> src{{0, 0, 1}, {0, 0, 2}, {0, 0, 3}, {0, 0, 4}};
    Eigen::Isometry3d est = Eigen::Isometry3d::Identity();
    CHECK_FALSE(kabsch(src, src, {}, &est));
  }
  SECTION("fewer than three pairs are rejected") {
    std::vector<Eigen::Vector3d> src{{0, 0, 1}, {1, 0, 2}};
    Eigen::Isometry3d est;
    CHECK_FALSE(kabsch(src, src, {}, &est));
  }
  SECTION("a reflection-inducing configuration still gives a proper rotation") {
    std::vector<Eigen::Vector3d> src{{0, 0, 1}, {1, 0, 1}, {0, 1, 1}, {1, 1, 1.0}};
    std::vector<Eigen::Vector3d> dst{{0, 0, 1}, {-1, 0, 1}, {0, 1, 1}, {-1, 1, 1.0}};  // mirrored in x
    Eigen::Isometry3d est;
    REQUIRE(kabsch(src, dst, {}, &est));
    CHECK(est.linear().determinant() == Approx(1.0));
  }
}

TEST_CASE("RANSAC keeps the true motion with 50 % outliers", "[ransac]") {
  std::mt19937_64 rng(11);
  std::normal_distribution<double> noise(0.0, 0.003);
  int good = 0;
  const int trials = 50;
  for (int t = 0; t < trials; ++t) {
    const Eigen::Isometry3d T = randomMotion(rng, 0.1, 0.1);
    auto src = cloud(rng, 300);
    auto junk = cloud(rng, 300);
    std::vector<Eigen::Vector3d> dst;
    std::vector<bool> is_inlier;
    for (size_t i = 0; i < src.size(); ++i) {
      const bool inl = (i % 2 == 0);
      dst.push_back(inl ? Eigen::Vector3d(T * src[i] + Eigen::Vector3d(noise(rng), noise(rng), noise(rng))) : junk[i]);
      is_inlier.push_back(inl);
    }
    std::vector<int> idx(src.size());
    for (size_t i = 0; i < idx.size(); ++i) idx[i] = static_cast<int>(i);
    RansacOptions o;
    o.threshold_m = 0.02;
    o.min_ratio = 0.45;
    RansacResult r = ransacKabsch(src, dst, idx, o, rng);
    REQUIRE(r.ok);
    int wrong = 0;
    for (int i : r.inliers) wrong += is_inlier[i] ? 0 : 1;
    Eigen::Isometry3d refit;
    REQUIRE(kabsch(src, dst, r.inliers, &refit));
    if (wrong <= 3 && (refit.translation() - T.translation()).norm() < 3e-3 && angleDeg(refit, T) < 0.2) ++good;
  }
  CHECK(good >= trials - 1);
}

TEST_CASE("RANSAC raises the threshold when too many draws fail", "[ransac]") {
  std::mt19937_64 rng(3);
  std::normal_distribution<double> noise(0.0, 0.01);  // 1 cm noise, far above a 1 mm threshold
  const Eigen::Isometry3d T = randomMotion(rng, 0.1, 0.1);
  auto src = cloud(rng, 200);
  std::vector<Eigen::Vector3d> dst;
  for (const auto& p : src) dst.push_back(T * p + Eigen::Vector3d(noise(rng), noise(rng), noise(rng)));
  std::vector<int> idx(src.size());
  for (size_t i = 0; i < idx.size(); ++i) idx[i] = static_cast<int>(i);
  RansacOptions o;
  o.threshold_m = 0.001;
  o.min_ratio = 0.8;
  o.draws = 20;
  o.growth = 1.5;
  RansacResult r = ransacKabsch(src, dst, idx, o, rng);
  REQUIRE(r.ok);
  CHECK(r.raises > 0);
  CHECK(r.threshold_m == Approx(0.001 * std::pow(1.5, r.raises)));
  CHECK(static_cast<double>(r.inliers.size()) >= 0.8 * 200);

  SECTION("gives up after max_raises") {
    o.max_raises = 2;
    o.min_ratio = 0.99;
    RansacResult r2 = ransacKabsch(src, dst, idx, o, rng);
    CHECK_FALSE(r2.ok);
    CHECK(r2.draws_total == 3 * o.draws);
  }
  SECTION("same seed, same result") {
    std::mt19937_64 a(99), b(99);
    RansacResult ra = ransacKabsch(src, dst, idx, o, a), rb = ransacKabsch(src, dst, idx, o, b);
    CHECK(ra.inliers == rb.inliers);
    CHECK(ra.T.matrix() == rb.T.matrix());
  }
}
