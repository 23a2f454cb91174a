#include "nmpc/model/serial_chain.h"

#include <sstream>

#include <Eigen/Eigenvalues>

#include "common/check.h"

namespace nmpc {
namespace {

bool AllFiniteDouble(const Eigen::MatrixXd& m) { return m.allFinite(); }

// A rotation whose third column is the unit vector a.
Eigen::Matrix3d FrameWithZAlong(const Eigen::Vector3d& a) {
  if ((a - Eigen::Vector3d::UnitZ()).norm() < 1e-15) return Eigen::Matrix3d::Identity();
  if ((a + Eigen::Vector3d::UnitZ()).norm() < 1e-15) {
    return Eigen::Vector3d(1.0, -1.0, -1.0).asDiagonal();  // half a turn about x
  }
  // x' along the component of the base axis least aligned with a.
  Eigen::Index k;
  a.cwiseAbs().minCoeff(&k);
  const Eigen::Vector3d x = (Eigen::Vector3d::Unit(k) - a(k) * a).normalized();
  Eigen::Matrix3d A;
  A.col(0) = x;
  A.col(1) = a.cross(x);
  A.col(2) = a;
  return A;
}

std::string JointField(const ChainJoint& j, std::size_t i, const char* field) {
  return "joint " + std::to_string(i + 1) + " ('" + j.name + "') " + field;
}

bool CheckJoint(const ChainJoint& j, std::size_t i, std::string* why) {
  using internal::Fail;
  const auto bad = [&](const char* field, const std::string& what) {
    return Fail(why, JointField(j, i, field) + " " + what);
  };
  if (!AllFiniteDouble(j.rotation) || !AllFiniteDouble(j.translation) ||
      !AllFiniteDouble(j.axis)) {
    return bad("origin/axis", "has a value that is not finite");
  }
  if ((j.rotation.transpose() * j.rotation - Eigen::Matrix3d::Identity()).norm() > 1e-9 ||
      j.rotation.determinant() < 0.0) {
    return bad("rotation", "is not a rotation (orthonormal, determinant +1)");
  }
  if (!(j.axis.norm() > 1e-12)) return bad("axis", "is zero");
  if (!std::isfinite(j.mass) || j.mass < 0.0) {
    return bad("mass", "= " + std::to_string(j.mass) + " must be finite and >= 0");
  }
  if (!AllFiniteDouble(j.com) || !AllFiniteDouble(j.inertia)) {
    return bad("inertia", "has a value that is not finite");
  }
  if (j.mass > 0.0 || j.inertia.norm() > 0.0) {
    const std::string problem = internal::RigidBodyInertiaProblem(j.inertia);
    if (!problem.empty()) return bad("inertia", problem);
  }
  for (const auto& [field, value] : {std::pair<const char*, double>{"damping", j.damping},
                                     {"friction", j.friction},
                                     {"armature", j.armature}}) {
    if (!std::isfinite(value) || value < 0.0) {
      return bad(field, "= " + std::to_string(value) + " must be finite and >= 0");
    }
  }
  if (std::isnan(j.lower) || std::isnan(j.upper) || !(j.lower <= j.upper)) {
    return bad("limit", "lower > upper (or not a number)");
  }
  if (!(j.velocity > 0.0)) return bad("velocity limit", "must be > 0");
  if (!(j.effort > 0.0)) return bad("effort limit", "must be > 0");
  return true;
}

}  // namespace

bool SerialChainDescription::IsValid(std::string* why) const {
  using internal::Fail;
  if (joints.empty()) return Fail(why, "the chain has no moving joint");
  if (!gravity.allFinite()) return Fail(why, "gravity is not finite");
  if (!tip_rotation.allFinite() || !tip_translation.allFinite() ||
      (tip_rotation.transpose() * tip_rotation - Eigen::Matrix3d::Identity()).norm() > 1e-9 ||
      tip_rotation.determinant() < 0.0) {
    return Fail(why, "the tip frame is not a finite rigid transform");
  }
  // Its reciprocal scales dq inside tanh: it must stay finite.
  if (!(std::isfinite(friction_velocity) && friction_velocity >= 1e-9)) {
    return Fail(why, internal::Describe("friction_velocity", friction_velocity) +
                         " must be finite and >= 1e-9");
  }
  for (std::size_t i = 0; i < joints.size(); ++i) {
    if (!CheckJoint(joints[i], i, why)) return false;
  }
  return true;
}

SerialChainDescription SerialChainDescription::Scaled(double delta) const {
  if (!std::isfinite(delta) || 1.0 + delta <= 0.0) {
    throw std::invalid_argument(internal::Describe("mismatch delta", delta) +
                                " must be finite and > -1");
  }
  const double s = 1.0 + delta;
  SerialChainDescription d = *this;
  for (ChainJoint& j : d.joints) {
    j.mass *= s;
    j.com *= s;
    j.inertia *= s;
    j.damping *= s;
    j.friction *= s;
    j.armature *= s;
  }
  return d;
}

namespace internal {

std::string RigidBodyInertiaProblem(const Eigen::Matrix3d& I) {
  std::ostringstream s;
  if ((I - I.transpose()).norm() > 1e-12 * (1.0 + I.norm())) return "is not symmetric";
  const Eigen::Vector3d e =
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(I, Eigen::EigenvaluesOnly).eigenvalues();
  if (!(e(0) > 0.0)) {
    s << "is not positive definite (eigenvalues " << e.transpose() << ")";
  } else if (e(0) + e(1) < e(2) * (1.0 - 1e-9)) {
    s << "is not a rigid body's: its principal moments " << e.transpose()
      << " break the triangle inequality I_a + I_b >= I_c";
  }
  return s.str();
}

std::vector<ChainLink> CompileChain(const SerialChainDescription& d,
                                    Eigen::Matrix3d* tip_rotation,
                                    Eigen::Vector3d* tip_translation) {
  std::string why;
  if (!d.IsValid(&why)) throw std::invalid_argument("SerialChainDescription: " + why);
  std::vector<ChainLink> links(d.joints.size());
  // Each body's frame is its link frame turned by A (A e_z = axis): vectors
  // in link coordinates become A^T v.
  Eigen::Matrix3d previous = Eigen::Matrix3d::Identity();  // the base is not turned
  for (std::size_t i = 0; i < d.joints.size(); ++i) {
    const ChainJoint& j = d.joints[i];
    const Eigen::Matrix3d A = FrameWithZAlong(j.axis.normalized());
    ChainLink& l = links[i];
    l.rotation = previous.transpose() * j.rotation * A;
    l.translation = previous.transpose() * j.translation;
    l.prismatic = j.type == ChainJoint::Type::kPrismatic;
    l.mass = j.mass;
    const Eigen::Vector3d c = A.transpose() * j.com;
    l.first_moment = j.mass * c;
    l.inertia = A.transpose() * j.inertia * A +
                j.mass * (c.squaredNorm() * Eigen::Matrix3d::Identity() - c * c.transpose());
    l.damping = j.damping;
    l.friction = j.friction;
    l.armature = j.armature;
    previous = A;
  }
  *tip_rotation = previous.transpose() * d.tip_rotation;
  *tip_translation = previous.transpose() * d.tip_translation;
  return links;
}

}  // namespace internal
}  // namespace nmpc
