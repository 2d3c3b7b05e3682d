// uvs identify: offline batch identification of theta up to scale from logged joint angles
// and pixels (spec §4, §7 Y_j, §8 ranks, §10 comparisons), the baseline the online estimate
// is judged against. Two stages:
//   linear:    min |Y theta| s.t. |theta| = 1 on the Hartley-normalized stack (SVD);
//   nonlinear: min sum_j rho(|xi_j - pi(M x_j)|^2) over M on the sphere (Ceres,
//              SphereManifold<12>), from the linear solution, robust loss per observation.
// Ceres-style: IdentifyOptions (IsValid), IdentifySummary (starts "not run").
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/camera.hpp"
#include "core/features.hpp"

namespace uvs {

/// Logged samples: at each instant the joint angles and every point's measured pixel.
struct IdentificationData {
  std::vector<double> t;                ///< s
  std::vector<VectorNd> q;              ///< rad, n each
  std::vector<Eigen::VectorXd> pixels;  ///< px, 2p each (u1 v1 u2 v2 ...)
  int size() const { return static_cast<int>(t.size()); }
};

/// Observations per point: sample j (one image, stamp t[j]) saw the points listed in
/// begin[j] .. begin[j + 1] - 1: point[k] (0-based) at x[k] (base frame, m) measured at xi[k]
/// (px). A sample may hold fewer than p points (a detector dropped some), even none.
struct PointObservations {
  std::vector<double> t;       ///< s
  std::vector<int> begin{0};   ///< samples() + 1 offsets
  std::vector<Vector3d> x;     ///< m, base frame
  std::vector<Vector2d> xi;    ///< px
  std::vector<int> point;      ///< 0 .. p-1
  int samples() const { return static_cast<int>(t.size()); }
  int size() const { return static_cast<int>(x.size()); }
  void Add(const Vector3d& x_k, const Vector2d& xi_k, int point_k) {
    x.push_back(x_k);
    xi.push_back(xi_k);
    point.push_back(point_k);
  }
  void EndSample(double t_j) {  ///< closes the sample of the points added since the last one
    t.push_back(t_j);
    begin.push_back(size());
  }
};

enum class RobustLoss { kHuber, kCauchy, kNone };

struct IdentifyOptions {
  RobustLoss loss = RobustLoss::kHuber;
  double loss_scale = 1.0;           ///< px; also: an observation is an outlier above 3x this
  bool allow_rank_deficient = false; ///< go on (with a warning) when rank Y < 11
  int max_iterations = 100;          ///< Ceres iterations
  int num_threads = 1;
  bool compute_covariance = true;
  /// Rank on the normalized stack: sigma_k counts when above rank_noise_factor * sigma_12
  /// and above rank_rel_tol * sigma_1 (spec §8: "noisy data: sigma_k above 10 sigma_12").
  double rank_noise_factor = 10.0;
  double rank_rel_tol = 1e-8;
  /// The configuration's rank is computed on at most about this many observations, evenly
  /// spread over the log (it is a property of the point configuration, not of N).
  int rank_max_observations = 20000;
  /// The points are coplanar when sigma_min / sigma_max of the centred 3-D points is below this.
  double coplanar_tol = 1e-6;
  /// Robust start (identify/robust_start.hpp): unless the plain DLT fits every observation
  /// within 3 loss_scale, LMedS-RANSAC over samples (DLTs of start_subset_samples random
  /// samples, 0: ceil(6/p) + 1, scored on at most start_score_samples random ones),
  /// then refits on the inlier samples (every point within max(3 loss_scale,
  /// start_noise_factor sigma), sigma from the median residual). The rank is decided on the
  /// inliers and the nonlinear stage starts there. false: the plain DLT, as before.
  bool robust_start = true;
  int start_max_hypotheses = 500;
  int start_subset_samples = 0;
  int start_score_samples = 500;
  std::uint64_t start_seed = 1;  ///< the hypotheses' RNG (mt19937_64): runs are reproducible
  double start_noise_factor = 4.0;
  bool IsValid(std::string* why) const;
};

enum class IdentifyStatus {
  kNotRun,
  kSuccess,          ///< both stages ran; the nonlinear one converged
  kNoConvergence,    ///< the nonlinear stage stopped without converging (result still usable)
  kNotIdentifiable,  ///< rank < 11, coplanar points, or fewer than 6 distinct points
  kFailed,
};
const char* ToString(IdentifyStatus s);

/// One observation's residual after the nonlinear stage.
struct ObservationResidual {
  int sample = 0, point = 0;
  double t = 0.0;             ///< s, the sample's stamp
  double ru = 0.0, rv = 0.0;  ///< px, measured - predicted
  double weight = 1.0;        ///< the robust loss's rho'(s): 1 inside the quadratic zone
  /// 0: inlier; 1: |r| above 3 loss_scale; 2: so are all the points of its sample (p >= 2),
  /// the sample is inconsistent as a whole (a wrong joint reading or time stamp?).
  int outlier = 0;
  bool excluded = false;      ///< left out of the nonlinear stage (beyond the start's threshold)
};

struct IdentifySummary {
  IdentifyStatus status = IdentifyStatus::kNotRun;
  std::string message = "not run";
  std::vector<std::string> warnings;

