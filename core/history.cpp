#include "core/history.hpp"

#include <Eigen/SVD>

namespace uvs {
namespace {

HistorySample MakeSample(double t, const VectorNd& q, const FeatureData<double>& fd,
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

}  // namespace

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

Eigen::MatrixXd SampleHistory::Stack(const std::vector<int>& idx, const HistorySample* extra) const {
  int rows = extra ? static_cast<int>(extra->Y.rows()) : 0;
  for (int i : idx) rows += static_cast<int>(samples_[i].Y.rows());
  Eigen::MatrixXd Y(rows, kThetaSize);
  int r = 0;
  for (int i : idx) {
    Y.middleRows(r, samples_[i].Y.rows()) = samples_[i].Y;
    r += static_cast<int>(samples_[i].Y.rows());
  }
  if (extra) Y.middleRows(r, extra->Y.rows()) = extra->Y;
  return Y;
}

StackRank SampleHistory::Rank() const { return RankOfStack(Stack(kept_, nullptr)); }

void SampleHistory::Recompute() {
  YtY_.setZero();
  for (int i : kept_) YtY_.noalias() += samples_[i].Y.transpose() * samples_[i].Y;
}

void SampleHistory::Add(double t, const VectorNd& q, const FeatureData<double>& fd,
                        const Eigen::VectorXd& pixels) {
  samples_.push_back(MakeSample(t, q, fd, pixels));
  kept_.push_back(static_cast<int>(samples_.size()) - 1);
  Recompute();
}

bool SampleHistory::Offer(double t, const VectorNd& q, const FeatureData<double>& fd,
                          const Eigen::VectorXd& pixels) {
  const HistorySample cand = MakeSample(t, q, fd, pixels);
  const StackRank now = RankOfStack(Stack(kept_, nullptr));
  if (kept() < record_max_) {
    const StackRank with = RankOfStack(Stack(kept_, &cand));
    if (with.rank > now.rank || (with.rank == now.rank && with.sigma_rank > now.sigma_rank)) {
      samples_.push_back(cand);
      kept_.push_back(static_cast<int>(samples_.size()) - 1);
      Recompute();
      return true;
    }
    return false;
  }
  // Full: the sample whose removal costs the least sigma_11.
  int best = -1;
  double best_sigma = -1.0;
  for (std::size_t j = 0; j < kept_.size(); ++j) {
    std::vector<int> without = kept_;
    without.erase(without.begin() + j);
    const double s = RankOfStack(Stack(without, nullptr)).sigma_11;
    if (s > best_sigma) {
      best_sigma = s;
      best = static_cast<int>(j);
    }
  }
  std::vector<int> replaced = kept_;
  replaced.erase(replaced.begin() + best);
  if (RankOfStack(Stack(replaced, &cand)).sigma_11 <= now.sigma_11) return false;
  samples_[kept_[best]].removed_at = t;
  samples_.push_back(cand);
  replaced.push_back(static_cast<int>(samples_.size()) - 1);
  kept_ = replaced;
  Recompute();
  return true;
}

}  // namespace uvs
