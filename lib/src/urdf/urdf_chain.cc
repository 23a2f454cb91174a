#include "nmpc/urdf/urdf_chain.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <mutex>
#include <set>
#include <sstream>

#include <Eigen/Geometry>
#include <console_bridge/console.h>
#include <urdf_parser/urdf_parser.h>

namespace nmpc {
namespace {

// A rigid transform: x_parent = R x_child + t.
struct Transform {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  Transform operator*(const Transform& o) const { return {R * o.R, R * o.t + t}; }
};

// A rigid body: mass, centre of mass and inertia about it, in some frame.
struct Body {
  double mass = 0.0;
  Eigen::Vector3d com = Eigen::Vector3d::Zero();
  Eigen::Matrix3d inertia = Eigen::Matrix3d::Zero();

  // Adds b, given in a frame placed at X in this body's frame.
  void Add(const Body& b, const Transform& X) {
    if (b.mass == 0.0 && b.inertia.isZero(0.0)) return;
    const Eigen::Vector3d cb = X.R * b.com + X.t;
    const Eigen::Matrix3d Ib = X.R * b.inertia * X.R.transpose();
    const double m = mass + b.mass;
    const Eigen::Vector3d c = m > 0.0 ? ((mass * com + b.mass * cb) / m).eval() : com;
    const auto shift = [](double mk, const Eigen::Vector3d& d) {
      return (mk * (d.squaredNorm() * Eigen::Matrix3d::Identity() - d * d.transpose())).eval();
    };
    inertia = inertia + shift(mass, com - c) + Ib + shift(b.mass, cb - c);
    mass = m;
    com = c;
  }
};

class Reader {
 public:
  Reader(const std::string& source, const UrdfChainOptions& options)
      : source_(source), options_(options) {}

  [[noreturn]] void Fail(const std::string& what) const {
    throw std::runtime_error(source_ + ": " + what);
  }

  Transform Pose(const urdf::Pose& p, const std::string& where) const {
    const double v[] = {p.position.x, p.position.y, p.position.z,
                        p.rotation.x, p.rotation.y, p.rotation.z, p.rotation.w};
    for (double x : v) {
      if (!std::isfinite(x)) Fail(where + " <origin> has a value that is not finite");
    }
    Transform X;
    X.R = Eigen::Quaterniond(p.rotation.w, p.rotation.x, p.rotation.y, p.rotation.z)
              .normalized()
              .toRotationMatrix();
    X.t = Eigen::Vector3d(p.position.x, p.position.y, p.position.z);
    return X;
  }

  // The link's own body in its frame; none without <inertial>.
  Body LinkBody(const urdf::Link& link) const {
    Body b;
    if (!link.inertial) return b;
    const urdf::Inertial& in = *link.inertial;
    const std::string where = "link '" + link.name + "' <inertial>";
    if (!std::isfinite(in.mass) || in.mass < 0.0) {
      std::ostringstream s;
      s << where << " <mass value=\"" << in.mass << "\"> must be finite and >= 0";
      Fail(s.str());
    }
    Eigen::Matrix3d I;
    I << in.ixx, in.ixy, in.ixz, in.ixy, in.iyy, in.iyz, in.ixz, in.iyz, in.izz;
    if (!I.allFinite()) Fail(where + " <inertia> has a value that is not finite");
    if (in.mass > 0.0 || !I.isZero(0.0)) {
      const std::string problem = internal::RigidBodyInertiaProblem(I);
      if (!problem.empty()) Fail(where + " <inertia> " + problem);
      if (!(in.mass > 0.0)) Fail(where + " has an inertia but no mass");
    }
    const Transform X = Pose(in.origin, where);
    b.mass = in.mass;
    b.com = X.t;
    b.inertia = X.R * I * X.R.transpose();
    return b;
  }

  // Adds to *body (in the frame `link` sits at, X) every link fixed to
  // `link` except through `skip`; records the links behind moving joints.
  void AddFixedChildren(const urdf::ModelInterface& model, const urdf::Link& link,
                        const urdf::Joint* skip, const Transform& X, Body* body,
                        std::vector<std::string>* left_out) const {
    Visit(link);
    for (const urdf::JointSharedPtr& j : link.child_joints) {
      if (j.get() == skip) continue;
      const urdf::LinkConstSharedPtr child = model.getLink(j->child_link_name);
      if (!child) Fail("joint '" + j->name + "' names a child link that does not exist");
      if (j->type == urdf::Joint::FIXED) {
        const Transform Xc = X * Pose(j->parent_to_joint_origin_transform, "joint '" + j->name + "'");
        body->Add(LinkBody(*child), Xc);
        AddFixedChildren(model, *child, nullptr, Xc, body, left_out);
      } else {
        LeaveOut(model, *child, left_out);
      }
    }
  }

  // The link and everything below it, left out of the model.
  void LeaveOut(const urdf::ModelInterface& model, const urdf::Link& link,
                std::vector<std::string>* left_out) const {
    Visit(link);
    left_out->push_back(link.name);
    for (const urdf::JointSharedPtr& j : link.child_joints) {
      const urdf::LinkConstSharedPtr child = model.getLink(j->child_link_name);
      if (!child) Fail("joint '" + j->name + "' names a child link that does not exist");
      LeaveOut(model, *child, left_out);
    }
  }

