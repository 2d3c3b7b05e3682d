// Serial-chain robot model: kinematics and rigid-body dynamics (spec §2, §3).
//
// Model/workspace split (Pinocchio style): RobotModel holds the parameters, RobotData<S>
// holds every intermediate of one evaluation. All algorithms are free functions templated
// on the scalar S, so the same formulas run on double and on AD scalars (ceres::Jet).
//
// Frame recursion, for both DH conventions:
//   T_i = T_{i-1} * A_i * RotZ(q_i + offset_i) * B_i
//   modified (Craig):  A_i = RotX(alpha_{i-1}) TransX(a_{i-1}),  B_i = TransZ(d_i)
//   standard:          A_i = I,                                 B_i = TransZ(d_i) TransX(a_i) RotX(alpha_i)
// Joint i turns about the z axis of T_{i-1} A_i. Link i's centre of mass and inertia are
// given in frame T_i. All joints are revolute. Units: m, kg, kg m^2, rad, N m.
#pragma once

#include <array>
#include <string>
#include <vector>

#include <Eigen/Cholesky>

#include "core/types.hpp"

namespace uvs {

enum class DhConvention { kModified, kStandard };

/// One link: its DH row and its inertial data.
struct Link {
  double alpha = 0.0;   ///< rad; alpha_{i-1} (modified) or alpha_i (standard)
  double a = 0.0;       ///< m;   a_{i-1} (modified) or a_i (standard)
  double d = 0.0;       ///< m
  double offset = 0.0;  ///< rad, joint angle offset: theta_i = q_i + offset
  double mass = 0.0;    ///< kg
  Vector3d com = Vector3d::Zero();      ///< m, centre of mass in link frame i
  Matrix3d inertia = Matrix3d::Zero();  ///< kg m^2, about the centre of mass, link axes
  double Jm = 0.0;      ///< kg m^2, motor rotor inertia (armature Jm G^2)
  double gear = 0.0;    ///< gear ratio G
};

/// The fixed parts of one link's transform, A_i and B_i above (computed by Finalize()).
struct LinkFixedFrames {
  Matrix3d RA = Matrix3d::Identity();
  Vector3d pA = Vector3d::Zero();
  Matrix3d RB = Matrix3d::Identity();
  Vector3d pB = Vector3d::Zero();
};

struct RobotModel {
  std::string name;
  DhConvention convention = DhConvention::kModified;
  std::vector<Link> links;
  Matrix3d tool_R = Matrix3d::Identity();  ///< tool frame E in the last link frame
  Vector3d tool_t = Vector3d::Zero();      ///< m
  Vector3d gravity = Vector3d(0.0, 0.0, -9.81);  ///< m/s^2, base frame
  bool armature = false;  ///< add Jm G^2 to H's diagonal

  /// Derived data; call Finalize() after changing links or convention.
  std::vector<LinkFixedFrames> fixed;
  void Finalize();

