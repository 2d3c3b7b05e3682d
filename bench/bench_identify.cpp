// Speed of `uvs identify`: 100 000 samples of 3 points (0.5 px noise). Goals (issue 4): the
// linear stage under 100 ms, the whole identification under 1 s. Issue 18: a 20 s two-stream
// log (1 kHz joints, 30 Hz camera, 3 points, 40 ms latency) with --latency auto under 1 s.
#include <cmath>
#include <random>

#include <benchmark/benchmark.h>

#include "identify/identify.hpp"
#include "identify/two_stream.hpp"
#include "io/scenario_io.hpp"

namespace {

uvs::IdentificationData MakeLog(const uvs::Scenario& s, int n, double outlier_fraction = 0.0) {
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> u(-0.3, 0.3);
  std::normal_distribution<double> g(0.0, 0.5);
  uvs::IdentificationData d;
  const uvs::Vector12d theta = s.camera.Theta();
  for (int k = 0; k < n; ++k) {
    uvs::VectorNd q = s.task.q0;
    for (int i = 0; i < 3; ++i) q(i) += u(rng);
    Eigen::VectorXd px = uvs::ProjectFeatures(s.robot, s.features, theta, q).xi;
    for (int i = 0; i < px.size(); ++i) px(i) += g(rng);
    if (k % 100 < 100 * outlier_fraction) px(0) += 150.0;  // gross pixel outliers: the sampled robust start
    d.t.push_back(0.01 * k);
    d.q.push_back(q);
    d.pixels.push_back(px);
  }
  return d;
}

// Identifies d every iteration; the counters are the linear stage's and the whole run's wall
// time per iteration (ms), as IdentifySummary measures them.
void TimeIdentify(benchmark::State& state, const uvs::Scenario& s, const uvs::IdentificationData& d,
                  const uvs::IdentifyOptions& o, uvs::IdentifyResult* r) {
  double lin = 0, all = 0;
  for (auto _ : state) {
    uvs::Identify(o, s.robot, s.features, d, s.camera.Theta(), r);
    lin += r->summary.linear_wall_time_s;
    all += r->summary.wall_time_s;
  }
  state.counters["linear_ms"] = 1e3 * lin / state.iterations();
  state.counters["total_ms"] = 1e3 * all / state.iterations();
}

void BM_Identify100k(benchmark::State& state) {
  const uvs::Scenario s = uvs::LoadScenarioPreset("thesis-sim2");
  const uvs::IdentificationData d = MakeLog(s, 100000);
  uvs::IdentifyOptions o;
  o.num_threads = static_cast<int>(state.range(0));
  o.compute_covariance = state.range(1) != 0;
  uvs::IdentifyResult r;
  TimeIdentify(state, s, d, o, &r);
  state.counters["iterations"] = r.summary.iterations;
}
BENCHMARK(BM_Identify100k)->Args({1, 1})->Args({2, 1})->Args({1, 0})->Unit(benchmark::kMillisecond)->Iterations(3);

// 1 % of the samples with a pixel 150 px off: the robust start samples (RANSAC + refits).
void BM_Identify100kOutliers(benchmark::State& state) {
  const uvs::Scenario s = uvs::LoadScenarioPreset("thesis-sim2");
  const uvs::IdentificationData d = MakeLog(s, 100000, 0.01);
  uvs::IdentifyOptions o;
  o.num_threads = 2;
  uvs::IdentifyResult r;
  TimeIdentify(state, s, d, o, &r);
  state.counters["excluded"] = static_cast<double>(r.summary.excluded_samples.size());
  state.counters["hypotheses"] = r.summary.start_hypotheses;
}
BENCHMARK(BM_Identify100kOutliers)->Unit(benchmark::kMillisecond)->Iterations(3);

// thesis-sim2's arm moving by sines (about 0.5 rad/s), images showing it 40 ms before their
// stamps, 0.5 px noise, 5 % of the detections dropped.
void BM_IdentifyTwoStream20s(benchmark::State& state) {
  const uvs::Scenario s = uvs::LoadScenarioPreset("thesis-sim2");
  const double latency = 0.04;
  auto q_at = [&](double t) {
    Eigen::VectorXd q = s.task.q0;
    const double w[3] = {0.9, 1.3, 1.7};
    for (int i = 0; i < 3; ++i) q(i) += 0.25 / w[i] * std::sin(w[i] * t + i);
    return q;
  };
  uvs::JointStream js;
  for (int k = 0; k <= 20000; ++k) {
    js.t.push_back(1e-3 * k);
    js.q.push_back(q_at(1e-3 * k));
  }
  std::mt19937_64 rng(1);
  std::normal_distribution<double> g(0.0, 0.5);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  uvs::ImageStream im;
  const uvs::Vector12d theta = s.camera.Theta();
  for (int k = 0; k <= 600; ++k) {
    const double t = k / 30.0;
    Eigen::VectorXd px = uvs::ProjectFeatures(s.robot, s.features, theta, uvs::VectorNd(q_at(t - latency))).xi;
    for (int i = 0; i < px.size(); ++i) px(i) += g(rng);
    for (int i = 0; i < 3; ++i)
      if (u(rng) < 0.05) px.segment<2>(2 * i).setConstant(std::nan(""));
    im.t.push_back(t);
    im.pixels.push_back(px);
  }
  uvs::TwoStreamOptions o;
  o.latency_mode = uvs::LatencyMode::kEstimate;
  o.identify.num_threads = static_cast<int>(state.range(0));
  uvs::TwoStreamResult r;
  double all = 0, scan = 0, joint = 0;
  for (auto _ : state) {
    const uvs::JointTrack track(s.robot, s.features, js, uvs::Interpolation::kCubic);
    uvs::IdentifyTwoStream(o, track, im, theta, &r);
    all += r.summary.wall_time_s;
    scan += r.summary.scan_wall_time_s;
    joint += r.summary.joint_wall_time_s;
  }
  state.counters["total_ms"] = 1e3 * all / state.iterations();
  state.counters["scan_ms"] = 1e3 * scan / state.iterations();
  state.counters["joint_ms"] = 1e3 * joint / state.iterations();
  state.counters["latency_ms"] = r.summary.latency_s ? 1e3 * *r.summary.latency_s : std::nan("");
  state.counters["latency_std_ms"] = r.summary.latency_std_s ? 1e3 * *r.summary.latency_std_s : std::nan("");
  state.counters["rms_px"] = r.summary.rms_px;
  state.counters["joint_iterations"] = r.summary.latency_iterations;
}
BENCHMARK(BM_IdentifyTwoStream20s)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->Iterations(3);

}  // namespace

BENCHMARK_MAIN();
