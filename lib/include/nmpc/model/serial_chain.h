// A serial chain of rigid bodies: the dynamics of a fixed-base robot arm from
// its joints and links, templated on the scalar (double and ceres::Jet).
//
// A chain has kNq moving joints (revolute or prismatic); each moves one rigid
// body (its link and whatever is fixed to it). The description says, per
// joint, where its frame sits in the previous body's frame, its axis, the
// body's mass, centre of mass and inertia, and the joint's damping, Coulomb
// friction, armature and limits; it is what a URDF file gives
// (nmpc/urdf/urdf_chain.h reads one) or what a user writes by hand.
//
// SerialChain<N> satisfies the manipulator concept of manipulator.h (so every
// controller that takes TwoLinkArm takes it) and the model concept of model.h:
//
//   M(q) ddq + C(q, dq) + G(q) + F(dq) = tau,   x = (q, dq), u = tau,
//
// with the recursions of rigid-body dynamics written on 3-vectors:
//   - InverseDynamics: the recursive Newton-Euler algorithm (RNEA), one pass
//     out (velocities, accelerations) and one pass in (forces), O(N);
//   - MassMatrix: the composite-rigid-body algorithm (CRBA), O(N^2);
//   - operator(): the bias C + G + F by one RNEA pass with ddq = 0, then
//     ddq = M^{-1} (tau - bias) by a Cholesky factorisation of M; on Jets,
//     its derivatives from the RNEA's, written out by hand (see operator()).
// Coriolis and Gravity are RNEA passes with gravity off or velocity off.
// F(dq) = damping dq + friction tanh(dq / friction_velocity): Coulomb
// friction smoothed so that Gauss-Newton and Ipopt see a differentiable model.
//
// Every joint frame is turned, once at construction, so that its axis is its
// local z: then the joint's rotation costs one cosine, one sine and four
// products per vector, whatever axis the file gives.
#ifndef NMPC_MODEL_SERIAL_CHAIN_H_
#define NMPC_MODEL_SERIAL_CHAIN_H_

#include <array>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/Geometry>

#include "nmpc/common/scalar.h"
#include "nmpc/common/small_cholesky.h"
#include "nmpc/model/manipulator.h"

namespace nmpc {

// One moving joint and the rigid body it moves. Units SI: m, kg, kg m^2, rad
// (m for a prismatic joint), N m (N).
struct ChainJoint {
  enum class Type { kRevolute, kPrismatic };
  std::string name;  // for messages (the URDF joint's name)
  Type type = Type::kRevolute;

  // The joint frame in the previous body's frame (the base's for the first
  // joint) at q = 0: a rotation (its columns are the joint frame's axes) and
  // the joint frame's origin.
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  // The joint's axis in the joint frame (normalised at construction). The
  // body's frame is the joint frame turned by q about the axis (revolute) or
  // moved by q along it (prismatic).
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();

  // The body, in its own frame: mass, centre of mass, inertia about the
  // centre of mass.
  double mass = 0.0;
  Eigen::Vector3d com = Eigen::Vector3d::Zero();
  Eigen::Matrix3d inertia = Eigen::Matrix3d::Zero();

  double damping = 0.0;   // viscous: N m s / rad
  double friction = 0.0;  // Coulomb: N m, smoothed by friction_velocity
  double armature = 0.0;  // rotor inertia reflected to the joint: kg m^2

  // Limits; infinite when none is given (a continuous joint).
  double lower = -std::numeric_limits<double>::infinity();
  double upper = std::numeric_limits<double>::infinity();
  double velocity = std::numeric_limits<double>::infinity();  // |dq| bound
  double effort = std::numeric_limits<double>::infinity();    // |tau| bound
};

struct SerialChainDescription {
  std::vector<ChainJoint> joints;
  // Gravity in the base frame, m / s^2.
  Eigen::Vector3d gravity = Eigen::Vector3d(0.0, 0.0, -9.81);
  // The tip frame (the end effector's) in the last body's frame.
  Eigen::Matrix3d tip_rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d tip_translation = Eigen::Vector3d::Zero();
  // The velocity (rad/s or m/s) over which Coulomb friction goes from 0 to
  // 76 % of its value (tanh(1)): small against the motions, large enough that
  // a Jacobian at dq near 0 is not a step. 0.01 rad/s by default.
  double friction_velocity = 0.01;
  std::string base, tip;  // names, for messages

  // False, naming the joint and the field: an empty chain, a non-finite
  // value, a rotation that is not a rotation (orthonormal, determinant +1,
  // the tip's too), a zero axis, a negative mass,
  // an inertia that is not symmetric positive definite (or breaks the
  // triangle inequality of a real body) for a body with mass, a negative
  // damping, friction or armature, lower > upper, a velocity or effort limit
  // that is not positive, a friction_velocity below 1e-9.
  bool IsValid(std::string* why) const;

