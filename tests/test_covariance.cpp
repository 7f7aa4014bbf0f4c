// The refinement's motion covariance (core/robust_motion.hpp, MotionCovariance) against a
// Monte-Carlo estimate on synthetic point sets with the RGB-D noise model, and its use in
// FrameResult (keyframe method: set on every frame with a motion; paper method: unset).
#include "core/odometry.hpp"
#include "core/robust_motion.hpp"
#include "drivers/synth_sequence.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <catch2/catch.hpp>
#include <random>

using namespace rgbdvo;
using Mat6 = Eigen::Matrix<double, 6, 6>;
using Vec6 = Eigen::Matrix<double, 6, 1>;

namespace {

Eigen::Isometry3d motion(double angle_rad, const Eigen::Vector3d& axis, const Eigen::Vector3d& t) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(angle_rad, axis.normalized()).toRotationMatrix();
  T.translation() = t;
  return T;
}

Eigen::Vector3d draw(const Eigen::Matrix3d& C, std::mt19937_64& rng) {
  std::normal_distribution<double> n01;
  const Eigen::Matrix3d L = C.llt().matrixL();
  return L * Eigen::Vector3d(n01(rng), n01(rng), n01(rng));
}

bool symmetricPositiveDefinite(const Mat6& C) {
  if ((C - C.transpose()).cwiseAbs().maxCoeff() > 1e-12 * C.cwiseAbs().maxCoeff()) return false;
  const Eigen::SelfAdjointEigenSolver<Mat6> es(C);
  return es.eigenvalues().minCoeff() > 0;
}

constexpr double kSigmaPx = 0.7, kFocal = 525, kDepthK = 0.004;

}  // namespace

TEST_CASE("motion covariance matches the Monte-Carlo spread of the refined motion, and is symmetric positive definite") {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> xy(-1.0, 1.0), z(0.8, 3.5);
  const int n = 80;
  std::vector<Eigen::Vector3d> dst_true(n);  // reference frame
  for (auto& p : dst_true) p = Eigen::Vector3d(xy(rng), xy(rng), z(rng));
  const Eigen::Isometry3d T_true = motion(0.05, Eigen::Vector3d(0.3, 1, 0.2), Eigen::Vector3d(0.03, -0.01, 0.02));  // maps cur into ref
  std::vector<Eigen::Vector3d> src_true(n);
  for (int i = 0; i < n; ++i) src_true[i] = T_true.inverse() * dst_true[i];
  std::vector<Eigen::Matrix3d> cs_true(n), cd_true(n);
  for (int i = 0; i < n; ++i) {
    cs_true[i] = pointCovariance(src_true[i], kSigmaPx, kFocal, kDepthK);
    cd_true[i] = pointCovariance(dst_true[i], kSigmaPx, kFocal, kDepthK);
  }
  std::vector<int> idx(n);
  for (int i = 0; i < n; ++i) idx[i] = i;

  const int trials = 600;
  RefineOptions ro;  // the defaults the odometry uses: Huber 2, gate 3
  Mat6 predicted = Mat6::Zero(), sample = Mat6::Zero();
  double nees = 0;
  for (int k = 0; k < trials; ++k) {
    std::vector<Eigen::Vector3d> src(n), dst(n);
    std::vector<Eigen::Matrix3d> cs(n), cd(n);
    for (int i = 0; i < n; ++i) {
      src[i] = src_true[i] + draw(cs_true[i], rng);
      dst[i] = dst_true[i] + draw(cd_true[i], rng);
      // As the odometry does: the covariances of the measured points.
      cs[i] = pointCovariance(src[i], kSigmaPx, kFocal, kDepthK);
      cd[i] = pointCovariance(dst[i], kSigmaPx, kFocal, kDepthK);
    }
    const RefineResult rr = refineMahalanobis(src, dst, cs, cd, idx, Eigen::Isometry3d::Identity(), ro);
    const MotionCovariance mc = motionCovariance(src, dst, cs, cd, rr.inliers, rr.T, ro.huber_sigma);
    REQUIRE(mc.ok);
    REQUIRE(mc.weak_directions == 0);
    REQUIRE(symmetricPositiveDefinite(mc.cov));
    const Vec6 e = motionError(T_true, rr.T);
    predicted += mc.cov / trials;
    sample += e * e.transpose() / trials;
    nees += e.dot(mc.cov.ldlt().solve(e)) / trials;
  }
  INFO("predicted diag " << predicted.diagonal().transpose());
  INFO("sample diag    " << sample.diagonal().transpose());
  INFO("mean NEES " << nees);
  // Each variance within a factor 1.5 of the Monte-Carlo one (600 draws: ~6% sampling error),
  // and the mean NEES near 6.
  for (int d = 0; d < 6; ++d) {
    CHECK(sample(d, d) / predicted(d, d) > 1 / 1.5);
    CHECK(sample(d, d) / predicted(d, d) < 1.5);
  }
  CHECK(nees > 5.0);
  CHECK(nees < 7.2);
  // The correlations too: the whitened sample covariance is near the identity.
  const Eigen::Matrix<double, 6, 6> L = predicted.llt().matrixL();
  const Mat6 white = L.triangularView<Eigen::Lower>().solve(L.triangularView<Eigen::Lower>().solve(sample).transpose());
  CHECK((white - Mat6::Identity()).cwiseAbs().maxCoeff() < 0.5);
  // Wrong on purpose: twice the point noise in the model makes the covariance 4x too large.
  std::vector<Eigen::Matrix3d> cs4(n), cd4(n);
  for (int i = 0; i < n; ++i) {
    cs4[i] = 4 * cs_true[i];
    cd4[i] = 4 * cd_true[i];
  }
  const MotionCovariance big = motionCovariance(src_true, dst_true, cs4, cd4, idx, T_true, 1e9);
  CHECK(big.cov.diagonal()(0) / predicted.diagonal()(0) > 3.0);
}

