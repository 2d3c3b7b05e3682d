#include "core/history.hpp"

#include <algorithm>

#include <Eigen/QR>
#include <Eigen/SVD>

#include "core/scenario.hpp"

namespace uvs {
namespace {

// A factor on top and at most 2 kMaxPoints rows (or a second factor) below it.
using Stack = Eigen::Matrix<double, Eigen::Dynamic, kThetaSize, 0, kThetaSize + 2 * kMaxPoints, kThetaSize>;

// R of [top; rows] by Householder QR (fixed-capacity storage: no heap).
template <class Rows>
void Factor(const Matrix12d& top, const Eigen::MatrixBase<Rows>& rows, Matrix12d* R) {
  Stack S(kThetaSize + rows.rows(), kThetaSize);
  S.topRows<kThetaSize>() = top;
  S.bottomRows(rows.rows()) = rows;
  const Eigen::HouseholderQR<Stack> qr(S);
  *R = qr.matrixQR().topRows<kThetaSize>().triangularView<Eigen::Upper>();
}

}  // namespace
}  // namespace uvs

// LAPACK (reference, Debian liblapack): values only, bidiagonalization and dqds; no heap, the
// workspace is the caller's. Four times faster than Eigen's JacobiSVD on 12 x 12 here, and the
// removal costs take one per kept sample.
extern "C" void dgesvd_(const char* jobu, const char* jobvt, const int* m, const int* n, double* a,
                        const int* lda, double* s, double* u, const int* ldu, double* vt,
                        const int* ldvt, double* work, const int* lwork, int* info);

