// Scenarios shared by the test programs: random variations of thesis-sim2 (fixed seeds).
#pragma once

#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "io/scenario_io.hpp"

namespace uvs {

inline std::string Vec(const VectorNd& v) {
  std::string s = "[";
  for (int i = 0; i < v.size(); ++i) s += (i ? "," : "") + std::to_string(v(i));
  return s + "]";
}

// Random scenarios around thesis-sim2: poses, initial estimates and gains (fixed seeds).
inline Scenario RandomScenario(int seed, const std::vector<std::string>& extra = {}) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const Scenario base = LoadScenarioPreset("thesis-sim2");
  VectorNd q0 = base.task.q0, qd = base.task.q0;
  for (int i = 0; i < 3; ++i) {
    q0(i) += 0.2 * u(rng);
    qd(i) += 0.4 * u(rng);
  }
  const double phi = 0.3 * u(rng);
  std::vector<std::string> o = {
      "task.q0=" + Vec(q0),
      "task.desired_q=" + Vec(qd),
      "task.dq0=[" + std::to_string(0.2 * u(rng)) + ",0,0]",
      "estimate.au=" + std::to_string(800 * (1 + 0.3 * u(rng))),
      "estimate.av=" + std::to_string(900 * (1 + 0.3 * u(rng))),
      "estimate.u0=" + std::to_string(300 + 100 * u(rng)),
      "estimate.v0=" + std::to_string(400 + 100 * u(rng)),
      "estimate.R=[[0,1,0],[" + std::to_string(-std::sin(phi)) + ",0," + std::to_string(std::cos(phi)) +
          "],[" + std::to_string(std::cos(phi)) + ",0," + std::to_string(std::sin(phi)) + "]]",
      "estimate.orthonormalize=true",
      "gains.Kp=" + std::to_string(4e-5 * std::pow(10.0, 0.5 * u(rng))),
      "gains.Kv=" + std::to_string(std::pow(10.0, 0.5 * u(rng))),
      "gains.K1=" + std::to_string(0.4 * std::pow(10.0, 0.5 * u(rng))),
      "gains.K2=" + std::to_string(4e-4 * std::pow(10.0, 0.5 * u(rng))),
      "sim.duration=5",
  };
  o.insert(o.end(), extra.begin(), extra.end());
  return LoadScenarioPreset("thesis-sim2", o);
}

// A turntable (one vertical joint) whose feature points all lie at one height, seen obliquely:
// coplanar whatever the motion. Tests append [estimate], [task], [gains] and the rest.
inline const char* kCoplanarTurntable = R"(name = "coplanar-turntable"
[robot]
[[robot.links]]
alpha = 0
a = 0
d = 0
m = 1.0
inertia = [0.01, 0.01, 0.01]
[camera]
au = 800
av = 800
u0 = 320
v0 = 240
R = [[0.8, 0.6, 0], [0.36, -0.48, -0.8], [-0.48, 0.64, -0.6]]
t = [0, 0, 2]
image_size = [640, 480]
[features]
points = [[0.2, 0, 0], [0.3, 0.1, 0], [0.25, -0.1, 0]]
)";

}  // namespace uvs
