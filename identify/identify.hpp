// uvs identify: offline batch identification of theta up to scale from logged joint angles
// and pixels (spec §4, §7 Y_j, §8 ranks, §10 comparisons), the baseline the online estimate
// is judged against. Two stages:
//   linear:    min |Y theta| s.t. |theta| = 1 on the Hartley-normalized stack (SVD);
//   nonlinear: min sum_j rho(|xi_j - pi(M x_j)|^2) over M on the sphere (Ceres,
//              SphereManifold<12>), from the linear solution, robust loss per observation.
// Ceres-style: IdentifyOptions (IsValid), IdentifySummary (starts "not run").
#pragma once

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
  double ru = 0.0, rv = 0.0;  ///< px, measured - predicted
  double weight = 1.0;        ///< the robust loss's rho'(s): 1 inside the quadratic zone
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
  /// and their reprojections under the linear estimate. Identifiability is a property of the
  /// point configuration (Proposition 2); on consistent data the null space is exact, so
  /// sigma_k counts above rank_rel_tol sigma_1, and gross outliers cannot hide rank 11. When
  /// the linear estimate is no physical camera (coplanar data), rank_measured decides.
  int rank = 0;
  /// The rank of the measured stack by the noise rule (sigma_k above rank_noise_factor sigma_12);
  /// reported, not decisive: gross outliers inflate sigma_12.
  int rank_measured = 0;
  bool coplanar = false;
  double planarity = 0.0;      ///< sigma_min / sigma_max of the centred points
  Vector12d theta_linear = Vector12d::Zero();  ///< normalized (spec §10)
  double linear_rms_px = 0.0;
  // Nonlinear stage
  int iterations = 0;
  std::string termination;
  double initial_cost = 0.0, final_cost = 0.0;  ///< Ceres cost, 1/2 sum rho
  int inliers = 0;
  std::vector<int> outlier_samples;  ///< samples with an observation above 3 loss_scale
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

}  // namespace uvs
