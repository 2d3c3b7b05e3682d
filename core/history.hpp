// The recorded history of projection samples (spec §8, `history = "recorded"` and "offline").
#pragma once

#include <limits>
#include <vector>

#include <Eigen/StdVector>

#include "core/features.hpp"
#include "core/law.hpp"

namespace uvs {

/// The largest adaptation.record_max a scenario may ask for. Rank Y is at most 12 and every
/// kept sample brings 2p rows, so beyond a few dozen samples more only average; the bound
/// keeps a full history's cost per accepted candidate (about 15 us per kept sample, see
/// SampleHistory) and its memory (about 3 KB per kept sample) small.
constexpr int kRecordMaxLimit = 1000;

/// One instant: every point's base position (from forward kinematics of the joint angles)
/// and its measured pixel; its rows of Y are the 2p rows of spec §7. An entry of the log of
/// every sample ever kept (history.csv), which the simulator keeps, not SampleHistory.
struct HistorySample {
  double t = 0.0;
  VectorNd q;
  Eigen::VectorXd pixels;  ///< 2p
  Eigen::Matrix<double, Eigen::Dynamic, kThetaSize> Y;  ///< 2p x 12, raw rows
  double removed_at = std::numeric_limits<double>::quiet_NaN();  ///< NaN while kept
};
/// The log entry of a sample (allocates; for the log, not for the control loop).
HistorySample MakeHistorySample(double t, const VectorNd& q, const FeatureData<double>& fd,
                                const Eigen::VectorXd& pixels);

/// Rank decisions on the column-scaled stack (each column divided by its norm over the
/// stack), rank tolerance 1e-10 sigma_1 (spec §8). The law itself uses raw rows.
struct StackRank {
  int rank = 0;
  double sigma_rank = 0.0;  ///< smallest singular value above the tolerance
  double sigma_11 = 0.0;    ///< the 11th singular value (0 when fewer)
};
/// From a fresh SVD of the column-scaled stack Y (rows x 12): the reference.
StackRank RankOfStack(const Eigen::MatrixXd& Y);
/// The same from an upper-triangular factor R (12 x 12) of the stack, Y = Q R: Q keeps column
/// norms and singular values, so the column-scaled stack Y D and R D share their singular
/// values. `rows` is the stack's row count (sigma_11 = 0 below 11 rows, as RankOfStack).
StackRank RankOfFactor(const Matrix12d& R, int rows);

/// Singular values of column-scaled stacks that differ by less than this are the same
/// (a tie, not a rise): the scaled stack has unit columns (sigma_1 in [1, sqrt 12]) and its
/// singular values are computed to about 1e-14 (Householder QR and Jacobi SVD are backward
/// stable column by column), so a difference below 1e-12 is round-off. Without it, offering
/// the same sample twice (a robot at rest) would be kept or not by rounding.
constexpr double kSigmaTieTol = 1e-12;

/// What one Offer or Add did, so that a log of every sample ever kept (history.csv) can live
/// outside this fixed-capacity object. Samples are numbered 0, 1, 2, ... in the order kept.
struct HistoryChange {
  bool changed = false;
  long added_id = -1;    ///< number of the sample now kept, -1 when none
  long removed_id = -1;  ///< number of the sample it replaced, -1 when none
};

/// The kept samples of spec §8 with fixed capacity (record_max samples of up to p_max points,
/// allocated by the constructor): Offer and Add never allocate.
///
/// Rank decisions use upper-triangular 12 x 12 factors, never Y^T Y (which would square the
/// condition number: spec §8's tolerance 1e-10 sigma_1 would sink below its round-off). A
/// binary tree over the slots holds at each node the R factor of the samples below it, a
/// parent being the QR of its children's stacked factors (no downdating, so no loss of
/// accuracy however many samples come and go). A candidate costs one QR of [R; Y_new]
/// ((12 + 2p) x 12) and one 12 x 12 SVD whatever the run's length. When the history is full,
/// the factor of "all kept but j" for every j comes from a top-down pass over the tree (2
/// record_max merges) and one SVD each; it changes only when the kept set changes, so it is
/// recomputed after an accepted replacement only: O(record_max) 12 x 12 work then, O(1)
/// for a candidate refused.
/// The log of every sample ever kept (history.csv): what Offer and Add reported, with the
/// removal times. Grows with the run (one entry per accepted sample), so it lives with the
/// simulator, outside the fixed-capacity SampleHistory.
class HistoryLog {
 public:
  void Record(const HistoryChange& change, double t, const VectorNd& q,
              const FeatureData<double>& fd, const Eigen::VectorXd& pixels);
  const std::vector<HistorySample>& samples() const { return samples_; }

