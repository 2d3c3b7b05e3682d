#include "core/inspect.hpp"

namespace uvs {

ModelSnapshot Inspect(const Scenario& s, const VectorNd& q, const VectorNd& dq) {
  ModelSnapshot out;
  out.scenario = s.name;
  out.robot = s.robot.name;
  out.q = q;
  out.dq = dq;
  const DynamicsTerms dyn = EvaluateDynamics(s.robot, q, dq);
  out.H = dyn.H;
  out.G = dyn.G;
  out.Cdq = dyn.Cdq;
  RobotData<double> rd;
  ComputeKinematics(s.robot, q, &rd);
  out.tool_R = rd.R_E;
  out.tool_p = rd.p_E;
  FeatureData<double> fd;
  ComputeFeatures(s.features, rd, &fd);
  for (int i = 0; i < fd.p; ++i) out.points.push_back(fd.x[i]);
  const Vector12d theta = s.camera.Theta();
  const Image now = ProjectFeatures(s.robot, s.features, theta, q);
  out.z = now.z;
  out.xi = now.xi;
  out.desired_q = s.task.desired_q;
  out.xi_d = ProjectFeatures(s.robot, s.features, theta, s.task.desired_q).xi;
  return out;
}

}  // namespace uvs