  // The description with the masses, centres of mass, inertias, damping,
  // friction and armature times (1 + delta), the joints' placements kept
  // (unlike TwoLinkArmParameters::Scaled, which scales the link lengths too):
  // a model mismatch. Throws std::invalid_argument when 1 + delta <= 0.
  SerialChainDescription Scaled(double delta) const;
};

namespace internal {

// One joint and its body as the recursions use them: the joint frame turned so
// that the axis is z, the body's inertial terms in that frame.
struct ChainLink {
  Eigen::Matrix3d rotation;     // joint frame (axis z) in the previous body's frame
  Eigen::Vector3d translation;  // its origin in the previous body's frame
  bool prismatic = false;
  double mass = 0.0;
  Eigen::Vector3d first_moment;  // mass * centre of mass
  Eigen::Matrix3d inertia;       // about the body frame's origin
  double damping = 0.0, friction = 0.0, armature = 0.0;
};

// Turns each joint frame to put its axis on z and expresses every body and
// the next joint in the turned frame. Also returns the tip frame in the last
// turned frame. Throws std::invalid_argument with IsValid's reason.
std::vector<ChainLink> CompileChain(const SerialChainDescription& d,
                                    Eigen::Matrix3d* tip_rotation,
                                    Eigen::Vector3d* tip_translation);

template <typename T>
using Vec3 = Eigen::Matrix<T, 3, 1>;

// Empty when I (about the centre of mass) is a rigid body's inertia:
// symmetric positive definite, principal moments with I_a + I_b >= I_c.
// Otherwise what is wrong, as "is not ...", for the caller to name the body.
std::string RigidBodyInertiaProblem(const Eigen::Matrix3d& I);

// True for ceres::Jet<double, K> (not for nested Jets).
template <typename T>
struct IsDoubleJet : std::false_type {};
template <int K>
struct IsDoubleJet<ceres::Jet<double, K>> : std::true_type {};

// E^T v and E v for a rotation E and a vector, of any scalars.
template <typename S, typename T,
          typename R = typename Eigen::ScalarBinaryOpTraits<S, T>::ReturnType>
EIGEN_ALWAYS_INLINE Vec3<R> RotateTransposed(const Eigen::Matrix<S, 3, 3>& E, const Vec3<T>& v) {
  return Vec3<R>(E(0, 0) * v(0) + E(1, 0) * v(1) + E(2, 0) * v(2),
                 E(0, 1) * v(0) + E(1, 1) * v(1) + E(2, 1) * v(2),
                 E(0, 2) * v(0) + E(1, 2) * v(1) + E(2, 2) * v(2));
}
template <typename S, typename T,
          typename R = typename Eigen::ScalarBinaryOpTraits<S, T>::ReturnType>
EIGEN_ALWAYS_INLINE Vec3<R> Rotate(const Eigen::Matrix<S, 3, 3>& E, const Vec3<T>& v) {
  return Vec3<R>(E(0, 0) * v(0) + E(0, 1) * v(1) + E(0, 2) * v(2),
                 E(1, 0) * v(0) + E(1, 1) * v(1) + E(1, 2) * v(2),
                 E(2, 0) * v(0) + E(2, 1) * v(1) + E(2, 2) * v(2));
}
// a x b for any mix of double and Jet vectors.
template <typename A, typename B,
          typename R = typename Eigen::ScalarBinaryOpTraits<A, B>::ReturnType>
EIGEN_ALWAYS_INLINE Vec3<R> Cross(const Eigen::Matrix<A, 3, 1>& a, const Eigen::Matrix<B, 3, 1>& b) {
  return Vec3<R>(a(1) * b(2) - a(2) * b(1), a(2) * b(0) - a(0) * b(2),
                 a(0) * b(1) - a(1) * b(0));
}

// The RNEA's derivatives carry the tangents by q_k and dq_k together, as the
// two columns of a 3 x 2 matrix kept as three rows of two: one path, and each
// row one SIMD register. Written out here rather than as Eigen block
// expressions on a 3 x 2 matrix, which the compiler may decline to inline in
// a long function (measured: 1.8x the instructions of RneaDerivatives in one
// program, none in another).
struct TangentPair {
  Eigen::Array2d row[3];  // row[a](0): the tangent by q_k, row[a](1): by dq_k

  EIGEN_ALWAYS_INLINE static TangentPair Zero() {
    TangentPair t;
    for (auto& r : t.row) r.setZero();
    return t;
  }
  EIGEN_ALWAYS_INLINE double& operator()(int a, int k) { return row[a](k); }
  EIGEN_ALWAYS_INLINE double operator()(int a, int k) const { return row[a](k); }
  EIGEN_ALWAYS_INLINE Eigen::Vector3d Column(int k) const {
    return Eigen::Vector3d(row[0](k), row[1](k), row[2](k));
  }
  EIGEN_ALWAYS_INLINE void SetColumn(int k, const Eigen::Vector3d& v) {
    for (int a = 0; a < 3; ++a) row[a](k) = v(a);
  }
  EIGEN_ALWAYS_INLINE void AddToColumn(int k, const Eigen::Vector3d& v) {
    for (int a = 0; a < 3; ++a) row[a](k) += v(a);
  }
  EIGEN_ALWAYS_INLINE TangentPair& operator+=(const TangentPair& o) {
    for (int a = 0; a < 3; ++a) row[a] += o.row[a];
    return *this;
  }
  EIGEN_ALWAYS_INLINE TangentPair operator+(const TangentPair& o) const {
    TangentPair t;
    for (int a = 0; a < 3; ++a) t.row[a] = row[a] + o.row[a];
    return t;
  }
  EIGEN_ALWAYS_INLINE TangentPair operator-(const TangentPair& o) const {
    TangentPair t;
    for (int a = 0; a < 3; ++a) t.row[a] = row[a] - o.row[a];
    return t;
  }
};
EIGEN_ALWAYS_INLINE TangentPair operator*(double s, const TangentPair& p) {
  TangentPair t;
  for (int a = 0; a < 3; ++a) t.row[a] = s * p.row[a];
  return t;
}
// Rz(q)^T y by q is y x z: (y1, -y0, 0).
EIGEN_ALWAYS_INLINE Eigen::Vector3d TurnedZ(const Eigen::Vector3d& y) {
  return Eigen::Vector3d(y(1), -y(0), 0.0);
}
// v x each column of t.
EIGEN_ALWAYS_INLINE TangentPair CrossEach(const Eigen::Vector3d& v, const TangentPair& t) {
  TangentPair c;
  c.row[0] = v(1) * t.row[2] - v(2) * t.row[1];
  c.row[1] = v(2) * t.row[0] - v(0) * t.row[2];
  c.row[2] = v(0) * t.row[1] - v(1) * t.row[0];
  return c;
}
// E t and E^T t.
EIGEN_ALWAYS_INLINE TangentPair RotateEach(const Eigen::Matrix3d& E, const TangentPair& t) {
  TangentPair c;
  for (int a = 0; a < 3; ++a) {
    c.row[a] = E(a, 0) * t.row[0] + E(a, 1) * t.row[1] + E(a, 2) * t.row[2];
  }
  return c;
}
EIGEN_ALWAYS_INLINE TangentPair RotateTransposedEach(const Eigen::Matrix3d& E,
                                                     const TangentPair& t) {
  TangentPair c;
  for (int a = 0; a < 3; ++a) {
    c.row[a] = E(0, a) * t.row[0] + E(1, a) * t.row[1] + E(2, a) * t.row[2];
  }
  return c;
}
// Each column y of t to y x z.
EIGEN_ALWAYS_INLINE TangentPair TurnedEach(const TangentPair& t) {
  TangentPair c;
  c.row[0] = t.row[1];
  c.row[1] = -t.row[0];
  c.row[2].setZero();
  return c;
}

}  // namespace internal

template <int N>
class SerialChain {
 public:
  static_assert(N >= 1, "SerialChain<N>: a chain has at least one moving joint");
  static constexpr int kNq = N, kNx = 2 * N, kNu = N;
  template <typename T>
  using Vec = Eigen::Matrix<T, N, 1>;
  using Limits = Eigen::Matrix<double, N, 1>;