TEST_CASE("motion covariance inflates the weak directions of a degenerate point set") {
  // All points on one line through the origin of the reference: the rotation about that line is
  // unobservable.
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i < 30; ++i) pts.emplace_back(0.0, 0.0, 1.0 + 0.1 * i);
  std::vector<Eigen::Matrix3d> c(pts.size());
  for (size_t i = 0; i < pts.size(); ++i) c[i] = pointCovariance(pts[i], kSigmaPx, kFocal, kDepthK);
  std::vector<int> idx(pts.size());
  for (size_t i = 0; i < idx.size(); ++i) idx[i] = static_cast<int>(i);
  const MotionCovariance mc = motionCovariance(pts, pts, c, c, idx, Eigen::Isometry3d::Identity(), 2.0);
  REQUIRE(mc.ok);
  CHECK(mc.weak_directions >= 1);
  CHECK(mc.eigen_ratio < 1e-4);
  CHECK(symmetricPositiveDefinite(mc.cov));
  CHECK(mc.cov(5, 5) >= 1.0);  // rotation about z: unknown
  CHECK(mc.cov(0, 0) < 1e-3);  // translation across the line: well known
  // A well-spread set has none.
  std::vector<Eigen::Vector3d> spread = pts;
  for (int i = 0; i < 30; ++i) spread.emplace_back(0.05 * (i % 7) - 0.15, 0.04 * (i % 5) - 0.1, 1.5);
  std::vector<Eigen::Matrix3d> c2(spread.size());
  for (size_t i = 0; i < spread.size(); ++i) c2[i] = pointCovariance(spread[i], kSigmaPx, kFocal, kDepthK);
  std::vector<int> idx2(spread.size());
  for (size_t i = 0; i < idx2.size(); ++i) idx2[i] = static_cast<int>(i);
  const MotionCovariance ok = motionCovariance(spread, spread, c2, c2, idx2, Eigen::Isometry3d::Identity(), 2.0);
  CHECK(ok.weak_directions == 0);
  CHECK(ok.cov(5, 5) < 1e-3);
}