  int samples = 0, observations = 0, distinct_points = 0;
  // Linear stage
  Eigen::Matrix<double, 12, 1> singular_values = Eigen::Matrix<double, 12, 1>::Zero();  ///< normalized stack
  double observability = 0.0;  ///< sigma_11 / sigma_1 of the normalized stack
  /// The rank that decides identifiability: of the normalized stack built from the 3-D points
  /// of the inlier samples (robust start) and their reprojections under the start.
  /// Identifiability is a property of the point configuration (Proposition 2); on consistent
  /// data the null space is exact, so sigma_k counts above rank_rel_tol sigma_1. When the start
  /// is no physical camera (coplanar data), start_rank_measured decides. Gross outliers wreck
  /// a plain DLT (no physical camera, then sigma_12 inflated by them): hence the robust start.
  int rank = 0;
  /// The rank of the measured stack of all samples by the noise rule (sigma_k above
  /// rank_noise_factor sigma_12); reported, not decisive: gross outliers inflate sigma_12.
  int rank_measured = 0;
  bool coplanar = false;
  double planarity = 0.0;      ///< sigma_min / sigma_max of the centred points (inlier samples)
  Vector12d theta_linear = Vector12d::Zero();  ///< normalized (spec §10)
  double linear_rms_px = 0.0;
  // Robust start (the fields above are the plain DLT over all samples)
  bool start_sampled = false;  ///< false: the plain DLT fitted every observation (or robust_start off)
  int start_hypotheses = 0;
  double start_threshold_px = 0.0, start_sigma_px = 0.0;
  std::vector<int> excluded_samples;  ///< left out of the start and of the rank decision
  int rank_samples = 0;               ///< samples the rank was decided on
  Eigen::Matrix<double, 12, 1> start_singular_values = Eigen::Matrix<double, 12, 1>::Zero();  ///< inlier stack
  int start_rank_measured = 0;        ///< noise rule on the inlier stack
  Vector12d theta_start = Vector12d::Zero();  ///< normalized (spec §10); the nonlinear stage's start
  double start_rms_px = 0.0;          ///< over the inlier samples
  // Nonlinear stage
  int iterations = 0;
  std::string termination;
  double initial_cost = 0.0, final_cost = 0.0;  ///< Ceres cost, 1/2 sum rho
  int observations_used = 0;  ///< in the nonlinear stage: those within start_threshold_px of the start
  int inliers = 0;
  std::vector<int> outlier_samples;  ///< samples with an observation above 3 loss_scale
  std::vector<int> pose_outlier_samples;  ///< samples with every point above 3 loss_scale (p >= 2)
  // Result
  Vector12d theta = Vector12d::Zero();  ///< |m3bar| = 1, depths positive
  CameraDecomposition camera;
  /// Standard deviations of au, av, u0, v0, skew (px): ceres::Covariance (unscaled) times
  /// s^2 = 2 cost / (2N - 11), propagated through the decomposition.
  Eigen::Matrix<double, 5, 1> intrinsics_std = Eigen::Matrix<double, 5, 1>::Zero();
  double s2 = 0.0;
  double rms_px = 0.0, median_px = 0.0, max_px = 0.0;  ///< reprojection |r| per observation
  double linear_wall_time_s = 0.0;  ///< kinematics, normalization and the SVD
  double wall_time_s = 0.0;         ///< the whole identification
  // With ground truth
  bool has_truth = false;
  double angle_rad = 0.0, relative_error = 0.0;
  double linear_angle_rad = 0.0, linear_relative_error = 0.0;
  Eigen::Matrix<double, 5, 1> intrinsics_error = Eigen::Matrix<double, 5, 1>::Zero();  ///< est - true

  std::string BriefReport() const;
};

struct IdentifyResult {
  IdentifySummary summary;
  std::vector<ObservationResidual> residuals;
};

/// Identifies theta from `data` for the robot and feature offsets given. `truth` (metric
/// theta of the real camera) only fills the comparison fields. Never throws for data that
/// cannot identify theta: the status says so. Throws std::invalid_argument for invalid options.
void Identify(const IdentifyOptions& options, const RobotModel& robot, const Features& features,
              const IdentificationData& data, const std::optional<Vector12d>& truth,
              IdentifyResult* result);

/// The same on points already positioned in the base frame, p of them at most per sample
/// (the robot is no longer needed: a tool-pose log, or images paired with interpolated joint
/// angles, identify/two_stream.hpp). Rank and coplanarity count only what was seen (§8).
void IdentifyPoints(const IdentifyOptions& options, const PointObservations& observations, int p,
                    const std::optional<Vector12d>& truth, IdentifyResult* result);

}  // namespace uvs