  // Throws std::invalid_argument when the description is not valid, when it
  // has a number of joints other than N, or when M(0) is not positive
  // definite (a joint that moves no mass and has no armature).
  explicit SerialChain(const SerialChainDescription& d) : description_(d) {
    if (static_cast<int>(d.joints.size()) != N) {
      throw std::invalid_argument(
          "SerialChain<" + std::to_string(N) + ">: the chain from '" + d.base + "' to '" +
          d.tip + "' has " + std::to_string(d.joints.size()) +
          " moving joints, the model was declared with " + std::to_string(N));
    }
    const std::vector<internal::ChainLink> links =
        internal::CompileChain(d, &tip_rotation_, &tip_translation_);
    for (int i = 0; i < N; ++i) {
      links_[i] = links[i];
      lower_(i) = d.joints[i].lower;
      upper_(i) = d.joints[i].upper;
      velocity_(i) = d.joints[i].velocity;
      effort_(i) = d.joints[i].effort;
    }
    gravity_ = d.gravity;
    friction_velocity_ = d.friction_velocity;
    const Eigen::Matrix<double, N, N> M0 = MassMatrix<double>(Vec<double>::Zero());
    if (!M0.allFinite()) {
      throw std::invalid_argument("SerialChain: the mass matrix at q = 0 is not finite "
                                  "(a length or inertia too large for doubles)");
    }
    for (int i = 0; i < N; ++i) {
      if (!(M0(i, i) > 0.0)) {
        throw std::invalid_argument(
            "SerialChain: joint " + std::to_string(i + 1) + " ('" + d.joints[i].name +
            "') moves no mass at q = 0 (give what it moves an <inertial>, or the joint an "
            "armature)");
      }
    }
    Eigen::LLT<Eigen::Matrix<double, N, N>> llt(M0);
    if (llt.info() != Eigen::Success) {
      throw std::invalid_argument(
          "SerialChain: the mass matrix at q = 0 is not positive definite: the joints "
          "move the same mass along dependent directions");
    }
  }

  const SerialChainDescription& description() const { return description_; }
  // Position, velocity and torque bounds, one per joint (infinite: none).
  const Limits& lower() const { return lower_; }
  const Limits& upper() const { return upper_; }
  const Limits& velocity_limit() const { return velocity_; }
  const Limits& effort_limit() const { return effort_; }

  // tau = M(q) ddq + C(q, dq) + G(q) + F(dq), by the recursive Newton-Euler
  // algorithm.
  template <typename T>
  Vec<T> InverseDynamics(const Vec<T>& q, const Vec<T>& dq, const Vec<T>& ddq) const {
    Vec<T> tau = Rnea(PlaceAll(q), &dq, &ddq, true);
    AddJointTerms(dq, &ddq, &tau);
    return tau;
  }

  // The manipulator concept (manipulator.h).
  template <typename T>
  Eigen::Matrix<T, N, N> MassMatrix(const Vec<T>& q) const {
    return Crba(PlaceAll(q));
  }
  template <typename T>
  Vec<T> Coriolis(const Vec<T>& q, const Vec<T>& dq) const {
    return Rnea(PlaceAll(q), &dq, static_cast<const Vec<T>*>(nullptr), false);
  }
  template <typename T>
  Vec<T> Gravity(const Vec<T>& q) const {
    return Rnea(PlaceAll(q), static_cast<const Vec<T>*>(nullptr),
                static_cast<const Vec<T>*>(nullptr), true);
  }
  template <typename T>
  Vec<T> Friction(const Vec<T>& dq) const {
    Vec<T> f = Vec<T>::Zero();
    AddJointTerms(dq, static_cast<const Vec<T>*>(nullptr), &f);
    return f;
  }