  // A link reached twice below the base: a loop (urdfdom finds the root
  // elsewhere and lets a cycle of joints through).
  void Visit(const urdf::Link& link) const {
    if (!visited_.insert(&link).second) {
      Fail("the tree has a loop through link '" + link.name + "'");
    }
  }

  ChainJoint MovingJoint(const urdf::Joint& j, const Transform& X) const {
    const std::string where = "joint '" + j.name + "'";
    ChainJoint c;
    c.name = j.name;
    c.type = j.type == urdf::Joint::PRISMATIC ? ChainJoint::Type::kPrismatic
                                               : ChainJoint::Type::kRevolute;
    c.rotation = X.R;
    c.translation = X.t;
    if (j.mimic) {
      Fail(where + " has <mimic>: a serial chain's joints move independently (give the "
           "mimicked joint's motion in your own model)");
    }
    const Eigen::Vector3d axis(j.axis.x, j.axis.y, j.axis.z);
    const double norm = axis.stableNorm();
    if (!axis.allFinite() || !std::isfinite(norm) || !(norm > 1e-12)) {
      Fail(where + " <axis> must be a finite, non-zero vector");
    }
    c.axis = axis / norm;
    if (j.dynamics) {
      c.damping = j.dynamics->damping;
      c.friction = j.dynamics->friction;
      if (!std::isfinite(c.damping) || c.damping < 0.0) {
        Fail(where + " <dynamics damping> must be finite and >= 0");
      }
      if (!std::isfinite(c.friction) || c.friction < 0.0) {
        Fail(where + " <dynamics friction> must be finite and >= 0");
      }
    }
    if (j.limits) {
      const urdf::JointLimits& l = *j.limits;
      if (j.type != urdf::Joint::CONTINUOUS) {
        if (!std::isfinite(l.lower) || !std::isfinite(l.upper) || !(l.lower <= l.upper)) {
          Fail(where + " <limit lower upper> must be finite with lower <= upper");
        }
        c.lower = l.lower;
        c.upper = l.upper;
      }
      if (!(l.effort > 0.0)) Fail(where + " <limit effort> must be > 0");
      if (!(l.velocity > 0.0)) Fail(where + " <limit velocity> must be > 0");
      c.effort = l.effort;
      c.velocity = l.velocity;
    } else if (j.type != urdf::Joint::CONTINUOUS) {
      Fail(where + " has no <limit> (a revolute or prismatic joint needs one)");
    }
    return c;
  }

  UrdfChain Read(const urdf::ModelInterface& model) const {
    // urdfdom gives each link the last joint that names it as a child: a link
    // with two parents (a loop) must be caught here.
    std::map<std::string, std::string> parent_of;
    for (const auto& [name, joint] : model.joints_) {
      const auto [it, inserted] = parent_of.emplace(joint->child_link_name, name);
      if (!inserted) {
        Fail("link '" + joint->child_link_name + "' is the child of two joints ('" +
             it->second + "' and '" + name + "'): a loop or a second parent, and a URDF is a "
             "tree");
      }
    }
    if (options_.tip.empty()) Fail("no tip link given (UrdfChainOptions::tip)");
    const urdf::LinkConstSharedPtr tip = model.getLink(options_.tip);
    if (!tip) Fail("there is no link '" + options_.tip + "' (the tip)");
    const urdf::LinkConstSharedPtr base =
        options_.base.empty() ? model.getRoot() : model.getLink(options_.base);
    if (!base) Fail("there is no link '" + options_.base + "' (the base)");

    // The joints from the base to the tip.
    std::vector<urdf::JointConstSharedPtr> path;
    for (urdf::LinkConstSharedPtr link = tip; link != base;) {
      if (!link->parent_joint) {
        Fail("the chain does not reach the tip: link '" + base->name +
             "' is not an ancestor of link '" + tip->name + "'");
      }
      path.push_back(link->parent_joint);
      link = model.getLink(link->parent_joint->parent_link_name);
      if (!link) Fail("joint '" + path.back()->name + "' names a parent that does not exist");
      if (path.size() > 100000) Fail("the tree has a loop above link '" + tip->name + "'");
    }
    std::reverse(path.begin(), path.end());

    UrdfChain out;
    SerialChainDescription& d = out.description;
    d.base = base->name;
    d.tip = tip->name;
    d.gravity = options_.gravity;
    d.friction_velocity = options_.friction_velocity;
    Body discarded;  // what is fixed to the base
    Body* body = &discarded;
    std::vector<Body> bodies;
    bodies.reserve(path.size());
    Transform X;  // the current link in the current body's frame
    AddFixedChildren(model, *base, path.empty() ? nullptr : path.front().get(), X, body,
                     &out.left_out);
    for (std::size_t k = 0; k < path.size(); ++k) {
      const urdf::Joint& j = *path[k];
      const urdf::LinkConstSharedPtr link = model.getLink(j.child_link_name);
      const urdf::Joint* next = k + 1 < path.size() ? path[k + 1].get() : nullptr;
      const Transform origin = Pose(j.parent_to_joint_origin_transform, "joint '" + j.name + "'");
      switch (j.type) {
        case urdf::Joint::FIXED:
          X = X * origin;
          break;
        case urdf::Joint::REVOLUTE:
        case urdf::Joint::CONTINUOUS:
        case urdf::Joint::PRISMATIC:
          d.joints.push_back(MovingJoint(j, X * origin));
          bodies.emplace_back();
          body = &bodies.back();
          X = Transform();
          break;
        default:
          Fail("joint '" + j.name + "' is floating, planar or of no known type: a serial "
               "chain takes revolute, continuous, prismatic and fixed joints");
      }
      body->Add(LinkBody(*link), X);
      AddFixedChildren(model, *link, next, X, body, &out.left_out);
    }
    if (d.joints.empty()) {
      Fail("the chain from '" + d.base + "' to '" + d.tip + "' has no moving joint");
    }
    if (!options_.armature.empty() && options_.armature.size() != d.joints.size()) {
      Fail("UrdfChainOptions::armature has " + std::to_string(options_.armature.size()) +
           " values, the chain has " + std::to_string(d.joints.size()) + " moving joints");
    }
    for (std::size_t i = 0; i < d.joints.size(); ++i) {
      d.joints[i].mass = bodies[i].mass;
      d.joints[i].com = bodies[i].com;
      d.joints[i].inertia = 0.5 * (bodies[i].inertia + bodies[i].inertia.transpose());
      if (!options_.armature.empty()) d.joints[i].armature = options_.armature[i];
    }
    d.tip_rotation = X.R;
    d.tip_translation = X.t;
    std::string why;
    if (!d.IsValid(&why)) Fail(why);
    return out;
  }

