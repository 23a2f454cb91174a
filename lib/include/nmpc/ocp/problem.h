// The optimal-control problem a user writes once, for double and ceres::Jet.
//
// Over a horizon of N intervals, with the measured state x0 and per-stage
// parameters p_0 .. p_N given at each control step, the solvers
// (sqp_solver.h, ipopt/ocp_ipopt.h) find x_0 .. x_N, u_0 .. u_{N-1} that
//
//   minimise   1/2 sum_{k<N} |r(x_k, u_k, p_k)|^2  +  1/2 |r_N(x_N, p_N)|^2
//              + sum over soft inequalities of (l1 s + 1/2 l2 s^2)
//   subject to x_0 = x0,   x_{k+1} = f(x_k, u_k, p_k)           (k < N)
//              lo <= u_k <= hi, lo <= x_k[i] <= hi  (k >= 1), chosen i
//              lo <= h(x_k, u_k, p_k) <= hi                      (k < N)
//              lo <= h_N(x_N, p_N) <= hi                         (terminal)
//
// The problem is a struct with compile-time sizes and templated members, the
// shape of Ceres' cost functors (T is double or a ceres::Jet; p is never
// differentiated):
//
//   struct CartPoleSwingUp {
//     static constexpr int kNx = 4, kNu = 1;     // required
//     static constexpr int kNr = 5, kNrN = 4;    // stage / terminal residual sizes
//     static constexpr int kNp = 0;              // parameters per stage (default 0)
//     static constexpr int kNh = 0, kNhN = 0;    // path / terminal constraints (default 0)
//     template <typename T>
//     bool Dynamics(const T* x, const T* u, const double* p, T* x_next) const;
//     template <typename T>
//     bool Residual(const T* x, const T* u, const double* p, T* r) const;
//     template <typename T>
//     bool TerminalResidual(const T* x, const double* p, T* r) const;  // if kNrN > 0
//     template <typename T>
//     bool PathConstraint(const T* x, const T* u, const double* p, T* h) const;  // if kNh > 0
//     template <typename T>
//     bool TerminalConstraint(const T* x, const double* p, T* h) const;  // if kNhN > 0
//   };
//
// Each member returns false when it cannot evaluate. Weights are the user's
// to put into r (sqrt(Q) (x - x_ref), ...). The dynamics are a discrete map:
// a continuous model (model.h) goes through DiscreteModel below (RK4 or
// Euler, substeps), or the user writes their own map. Bounds, softness and
// back-off margins are run-time data (constraints.h).
//
// Optional, for speed: a problem may also give the dynamics' Jacobians by
// hand (an analytic or library-compiled path; the solvers then skip the Jets
// for f, and tests check it against them):
//   bool DynamicsJacobian(const double* x, const double* u, const double* p,
//                         double* x_next, double* A, double* B) const;
// with A (kNx x kNx) and B (kNx x kNu) column-major, as Eigen stores them;
// and the stage residual's (a linear residual's are constants, acados'
// LINEAR_LS cost):
//   bool ResidualJacobian(const double* x, const double* u, const double* p,
//                         double* r, double* Jx, double* Ju) const;
// with Jx (kNr x kNx) and Ju (kNr x kNu) column-major. Each writes its
// functor's value too (x_next, r), which must equal Dynamics' and
// Residual's: the solvers take values from both (CheckOcpJacobians
// compares them). With both and no path constraint a stage's linearisation
// runs no Jets. A residual whose Jacobian is the same at every x, u and p
// (r = Vx x + Vu u + c(p), as acados' LINEAR_LS) may say so:
//   static constexpr bool kConstantResidualJacobian = true;
// the SQP then takes the Jacobian once, at the first stage it linearises,
// for every stage (its QPs' blocks J'J built once, the gradients J'r and
// the KKT test with it; the terminal residual's at every QP), and again
// after each mutable_problem(): call it for every change of the problem's
// data (keeping its reference does not count). A wrong claim makes the SQP
// converge to a wrong point: CheckOcpJacobians checks the claim at a second
// point. Each linearisation then evaluates r alone, on doubles.
#ifndef NMPC_OCP_PROBLEM_H_
#define NMPC_OCP_PROBLEM_H_

#include <type_traits>
#include <utility>

#include <Eigen/Core>
#include <ceres/jet.h>

#include "nmpc/model/integrator.h"