  int n() const { return static_cast<int>(links.size()); }
  /// Armature inertia Jm G^2 per joint (zeros when `armature` is false).
  VectorNd ArmatureInertia() const;
};

/// Built-in robots: "puma560-akb-3dof" (modified DH) and "puma560-std" (6 joints,
/// standard DH), values from shared/data/puma560.md. Returns false for an unknown name.
bool MakeRobotPreset(const std::string& name, RobotModel* model);
std::vector<std::string> RobotPresetNames();

/// Workspace of one evaluation at q (and q-dot for the Coriolis terms).
template <class S> struct RobotData {
  int n = 0;
  std::array<Mat3<S>, kMaxJoints> R;   ///< orientation of link frame i in the base
  std::array<Vec3<S>, kMaxJoints> p;   ///< origin of link frame i (m)
  std::array<Vec3<S>, kMaxJoints> z;   ///< axis of joint i, unit, base frame
  std::array<Vec3<S>, kMaxJoints> o;   ///< a point on the axis of joint i (m)
  Mat3<S> R_E;                         ///< tool orientation
  Vec3<S> p_E;                         ///< tool origin (m)
  // Filled by ComputeDynamics:
  std::array<Vec3<S>, kMaxJoints> c;   ///< centre of mass of link i (m)
  std::array<Mat3N<S>, kMaxJoints> Jv; ///< 3 x n linear Jacobian of c_i
  std::array<Mat3<S>, kMaxJoints> Iw;  ///< inertia of link i about c_i, base axes
  MatN<S> H;                           ///< n x n mass matrix (kg m^2)
  VecN<S> G;                           ///< n gravity torques (N m)
  // Filled by ComputeMassMatrixDerivatives:
  std::array<MatN<S>, kMaxJoints> dH;  ///< dH/dq_k, k = 0..n-1
};

namespace detail {
template <class S> Mat3<S> CastM(const Matrix3d& m) { return m.template cast<S>(); }
template <class S> Vec3<S> CastV(const Vector3d& v) { return v.template cast<S>(); }
}  // namespace detail

/// Frames, joint axes and tool pose at q (n-vector, rad).
template <class S>
void ComputeKinematics(const RobotModel& model, const VecN<S>& q, RobotData<S>* data) {
  using std::cos;
  using std::sin;
  const int n = model.n();
  data->n = n;
  Mat3<S> R = Mat3<S>::Identity();
  Vec3<S> p = Vec3<S>::Zero();
  for (int i = 0; i < n; ++i) {
    const LinkFixedFrames& f = model.fixed[i];
    // Joint frame T_{i-1} A_i.
    const Mat3<S> RJ = R * detail::CastM<S>(f.RA);
    const Vec3<S> pJ = p + R * detail::CastV<S>(f.pA);
    data->z[i] = RJ.col(2);
    data->o[i] = pJ;
    const S th = q(i) + S(model.links[i].offset);
    const S ct = cos(th), st = sin(th);
    Mat3<S> Rz;
    Rz << ct, -st, S(0), st, ct, S(0), S(0), S(0), S(1);
    const Mat3<S> RJz = RJ * Rz;
    R = RJz * detail::CastM<S>(f.RB);
    p = pJ + RJz * detail::CastV<S>(f.pB);
    data->R[i] = R;
    data->p[i] = p;
  }
  data->R_E = R * detail::CastM<S>(model.tool_R);
  data->p_E = p + R * detail::CastV<S>(model.tool_t);
}

/// 3 x n Jacobian d x / d q of a base-frame point x moving rigidly with link `link`
/// (default: the last link). Column j = z_j x (x - o_j) for j <= link, 0 beyond.
template <class S>
Mat3N<S> PointJacobian(const RobotData<S>& data, const Vec3<S>& x, int link = -1) {
  if (link < 0) link = data.n - 1;
  Mat3N<S> J(3, data.n);
  J.setZero();
  for (int j = 0; j <= link; ++j) J.col(j) = data.z[j].cross(x - data.o[j]);
  return J;
}

/// H(q) (spec §2) and G(q) = -sum_i m_i Jv_i^T g. Needs ComputeKinematics first.
///   H = sum_i m_i Jv_i^T Jv_i + Jw_i^T Iw_i Jw_i  (+ diag(Jm G^2) with armature)
template <class S> void ComputeDynamics(const RobotModel& model, RobotData<S>* data) {
  const int n = data->n;
  data->H.setZero(n, n);
  data->G.setZero(n);
  const Vec3<S> g = detail::CastV<S>(model.gravity);
  for (int i = 0; i < n; ++i) {
    const Link& L = model.links[i];
    data->c[i] = data->p[i] + data->R[i] * detail::CastV<S>(L.com);
    data->Jv[i] = PointJacobian(*data, data->c[i], i);
    data->Iw[i] = data->R[i] * detail::CastM<S>(L.inertia) * data->R[i].transpose();
    const S m(L.mass);
    data->H.noalias() += m * data->Jv[i].transpose() * data->Jv[i];
    // Jw_i has columns z_0..z_i, so Jw^T Iw Jw is the top-left (i+1) block.
    for (int a = 0; a <= i; ++a) {
      const Vec3<S> Iz = data->Iw[i] * data->z[a];
      for (int b = 0; b <= i; ++b) data->H(b, a) += data->z[b].dot(Iz);
    }
    data->G.noalias() -= m * data->Jv[i].transpose() * g;
  }
  if (model.armature) {
    const VectorNd arm = model.ArmatureInertia();
    for (int i = 0; i < n; ++i) data->H(i, i) += S(arm(i));
  }
}

/// dH/dq_k for k = 0..n-1, analytically (revolute joints):
///   dz_j/dq_k = z_k x z_j (k < j),  do_j/dq_k = z_k x (o_j - o_k) (k < j),
///   dc_i/dq_k = z_k x (c_i - o_k) (k <= i),  dIw_i/dq_k = [z_k]x Iw_i - Iw_i [z_k]x (k <= i).
/// Needs ComputeDynamics first.
template <class S> void ComputeMassMatrixDerivatives(const RobotModel& model, RobotData<S>* data) {
  (void)model;
  const int n = data->n;
  for (int k = 0; k < n; ++k) {
    MatN<S>& dH = data->dH[k];
    dH.setZero(n, n);
    const Vec3<S>& zk = data->z[k];
    const Mat3<S> Zk = skew(zk);
    for (int i = k; i < n; ++i) {  // links before k do not move with q_k
      const S m(model.links[i].mass);
      const Vec3<S> dc = zk.cross(data->c[i] - data->o[k]);
      Mat3N<S> dJv(3, n);
      dJv.setZero();
      Mat3N<S> Jw(3, n), dJw(3, n);
      Jw.setZero();
      dJw.setZero();
      for (int j = 0; j <= i; ++j) {
        Vec3<S> dz = Vec3<S>::Zero(), dO = Vec3<S>::Zero();
        if (k < j) {
          dz = zk.cross(data->z[j]);
          dO = zk.cross(data->o[j] - data->o[k]);
        }
        dJv.col(j) = dz.cross(data->c[i] - data->o[j]) + data->z[j].cross(dc - dO);
        Jw.col(j) = data->z[j];
        dJw.col(j) = dz;
      }
      const Mat3<S> dIw = Zk * data->Iw[i] - data->Iw[i] * Zk;
      const MatN<S> t1 = m * data->Jv[i].transpose() * dJv;
      const MatN<S> t2 = Jw.transpose() * data->Iw[i] * dJw;
      dH.noalias() += t1 + t1.transpose() + t2 + t2.transpose();
      dH.noalias() += Jw.transpose() * dIw * Jw;
    }
  }
}

/// C(q, qdot) from the Christoffel symbols (spec §2), so that Hdot - 2C is skew:
///   C_ij = sum_k 1/2 (dH_ij/dq_k + dH_ik/dq_j - dH_jk/dq_i) qdot_k.
/// Needs ComputeMassMatrixDerivatives first.
template <class S> MatN<S> CoriolisMatrix(const RobotData<S>& data, const VecN<S>& dq) {
  const int n = data.n;
  MatN<S> C(n, n);
  C.setZero();
  for (int k = 0; k < n; ++k) C.noalias() += data.dH[k] * dq(k);  // dH_ij/dq_k qdot_k
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) {
      S s(0);
      for (int k = 0; k < n; ++k) s += (data.dH[j](i, k) - data.dH[i](j, k)) * dq(k);
      C(i, j) += s;
    }
  }
  return S(0.5) * C;
}