namespace uvs {
namespace {

// Singular values (descending) of the column-scaled stack whose factor is R.
Eigen::Matrix<double, kThetaSize, 1> ScaledSingularValues(const Matrix12d& R) {
  Matrix12d Rs = R;
  for (int c = 0; c < kThetaSize; ++c) {
    const double nrm = Rs.col(c).norm();
    if (nrm > 0.0) Rs.col(c) /= nrm;
  }
  Eigen::Matrix<double, kThetaSize, 1> sv;
  const int n = kThetaSize, one = 1, lwork = 8 * kThetaSize;
  double work[8 * kThetaSize], unused = 0.0;
  int info = 0;
  Matrix12d A = Rs;  // overwritten
  dgesvd_("N", "N", &n, &n, A.data(), &n, sv.data(), &unused, &one, &unused, &one, work, &lwork, &info);
  if (info != 0) return Eigen::JacobiSVD<Matrix12d>(Rs).singularValues();  // dqds did not converge
  return sv;
}

double Sigma11OfFactor(const Matrix12d& R, int rows) {
  return rows >= 11 ? ScaledSingularValues(R)(10) : 0.0;
}

}  // namespace

HistorySample MakeHistorySample(double t, const VectorNd& q, const FeatureData<double>& fd,
                                const Eigen::VectorXd& pixels) {
  HistorySample s;
  s.t = t;
  s.q = q;
  s.pixels = pixels;
  s.Y.resize(2 * fd.p, kThetaSize);
  for (int i = 0; i < fd.p; ++i)
    s.Y.middleRows<2>(2 * i) = ProjectionRegressor<double>(fd.x[i], pixels.segment<2>(2 * i));
  return s;
}

int HistoryCapacity(const AdaptationSpec& a) {
  const int offline = a.history == HistoryMode::kOffline ? static_cast<int>(a.samples.size()) : 0;
  return std::max({1, a.record_max, offline});
}

void HistoryLog::Record(const HistoryChange& change, double t, const VectorNd& q,
                        const FeatureData<double>& fd, const Eigen::VectorXd& pixels) {
  if (!change.changed) return;
  if (change.removed_id >= 0 && change.removed_id < static_cast<long>(samples_.size()))
    samples_[change.removed_id].removed_at = t;
  if (change.added_id >= 0) samples_.push_back(MakeHistorySample(t, q, fd, pixels));
}

StackRank RankOfStack(const Eigen::MatrixXd& Y) {
  StackRank r;
  if (Y.rows() == 0) return r;
  Eigen::MatrixXd Ys = Y;
  for (int c = 0; c < Ys.cols(); ++c) {
    const double nrm = Ys.col(c).norm();
    if (nrm > 0.0) Ys.col(c) /= nrm;
  }
  const Eigen::VectorXd sv = Eigen::JacobiSVD<Eigen::MatrixXd>(Ys).singularValues();
  const double tol = 1e-10 * sv(0);
  for (int i = 0; i < sv.size(); ++i) {
    if (sv(i) > tol) {
      r.rank = i + 1;
      r.sigma_rank = sv(i);
    }
  }
  r.sigma_11 = sv.size() >= 11 ? sv(10) : 0.0;
  return r;
}

StackRank RankOfFactor(const Matrix12d& R, int rows) {
  StackRank r;
  if (rows <= 0) return r;
  const Eigen::Matrix<double, kThetaSize, 1> sv = ScaledSingularValues(R);
  const double tol = 1e-10 * sv(0);
  // A stack of fewer than 12 rows has 12 - rows zero values here and none in RankOfStack.
  const int n = std::min(rows, kThetaSize);
  for (int i = 0; i < n; ++i) {
    if (sv(i) > tol) {
      r.rank = i + 1;
      r.sigma_rank = sv(i);
    }
  }
  r.sigma_11 = rows >= 11 ? sv(10) : 0.0;
  return r;
}

SampleHistory::SampleHistory(int record_max, int p_max)
    : capacity_(std::max(1, record_max)), rows_max_(2 * std::clamp(p_max, 1, kMaxPoints)) {
  Y_.setZero(static_cast<Eigen::Index>(capacity_) * rows_max_, kThetaSize);
  rows_.assign(capacity_, 0);
  id_.assign(capacity_, -1);
  order_.assign(capacity_, -1);
  loss_.assign(capacity_, 0.0);
  tree_.assign(2 * capacity_, Matrix12d::Zero());
  comp_.assign(2 * capacity_, Matrix12d::Zero());
  tree_rows_.assign(2 * capacity_, 0);
  comp_rows_.assign(2 * capacity_, 0);
}

bool SampleHistory::SetRows(const FeatureData<double>& fd, const Eigen::VectorXd& pixels) {
  if (fd.p < 1 || 2 * fd.p > rows_max_ || pixels.size() < 2 * fd.p) return false;
  cand_.resize(2 * fd.p, kThetaSize);
  for (int i = 0; i < fd.p; ++i)
    cand_.middleRows<2>(2 * i) = ProjectionRegressor<double>(fd.x[i], pixels.segment<2>(2 * i));
  return true;
}

void SampleHistory::Store(int slot, long id) {
  const int m = static_cast<int>(cand_.rows());
  Y_.middleRows(static_cast<Eigen::Index>(slot) * rows_max_, m) = cand_;
  rows_[slot] = m;
  id_[slot] = id;
  int node = capacity_ + slot;
  Factor(Matrix12d::Zero(), cand_, &tree_[node]);
  tree_rows_[node] = m;
  for (node /= 2; node >= 1; node /= 2) {
    const int a = 2 * node, b = 2 * node + 1;
    tree_rows_[node] = tree_rows_[a] + tree_rows_[b];
    if (tree_rows_[a] == 0 || tree_rows_[b] == 0)
      tree_[node] = tree_rows_[a] == 0 ? tree_[b] : tree_[a];
    else
      Factor(tree_[a], tree_[b], &tree_[node]);
  }
  now_ = RankOfFactor(tree_[1], tree_rows_[1]);
  costs_valid_ = false;
}

// The candidate into the next free slot; it comes last in the order kept, so adding its rows
// to Y^T Y sums in the same order as RecomputeYtY.
void SampleHistory::Append(HistoryChange* change) {
  const int slot = count_;
  order_[count_++] = slot;
  const long id = next_id_++;
  Store(slot, id);
  for (int r = 0; r < rows_[slot]; ++r) {
    const Eigen::Matrix<double, 1, kThetaSize> y = cand_.row(r);
    YtY_.noalias() += y.transpose() * y;
  }
  if (change) *change = HistoryChange{true, id, -1};
}

void SampleHistory::RecomputeYtY() {
  YtY_.setZero();
  for (int k = 0; k < count_; ++k) {
    const int slot = order_[k];
    for (int r = 0; r < rows_[slot]; ++r) {
      const Eigen::Matrix<double, 1, kThetaSize> y = Y_.row(static_cast<Eigen::Index>(slot) * rows_max_ + r);
      YtY_.noalias() += y.transpose() * y;
    }
  }
}

// comp_ of a node: the factor of every kept sample outside it. Top-down (a parent's index is
// below its children's), each from the parent's complement and the sibling's factor.
void SampleHistory::RemovalCosts() {
  comp_[1].setZero();
  comp_rows_[1] = 0;
  for (int node = 1; node < capacity_; ++node) {
    for (int child : {2 * node, 2 * node + 1}) {
      const int sibling = child ^ 1;
      comp_rows_[child] = comp_rows_[node] + tree_rows_[sibling];
      if (comp_rows_[node] == 0 || tree_rows_[sibling] == 0)
        comp_[child] = comp_rows_[node] == 0 ? tree_[sibling] : comp_[node];
      else
        Factor(comp_[node], tree_[sibling], &comp_[child]);
    }
  }
  best_slot_ = -1;
  double best = -1.0;
  for (int k = 0; k < count_; ++k) {
    const int slot = order_[k], leaf = capacity_ + slot;
    loss_[slot] = Sigma11OfFactor(comp_[leaf], comp_rows_[leaf]);
    if (best_slot_ < 0 || loss_[slot] > best + kSigmaTieTol) {
      best = loss_[slot];
      best_slot_ = slot;
    }
  }
  costs_valid_ = true;
}

bool SampleHistory::Offer(double t, const VectorNd&, const FeatureData<double>& fd,
                          const Eigen::VectorXd& pixels, HistoryChange* change) {
  (void)t;
  if (change) *change = HistoryChange{};
  if (!SetRows(fd, pixels)) return false;
  const int m = static_cast<int>(cand_.rows());
  Matrix12d R;
  if (count_ < capacity_) {
    Factor(tree_[1], cand_, &R);
    const StackRank with = RankOfFactor(R, tree_rows_[1] + m);
    if (!(with.rank > now_.rank ||
          (with.rank == now_.rank && with.sigma_rank > now_.sigma_rank + kSigmaTieTol)))
      return false;
    Append(change);
    return true;
  }
  if (!costs_valid_) RemovalCosts();
  const int leaf = capacity_ + best_slot_;
  Factor(comp_[leaf], cand_, &R);
  if (!(Sigma11OfFactor(R, comp_rows_[leaf] + m) > now_.sigma_11 + kSigmaTieTol)) return false;
  const long removed = id_[best_slot_], id = next_id_++;
  const int slot = best_slot_;
  // The replaced sample leaves the order kept; the new one comes last.
  int* end = order_.data() + count_;
  std::rotate(std::find(order_.data(), end, slot), std::find(order_.data(), end, slot) + 1, end);
  Store(slot, id);
  RecomputeYtY();
  if (change) *change = HistoryChange{true, id, removed};
  return true;
}

bool SampleHistory::Add(double, const VectorNd&, const FeatureData<double>& fd,
                        const Eigen::VectorXd& pixels, HistoryChange* change) {
  if (change) *change = HistoryChange{};
  if (count_ == capacity_ || !SetRows(fd, pixels)) return false;
  Append(change);
  return true;
}

void SampleHistory::KeptIds(std::vector<long>* ids) const {
  ids->clear();
  for (int k = 0; k < count_; ++k) ids->push_back(id_[order_[k]]);
}

}  // namespace uvs