namespace nmpc {

namespace ocp_detail {

// Each optional size defaults to 0 when the problem does not declare it.
#define NMPC_OCP_OPTIONAL_SIZE(Name, member)                                       \
  template <class P, class = void>                                                 \
  struct Name : std::integral_constant<int, 0> {};                                 \
  template <class P>                                                               \
  struct Name<P, std::void_t<decltype(P::member)>> : std::integral_constant<int, P::member> {};
NMPC_OCP_OPTIONAL_SIZE(TerminalResidualSize, kNrN)
NMPC_OCP_OPTIONAL_SIZE(ParameterSize, kNp)
NMPC_OCP_OPTIONAL_SIZE(PathConstraintSize, kNh)
NMPC_OCP_OPTIONAL_SIZE(TerminalConstraintSize, kNhN)
#undef NMPC_OCP_OPTIONAL_SIZE

template <class P, class = void>
struct ConstantResidualJacobian : std::false_type {};
template <class P>
struct ConstantResidualJacobian<P, std::void_t<decltype(P::kConstantResidualJacobian)>>
    : std::integral_constant<bool, P::kConstantResidualJacobian> {};

template <class P, class = void>
struct HasSizes : std::false_type {};
template <class P>
struct HasSizes<P, std::void_t<decltype(P::kNx), decltype(P::kNu), decltype(P::kNr)>>
    : std::true_type {};

// Whether a member can be called with scalars T (double, and the Jets the
// solvers differentiate with): a readable check of the signature (the body
// is not instantiated by it).
template <class P, class T, class = void>
struct HasDynamics : std::false_type {};
template <class P, class T>
struct HasDynamics<P, T, std::void_t<decltype(std::declval<const P&>().Dynamics(
                             std::declval<const T*>(), std::declval<const T*>(),
                             std::declval<const double*>(), std::declval<T*>()))>>
    : std::true_type {};

template <class P, class T, class = void>
struct HasResidual : std::false_type {};
template <class P, class T>
struct HasResidual<P, T, std::void_t<decltype(std::declval<const P&>().Residual(
                             std::declval<const T*>(), std::declval<const T*>(),
                             std::declval<const double*>(), std::declval<T*>()))>>
    : std::true_type {};

template <class P, class T, class = void>
struct HasTerminalResidual : std::false_type {};
template <class P, class T>
struct HasTerminalResidual<P, T, std::void_t<decltype(std::declval<const P&>().TerminalResidual(
                                     std::declval<const T*>(), std::declval<const double*>(),
                                     std::declval<T*>()))>> : std::true_type {};

template <class P, class T, class = void>
struct HasPathConstraint : std::false_type {};
template <class P, class T>
struct HasPathConstraint<P, T, std::void_t<decltype(std::declval<const P&>().PathConstraint(
                                   std::declval<const T*>(), std::declval<const T*>(),
                                   std::declval<const double*>(), std::declval<T*>()))>>
    : std::true_type {};

template <class P, class T, class = void>
struct HasTerminalConstraint : std::false_type {};
template <class P, class T>
struct HasTerminalConstraint<P, T, std::void_t<decltype(std::declval<const P&>().TerminalConstraint(
                                       std::declval<const T*>(), std::declval<const double*>(),
                                       std::declval<T*>()))>> : std::true_type {};

template <class P, class = void>
struct HasDynamicsJacobian : std::false_type {};
template <class P>
struct HasDynamicsJacobian<P, std::void_t<decltype(std::declval<const P&>().DynamicsJacobian(
                                  std::declval<const double*>(), std::declval<const double*>(),
                                  std::declval<const double*>(), std::declval<double*>(),
                                  std::declval<double*>(), std::declval<double*>()))>>
    : std::true_type {};

template <class P, class = void>
struct HasResidualJacobian : std::false_type {};
template <class P>
struct HasResidualJacobian<P, std::void_t<decltype(std::declval<const P&>().ResidualJacobian(
                                  std::declval<const double*>(), std::declval<const double*>(),
                                  std::declval<const double*>(), std::declval<double*>(),
                                  std::declval<double*>(), std::declval<double*>()))>>
    : std::true_type {};

}  // namespace ocp_detail

// Sizes and fixed-size types of a problem, with a compile-time check that
// names what is missing.
template <class Problem>
struct OcpTraits {
  static_assert(ocp_detail::HasSizes<Problem>::value,
                "an OCP problem declares static constexpr int kNx, kNu and kNr "
                "(state, input and stage-residual sizes)");
  static constexpr int kNx = Problem::kNx;
  static constexpr int kNu = Problem::kNu;
  static constexpr int kNr = Problem::kNr;
  static constexpr int kNrN = ocp_detail::TerminalResidualSize<Problem>::value;
  static constexpr int kNp = ocp_detail::ParameterSize<Problem>::value;
  static constexpr int kNh = ocp_detail::PathConstraintSize<Problem>::value;
  static constexpr int kNhN = ocp_detail::TerminalConstraintSize<Problem>::value;
  static_assert(kNx > 0 && kNu > 0 && kNr > 0, "an OCP problem needs kNx, kNu, kNr > 0");
  static_assert(kNrN >= 0 && kNp >= 0 && kNh >= 0 && kNhN >= 0,
                "kNrN, kNp, kNh and kNhN must be >= 0");
  static constexpr bool kHasDynamicsJacobian =
      ocp_detail::HasDynamicsJacobian<Problem>::value;
  static constexpr bool kHasResidualJacobian =
      ocp_detail::HasResidualJacobian<Problem>::value;
  // The Jets of a stage: its state and input. The SQP calls Dynamics and
  // Residual on them unless the problem gives their Jacobians
  // (DynamicsJacobian, ResidualJacobian); the terminal residual and the
  // constraints always.
  using StageJet = ceres::Jet<double, (kNx > 0 ? kNx : 1) + (kNu > 0 ? kNu : 1)>;
  static_assert(ocp_detail::HasDynamics<Problem, double>::value,
                "an OCP problem needs: template <typename T> bool Dynamics(const T* x, "
                "const T* u, const double* p, T* x_next) const");
  static_assert(!ocp_detail::HasDynamics<Problem, double>::value || kHasDynamicsJacobian ||
                    ocp_detail::HasDynamics<Problem, StageJet>::value,
                "Dynamics must accept ceres::Jet for x, u and x_next (a template on the "
                "scalar T; p stays const double*), or the problem must give "
                "bool DynamicsJacobian(x, u, p, x_next, A, B) const");
  static_assert(ocp_detail::HasResidual<Problem, double>::value,
                "an OCP problem needs: template <typename T> bool Residual(const T* x, "
                "const T* u, const double* p, T* r) const");
  static_assert(!ocp_detail::HasResidual<Problem, double>::value || kHasResidualJacobian ||
                    ocp_detail::HasResidual<Problem, StageJet>::value,
                "Residual must accept ceres::Jet for x, u and r (a template on the scalar "
                "T; p stays const double*), or the problem must give "
                "bool ResidualJacobian(x, u, p, r, Jx, Ju) const");
  static_assert(kNrN == 0 || (ocp_detail::HasTerminalResidual<Problem, double>::value &&
                              ocp_detail::HasTerminalResidual<Problem, StageJet>::value),
                "kNrN > 0 needs: template <typename T> bool TerminalResidual(const T* x, "
                "const double* p, T* r) const");
  static_assert(kNh == 0 || (ocp_detail::HasPathConstraint<Problem, double>::value &&
                             ocp_detail::HasPathConstraint<Problem, StageJet>::value),
                "kNh > 0 needs: template <typename T> bool PathConstraint(const T* x, "
                "const T* u, const double* p, T* h) const");
  static_assert(kNhN == 0 || (ocp_detail::HasTerminalConstraint<Problem, double>::value &&
                              ocp_detail::HasTerminalConstraint<Problem, StageJet>::value),
                "kNhN > 0 needs: template <typename T> bool TerminalConstraint(const T* x, "
                "const double* p, T* h) const");
  static constexpr bool kConstantResidualJacobian =
      ocp_detail::ConstantResidualJacobian<Problem>::value;

