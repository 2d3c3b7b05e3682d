// The recorded history of spec §8: the incremental decisions of SampleHistory (tree of QR
// factors) against a brute-force reference that takes a fresh SVD of the column-scaled stack
// for every question, over seeded random streams of candidates; and the factor-based rank
// against the stack's.
#include <algorithm>
#include <random>
#include <vector>

#include <Eigen/SVD>
#include <gtest/gtest.h>

#include "core/camera.hpp"
#include "core/history.hpp"

namespace uvs {
namespace {

// Singular values of a 12-column stack with each column divided by its norm over the stack.
Eigen::VectorXd ScaledSingularValues(const Eigen::MatrixXd& Y) {
  Eigen::MatrixXd Ys = Y;
  for (int c = 0; c < Ys.cols(); ++c)
    if (Ys.col(c).norm() > 0) Ys.col(c) /= Ys.col(c).norm();
  return Eigen::JacobiSVD<Eigen::MatrixXd>(Ys).singularValues();
}

struct Ranked {
  int rank = 0;
  double sigma_rank = 0, sigma_11 = 0;
};

Ranked RankOf(const Eigen::MatrixXd& Y) {
  Ranked r;
  if (Y.rows() == 0) return r;
  const Eigen::VectorXd sv = ScaledSingularValues(Y);
  for (int i = 0; i < sv.size(); ++i)
    if (sv(i) > 1e-10 * sv(0)) {
      r.rank = i + 1;
      r.sigma_rank = sv(i);
    }
  r.sigma_11 = sv.size() >= 11 ? sv(10) : 0.0;
  return r;
}

// Spec §8 as written, every question answered from scratch (the pre-tree implementation,
// with the same tie tolerance).
class ReferenceHistory {
 public:
  explicit ReferenceHistory(int record_max) : record_max_(record_max) {}

  HistoryChange Offer(const Eigen::MatrixXd& Yc) {
    HistoryChange c;
    const Ranked now = RankOf(Stack(kept_, nullptr));
    if (static_cast<int>(kept_.size()) < record_max_) {
      const Ranked with = RankOf(Stack(kept_, &Yc));
      if (with.rank > now.rank || (with.rank == now.rank && with.sigma_rank > now.sigma_rank + kSigmaTieTol)) {
        kept_.push_back({next_id_, Yc});
        c = {true, next_id_++, -1};
      }
      return c;
    }
    int best = -1;
    double best_sigma = -1;
    for (std::size_t j = 0; j < kept_.size(); ++j) {
      std::vector<Entry> without = kept_;
      without.erase(without.begin() + j);
      const double s = RankOf(Stack(without, nullptr)).sigma_11;
      if (best < 0 || s > best_sigma + kSigmaTieTol) {
        best_sigma = s;
        best = static_cast<int>(j);
      }
    }
    std::vector<Entry> replaced = kept_;
    replaced.erase(replaced.begin() + best);
    if (!(RankOf(Stack(replaced, &Yc)).sigma_11 > now.sigma_11 + kSigmaTieTol)) return c;
    c = {true, next_id_, kept_[best].id};
    replaced.push_back({next_id_++, Yc});
    kept_ = replaced;
    return c;
  }

  std::vector<long> Ids() const {
    std::vector<long> ids;
    for (const Entry& e : kept_) ids.push_back(e.id);
    return ids;
  }
  Eigen::MatrixXd Kept() const { return Stack(kept_, nullptr); }

