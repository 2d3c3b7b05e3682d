// Robot kinematics and dynamics against independent oracles: Orocos KDL (its own DH
// frames and recursive Newton-Euler), the reference tables of shared/data/puma560.md, and
// finite differences of our own functions for every derivative.
#include <random>

#include <ceres/jet.h>
#include <gtest/gtest.h>
#include <kdl/chain.hpp>
#include <kdl/chaindynparam.hpp>
#include <kdl/chainfksolverpos_recursive.hpp>

#include <Eigen/Eigenvalues>

#include "core/features.hpp"
#include "core/robot.hpp"

namespace uvs {
namespace {

// KDL and our code compute the same quantities along different paths (RNEA vs Jacobian
// sums and Christoffel symbols); both are exact in exact arithmetic, so they agree to a
// few hundred ulps of the largest entry.
constexpr double kOracleRelTol = 1e-9;
// The reference tables print 4 decimals: half a unit in the last place, plus margin.
constexpr double kTableTol = 6e-5;
// Central differences with h = 1e-6 on O(1) smooth functions: truncation ~h^2, round-off
// ~eps/h ~ 1e-10.
constexpr double kFdStep = 1e-6;
constexpr double kFdTol = 1e-7;

RobotModel Preset(const std::string& name, bool armature = false) {
  RobotModel m;
  EXPECT_TRUE(MakeRobotPreset(name, &m));
  m.armature = armature;
  return m;
}

// Builds the KDL chain from the DH rows with KDL's own DH frame functions.
KDL::Chain ToKdl(const RobotModel& m) {
  KDL::Chain chain;
  for (const Link& L : m.links) {
    const KDL::RigidBodyInertia I(
        L.mass, KDL::Vector(L.com(0), L.com(1), L.com(2)),
        KDL::RotationalInertia(L.inertia(0, 0), L.inertia(1, 1), L.inertia(2, 2), L.inertia(0, 1),
                               L.inertia(0, 2), L.inertia(1, 2)));
    const KDL::Joint joint(KDL::Joint::RotZ, 1.0, L.offset);
    if (m.convention == DhConvention::kModified) {
      // DH_Craig1989(a, alpha, d, theta) = RotX(alpha) TransX(a) RotZ(theta) TransZ(d): the
      // fixed part before the joint is its theta = d = 0 frame.
      chain.addSegment(KDL::Segment(KDL::Joint(KDL::Joint::None),
                                    KDL::Frame::DH_Craig1989(L.a, L.alpha, 0.0, 0.0)));
      chain.addSegment(KDL::Segment(joint, KDL::Frame(KDL::Vector(0.0, 0.0, L.d)), I));
    } else {
      chain.addSegment(KDL::Segment(joint, KDL::Frame::DH(L.a, L.alpha, L.d, 0.0), I));
    }
  }
  return chain;
}

struct KdlTerms {
  Eigen::MatrixXd H;
  Eigen::VectorXd G, Cdq;
};

KdlTerms KdlDynamics(const RobotModel& m, const VectorNd& q, const VectorNd& dq) {
  const KDL::Chain chain = ToKdl(m);
  KDL::ChainDynParam dyn(chain, KDL::Vector(m.gravity(0), m.gravity(1), m.gravity(2)));
  const int n = m.n();
  KDL::JntArray kq(n), kdq(n), kG(n), kC(n);
  for (int i = 0; i < n; ++i) {
    kq(i) = q(i);
    kdq(i) = dq(i);
  }
  KDL::JntSpaceInertiaMatrix kH(n);
  EXPECT_GE(dyn.JntToMass(kq, kH), 0);
  EXPECT_GE(dyn.JntToGravity(kq, kG), 0);
  EXPECT_GE(dyn.JntToCoriolis(kq, kdq, kC), 0);
  return {kH.data, kG.data, kC.data};
}

double RelErr(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  return (a - b).cwiseAbs().maxCoeff() / std::max(1.0, b.cwiseAbs().maxCoeff());
}

VectorNd RandomVector(std::mt19937_64& rng, int n, double lo, double hi) {
  std::uniform_real_distribution<double> u(lo, hi);
  VectorNd v(n);
  for (int i = 0; i < n; ++i) v(i) = u(rng);
  return v;
}

class RobotPresets : public ::testing::TestWithParam<std::string> {};

TEST_P(RobotPresets, DynamicsMatchKdlAt200RandomConfigurations) {
  const RobotModel m = Preset(GetParam());
  std::mt19937_64 rng(20261213);
  for (int trial = 0; trial < 200; ++trial) {
    const VectorNd q = RandomVector(rng, m.n(), -M_PI, M_PI);
    const VectorNd dq = RandomVector(rng, m.n(), -3.0, 3.0);
    const DynamicsTerms ours = EvaluateDynamics(m, q, dq);
    const KdlTerms kdl = KdlDynamics(m, q, dq);
    ASSERT_LT(RelErr(ours.H, kdl.H), kOracleRelTol) << "H at trial " << trial;
    ASSERT_LT(RelErr(ours.G, kdl.G), kOracleRelTol) << "G at trial " << trial;
    // Both of our paths to C qdot: the Newton-Euler pass and the Christoffel matrix.
    ASSERT_LT(RelErr(ours.Cdq, kdl.Cdq), kOracleRelTol) << "C qdot (Newton-Euler) at trial " << trial;
    ASSERT_LT(RelErr(VectorNd(ours.C * dq), kdl.Cdq), kOracleRelTol) << "C qdot (Christoffel) at trial " << trial;
  }
}

// The Newton-Euler C qdot and the Christoffel C times qdot, with the armature and along Jets
// (the simulator differentiates the former): the same to round-off.
TEST_P(RobotPresets, CoriolisPathsAgreeWithArmatureAndJets) {
  const RobotModel m = Preset(GetParam(), true);
  const int n = m.n();
  std::mt19937_64 rng(7);
  for (int trial = 0; trial < 100; ++trial) {
    const VectorNd q = RandomVector(rng, n, -M_PI, M_PI);
    const VectorNd dq = RandomVector(rng, n, -3.0, 3.0);
    const DynamicsTerms t = EvaluateDynamics(m, q, dq);
    ASSERT_LT(RelErr(t.Cdq, VectorNd(t.C * dq)), kOracleRelTol) << "trial " << trial;
    // Jets: the derivative of C qdot along a direction, against central differences.
    using J = ceres::Jet<double, 1>;
    const VectorNd dir = RandomVector(rng, n, -1.0, 1.0);
    VecN<J> qj(n), dqj(n);
    for (int i = 0; i < n; ++i) {
      qj(i) = J(q(i), 0);
      qj(i).v(0) = dir(i);
      dqj(i) = J(dq(i));
    }
    RobotData<J> dj;
    ComputeKinematics(m, qj, &dj);
    ComputeDynamics(m, &dj);
    const VecN<J> hj = CoriolisTimesVelocity(m, dj, dqj);
    const VectorNd fd = (EvaluateDynamics(m, q + kFdStep * dir, dq).Cdq - EvaluateDynamics(m, q - kFdStep * dir, dq).Cdq) /
                        (2 * kFdStep);
    for (int i = 0; i < n; ++i) ASSERT_NEAR(hj(i).v(0), fd(i), kFdTol * (1 + fd.cwiseAbs().maxCoeff())) << "trial " << trial;
  }
}

TEST_P(RobotPresets, ToolPoseMatchesKdlForwardKinematics) {
  const RobotModel m = Preset(GetParam());
  KDL::Chain chain = ToKdl(m);
  chain.addSegment(KDL::Segment(
      KDL::Joint(KDL::Joint::None),
      KDL::Frame(KDL::Rotation(m.tool_R(0, 0), m.tool_R(0, 1), m.tool_R(0, 2), m.tool_R(1, 0),
                               m.tool_R(1, 1), m.tool_R(1, 2), m.tool_R(2, 0), m.tool_R(2, 1),
                               m.tool_R(2, 2)),
                 KDL::Vector(m.tool_t(0), m.tool_t(1), m.tool_t(2)))));
  KDL::ChainFkSolverPos_recursive fk(chain);
  std::mt19937_64 rng(7);
  for (int trial = 0; trial < 50; ++trial) {
    const VectorNd q = RandomVector(rng, m.n(), -M_PI, M_PI);
    KDL::JntArray kq(m.n());
    for (int i = 0; i < m.n(); ++i) kq(i) = q(i);
    KDL::Frame f;
    ASSERT_GE(fk.JntToCart(kq, f), 0);
    RobotData<double> d;
    ComputeKinematics(m, q, &d);
    for (int r = 0; r < 3; ++r) {
      EXPECT_NEAR(d.p_E(r), f.p(r), 1e-12);
      for (int c = 0; c < 3; ++c) EXPECT_NEAR(d.R_E(r, c), f.M(r, c), 1e-12);
    }
  }
}

TEST_P(RobotPresets, MassMatrixSymmetricPositiveDefinite) {
  for (bool armature : {false, true}) {
    const RobotModel m = Preset(GetParam(), armature);
    std::mt19937_64 rng(11);
    for (int trial = 0; trial < 100; ++trial) {
      const VectorNd q = RandomVector(rng, m.n(), -M_PI, M_PI);
      const MatrixNd H = EvaluateDynamics(m, q, VectorNd::Zero(m.n())).H;
      EXPECT_LT((H - H.transpose()).cwiseAbs().maxCoeff(), 1e-14 * H.norm());
      Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(H);
      EXPECT_GT(es.eigenvalues().minCoeff(), 0.0) << "trial " << trial;
    }
  }
}

TEST_P(RobotPresets, MassMatrixDerivativesMatchFiniteDifferences) {
  const RobotModel m = Preset(GetParam());
  std::mt19937_64 rng(3);
  for (int trial = 0; trial < 20; ++trial) {
    const VectorNd q = RandomVector(rng, m.n(), -M_PI, M_PI);
    RobotData<double> d;
    ComputeKinematics(m, q, &d);
    ComputeDynamics(m, &d);
    ComputeMassMatrixDerivatives(m, &d);
    for (int k = 0; k < m.n(); ++k) {
      VectorNd qp = q, qm = q;
      qp(k) += kFdStep;
      qm(k) -= kFdStep;
      const MatrixNd fd = (EvaluateDynamics(m, qp, q * 0).H - EvaluateDynamics(m, qm, q * 0).H) /
                          (2 * kFdStep);
      EXPECT_LT((d.dH[k] - fd).cwiseAbs().maxCoeff(), kFdTol) << "dH/dq" << k + 1;
    }
  }
}

TEST_P(RobotPresets, HdotMinusTwoCIsSkewSymmetric) {
  const RobotModel m = Preset(GetParam());
  std::mt19937_64 rng(5);
  for (int trial = 0; trial < 50; ++trial) {
    const VectorNd q = RandomVector(rng, m.n(), -M_PI, M_PI);
    const VectorNd dq = RandomVector(rng, m.n(), -3.0, 3.0);
    // Hdot along q(t) = q + t qdot, by central differences (independent of dH/dq).
    const MatrixNd Hdot = (EvaluateDynamics(m, q + kFdStep * dq, dq).H -
                           EvaluateDynamics(m, q - kFdStep * dq, dq).H) /
                          (2 * kFdStep);
    const MatrixNd C = EvaluateDynamics(m, q, dq).C;
    const MatrixNd N = Hdot - 2 * C;
    EXPECT_LT((N + N.transpose()).cwiseAbs().maxCoeff(), 3 * kFdTol) << "trial " << trial;
    // Skewness is not vacuous: N itself is far from zero.
    EXPECT_GT(N.cwiseAbs().maxCoeff(), 1e-3);
  }
}

TEST_P(RobotPresets, JacobiansMatchFiniteDifferencesAndJets) {
  const RobotModel m = Preset(GetParam());
  Features f;
  f.points = {Vector3d(0.01, 0.02, 0.05), Vector3d(-0.03, 0.0, 0.02), Vector3d(0.0, 0.04, -0.01)};
  std::mt19937_64 rng(9);
  using Jet = ceres::Jet<double, kMaxJoints>;
  for (int trial = 0; trial < 20; ++trial) {
    const VectorNd q = RandomVector(rng, m.n(), -M_PI, M_PI);
    RobotData<double> d;
    ComputeKinematics(m, q, &d);
    FeatureData<double> fd;
    ComputeFeatures(f, d, &fd);
    // Automatic differentiation through the same templated code.
    VecN<Jet> qj(m.n());
    for (int i = 0; i < m.n(); ++i) qj(i) = Jet(q(i), i);
    RobotData<Jet> dj;
    ComputeKinematics(m, qj, &dj);
    FeatureData<Jet> fj;
    ComputeFeatures(f, dj, &fj);
    for (int i = 0; i < f.p(); ++i) {
      for (int k = 0; k < m.n(); ++k) {
        VectorNd qp = q, qm = q;
        qp(k) += kFdStep;
        qm(k) -= kFdStep;
        RobotData<double> dp, dm;
        ComputeKinematics(m, qp, &dp);
        ComputeKinematics(m, qm, &dm);
        FeatureData<double> fp, fm;
        ComputeFeatures(f, dp, &fp);
        ComputeFeatures(f, dm, &fm);
        const Vector3d col = (fp.x[i] - fm.x[i]) / (2 * kFdStep);
        EXPECT_LT((fd.J[i].col(k) - col).norm(), kFdTol) << "point " << i << " joint " << k;
        for (int r = 0; r < 3; ++r) EXPECT_NEAR(fj.x[i](r).v(k), fd.J[i](r, k), 1e-13);
      }
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Puma, RobotPresets, ::testing::Values("puma560-akb-3dof", "puma560-std"),
                         [](const auto& info) {
                           return info.param == std::string("puma560-std") ? "std" : "akb3";
                         });

// ---- Reference values of shared/data/puma560.md

void ExpectMatrixNear(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b, double tol) {
  ASSERT_EQ(a.rows(), b.rows());
  ASSERT_EQ(a.cols(), b.cols());
  for (int r = 0; r < a.rows(); ++r)
    for (int c = 0; c < a.cols(); ++c) EXPECT_NEAR(a(r, c), b(r, c), tol) << "(" << r << "," << c << ")";
}

Eigen::Matrix3d Sym3(double h11, double h12, double h13, double h22, double h23, double h33) {
  Eigen::Matrix3d H;
  H << h11, h12, h13, h12, h22, h23, h13, h23, h33;
  return H;
}

TEST(PumaAkbReference, TableValues) {
  const RobotModel m = Preset("puma560-akb-3dof");
  const VectorNd dq = Eigen::Vector3d(1, 2, 3);
  {
    const DynamicsTerms t = EvaluateDynamics(m, Eigen::Vector3d(0, 0, 0), dq);
    ExpectMatrixNear(t.H, Sym3(2.8917, -0.0314, -0.0551, 1.6046, 0.0895, 0.0895), kTableTol);
    ExpectMatrixNear(t.G, Eigen::Vector3d(0, -31.9398, 0), kTableTol);
    ExpectMatrixNear(t.Cdq, Eigen::Vector3d(3.8596, 2.9088, -0.7254), kTableTol);
  }
  {
    const DynamicsTerms t = EvaluateDynamics(m, Eigen::Vector3d(0, M_PI / 4, M_PI), dq);
    ExpectMatrixNear(t.H, Sym3(2.0937, 0.4866, 0.0390, 1.6046, 0.0895, 0.0895), kTableTol);
    ExpectMatrixNear(t.G, Eigen::Vector3d(0, -19.5299, 2.3307), kTableTol);
    ExpectMatrixNear(t.Cdq, Eigen::Vector3d(-2.1063, -2.4009, 0.6144), kTableTol);
  }
  RobotData<double> d;
  ComputeKinematics(m, VectorNd(Eigen::Vector3d::Zero()), &d);
  EXPECT_NEAR(d.p[2](0), 0.4318, 1e-12);
  EXPECT_NEAR(d.p[2](1), 0.1501, 1e-12);
  EXPECT_NEAR(d.p[2](2), 0.0, 1e-12);
}

TEST(PumaAkbReference, ArmatureInertia) {
  const RobotModel m = Preset("puma560-akb-3dof", true);
  ExpectMatrixNear(m.ArmatureInertia(), Eigen::Vector3d(1.1408, 4.7542, 0.8624), kTableTol);
  const RobotModel plain = Preset("puma560-akb-3dof", false);
  const VectorNd q = Eigen::Vector3d(0.3, -0.2, 0.9);
  const MatrixNd dH = EvaluateDynamics(m, q, q).H - EvaluateDynamics(plain, q, q).H;
  ExpectMatrixNear(dH, m.ArmatureInertia().asDiagonal().toDenseMatrix(), 1e-12);
}

TEST(PumaStdReference, SixJointsWithArmatureMatchToolbox) {
  const RobotModel m = Preset("puma560-std", true);
  VectorNd qn(6);
  qn << 0, M_PI / 4, M_PI, 0, M_PI / 4, 0;
  const DynamicsTerms t = EvaluateDynamics(m, qn, VectorNd::Zero(6));
  Eigen::VectorXd G(6);
  G << 0, 31.6399, 6.0351, 0, 0.0283, 0;
  ExpectMatrixNear(t.G, G, kTableTol);
  Eigen::MatrixXd rows(3, 6);
  rows << 3.6594, -0.4044, 0.1006, -0.0025, 0, 0,  //
      -0.4044, 4.4137, 0.3509, 0, 0.0024, 0,       //
      0.1006, 0.3509, 0.9378, 0, 0.0015, 0;
  ExpectMatrixNear(t.H.topRows(3), rows, kTableTol);
}

TEST(PumaStdReference, FirstThreeJointsWithoutArmature) {
  RobotModel m = Preset("puma560-std");
  m.links.resize(3);
  m.Finalize();
  const DynamicsTerms t = EvaluateDynamics(m, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
  ExpectMatrixNear(t.H, Sym3(2.8918, -0.0789, -0.0552, 1.6246, 0.1095, 0.1095), kTableTol);
  ExpectMatrixNear(t.G, Eigen::Vector3d(0, 31.9398, 0), kTableTol);
}

TEST(RobotModelValidation, RejectsBadModels) {
  RobotModel m = Preset("puma560-akb-3dof");
  std::string why;
  EXPECT_TRUE(ValidateRobotModel(m, &why)) << why;
  RobotModel bad = m;
  bad.links[1].mass = -1;
  EXPECT_FALSE(ValidateRobotModel(bad, &why));
  EXPECT_NE(why.find("link 2"), std::string::npos) << why;
  bad = m;
  bad.links[2].inertia(0, 0) = -0.5;
  EXPECT_FALSE(ValidateRobotModel(bad, &why));
  EXPECT_NE(why.find("positive semidefinite"), std::string::npos) << why;
  bad = m;
  bad.tool_R(0, 0) = 2.0;
  EXPECT_FALSE(ValidateRobotModel(bad, &why));
  bad = m;
  bad.links.clear();
  bad.Finalize();
  EXPECT_FALSE(ValidateRobotModel(bad, &why));
}

}  // namespace
}  // namespace uvs
