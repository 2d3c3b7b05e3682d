#include "core/robot.hpp"

#include <cmath>
#include <sstream>

#include <Eigen/Eigenvalues>

namespace uvs {
namespace {

Matrix3d RotX(double a) {
  Matrix3d R;
  R << 1, 0, 0, 0, std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a);
  return R;
}

Link MakeLink(double alpha, double a, double d, double mass, const Vector3d& com,
              const Vector3d& inertia_diag, double Jm, double gear) {
  Link L;
  L.alpha = alpha;
  L.a = a;
  L.d = d;
  L.mass = mass;
  L.com = com;
  L.inertia = inertia_diag.asDiagonal();
  L.Jm = Jm;
  L.gear = gear;
  return L;
}

}  // namespace

void RobotModel::Finalize() {
  fixed.assign(links.size(), LinkFixedFrames{});
  for (std::size_t i = 0; i < links.size(); ++i) {
    const Link& L = links[i];
    LinkFixedFrames& f = fixed[i];
    if (convention == DhConvention::kModified) {
      f.RA = RotX(L.alpha);
      f.pA = Vector3d(L.a, 0.0, 0.0);  // RotX leaves the x axis where it is
      f.RB.setIdentity();
      f.pB = Vector3d(0.0, 0.0, L.d);
    } else {
      f.RA.setIdentity();
      f.pA.setZero();
      f.RB = RotX(L.alpha);
      f.pB = Vector3d(L.a, 0.0, L.d);
    }
  }
}

VectorNd RobotModel::ArmatureInertia() const {
  VectorNd arm = VectorNd::Zero(n());
  if (!armature) return arm;
  for (int i = 0; i < n(); ++i) arm(i) = links[i].Jm * links[i].gear * links[i].gear;
  return arm;
}

std::vector<std::string> RobotPresetNames() { return {"puma560-akb-3dof", "puma560-std"}; }

bool MakeRobotPreset(const std::string& name, RobotModel* model) {
  RobotModel m;
  m.name = name;
  const double pi = M_PI;
  if (name == "puma560-akb-3dof") {
    // Armstrong-Khatib-Burdick, modified DH (shared/data/puma560.md).
    m.convention = DhConvention::kModified;
    m.links = {
        MakeLink(0.0, 0.0, 0.0, 0.0, {0, 0, 0}, {0, 0, 0.35}, 291e-6, -62.6111),
        MakeLink(-pi / 2, 0.0, 0.2435, 17.4, {0.068, 0.006, -0.016}, {0.130, 0.524, 0.539},
                 409e-6, 107.815),
        MakeLink(0.0, 0.4318, -0.0934, 4.8, {0, -0.070, 0.014}, {0.066, 0.0125, 0.066}, 299e-6,
                 -53.7063),
    };
    // Tool frame: the wrist centre, RotX(pi/2) TransX(-0.0203) TransZ(0.4331) in link 3.
    m.tool_R = RotX(pi / 2);
    m.tool_t = m.tool_R * Vector3d(0.0, 0.0, 0.4331) + Vector3d(-0.0203, 0.0, 0.0);
  } else if (name == "puma560-std") {
    // Corke/Armstrong, standard DH, 6 joints, pedestal d1 = 0.
    m.convention = DhConvention::kStandard;
    m.links = {
        MakeLink(pi / 2, 0.0, 0.0, 0.0, {0, 0, 0}, {0, 0.35, 0}, 200e-6, -62.6111),
        MakeLink(0.0, 0.4318, 0.0, 17.4, {-0.3638, 0.006, 0.2275}, {0.13, 0.524, 0.539}, 200e-6,
                 107.815),
        MakeLink(-pi / 2, 0.0203, 0.15005, 4.8, {-0.0203, -0.0141, 0.070}, {0.066, 0.086, 0.0125},
                 200e-6, -53.7063),
        MakeLink(pi / 2, 0.0, 0.4318, 0.82, {0, 0.019, 0}, {1.8e-3, 1.3e-3, 1.8e-3}, 33e-6,
                 76.0364),
        MakeLink(-pi / 2, 0.0, 0.0, 0.34, {0, 0, 0}, {0.3e-3, 0.4e-3, 0.3e-3}, 33e-6, 71.923),
        MakeLink(0.0, 0.0, 0.0, 0.09, {0, 0, 0.032}, {0.15e-3, 0.15e-3, 0.04e-3}, 33e-6, 76.686),
    };
  } else {
    return false;
  }
  m.Finalize();
  *model = m;
  return true;
}

DynamicsTerms EvaluateDynamics(const RobotModel& model, const VectorNd& q, const VectorNd& dq) {
  RobotData<double> data;
  ComputeKinematics(model, q, &data);
  ComputeDynamics(model, &data);
  ComputeMassMatrixDerivatives(model, &data);
  DynamicsTerms out;
  out.H = data.H;
  out.G = data.G;
  out.C = CoriolisMatrix(data, dq);
  out.Cdq = CoriolisTimesVelocity(model, data, dq);
  return out;
}

bool ValidateRobotModel(const RobotModel& model, std::string* why) {
  auto fail = [why](const std::string& s) {
    if (why) *why = s;
    return false;
  };
  if (model.n() < 1 || model.n() > kMaxJoints) {
    std::ostringstream os;
    os << "a chain of 1 to " << kMaxJoints << " links, found " << model.n();
    return fail(os.str());
  }
  if (model.fixed.size() != model.links.size()) return fail("RobotModel::Finalize() not called");
  for (int i = 0; i < model.n(); ++i) {
    const Link& L = model.links[i];
    const std::string at = "link " + std::to_string(i + 1) + ": ";
    if (!std::isfinite(L.alpha) || !std::isfinite(L.a) || !std::isfinite(L.d) ||
        !std::isfinite(L.offset))
      return fail(at + "DH values must be finite");
    if (!(L.mass >= 0.0) || !std::isfinite(L.mass)) return fail(at + "mass must be >= 0");
    if (!L.com.allFinite()) return fail(at + "com must be finite");
    if (!L.inertia.allFinite()) return fail(at + "inertia must be finite");
    if ((L.inertia - L.inertia.transpose()).norm() > 1e-12 * (1.0 + L.inertia.norm()))
      return fail(at + "inertia must be symmetric");
    Eigen::SelfAdjointEigenSolver<Matrix3d> es(L.inertia);
    if (es.eigenvalues().minCoeff() < -1e-12 * (1.0 + L.inertia.norm()))
      return fail(at + "inertia must be positive semidefinite");
    if (!std::isfinite(L.Jm) || !std::isfinite(L.gear) || L.Jm < 0.0)
      return fail(at + "Jm must be >= 0 and gear finite");
  }
  if (!model.gravity.allFinite()) return fail("gravity must be finite");
  if (!model.tool_t.allFinite() || !model.tool_R.allFinite()) return fail("tool must be finite");
  if ((model.tool_R.transpose() * model.tool_R - Matrix3d::Identity()).cwiseAbs().maxCoeff() >
          1e-9 ||
      model.tool_R.determinant() < 0.0)
    return fail("tool.R must be a rotation (orthonormal, det +1)");
  return true;
}

}  // namespace uvs