 private:
  std::string source_;
  UrdfChainOptions options_;
  mutable std::set<const urdf::Link*> visited_;
};

// urdfdom reports through console_bridge; keep its messages for the error.
class Capture : public console_bridge::OutputHandler {
 public:
  void log(const std::string& text, console_bridge::LogLevel level, const char*,
           int) override {
    if (level >= console_bridge::CONSOLE_BRIDGE_LOG_ERROR) {
      messages_ += (messages_.empty() ? "" : "; ") + text;
    }
  }
  const std::string& messages() const { return messages_; }

 private:
  std::string messages_;
};

// urdfdom's links hold their children by shared_ptr: a file with a loop (a
// link that is its own descendant) makes a cycle that would never be freed.
// Cutting every link's edges on the way out frees any model.
struct ReleaseModel {
  urdf::ModelInterfaceSharedPtr model;
  ~ReleaseModel() {
    if (!model) return;
    for (auto& [name, link] : model->links_) {
      link->child_links.clear();
      link->child_joints.clear();
      link->parent_joint.reset();
    }
  }
};

std::mutex& ParserMutex() {
  static std::mutex m;
  return m;
}

}  // namespace

bool UrdfChainOptions::IsValid(std::string* why) const {
  const auto fail = [why](const std::string& w) {
    if (why != nullptr) *why = w;
    return false;
  };
  if (tip.empty()) return fail("tip: no tip link given");
  if (!gravity.allFinite()) return fail("gravity is not finite");
  if (!(std::isfinite(friction_velocity) && friction_velocity >= 1e-9)) {
    return fail("friction_velocity must be finite and >= 1e-9");
  }
  for (std::size_t i = 0; i < armature.size(); ++i) {
    if (!(std::isfinite(armature[i]) && armature[i] >= 0.0)) {
      return fail("armature[" + std::to_string(i) + "] must be finite and >= 0");
    }
  }
  return true;
}

UrdfChain ParseUrdfChain(const std::string& xml, const std::string& source,
                         const UrdfChainOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw std::runtime_error(source + ": UrdfChainOptions: " + why);
  ReleaseModel release;
  urdf::ModelInterfaceSharedPtr& model = release.model;
  std::string messages;
  {
    const std::lock_guard<std::mutex> lock(ParserMutex());
    Capture capture;
    console_bridge::useOutputHandler(&capture);
    try {
      model = urdf::parseURDF(xml);
    } catch (const std::exception& e) {
      model.reset();
      messages = e.what();
    }
    console_bridge::restorePreviousOutputHandler();
    if (messages.empty()) messages = capture.messages();
  }
  // urdfdom returns a model even after some errors (a number that does not
  // parse becomes 0): any error refuses the file.
  if (!model || !messages.empty()) {
    throw std::runtime_error(source + ": not a valid URDF" +
                             (messages.empty() ? std::string() : ": " + messages));
  }
  return Reader(source, options).Read(*model);
}

UrdfChain ReadUrdfChain(const std::string& path, const UrdfChainOptions& options) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path + ": cannot open the file");
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw std::runtime_error(path + ": cannot read the file");
  return ParseUrdfChain(text.str(), path, options);
}

}  // namespace nmpc