 private:
  struct Entry {
    long id;
    Eigen::MatrixXd Y;
  };
  static Eigen::MatrixXd Stack(const std::vector<Entry>& e, const Eigen::MatrixXd* extra) {
    Eigen::Index rows = extra ? extra->rows() : 0;
    for (const Entry& k : e) rows += k.Y.rows();
    Eigen::MatrixXd Y(rows, kThetaSize);
    Eigen::Index r = 0;
    for (const Entry& k : e) {
      Y.middleRows(r, k.Y.rows()) = k.Y;
      r += k.Y.rows();
    }
    if (extra) Y.bottomRows(extra->rows()) = *extra;
    return Y;
  }
  int record_max_;
  long next_id_ = 0;
  std::vector<Entry> kept_;
};

// A camera 2.5 m away looking at points near the origin, with an 800 px focal length.
Vector12d SomeCamera() {
  Intrinsics k;
  k.au = 800;
  k.av = 850;
  k.u0 = 320;
  k.v0 = 240;
  const Matrix3d R = Eigen::AngleAxisd(0.3, Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  return ThetaFromMatrix(ProjectionMatrix(k, R, Vector3d(0.1, -0.05, 2.5)));
}

struct Candidate {
  FeatureData<double> fd;
  Eigen::VectorXd pixels;
};

// A stream mixing what a run offers: fresh poses, small motions (1 ms apart), the same
// sample again (a robot at rest), coplanar samples (rank <= 8) and noisy pixels.
class CandidateStream {
 public:
  CandidateStream(int p, unsigned seed) : p_(p), rng_(seed), theta_(SomeCamera()) {
    for (int i = 0; i < p; ++i) offsets_.push_back(0.05 * Vector3d(u_(rng_), u_(rng_), u_(rng_)));
    Fresh();
  }

  Candidate Next() {
    const double r = 0.5 * (u_(rng_) + 1);
    if (r < 0.25) Fresh();
    else if (r < 0.55) Move(1e-3);
    else if (r < 0.65) Move(0.05);
    else if (r < 0.75) Planar();
    // else: the same sample again
    Candidate c;
    c.fd.p = p_;
    c.pixels.resize(2 * p_);
    const Matrix34d M = MatrixFromTheta(theta_);
    const bool noisy = u_(rng_) > 0.6;
    for (int i = 0; i < p_; ++i) {
      c.fd.x[i] = x_[i];
      const Eigen::Vector3d h = M * x_[i].homogeneous();
      c.pixels.segment<2>(2 * i) = h.head<2>() / h(2);
      if (noisy) c.pixels.segment<2>(2 * i) += 0.3 * Vector2d(u_(rng_), u_(rng_));
    }
    return c;
  }

 private:
  void Fresh() {
    centre_ = 0.3 * Vector3d(u_(rng_), u_(rng_), u_(rng_));
    rot_ = Eigen::AngleAxisd(3 * u_(rng_), Vector3d(u_(rng_), u_(rng_), 1).normalized()).toRotationMatrix();
    Place();
  }
  void Move(double step) {
    centre_ += step * Vector3d(u_(rng_), u_(rng_), u_(rng_));
    rot_ = rot_ * Eigen::AngleAxisd(step * u_(rng_), Vector3d::UnitZ()).toRotationMatrix();
    Place();
  }
  void Place() {
    x_.clear();
    for (const Vector3d& o : offsets_) x_.push_back(centre_ + rot_ * o);
  }
  void Planar() {  // every point of the sample on the plane z = centre_z
    for (Vector3d& x : x_) x(2) = centre_(2);
  }

  int p_;
  std::mt19937_64 rng_;
  std::uniform_real_distribution<double> u_{-1.0, 1.0};
  Vector12d theta_;
  std::vector<Vector3d> offsets_, x_;
  Vector3d centre_;
  Matrix3d rot_;
};

Eigen::MatrixXd RowsOf(const Candidate& c) {
  Eigen::MatrixXd Y(2 * c.fd.p, kThetaSize);
  for (int i = 0; i < c.fd.p; ++i)
    Y.middleRows<2>(2 * i) = ProjectionRegressor<double>(c.fd.x[i], c.pixels.segment<2>(2 * i));
  return Y;
}

// Singular values of the scaled stack agree to round-off: about 1e-14 (header of history.hpp);
// 1e-11 leaves room and is still far below every decision's margin.
constexpr double kSigmaAgree = 1e-11;

void ExpectSameDecisions(int p, int record_max, unsigned seed, int candidates) {
  SCOPED_TRACE("p = " + std::to_string(p) + ", record_max = " + std::to_string(record_max) +
               ", seed = " + std::to_string(seed));
  CandidateStream stream(p, seed);
  SampleHistory h(record_max, p);
  ReferenceHistory ref(record_max);
  int accepted = 0, replaced = 0;
  std::vector<long> ids;
  for (int k = 0; k < candidates; ++k) {
    const Candidate c = stream.Next();
    HistoryChange got;
    const bool changed = h.Offer(0.001 * k, VectorNd::Zero(3), c.fd, c.pixels, &got);
    const HistoryChange want = ref.Offer(RowsOf(c));
    ASSERT_EQ(changed, want.changed) << "candidate " << k;
    ASSERT_EQ(got.changed, want.changed) << "candidate " << k;
    ASSERT_EQ(got.added_id, want.added_id) << "candidate " << k;
    ASSERT_EQ(got.removed_id, want.removed_id) << "candidate " << k;
    h.KeptIds(&ids);
    ASSERT_EQ(ids, ref.Ids()) << "candidate " << k;
    const Eigen::MatrixXd kept = ref.Kept();
    const Ranked r = RankOf(kept);
    const StackRank s = h.Rank();
    ASSERT_EQ(s.rank, r.rank) << "candidate " << k;
    EXPECT_NEAR(s.sigma_rank, r.sigma_rank, kSigmaAgree) << "candidate " << k;
    EXPECT_NEAR(s.sigma_11, r.sigma_11, kSigmaAgree) << "candidate " << k;
    // Y^T Y over the raw rows, summed in the order kept.
    const Matrix12d YtY = kept.transpose() * kept;
    EXPECT_LE((h.YtY() - YtY).norm(), 1e-13 * YtY.norm()) << "candidate " << k;
    accepted += want.changed;
    replaced += want.removed_id >= 0;
  }
  // The streams must exercise both rules, or the comparison says little.
  EXPECT_GT(accepted, record_max) << "accepted " << accepted;
  EXPECT_GT(replaced, 2) << "replaced " << replaced;
  std::cout << "p " << p << ", record_max " << record_max << ": " << accepted << " kept, "
            << replaced << " replacements of " << candidates << "\n";
}

TEST(History, IncrementalDecisionsEqualFreshSvdOfTheScaledStack) {
  ExpectSameDecisions(3, 4, 1, 300);
  ExpectSameDecisions(4, 9, 2, 300);
  ExpectSameDecisions(1, 7, 3, 300);   // 2 rows a sample: rank builds up over many samples
  ExpectSameDecisions(6, 1, 4, 150);   // one slot (12 rows: sigma_11 exists): a single leaf
  ExpectSameDecisions(3, 20, 5, 250);
}

TEST(History, FactorRankEqualsStackRank) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int rows : {1, 6, 10, 11, 12, 40}) {
    Eigen::MatrixXd Y(rows, kThetaSize);
    for (int i = 0; i < Y.size(); ++i) Y(i) = u(rng) * (1 + 500 * (i % 3 == 0));
    if (rows > 20) Y.col(11) = Y.col(0) + Y.col(5);  // rank 11
    const Eigen::HouseholderQR<Eigen::MatrixXd> qr(Y);
    Matrix12d R = Matrix12d::Zero();
    const int k = std::min(rows, kThetaSize);
    R.topRows(k) = qr.matrixQR().topRows(k).triangularView<Eigen::Upper>();
    const StackRank a = RankOfFactor(R, rows), b = RankOfStack(Y);
    EXPECT_EQ(a.rank, b.rank) << rows;
    EXPECT_NEAR(a.sigma_rank, b.sigma_rank, kSigmaAgree) << rows;
    EXPECT_NEAR(a.sigma_11, b.sigma_11, kSigmaAgree) << rows;
  }
}

TEST(History, CapacityIsFixedAndAddStopsWhenFull) {
  CandidateStream stream(3, 7);
  SampleHistory h(2, 3);
  EXPECT_EQ(h.capacity(), 2);
  HistoryChange c;
  for (int k = 0; k < 2; ++k) {
    const Candidate s = stream.Next();
    EXPECT_TRUE(h.Add(k, VectorNd::Zero(3), s.fd, s.pixels, &c));
    EXPECT_EQ(c.added_id, k);
  }
  const Candidate s = stream.Next();
  EXPECT_FALSE(h.Add(2, VectorNd::Zero(3), s.fd, s.pixels, &c));
  EXPECT_FALSE(c.changed);
  EXPECT_EQ(h.kept(), 2);
  // More points than the capacity was built for: refused, not written past the slot.
  CandidateStream wide(5, 8);
  const Candidate w = wide.Next();
  SampleHistory small(3, 3);
  EXPECT_FALSE(small.Offer(0, VectorNd::Zero(3), w.fd, w.pixels, &c));
  EXPECT_EQ(small.kept(), 0);
}

TEST(History, LogRecordsRemovalTimes) {
  HistoryLog log;
  CandidateStream stream(3, 9);
  const Candidate a = stream.Next(), b = stream.Next();
  log.Record({true, 0, -1}, 0.0, VectorNd::Zero(3), a.fd, a.pixels);
  log.Record({false, -1, -1}, 0.5, VectorNd::Zero(3), b.fd, b.pixels);
  log.Record({true, 1, 0}, 1.0, VectorNd::Zero(3), b.fd, b.pixels);
  ASSERT_EQ(log.samples().size(), 2u);
  EXPECT_EQ(log.samples()[0].removed_at, 1.0);
  EXPECT_TRUE(std::isnan(log.samples()[1].removed_at));
  EXPECT_EQ(log.samples()[1].t, 1.0);
  EXPECT_EQ(log.samples()[1].Y.rows(), 6);
}

}  // namespace
}  // namespace uvs