 private:
  std::vector<HistorySample> samples_;
};

struct AdaptationSpec;
/// Slots a run needs: record_max, or every offline sample when there are more.
int HistoryCapacity(const AdaptationSpec& a);

class SampleHistory {
 public:
  /// record_max: 1 .. kRecordMaxLimit (clamped); p_max: the most points a sample has.
  explicit SampleHistory(int record_max = 20, int p_max = kMaxPoints);

  /// Offers a candidate; keeps it when it raises (rank, sigma_rank) lexicographically, or,
  /// when record_max samples are kept, replaces the sample whose removal costs the least
  /// sigma_11 (the oldest among ties) if sigma_11 then rises (differences up to kSigmaTieTol
  /// are ties). Returns true when the kept set changed; `change` says how. A sample of more
  /// than p_max points is refused.
  bool Offer(double t, const VectorNd& q, const FeatureData<double>& fd,
             const Eigen::VectorXd& pixels, HistoryChange* change = nullptr);
  /// Adds a sample unconditionally (history = "offline"); false (nothing done) when full.
  bool Add(double t, const VectorNd& q, const FeatureData<double>& fd,
           const Eigen::VectorXd& pixels, HistoryChange* change = nullptr);

  /// Sum of Y^T Y over the kept samples (raw rows), in the order kept.
  const Matrix12d& YtY() const { return YtY_; }
  /// Rank of the column-scaled stack of the kept samples.
  StackRank Rank() const { return now_; }
  int kept() const { return count_; }
  int capacity() const { return capacity_; }
  /// Numbers (see HistoryChange) of the kept samples, in the order kept.
  void KeptIds(std::vector<long>* ids) const;

 private:
  using Factors = std::vector<Matrix12d, Eigen::aligned_allocator<Matrix12d>>;
  bool SetRows(const FeatureData<double>& fd, const Eigen::VectorXd& pixels);
  void Store(int slot, long id);  // the candidate rows into a slot; the tree path above it
  void Append(HistoryChange* change);
  void RecomputeYtY();
  void RemovalCosts();            // sigma_11 without each kept sample; best_slot_

  int capacity_, rows_max_;
  int count_ = 0;
  long next_id_ = 0;
  Eigen::Matrix<double, Eigen::Dynamic, kThetaSize> Y_;  ///< capacity x rows_max_ raw rows
  std::vector<int> rows_;       ///< rows in each slot
  std::vector<long> id_;        ///< sample number in each slot
  std::vector<int> order_;      ///< slots in the order kept (count_ used)
  Factors tree_, comp_;         ///< node factors; factors of everything outside a node
  std::vector<int> tree_rows_, comp_rows_;
  std::vector<double> loss_;    ///< per slot: sigma_11 of the kept set without it
  bool costs_valid_ = false;
  int best_slot_ = -1;
  StackRank now_;
  Matrix12d YtY_ = Matrix12d::Zero();
  // the candidate
  Eigen::Matrix<double, Eigen::Dynamic, kThetaSize, 0, 2 * kMaxPoints, kThetaSize> cand_;
};

}  // namespace uvs