TEST_CASE("conjugateCovariance maps a perturbation of T to that of A T A^-1") {
  const Eigen::Isometry3d A = motion(0.7, Eigen::Vector3d(1, -2, 0.5), Eigen::Vector3d(0.2, 0.1, -0.3));
  const Eigen::Isometry3d T = motion(0.1, Eigen::Vector3d(0, 1, 0), Eigen::Vector3d(0.05, 0, 0.01));
  Mat6 C = Mat6::Zero();
  std::mt19937_64 rng(3);
  std::normal_distribution<double> n01;
  for (int k = 0; k < 20; ++k) {
    Vec6 v;
    for (int d = 0; d < 6; ++d) v(d) = n01(rng);
    C += v * v.transpose();
  }
  C *= 1e-6;
  const Mat6 Cb = conjugateCovariance(C, A);
  // A small perturbation delta of T: the error of A T A^-1 is Ad_A delta to first order.
  const Eigen::LLT<Mat6> llt(C);
  const Mat6 L = llt.matrixL();
  for (int k = 0; k < 6; ++k) {
    const Vec6 delta = 1e-4 * Mat6::Identity().col(k);
    const Eigen::Isometry3d D = motion(delta.tail<3>().norm(), delta.tail<3>().norm() > 0 ? Eigen::Vector3d(delta.tail<3>()) : Eigen::Vector3d::UnitX(),
                                       delta.head<3>());
    const Vec6 eb = motionError(A * D * T * A.inverse(), A * T * A.inverse());
    // Cb's quadratic form of eb equals C's of delta.
    const double q = delta.dot(C.ldlt().solve(delta)), qb = eb.dot(Cb.ldlt().solve(eb));
    CHECK(qb == Approx(q).epsilon(1e-3));
  }
  (void)L;
  CHECK(symmetricPositiveDefinite(Cb));
}

TEST_CASE("keyframe method sets a covariance on every frame with a motion, larger when the prior carries the pose, none from the paper method") {
  synth::SequenceOptions o;
  o.frames = 8;
  synth::Sequence seq("textured", o);
  VoParams kp;  // keyframe method, the defaults but the noise model's own covariance (no calibration)
  kp.cov_scale = 1.0;
  Odometry vo(seq.camera(), kp);
  // cov_scale multiplies a tracked frame's covariance and changes nothing else.
  VoParams kp2 = kp;
  kp2.cov_scale = 400.0;
  Odometry vo2(seq.camera(), kp2);
  Mat6 last = Mat6::Zero();
  Eigen::Isometry3d last_T = Eigen::Isometry3d::Identity();
  for (int i = 0; i < 6; ++i) {
    const FrameResult r = vo.process(seq.frame(i));
    if (i == 0) {
      CHECK(r.status == VoStatus::kFirstFrame);
      CHECK_FALSE(r.cov_valid);
      continue;
    }
    REQUIRE(r.status == VoStatus::kSuccess);
    REQUIRE(r.cov_valid);
    CHECK(symmetricPositiveDefinite(r.cov_ref_cur));
    last = r.cov_ref_cur;
    last_T = r.T_ref_cur;
  }
  for (int i = 0; i < 6; ++i) {
    const FrameResult r2 = vo2.process(seq.frame(i));
    if (i < 5) continue;
    CHECK(r2.T_ref_cur.matrix() == last_T.matrix());
    CHECK((r2.cov_ref_cur - 400.0 * last).norm() <= 1e-9 * last.norm() * 400.0);
  }
  // A frame without depth or image: no keypoints, nothing for depth ICP or PnP, the pose is
  // carried by the motion prior.
  Frame blank = seq.frame(6);
  blank.depth = cv::Mat(blank.depth.size(), blank.depth.type(), cv::Scalar::all(0));
  blank.rgb = cv::Mat(blank.rgb.size(), blank.rgb.type(), cv::Scalar::all(0));
  const FrameResult carried = vo.process(blank);
  REQUIRE(carried.status != VoStatus::kSuccess);
  REQUIRE(carried.cov_valid);
  CHECK(symmetricPositiveDefinite(carried.cov_ref_cur));
  for (int d = 0; d < 6; ++d) CHECK(carried.cov_ref_cur(d, d) > 10 * last(d, d));
  // Two frames later the carried covariance has grown.
  const FrameResult carried2 = vo.process([&] {
    Frame f = seq.frame(7);
    f.depth.setTo(0);
    return f;
  }());
  REQUIRE(carried2.cov_valid);
  CHECK(carried2.cov_ref_cur(0, 0) > carried.cov_ref_cur(0, 0));

  VoParams pp;
  selectMethod(&pp, VoMethod::kPaper);
  Odometry paper(seq.camera(), pp);
  for (int i = 0; i < 3; ++i) CHECK_FALSE(paper.process(seq.frame(i)).cov_valid);
}
