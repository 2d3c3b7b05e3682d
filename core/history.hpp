// The recorded history of projection samples (spec §8, `history = "recorded"` and "offline").
#pragma once

#include <limits>
#include <vector>

#include "core/law.hpp"

namespace uvs {

/// One instant: every point's base position (from forward kinematics of the joint angles)
/// and its measured pixel; its rows of Y are the 2p rows of spec §7.
struct HistorySample {
  double t = 0.0;
  VectorNd q;
  Eigen::VectorXd pixels;  ///< 2p
  Eigen::Matrix<double, Eigen::Dynamic, kThetaSize> Y;  ///< 2p x 12, raw rows
  double removed_at = std::numeric_limits<double>::quiet_NaN();  ///< NaN while kept
};

/// Rank decisions on the column-scaled stack (each column divided by its norm over the
/// stack), rank tolerance 1e-10 sigma_1 (spec §8). The law itself uses raw rows.
struct StackRank {
  int rank = 0;
  double sigma_rank = 0.0;  ///< smallest singular value above the tolerance
  double sigma_11 = 0.0;    ///< the 11th singular value (0 when fewer)
};
StackRank RankOfStack(const Eigen::MatrixXd& Y);

class SampleHistory {
 public:
  explicit SampleHistory(int record_max = 20) : record_max_(record_max) {}

  /// Offers a candidate; keeps it when it raises (rank, sigma_rank) lexicographically, or,
  /// when record_max samples are kept, replaces the sample whose removal costs the least
  /// sigma_11 if sigma_11 then rises. Returns true when the kept set changed.
  bool Offer(double t, const VectorNd& q, const FeatureData<double>& fd,
             const Eigen::VectorXd& pixels);
  /// Adds a sample unconditionally (history = "offline").
  void Add(double t, const VectorNd& q, const FeatureData<double>& fd,
           const Eigen::VectorXd& pixels);

  /// Sum of Y^T Y over the kept samples (raw rows).
  const Matrix12d& YtY() const { return YtY_; }
  /// Every sample ever kept, in the order kept; removed ones carry removed_at.
  const std::vector<HistorySample>& samples() const { return samples_; }
  StackRank Rank() const;
  int kept() const { return static_cast<int>(kept_.size()); }

 private:
  Eigen::MatrixXd Stack(const std::vector<int>& idx, const HistorySample* extra) const;
  void Recompute();

  int record_max_;
  std::vector<HistorySample> samples_;
  std::vector<int> kept_;  ///< indices into samples_
  Matrix12d YtY_ = Matrix12d::Zero();
};

}  // namespace uvs