/// Hdot = sum_k dH/dq_k qdot_k. Needs ComputeMassMatrixDerivatives first.
template <class S> MatN<S> MassMatrixRate(const RobotData<S>& data, const VecN<S>& dq) {
  MatN<S> Hd(data.n, data.n);
  Hd.setZero();
  for (int k = 0; k < data.n; ++k) Hd.noalias() += data.dH[k] * dq(k);
  return Hd;
}

/// C(q, qdot) qdot (N m, n-vector) without dH: the velocity-product terms of the Newton-Euler
/// equations (spec §2), one forward pass with qddot = 0 and no gravity, then Jacobian transposes:
///   C qdot = sum_i m_i Jv_i^T a_i + Jw_i^T (Iw_i alpha_i + w_i x Iw_i w_i),
/// with w_i = w_{i-1} + z_i qdot_i, alpha_i = alpha_{i-1} + (w_{i-1} x z_i) qdot_i (= Jw_i' qdot),
/// a_i the acceleration of c_i (= Jv_i' qdot), carried along the joint-axis points o_i (fixed in
/// link i-1 and in link i). Equal to CoriolisMatrix(data, qdot) qdot; O(n^2) against the
/// O(n^4) of the dH path. The armature adds nothing (constant inertia). Needs ComputeDynamics.
template <class S>
VecN<S> CoriolisTimesVelocity(const RobotModel& model, const RobotData<S>& data, const VecN<S>& dq) {
  (void)model;
  const int n = data.n;
  VecN<S> h(n);
  h.setZero();
  Vec3<S> w = Vec3<S>::Zero(), alpha = Vec3<S>::Zero();  // of link i-1
  Vec3<S> a_o = Vec3<S>::Zero();                          // acceleration of o_{i-1}
  for (int i = 0; i < n; ++i) {
    // o_i as a point of link i-1 (o_0 is on the fixed base).
    if (i > 0) {
      const Vec3<S> r = data.o[i] - data.o[i - 1];
      a_o += alpha.cross(r) + w.cross(w.cross(r));
    }
    const Vec3<S> w_prev = w;
    w += data.z[i] * dq(i);
    alpha += w_prev.cross(data.z[i]) * dq(i);
    const Vec3<S> rc = data.c[i] - data.o[i];
    const Vec3<S> a_c = a_o + alpha.cross(rc) + w.cross(w.cross(rc));
    const Vec3<S> f = S(model.links[i].mass) * a_c;
    const Vec3<S> tau = data.Iw[i] * alpha + w.cross(data.Iw[i] * w);
    h.noalias() += data.Jv[i].transpose() * f;
    for (int j = 0; j <= i; ++j) h(j) += data.z[j].dot(tau);
  }
  return h;
}

