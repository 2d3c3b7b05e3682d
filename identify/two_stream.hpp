// uvs identify on logs as experiments record them (issue 18): a joint (or tool-pose) stream
// at its own rate and an image stream of detections on another clock, each image showing the
// robot `latency` seconds before its stamp, some points not detected.
//
// Each image at stamp t is paired with the points x_i(t - latency) of a PointTrack (joint
// angles or tool poses interpolated at that instant, identify/interpolation.hpp); an image
// outside the track's span, or inside a gap of it longer than max_gap, is skipped and counted.
// Then IdentifyPoints (identify.hpp) on what was seen: rank and coplanarity count only the
// detected points (spec §8).
//
// Latency estimated (LatencyMode::kEstimate): jointly with theta,
//   min over (theta' on S^11, tau in [A, B]) of sum_k rho(|xi_k - pi(M' x_{i(k)}(t_k - tau))|^2),
// in Hartley-normalized coordinates, with the exact Jacobian
//   d r_k / d tau = -(d pi / d x) dx_i/ds (s = t_k - tau), dx_i/ds = J_i(q) dq/ds (joints) or
//   v + w x (R r_i) (poses), from the interpolant's own derivative,
// started from a coarse scan over [A, B] (the DLT's reprojection RMS at each tau, on the images
// usable over the whole range, evenly subsampled, so every tau sees the same data). std dev of tau from
// ceres::Covariance of the joint problem times s^2 = 2 cost / (2N - 12). A flat cost in tau
// (robot not moving: dx/ds = 0) leaves the covariance rank deficient or tau's std dev beyond
// flat_fraction (B - A): the latency is not identifiable, theta is identified at latency 0.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "core/features.hpp"
#include "identify/identify.hpp"
#include "identify/interpolation.hpp"

namespace uvs {

/// Joint angles sampled at strictly increasing t (s; rad, n each).
struct JointStream {
  std::vector<double> t;
  std::vector<Eigen::VectorXd> q;
};

/// Tool poses (base frame): position (m) and orientation (unit quaternion) at increasing t.
struct PoseStream {
  std::vector<double> t;
  std::vector<Vector3d> position;
  std::vector<Eigen::Quaterniond> orientation;
};

/// Detections: per image, u1 v1 .. up vp (px); a NaN pair: point not detected.
struct ImageStream {
  std::vector<double> t;
  std::vector<Eigen::VectorXd> pixels;
};

/// The feature points' positions x_i(s) and velocities dx_i/ds (base frame) at any instant
/// of a stream's span.
class PointTrack {
 public:
  virtual ~PointTrack() = default;
  virtual int p() const = 0;
  const StreamInterpolator& clock() const { return clock_; }  ///< the stream's times
  /// s must be inside the span; dx may be null.
  virtual void Evaluate(double s, std::vector<Vector3d>* x, std::vector<Vector3d>* dx) const = 0;

 protected:
  StreamInterpolator clock_;
};

/// Joint angles interpolated, then forward kinematics: x_i = p_E + R_E r_i, dx_i/ds = J_i dq/ds.
class JointTrack final : public PointTrack {
 public:
  JointTrack(const RobotModel& robot, const Features& features, const JointStream& joints, Interpolation kind);
  int p() const override { return features_.p(); }
  void Evaluate(double s, std::vector<Vector3d>* x, std::vector<Vector3d>* dx) const override;

 private:
  RobotModel robot_;
  Features features_;
};

/// Tool poses, robot-agnostic: positions interpolated like joints, orientations by slerp;
/// x_i = p + R r_i, dx_i/ds = v + w x (R r_i).
class PoseTrack final : public PointTrack {
 public:
  PoseTrack(const Features& features, const PoseStream& poses, Interpolation kind);
  int p() const override { return features_.p(); }
  void Evaluate(double s, std::vector<Vector3d>* x, std::vector<Vector3d>* dx) const override;

 private:
  Features features_;
  OrientationInterpolator orientation_;
};

enum class LatencyMode { kFixed, kEstimate };

struct TwoStreamOptions {
  IdentifyOptions identify;
  LatencyMode latency_mode = LatencyMode::kFixed;
  double latency_s = 0.0;                         ///< kFixed: s, the image shows the robot at t - latency
  double latency_min_s = 0.0, latency_max_s = 0.3;  ///< kEstimate: the range searched, s
  /// The coarse scan: this many latencies evenly over the range (10 ms apart by default: the
  /// basin of the cost in tau is about a quarter of the motion's period wide), each scored on
  /// at most latency_scan_images images spread over the log.
  int latency_scan_steps = 31;
  int latency_scan_images = 200;
  double latency_flat_fraction = 0.1;             ///< not identifiable: std dev above this fraction of the range
  double max_gap_s = 0.0;                         ///< s; 0: 5 x the track's median period
  bool IsValid(std::string* why) const;
};

/// An image that did not take part, and why: "outside the joint stream's span", "in a gap
/// of ... s", "no point detected".
struct SkippedImage {
  int image = 0;
  double t = 0.0;
  std::string reason;
};

struct TwoStreamSummary {
  int images = 0, images_used = 0;
  int detections = 0, detections_missing = 0;  ///< over the images used
  int observations_used = 0;                   ///< detections in the final fit
  int skipped_outside = 0, skipped_gap = 0, skipped_empty = 0;
  std::vector<SkippedImage> skipped;
  double max_gap_s = 0.0;     ///< the gap rule applied
  Interpolation interpolation = Interpolation::kCubic;
  bool latency_estimated = false;
  /// The latency used (fixed or estimated); none when estimation found it not identifiable
  /// (then theta was identified at latency 0).
  std::optional<double> latency_s;
  std::optional<double> latency_std_s;  ///< estimated only, from the covariance
  double rms_px = 0.0;                  ///< reprojection RMS at the latency used
  std::optional<double> rms_at_zero_px; ///< the same fit at latency 0 (when the latency is not 0)
  std::vector<double> scan_latency_s, scan_rms_px;  ///< the coarse scan (kEstimate)
  int latency_iterations = 0;
  std::string latency_termination;
  std::vector<std::string> warnings;
  std::string message;  ///< what was paired and how
  double scan_wall_time_s = 0.0;   ///< the coarse latency scan
  double joint_wall_time_s = 0.0;  ///< the joint (theta, tau) solve
  double wall_time_s = 0.0;        ///< everything, the final identifications included
  std::string BriefReport() const;
};

struct TwoStreamResult {
  TwoStreamSummary summary;
  IdentifyResult identification;  ///< theta at the latency used; its status decides
};

/// Pairs `images` with `track` and identifies theta (and the latency, when estimated).
/// Throws std::invalid_argument for invalid options; an image set that cannot identify theta
/// is a status (identification.summary).
void IdentifyTwoStream(const TwoStreamOptions& options, const PointTrack& track, const ImageStream& images,
                       const std::optional<Vector12d>& truth, TwoStreamResult* result);

}  // namespace uvs
