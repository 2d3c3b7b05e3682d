#include "io/json_io.hpp"

#include <nlohmann/json.hpp>

#include "io/json_util.hpp"

namespace uvs {

std::string ModelSnapshotToJson(const ModelSnapshot& m) {
  nlohmann::json j;
  j["scenario"] = m.scenario;
  j["robot"] = m.robot;
  j["q"] = JsonArray(m.q);
  j["dq"] = JsonArray(m.dq);
  j["H"] = JsonRows(m.H);
  j["G"] = JsonArray(m.G);
  j["C_dq"] = JsonArray(m.Cdq);
  j["tool"] = {{"R", JsonRows(m.tool_R)}, {"p", JsonArray(m.tool_p)}};
  nlohmann::json pts = nlohmann::json::array();
  for (std::size_t i = 0; i < m.points.size(); ++i) {
    pts.push_back({{"position", JsonArray(m.points[i])},
                   {"depth", m.z(i)},
                   {"pixel", JsonArray(m.xi.segment<2>(2 * i))},
                   {"desired_pixel", JsonArray(m.xi_d.segment<2>(2 * i))}});
  }
  j["points"] = pts;
  j["xi"] = JsonArray(m.xi);
  j["xi_d"] = JsonArray(m.xi_d);
  j["desired_q"] = JsonArray(m.desired_q);
  return JsonFileText(j);
}

}  // namespace uvs