  // The model concept (model.h): xdot = (dq, M^{-1} (tau - C - G - F)), with
  // C + G from one RNEA pass. False when M(q) is not positive definite.
  //
  // For T = ceres::Jet<double, K> it does not push the Jets through the CRBA
  // and the Cholesky factorisation: with ddq = FD(q, dq, tau) in doubles and
  // ID the inverse dynamics, ID(q, dq, FD(q, dq, tau)) = tau gives
  //   dFD/d(q, dq) = -M^{-1} dID/d(q, dq),   dFD/dtau = M^{-1},
  // where dID/d(q, dq) comes from InverseDynamicsDerivatives (in doubles,
  // whatever K the caller uses: 21 for the Panda's x and u). The passes share
  // their work: the joints' sines and cosines once, and the derivatives start
  // from the values the bias's RNEA kept. The chain rule then maps the
  // caller's derivative parts. ForwardDynamics is the plain path on any
  // scalar (tests check that the two agree).
  template <typename T>
  bool operator()(const T* x, const T* u, T* xdot) const {
    if constexpr (internal::IsDoubleJet<T>::value) {
      return JetForwardDynamics(x, u, xdot);
    } else {
      return ForwardDynamics(x, u, xdot);
    }
  }

  template <typename T>
  bool ForwardDynamics(const T* x, const T* u, T* xdot) const {
    const Eigen::Map<const Vec<T>> q(x), dq(x + N), tau(u);
    const Vec<T> dqv = dq;
    // The joints' placements (their sines and cosines) once, for both passes.
    const Joints<T> joint = PlaceAll(Vec<T>(q));
    const Vec<T> rhs = tau - Bias(joint, dqv);
    Eigen::Map<Vec<T>> velocity(xdot), acceleration(xdot + N);
    if constexpr (std::is_same<T, double>::value) {
      // As the Jet path solves (the same values).
      internal::SmallCholesky<N> cholesky;
      if (!AllFinite(rhs) || !cholesky.Factor(Crba(joint))) return false;
      Vec<double> ddq = rhs;
      cholesky.SolveInPlace(&ddq);
      if (!ddq.allFinite()) return false;
      acceleration = ddq;
    } else {
      const Eigen::Matrix<T, N, N> M = Crba(joint);
      // LLT does not see a NaN (NaN <= 0 is false): check first.
      if (!AllFinite(M) || !AllFinite(rhs)) return false;
      const Eigen::LLT<Eigen::Matrix<T, N, N>> llt(M);
      if (llt.info() != Eigen::Success) return false;
      acceleration = llt.solve(rhs);
    }
    velocity = dqv;
    return true;
  }

  // d tau / d(q, dq) of InverseDynamics at (q, dq, ddq): the RNEA's
  // forward-mode derivatives written out by hand (each joint's tangents by q_i
  // and dq_i pushed out from joint i and back in), in doubles. Tests check it
  // against the RNEA on Jets.
  void InverseDynamicsDerivatives(const Vec<double>& q, const Vec<double>& dq,
                                  const Vec<double>& ddq,
                                  Eigen::Matrix<double, N, 2 * N>* derivatives) const {
    const Joints<double> joint = PlaceAll(q);
    RneaRecord record;
    Rnea(joint, &dq, static_cast<const Vec<double>*>(nullptr), true, &record);
    AddAccelerations(joint, ddq, &record);
    RneaDerivatives(joint, dq, record, derivatives);
  }

  // d(xdot)/d(x, u) at doubles, as operator() on Jets uses it: rows N..2N-1
  // of [A B] (the velocity rows are [0 I 0]). False when M(q) is not
  // positive definite.
  bool AccelerationJacobian(const double* x, const double* u, Vec<double>* ddq,
                            Eigen::Matrix<double, N, 3 * N>* jacobian) const;

  // Energies (armature included in the kinetic one) and the tip frame in the
  // base frame.
  template <typename T>
  T KineticEnergy(const Vec<T>& q, const Vec<T>& dq) const {
    return T(0.5) * dq.dot(MassMatrix(q) * dq);
  }
  template <typename T>
  T PotentialEnergy(const Vec<T>& q) const;
  template <typename T>
  void TipPose(const Vec<T>& q, Eigen::Matrix<T, 3, 3>* rotation,
               internal::Vec3<T>* position) const;

 private:
  template <typename T>
  using Vec3 = internal::Vec3<T>;

  // Body i's frame in body i-1's: x_parent = R x_child + r, R = E Rz(q) for
  // a revolute joint, E for a prismatic one. R is formed once per joint and
  // call (18 products), and each vector then turns by it in 15 operations.
  template <typename T>
  struct Joint {
    Eigen::Matrix<T, 3, 3> R;
    Vec3<T> r;  // the child's origin in the parent's frame
  };
  template <typename T>
  Joint<T> Place(int i, const T& qi) const {
    using std::cos;
    using std::sin;
    const internal::ChainLink& l = links_[i];
    Joint<T> j;
    if (l.prismatic) {
      j.R = l.rotation.template cast<T>();
      j.r = Vec3<T>(l.translation(0) + l.rotation(0, 2) * qi,
                    l.translation(1) + l.rotation(1, 2) * qi,
                    l.translation(2) + l.rotation(2, 2) * qi);
    } else {
      const T c = cos(qi), s = sin(qi);
      for (int a = 0; a < 3; ++a) {
        j.R(a, 0) = c * l.rotation(a, 0) + s * l.rotation(a, 1);
        j.R(a, 1) = c * l.rotation(a, 1) - s * l.rotation(a, 0);
        j.R(a, 2) = T(l.rotation(a, 2));
      }
      j.r = Vec3<T>(T(l.translation(0)), T(l.translation(1)), T(l.translation(2)));
    }
    return j;
  }
  // All the joints at q: one sine and cosine per joint for a whole call.
  template <typename T>
  using Joints = std::array<Joint<T>, N>;
  template <typename T>
  Joints<T> PlaceAll(const Vec<T>& q) const {
    Joints<T> joint;
    for (int i = 0; i < N; ++i) joint[i] = Place(i, q(i));
    return joint;
  }
  // Parent-frame vector to child frame, and back.
  template <typename T>
  EIGEN_ALWAYS_INLINE Vec3<T> ToChild(const Joint<T>& j, const Vec3<T>& v) const {
    return internal::RotateTransposed(j.R, v);
  }
  template <typename T>
  EIGEN_ALWAYS_INLINE Vec3<T> ToParent(const Joint<T>& j, const Vec3<T>& v) const {
    return internal::Rotate(j.R, v);
  }

