// The robust linear start of uvs identify (internal to identify/): a DLT that one bad sample
// cannot wreck. A plain DLT (min |Y theta| on the whole Hartley-normalized stack, spec §7-§8)
// is a least-squares fit: one gross outlier (a pixel 140 px off, or a wrong joint reading that
// moves every point of a sample) pulls it far enough to leave no physical camera, and the rank
// decided from it flips. Here samples (all p points of one instant) are the unit:
//   1. if every observation is within min_threshold_px of the plain DLT, it is the start;
//   2. else LMedS-RANSAC: hypotheses are DLTs on small random subsets of samples (seeded RNG),
//      scored by the median squared reprojection error over a random scoring set of samples
//      (no noise level needed; breakdown 50 % of the observations); the plain DLT competes;
//   3. the noise scale sigma = median |r| / 1.1774 (|r| of 2-D Gaussian pixel noise is Rayleigh)
//      gives the threshold tau = max(min_threshold_px, noise_factor sigma); a sample is an
//      inlier when all its points are within tau;
//   4. the best hypothesis is refitted on its inliers (on the scoring set, then on the whole
//      log) until the inlier set no longer changes.
#pragma once

#include <cstdint>
#include <vector>

#include "core/law.hpp"

namespace uvs {

/// Observations in Hartley-normalized coordinates, sample-major: sample j (one image) holds
/// observations begin[j] .. begin[j + 1] - 1, its detected points (p at most; fewer when a
/// detector dropped some). A normalized pixel residual divided by s2 is in px.
struct StartObservations {
  std::vector<Vector3d> x;
  std::vector<Vector2d> xi;
  std::vector<int> begin{0};  ///< samples() + 1 offsets into x, xi
  int p = 1;                  ///< points per sample at most (the subset size depends on it)
  double s2 = 1.0;
  int samples() const { return static_cast<int>(begin.size()) - 1; }
};

struct RobustStartSettings {
  int max_hypotheses = 500;
  int subset_samples = 0;       ///< samples per hypothesis; 0: ceil(6 / p) + 1
  int score_samples = 500;      ///< hypotheses are scored on at most this many samples
  std::uint64_t seed = 1;
  double confidence = 0.999;    ///< adaptive stop: P(one all-inlier subset drawn)
  double min_threshold_px = 3;  ///< px; also the fast path's test
  double noise_factor = 4;      ///< tau = max(min_threshold_px, noise_factor sigma)
};

struct RobustStartResult {
  Vector12d theta_n = Vector12d::Zero();  ///< normalized coordinates, unit norm
  Eigen::Matrix<double, 12, 1> singular_values = Eigen::Matrix<double, 12, 1>::Zero();  ///< of the inlier stack
  std::vector<char> inlier;  ///< per sample
  int excluded = 0;          ///< samples not inliers
  bool sampled = false;      ///< false: the fast path (the plain DLT fits every observation)
  int hypotheses = 0;
  double threshold_px = 0.0, sigma_px = 0.0;
};

/// |r| in px of every observation under theta_n (normalized coordinates). A depth that is
/// zero or not finite gives +infinity.
void ResidualNorms(const StartObservations& obs, const Vector12d& theta_n, std::vector<double>* r);

/// The DLT (unit null vector, normalized coordinates) and singular values of the stack of the
/// samples with inlier[j] != 0 (all samples when inlier is empty).
Vector12d InlierDlt(const StartObservations& obs, const std::vector<char>& inlier,
                    Eigen::Matrix<double, 12, 1>* singular_values);

/// The robust start from the plain DLT over all samples (theta_all, its singular values).
RobustStartResult RobustStart(const RobustStartSettings& settings, const StartObservations& obs,
                              const Vector12d& theta_all, const Eigen::Matrix<double, 12, 1>& sv_all);

}  // namespace uvs
