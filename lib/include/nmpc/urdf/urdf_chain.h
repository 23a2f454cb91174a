// A serial chain read from a URDF file (urdfdom 3.0, Debian's
// liburdfdom-dev): target nmpc::urdf, find_package component `urdf`.
//
//   nmpc::UrdfChainOptions options;
//   options.tip = "panda_link8";
//   nmpc::SerialChain<7> panda = nmpc::LoadUrdfChain<7>("urdf/panda.urdf", options);
//
// The chain runs from options.base (the file's root link when empty) to
// options.tip through revolute, continuous, prismatic and fixed joints. Each
// moving joint carries its child link and every link fixed to it (through
// fixed joints, on or off the path); the links behind a moving joint off the
// path (the joint's child and all below it) are left out, mass included, and
// listed in UrdfChain::left_out. A <mimic> joint on the path is refused. From the file: masses,
// inertias and centre-of-mass frames, joint origins and axes,
// <dynamics damping friction>, <limit effort velocity lower upper>. Not in a
// URDF, so from the options: gravity and an armature per joint.
//
// Bad input (a file that does not parse, a tip or base that is not a link, a
// chain that does not reach the tip, a floating or planar joint on it, a
// value that is not finite or not physical, a joint count other than N)
// throws std::runtime_error whose message names the file and the element;
// nothing is returned half-read. Parsing is serialised by a mutex, and while a
// file is parsed console_bridge's output handler (process-wide) is the
// reader's: messages another thread logs meanwhile go to that file's error.
#ifndef NMPC_URDF_URDF_CHAIN_H_
#define NMPC_URDF_URDF_CHAIN_H_

#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "nmpc/model/serial_chain.h"

namespace nmpc {

struct UrdfChainOptions {
  std::string base;  // the chain's fixed base link; empty: the file's root link
  std::string tip;   // the end-effector link (required)
  // Gravity in the base link's frame, m / s^2 (URDF has no gravity).
  Eigen::Vector3d gravity = Eigen::Vector3d(0.0, 0.0, -9.81);
  // Rotor inertia per moving joint, kg m^2 (URDF has none): empty for none,
  // else one value per moving joint, base to tip.
  std::vector<double> armature;
  // Coulomb friction's smoothing velocity (SerialChainDescription).
  double friction_velocity = 0.01;

  bool IsValid(std::string* why) const;
};

struct UrdfChain {
  SerialChainDescription description;
  std::vector<std::string> left_out;  // every link behind a moving joint off the path
};

// Reads a file / parses a string (`source` names it in messages).
UrdfChain ReadUrdfChain(const std::string& path, const UrdfChainOptions& options);
UrdfChain ParseUrdfChain(const std::string& xml, const std::string& source,
                         const UrdfChainOptions& options);

// The chain as a model with N joints; throws std::runtime_error naming the
// file when the chain has another number of moving joints.
template <int N>
SerialChain<N> LoadUrdfChain(const std::string& path, const UrdfChainOptions& options) {
  UrdfChain chain = ReadUrdfChain(path, options);
  const int n = static_cast<int>(chain.description.joints.size());
  if (n != N) {
    std::string names;
    for (const ChainJoint& j : chain.description.joints) {
      names += (names.empty() ? "" : ", ") + j.name;
    }
    throw std::runtime_error(path + ": the chain from '" + chain.description.base +
                             "' to '" + chain.description.tip + "' has " +
                             std::to_string(n) + " moving joints (" + names +
                             "), the model was declared with " + std::to_string(N));
  }
  try {
    return SerialChain<N>(chain.description);
  } catch (const std::invalid_argument& e) {  // e.g. a joint that moves no mass
    throw std::runtime_error(path + ": " + e.what());
  }
}

}  // namespace nmpc

#endif  // NMPC_URDF_URDF_CHAIN_H_