  // Each body's frame in the base's, base to tip: visit(i, R_i, p_i); R and p
  // end as the last body's.
  template <typename T, class Visit>
  void WalkBodies(const Vec<T>& q, Eigen::Matrix<T, 3, 3>* R, Vec3<T>* p, Visit&& visit) const;

  // RNEA without the joint terms: the joint forces that give the bodies the
  // acceleration ddq (none when null) at velocity dq (none when null), with
  // gravity or without.
  // The RNEA's values body by body, in doubles, as the derivatives use them
  // (each in the body's frame unless said).
  struct RneaBody {
    Eigen::Vector3d w_p, dw_p;       // the parent's angular velocity and acceleration
                                     // (parent frame)
    Eigen::Vector3d t;               // w_p x r (parent frame)
    Eigen::Vector3d w_in, a_in, dw_in;  // w_p, the origin's acceleration and dw_p,
                                     // before the joint's own terms
    Eigen::Vector3d w, Iw, wh;       // the body's angular velocity, I w, w x h
    Eigen::Vector3d f, n;            // force and moment (about the origin) of the body
                                     // and those beyond it
  };
  using RneaRecord = std::array<RneaBody, N>;

  // The joints are placed at q by PlaceAll. With a record (doubles, dq given)
  // it also keeps the values body by body, for the derivatives.
  template <typename T>
  Vec<T> Rnea(const Joints<T>& joint, const Vec<T>* dq, const Vec<T>* ddq, bool gravity,
              RneaRecord* record = nullptr) const;

  // A record at ddq = 0 (the bias's) made the record at ddq: the RNEA is
  // affine in ddq, and the velocities do not depend on it.
  void AddAccelerations(const Joints<double>& joint, const Vec<double>& ddq,
                        RneaRecord* record) const;

  // The CRBA: M(q), the joints placed at q.
  template <typename T>
  Eigen::Matrix<T, N, N> Crba(const Joints<T>& joint) const;

  // InverseDynamicsDerivatives from the joints placed at q and the RNEA's
  // record at (q, dq, ddq).
  void RneaDerivatives(const Joints<double>& joint, const Vec<double>& dq,
                       const RneaRecord& record, Eigen::Matrix<double, N, 2 * N>* out) const;

  // C + G + F: the torque that holds the chain at zero acceleration.
  template <typename T>
  Vec<T> Bias(const Joints<T>& joint, const Vec<T>& dq, RneaRecord* record = nullptr) const {
    Vec<T> bias = Rnea(joint, &dq, static_cast<const Vec<T>*>(nullptr), true, record);
    AddJointTerms(dq, static_cast<const Vec<T>*>(nullptr), &bias);
    return bias;
  }

  template <typename T>
  void AddJointTerms(const Vec<T>& dq, const Vec<T>* ddq, Vec<T>* tau) const {
    using std::tanh;
    for (int i = 0; i < N; ++i) {
      const internal::ChainLink& l = links_[i];
      if (l.damping != 0.0) (*tau)(i) += l.damping * dq(i);
      if (l.friction != 0.0) {
        (*tau)(i) += l.friction * tanh(dq(i) * (1.0 / friction_velocity_));
      }
      if (ddq != nullptr && l.armature != 0.0) (*tau)(i) += l.armature * (*ddq)(i);
    }
  }

  template <typename Jet>
  bool JetForwardDynamics(const Jet* x, const Jet* u, Jet* xdot) const {
    double xa[2 * N], ua[N];
    for (int i = 0; i < 2 * N; ++i) xa[i] = x[i].a;
    for (int i = 0; i < N; ++i) ua[i] = u[i].a;
    // The chain rule before the solve: M^{-1} ([-dID/d(q, dq), I] [x.v; u.v])
    // solves for K columns, not 3N, and the identity block costs a copy.
    constexpr int K = Jet::DIMENSION;
    Vec<double> ddq;
    RowsOf<K> D;
    const auto chain = [&](const Eigen::Matrix<double, N, 2 * N>& did, RowsOf<K>* rows) {
      for (int i = 0; i < N; ++i) {
        rows->row(i) = u[i].v.transpose();
        for (int j = 0; j < 2 * N; ++j) rows->row(i) -= did(i, j) * x[j].v.transpose();
      }
    };
    if (!SolveAcceleration(xa, ua, &ddq, &D, chain)) return false;
    for (int i = 0; i < N; ++i) {
      xdot[i] = x[N + i];
      xdot[N + i].a = ddq(i);
      xdot[N + i].v = D.row(i).transpose();
    }
    return true;
  }

  // ddq = FD(x, u) and M(q)^{-1} B, where fill(dID/d(q, dq), &B) makes B:
  // the Jacobian's rows or the chain rule's, solved in place.
  // Row-major, for the substitution's row operations (Eigen wants a single
  // column column-major: a Jet of one derivative).
  template <int C>
  using RowsOf = Eigen::Matrix<double, N, C, C == 1 ? Eigen::ColMajor : Eigen::RowMajor>;
  template <int C, class Fill>
  bool SolveAcceleration(const double* x, const double* u, Vec<double>* ddq, RowsOf<C>* rows,
                         Fill&& fill) const;

