#include "io/json_io.hpp"

#include <nlohmann/json.hpp>

namespace uvs {
namespace {

template <class Derived> nlohmann::json Vec(const Eigen::MatrixBase<Derived>& v) {
  nlohmann::json a = nlohmann::json::array();
  for (int i = 0; i < v.size(); ++i) a.push_back(v(i));
  return a;
}

template <class Derived> nlohmann::json Mat(const Eigen::MatrixBase<Derived>& M) {
  nlohmann::json a = nlohmann::json::array();
  for (int r = 0; r < M.rows(); ++r) a.push_back(Vec(M.row(r)));
  return a;
}

}  // namespace

std::string ModelSnapshotToJson(const ModelSnapshot& m) {
  nlohmann::json j;
  j["scenario"] = m.scenario;
  j["robot"] = m.robot;
  j["q"] = Vec(m.q);
  j["dq"] = Vec(m.dq);
  j["H"] = Mat(m.H);
  j["G"] = Vec(m.G);
  j["C_dq"] = Vec(m.Cdq);
  j["tool"] = {{"R", Mat(m.tool_R)}, {"p", Vec(m.tool_p)}};
  nlohmann::json pts = nlohmann::json::array();
  for (std::size_t i = 0; i < m.points.size(); ++i) {
    pts.push_back({{"position", Vec(m.points[i])},
                   {"depth", m.z(i)},
                   {"pixel", Vec(m.xi.segment<2>(2 * i))},
                   {"desired_pixel", Vec(m.xi_d.segment<2>(2 * i))}});
  }
  j["points"] = pts;
  j["xi"] = Vec(m.xi);
  j["xi_d"] = Vec(m.xi_d);
  j["desired_q"] = Vec(m.desired_q);
  return j.dump(2) + "\n";
}

}  // namespace uvs