/// q-ddot = H^-1 (tau - C q-dot - G) (spec §2; n, rad/s^2; tau in N m): the plant's
/// acceleration. Needs ComputeKinematics and ComputeDynamics at q in data.
template <class S>
VecN<S> ForwardDynamics(const RobotModel& model, const RobotData<S>& data, const VecN<S>& dq,
                        const VecN<S>& tau) {
  const VecN<S> Cdq = CoriolisTimesVelocity(model, data, dq);
  return data.H.llt().solve(tau - Cdq - data.G);
}

/// The robot's state rate under a torque: x = (q, q-dot) (2n), x-dot = (q-dot, ForwardDynamics)
/// (spec §2), into xdot (2n). Computes the kinematics and dynamics at q into data.
template <class S>
void PlantRate(const RobotModel& model, const S* x, const VecN<S>& tau, RobotData<S>* data, S* xdot) {
  const int n = model.n();
  const VecN<S> q = Eigen::Map<const Eigen::Matrix<S, Eigen::Dynamic, 1>>(x, n);
  const VecN<S> dq = Eigen::Map<const Eigen::Matrix<S, Eigen::Dynamic, 1>>(x + n, n);
  ComputeKinematics(model, q, data);
  ComputeDynamics(model, data);
  const VecN<S> ddq = ForwardDynamics(model, *data, dq, tau);
  for (int i = 0; i < n; ++i) {
    xdot[i] = dq(i);
    xdot[n + i] = ddq(i);
  }
}

/// Convenience for double: everything at (q, qdot).
struct DynamicsTerms {
  MatrixNd H, C;   ///< C from the Christoffel symbols (CoriolisMatrix)
  VectorNd G, Cdq; ///< Cdq by the Newton-Euler pass (CoriolisTimesVelocity); tests compare it with C dq
};
DynamicsTerms EvaluateDynamics(const RobotModel& model, const VectorNd& q, const VectorNd& dq);

/// Checks a model (n between 1 and kMaxJoints, finite values, masses >= 0, inertia
/// symmetric positive semidefinite, tool rotation orthonormal). Returns false with a
/// reason naming the link and field.
bool ValidateRobotModel(const RobotModel& model, std::string* why);

}  // namespace uvs