  using State = Eigen::Matrix<double, kNx, 1>;
  using Input = Eigen::Matrix<double, kNu, 1>;
  // A zero-size parameter is stored as one unused entry (Eigen's fixed
  // zero-size vectors are awkward as members).
  static constexpr int kParameterStorage = kNp > 0 ? kNp : 1;
  using Parameter = Eigen::Matrix<double, kParameterStorage, 1>;
  using StateMatrix = Eigen::Matrix<double, kNx, kNx>;
  using InputMatrix = Eigen::Matrix<double, kNx, kNu>;
};

// A continuous model (model.h: kNx, kNu, operator()(x, u, xdot)) as the
// discrete map of a problem, by integrator.h:
//
//   struct MyProblem {
//     nmpc::DiscreteModel<CartPole> model{CartPole{}, {0.05, 2}};  // dt 0.05 s, 2 RK4 substeps
//     template <typename T>
//     bool Dynamics(const T* x, const T* u, const double*, T* x_next) const {
//       return model(x, u, x_next);
//     }
//   };
template <class Model>
struct DiscreteModel {
  Model model;
  Discretization discretization;
  template <typename T>
  bool operator()(const T* x, const T* u, T* x_next) const {
    return Discretize(model, discretization, x, u, x_next);
  }
};

}  // namespace nmpc

#endif  // NMPC_OCP_PROBLEM_H_
