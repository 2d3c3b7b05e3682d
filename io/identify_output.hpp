// Outputs of `uvs identify` (-o DIR): identification.json, camera.yaml (ROS camera_info),
// residuals.csv.
#pragma once

#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "identify/identify.hpp"
#include "io/log_io.hpp"

namespace uvs {

/// The online estimate of a simulation, put beside the offline one (--compare DIR).
struct OnlineEstimate {
  std::string dir;
  double t = 0.0;
  Vector12d theta_hat = Vector12d::Zero();  ///< theta-hat(T), as the simulation left it
};

/// Reads theta1..theta12 of the last row of DIR/trajectory.csv (InputError when missing).
OnlineEstimate ReadOnlineEstimate(const std::string& dir);

nlohmann::json IdentificationJson(const IdentifyResult& r, const LogReadReport& log,
                                  const std::optional<Vector12d>& truth,
                                  const std::optional<OnlineEstimate>& online);

/// ROS camera_info YAML of K-hat (plumb_bob, zero distortion, P = [K | 0]).
std::string CameraYaml(const CameraDecomposition& cam, int width, int height);

void WriteIdentificationOutput(const std::string& dir, const IdentifyResult& r,
                               const LogReadReport& log, const std::optional<Vector12d>& truth,
                               const std::optional<OnlineEstimate>& online, int width, int height,
                               bool force = false);

}  // namespace uvs