  SerialChainDescription description_;
  std::array<internal::ChainLink, N> links_;
  Eigen::Matrix3d tip_rotation_;
  Eigen::Vector3d tip_translation_;
  Eigen::Vector3d gravity_;
  double friction_velocity_ = 0.01;
  Limits lower_, upper_, velocity_, effort_;
};

template <int N>
template <typename T>
typename SerialChain<N>::template Vec<T> SerialChain<N>::Rnea(const Joints<T>& joint,
                                                              const Vec<T>* dq,
                                                              const Vec<T>* ddq,
                                                              bool gravity,
                                                              RneaRecord* record) const {
  using internal::Cross;
  constexpr bool kDouble = std::is_same<T, double>::value;
  std::array<Vec3<T>, N> force, moment;
  const Vec3<T> zero = Vec3<T>::Zero();
  // The base: at rest; gravity as an upward acceleration of the base.
  Vec3<T> w = zero, dw = zero, a = zero;
  if (gravity) a = Vec3<T>(T(-gravity_(0)), T(-gravity_(1)), T(-gravity_(2)));
  for (int i = 0; i < N; ++i) {
    const internal::ChainLink& l = links_[i];
    const Joint<T>& j = joint[i];
    // Acceleration of the child's origin, still in the parent's frame.
    Vec3<T> a_parent = a + Cross(dw, j.r);
    const Vec3<T> t = dq != nullptr ? Cross(w, j.r) : zero;
    if (dq != nullptr) a_parent += Cross(w, t);
    const Vec3<T> w_in = ToChild(j, w);
    if constexpr (kDouble) {
      if (record != nullptr) {
        RneaBody& b = (*record)[i];
        b.w_p = w;
        b.dw_p = dw;
        b.t = t;
      }
    }
    a = ToChild(j, a_parent);
    dw = ToChild(j, dw);
    w = w_in;
    if constexpr (kDouble) {
      if (record != nullptr) {
        RneaBody& b = (*record)[i];
        b.w_in = w_in;
        b.a_in = a;
        b.dw_in = dw;
      }
    }
    const T qd = dq != nullptr ? (*dq)(i) : T(0.0);
    const T qdd = ddq != nullptr ? (*ddq)(i) : T(0.0);
    if (l.prismatic) {
      a(2) += qdd;
      if (dq != nullptr) {  // 2 w x (z qd)
        a(0) += 2.0 * w(1) * qd;
        a(1) -= 2.0 * w(0) * qd;
      }
    } else {
      dw(2) += qdd;
      if (dq != nullptr) {  // w_in x (z qd)
        dw(0) += w_in(1) * qd;
        dw(1) -= w_in(0) * qd;
        w(2) += qd;
      }
    }
    // The body's inertial force and its moment about the body's origin.
    const Vec3<T> Iw = internal::Rotate(l.inertia, w);
    const Vec3<T> Idw = internal::Rotate(l.inertia, dw);
    force[i] = l.mass * a + Cross(dw, l.first_moment);
    moment[i] = Idw + Cross(l.first_moment, a);
    if (dq != nullptr) {
      const Vec3<T> wh = Cross(w, l.first_moment);
      force[i] += Cross(w, wh);
      moment[i] += Cross(w, Iw);
      if constexpr (kDouble) {
        if (record != nullptr) {
          RneaBody& b = (*record)[i];
          b.w = w;
          b.Iw = Iw;
          b.wh = wh;
        }
      }
    }
  }
  Vec<T> tau;
  for (int i = N - 1; i >= 0; --i) {
    tau(i) = links_[i].prismatic ? force[i](2) : moment[i](2);
    if constexpr (kDouble) {
      if (record != nullptr) {
        (*record)[i].f = force[i];
        (*record)[i].n = moment[i];
      }
    }
    if (i > 0) {
      const Vec3<T> f = ToParent(joint[i], force[i]);
      force[i - 1] += f;
      moment[i - 1] += ToParent(joint[i], moment[i]) + Cross(joint[i].r, f);
    }
  }
  return tau;
}

template <int N>
template <typename T>
Eigen::Matrix<T, N, N> SerialChain<N>::Crba(const Joints<T>& joint) const {
  using internal::Cross;
  using Mat3 = Eigen::Matrix<T, 3, 3>;
  // Composite bodies, each in its own frame: mass, first moment, inertia about
  // the origin.
  std::array<T, N> mass;
  std::array<Vec3<T>, N> h;
  std::array<Mat3, N> inertia;
  for (int i = 0; i < N; ++i) {
    mass[i] = T(links_[i].mass);
    h[i] = links_[i].first_moment.template cast<T>();
    inertia[i] = links_[i].inertia.template cast<T>();
  }
  for (int i = N - 1; i > 0; --i) {
    const Joint<T>& j = joint[i];
    const Vec3<T> hp = ToParent(j, h[i]);
    // R I R^T, column by column of R I^T = R I (I symmetric).
    Mat3 RI, RIRt;
    for (int c = 0; c < 3; ++c) RI.col(c) = ToParent(j, Vec3<T>(inertia[i].col(c)));
    for (int r = 0; r < 3; ++r) RIRt.col(r) = ToParent(j, Vec3<T>(RI.row(r).transpose()));
    // Shift to the parent's origin: - m [r]x[r]x - [r]x[h]x - [h]x[r]x.
    const Vec3<T>& r = j.r;
    const T rr = r.dot(r), rh = r.dot(hp);
    for (int a = 0; a < 3; ++a) {
      for (int b = 0; b < 3; ++b) {
        T shift = -mass[i] * r(a) * r(b) - r(a) * hp(b) - hp(a) * r(b);
        if (a == b) shift += mass[i] * rr + 2.0 * rh;
        inertia[i - 1](a, b) += RIRt(a, b) + shift;
      }
    }
    h[i - 1] += hp + mass[i] * r;
    mass[i - 1] += mass[i];
  }
  Eigen::Matrix<T, N, N> M;
  for (int i = 0; i < N; ++i) {
    // The force and moment (about body i's origin) that give the composite
    // body i a unit acceleration of joint i.
    Vec3<T> f, n;
    if (links_[i].prismatic) {
      f = Vec3<T>(T(0.0), T(0.0), mass[i]);
      n = Vec3<T>(h[i](1), -h[i](0), T(0.0));
    } else {
      f = Vec3<T>(-h[i](1), h[i](0), T(0.0));
      n = inertia[i].col(2);
    }
    M(i, i) = (links_[i].prismatic ? f(2) : n(2)) + links_[i].armature;
    for (int k = i; k > 0; --k) {
      const Vec3<T> fp = ToParent(joint[k], f);
      n = ToParent(joint[k], n) + Cross(joint[k].r, fp);
      f = fp;
      M(k - 1, i) = links_[k - 1].prismatic ? f(2) : n(2);
      M(i, k - 1) = M(k - 1, i);
    }
  }
  return M;
}

template <int N>
void SerialChain<N>::AddAccelerations(const Joints<double>& joint, const Vec<double>& ddq,
                                      RneaRecord* record) const {
  using V = Eigen::Vector3d;
  // What ddq adds: a pass with no velocity and no gravity, out then in.
  std::array<V, N> df, dn;
  V ddw = V::Zero(), da = V::Zero();  // added to the parent's dw and a
  for (int i = 0; i < N; ++i) {
    const internal::ChainLink& l = links_[i];
    RneaBody& b = (*record)[i];
    const V dap = da + ddw.cross(joint[i].r);
    b.dw_p += ddw;
    da = joint[i].R.transpose() * dap;
    ddw = joint[i].R.transpose() * ddw;
    b.a_in += da;
    b.dw_in += ddw;
    if (l.prismatic) {
      da(2) += ddq(i);
    } else {
      ddw(2) += ddq(i);
    }
    df[i] = l.mass * da + ddw.cross(l.first_moment);
    dn[i] = l.inertia * ddw + l.first_moment.cross(da);
  }
  for (int i = N - 1; i >= 0; --i) {
    RneaBody& b = (*record)[i];
    b.f += df[i];
    b.n += dn[i];
    if (i == 0) break;
    const V f = joint[i].R * df[i];
    df[i - 1] += f;
    dn[i - 1] += joint[i].R * dn[i] + joint[i].r.cross(f);
  }
}

// The RNEA's forward-mode derivatives joint by joint, from its values: the
// tangents of (w, dw, a) by q_k and dq_k start at joint k (the bodies before
// it do not move with them), go out to the tip and come back in as tangents of
// the forces. The bodies before joint k cost nothing on the way out.
template <int N>
void SerialChain<N>::RneaDerivatives(const Joints<double>& joint, const Vec<double>& dq,
                                     const RneaRecord& body,
                                     Eigen::Matrix<double, N, 2 * N>* out) const {
  using V = Eigen::Vector3d;
  using P = internal::TangentPair;
  using internal::CrossEach;
  using internal::RotateEach;
  using internal::RotateTransposedEach;
  using internal::TurnedEach;
  using internal::TurnedZ;
  std::array<P, N> dforce, dmoment;  // each body's own force and moment tangents
  for (int k = 0; k < N; ++k) {
    const internal::ChainLink& lk = links_[k];
    const RneaBody& bk = body[k];
    // Joint k's own step: the tangents of body k's w, dw, a.
    P tw = P::Zero(), tdw = P::Zero(), ta = P::Zero();
    if (lk.prismatic) {
      // By q: the origin slides along E z, d ap = dw_p x Ez + w_p x (w_p x Ez).
      const V ez = lk.rotation.col(2);
      ta.SetColumn(0, joint[k].R.transpose() *
                          (bk.dw_p.cross(ez) + bk.w_p.cross(bk.w_p.cross(ez))));
      // By dq: 2 w x z qd.
      ta.SetColumn(1, 2.0 * TurnedZ(bk.w_in));
    } else {
      // By q: the turn; then the joint's w_in x z qd moves with w_in.
      tw.SetColumn(0, TurnedZ(bk.w_in));
      ta.SetColumn(0, TurnedZ(bk.a_in));
      tdw.SetColumn(0, TurnedZ(bk.dw_in) + dq(k) * TurnedZ(tw.Column(0)));
      // By dq: w_in x z qd, and w(2) += qd.
      tdw.SetColumn(1, TurnedZ(bk.w_in));
      tw(2, 1) = 1.0;
    }
    for (int i = k; i < N; ++i) {
      const internal::ChainLink& l = links_[i];
      const RneaBody& b = body[i];
      if (i > k) {  // through joint i, which does not move with q_k or dq_k
        const V& r = joint[i].r;
        const P tap = ta - CrossEach(r, tdw) - CrossEach(b.t, tw) - CrossEach(b.w_p, CrossEach(r, tw));
        const P tw_in = RotateTransposedEach(joint[i].R, tw);
        ta = RotateTransposedEach(joint[i].R, tap);
        tdw = RotateTransposedEach(joint[i].R, tdw);
        if (l.prismatic) {
          ta += (2.0 * dq(i)) * TurnedEach(tw_in);
        } else {
          tdw += dq(i) * TurnedEach(tw_in);
        }
        tw = tw_in;
      }
      const V& h = l.first_moment;
      dforce[i] = l.mass * ta - CrossEach(h, tdw) - CrossEach(b.wh, tw) - CrossEach(b.w, CrossEach(h, tw));
      dmoment[i] = RotateEach(l.inertia, tdw) + CrossEach(h, ta) - CrossEach(b.Iw, tw) +
                   CrossEach(b.w, RotateEach(l.inertia, tw));
    }
    // In: the tangents of the forces on body i and those beyond it.
    P F = P::Zero(), M = P::Zero();
    for (int i = N - 1; i >= 0; --i) {
      const internal::ChainLink& l = links_[i];
      if (i >= k) {
        F += dforce[i];
        M += dmoment[i];
      }
      const P& row_source = l.prismatic ? F : M;
      (*out)(i, k) = row_source(2, 0);
      (*out)(i, N + k) = row_source(2, 1);
      if (i == 0) break;
      const RneaBody& b = body[i];
      if (i == k && !l.prismatic) {  // by q_i: d(R v)/dq_i = R (z x v)
        F.AddToColumn(0, -TurnedZ(b.f));
        M.AddToColumn(0, -TurnedZ(b.n));
      }
      F = RotateEach(joint[i].R, F);
      M = RotateEach(joint[i].R, M) + CrossEach(joint[i].r, F);
      if (i == k && l.prismatic) {  // by q_i: r moves along E z
        M.AddToColumn(0, l.rotation.col(2).cross(joint[i].R * b.f));
      }
    }
  }
  // The joints' own terms: damping and smoothed Coulomb friction.
  for (int i = 0; i < N; ++i) {
    const internal::ChainLink& l = links_[i];
    if (l.damping != 0.0) (*out)(i, N + i) += l.damping;
    if (l.friction != 0.0) {
      const double th = std::tanh(dq(i) / friction_velocity_);
      (*out)(i, N + i) += l.friction * (1.0 - th * th) / friction_velocity_;
    }
  }
}

template <int N>
template <int C, class Fill>
bool SerialChain<N>::SolveAcceleration(const double* x, const double* u, Vec<double>* ddq,
                                       RowsOf<C>* rows, Fill&& fill) const {
  const Eigen::Map<const Vec<double>> q(x), dq(x + N), tau(u);
  const Vec<double> dqv = dq;
  // The same arithmetic as ForwardDynamics<double> for ddq (the same values),
  // the joints placed once for the bias, the CRBA and the derivatives.
  const Joints<double> joint = PlaceAll(Vec<double>(q));
  // The bias's RNEA keeps its values; ddq's share is added to them once known.
  RneaRecord record;
  const Vec<double> rhs = tau - Bias(joint, dqv, &record);
  internal::SmallCholesky<N> cholesky;
  if (!rhs.allFinite() || !cholesky.Factor(Crba(joint))) return false;
  *ddq = rhs;
  cholesky.SolveInPlace(ddq);
  AddAccelerations(joint, *ddq, &record);
  Eigen::Matrix<double, N, 2 * N> did;
  RneaDerivatives(joint, dqv, record, &did);
  fill(did, rows);
  cholesky.SolveInPlace(rows);
  return ddq->allFinite() && rows->allFinite();
}

template <int N>
bool SerialChain<N>::AccelerationJacobian(const double* x, const double* u, Vec<double>* ddq,
                                          Eigen::Matrix<double, N, 3 * N>* jacobian) const {
  // J = M^{-1} [-dID/d(q, dq), I].
  RowsOf<3 * N> J;
  if (!SolveAcceleration(x, u, ddq, &J,
                         [](const Eigen::Matrix<double, N, 2 * N>& did, RowsOf<3 * N>* rows) {
                           rows->template leftCols<2 * N>() = -did;
                           rows->template rightCols<N>().setIdentity();
                         })) {
    return false;
  }
  *jacobian = J;
  return true;
}

template <int N>
template <typename T, class Visit>
void SerialChain<N>::WalkBodies(const Vec<T>& q, Eigen::Matrix<T, 3, 3>* R, Vec3<T>* p,
                                Visit&& visit) const {
  R->setIdentity();
  p->setZero();
  for (int i = 0; i < N; ++i) {
    const Joint<T> j = Place(i, q(i));
    *p += *R * j.r;
    *R = (*R * j.R).eval();
    visit(i, *R, *p);
  }
}

template <int N>
template <typename T>
void SerialChain<N>::TipPose(const Vec<T>& q, Eigen::Matrix<T, 3, 3>* rotation,
                             Vec3<T>* position) const {
  Eigen::Matrix<T, 3, 3> R;
  Vec3<T> p;
  WalkBodies(q, &R, &p, [](int, const Eigen::Matrix<T, 3, 3>&, const Vec3<T>&) {});
  *position = p + R * tip_translation_.template cast<T>();
  *rotation = R * tip_rotation_.template cast<T>();
}

template <int N>
template <typename T>
T SerialChain<N>::PotentialEnergy(const Vec<T>& q) const {
  Eigen::Matrix<T, 3, 3> R;
  Vec3<T> p;
  T energy(0.0);
  WalkBodies(q, &R, &p, [&](int i, const Eigen::Matrix<T, 3, 3>& Ri, const Vec3<T>& pi) {
    // - g . (m p + R h): the body's first moment about the base origin.
    const Vec3<T> moment = links_[i].mass * pi + Ri * links_[i].first_moment.template cast<T>();
    energy -= gravity_.template cast<T>().dot(moment);
  });
  return energy;
}

}  // namespace nmpc

#endif  // NMPC_MODEL_SERIAL_CHAIN_H_
