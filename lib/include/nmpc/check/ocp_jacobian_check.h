// The Jacobian check of any optimal-control problem (ocp/problem.h): what
// the solvers use (the Jets of StageEvaluator, or the problem's own
// DynamicsJacobian and ResidualJacobian) against central differences of the
// problem's functors on doubles (check/jacobian_check.h), at one point
// (x, u, p).
//
//   for (const auto& e : nmpc::CheckOcpJacobians(problem, x, u, p))
//     if (e.cmp.max_rel_err > 1e-6) std::printf("%s: %g\n", e.name.c_str(), e.cmp.max_rel_err);
//
// Entries: dynamics_x, dynamics_u, residual_x, residual_u, path_x, path_u
// (kNh > 0), terminal_residual_x (kNrN > 0), terminal_constraint_x
// (kNhN > 0), and with a DynamicsJacobian also dynamics_jet_vs_analytic_x/u
// (the hand-written Jacobian against the Jets of Dynamics) and
// dynamics_jet_vs_analytic_value (its x_next against Dynamics' value), with
// a ResidualJacobian residual_jet_vs_analytic_x/u/value alike; with
// kConstantResidualJacobian residual_jacobian_constant (the residual's
// Jacobian at a second point, x, u and p moved by 0.5 (1 + |.|), against the
// first; infinite also when a functor fails there). An entry whose functor
// fails at the point or a perturbed one has infinite errors.
#ifndef NMPC_CHECK_OCP_JACOBIAN_CHECK_H_
#define NMPC_CHECK_OCP_JACOBIAN_CHECK_H_

#include <string>
#include <type_traits>
#include <vector>

#include <Eigen/Core>
#include <ceres/jet.h>

#include "nmpc/check/jacobian_check.h"
#include "nmpc/ocp/stage_evaluator.h"

namespace nmpc {

struct OcpJacobianEntry {
  std::string name;
  JacobianComparison cmp;
};

template <class Problem>
std::vector<OcpJacobianEntry> CheckOcpJacobians(const Problem& problem,
                                                const typename OcpTraits<Problem>::State& x,
                                                const typename OcpTraits<Problem>::Input& u,
                                                const typename OcpTraits<Problem>::Parameter& p,
                                                double step = 1e-6) {
  using Traits = OcpTraits<Problem>;
  static_assert(ocp_detail::HasDynamics<Problem, typename Traits::StageJet>::value &&
                    ocp_detail::HasResidual<Problem, typename Traits::StageJet>::value,
                "CheckOcpJacobians compares your Jacobians with the Jets of Dynamics and "
                "Residual: write them as templates on the scalar T");
  using Ev = StageEvaluator<Problem>;
  constexpr int kNx = Traits::kNx, kNu = Traits::kNu, kNr = Traits::kNr;
  constexpr int kNh = Traits::kNh, kNrN = Traits::kNrN, kNhN = Traits::kNhN;
  const double* pd = Traits::kNp > 0 ? p.data() : nullptr;
  std::vector<OcpJacobianEntry> out;
  auto failed = [] {
    JacobianComparison c;
    c.max_abs_err = c.max_rel_err = INFINITY;
    return c;
  };
  Ev ev(problem);
  typename Traits::State f;
  typename Ev::Residual r;
  typename Ev::Path h;
  typename Ev::StateMatrix A;
  typename Ev::InputMatrix B;
  typename Ev::ResidualX Jx;
  typename Ev::ResidualU Ju;
  typename Ev::PathX Hx;
  typename Ev::PathU Hu;
  const bool ok = ev.Evaluate(x, u, pd, &f, &r, &h, &A, &B, &Jx, &Ju, &Hx, &Hu);
  Eigen::VectorXd w(kNx + kNu);
  w << x, u;
  // f(w) for a functor of (x, u) writing `rows` outputs.
  auto check = [&](const std::string& name, int rows, const Eigen::MatrixXd& exact, auto&& fn) {
    const VectorFunction vf = [&](const Eigen::VectorXd& q, Eigen::VectorXd* y) {
      y->resize(rows);
      return fn(q.data(), q.data() + kNx, y->data()) && y->allFinite();
    };
    Eigen::MatrixXd fd;
    if (!ok || !CentralDifference(vf, w, rows, &fd, step)) {
      out.push_back({name + "_x", failed()});
      out.push_back({name + "_u", failed()});
      return;
    }
    out.push_back({name + "_x", CompareJacobians(exact.leftCols(kNx), fd.leftCols(kNx))});
    out.push_back({name + "_u", CompareJacobians(exact.rightCols(kNu), fd.rightCols(kNu))});
  };
  Eigen::MatrixXd J(kNx, kNx + kNu);
  J << A, B;
  check("dynamics", kNx, J, [&](const double* xs, const double* us, double* y) {
    return problem.Dynamics(xs, us, pd, y);
  });
  Eigen::MatrixXd R(kNr, kNx + kNu);
  R << Jx, Ju;
  check("residual", kNr, R, [&](const double* xs, const double* us, double* y) {
    return problem.Residual(xs, us, pd, y);
  });
  if constexpr (kNh > 0) {
    Eigen::MatrixXd H(kNh, kNx + kNu);
    H << Hx, Hu;
    check("path", kNh, H, [&](const double* xs, const double* us, double* y) {
      return problem.PathConstraint(xs, us, pd, y);
    });
  }
  // A hand-written Jacobian (dx, du) and its value against the Jets of the
  // functor fn itself (rows outputs), as `<name>_jet_vs_analytic_x`, `_u`
  // and `_value` (the solvers take values from both paths: they must agree).
  using Jet [[maybe_unused]] = typename Traits::StageJet;
  [[maybe_unused]] auto jet_vs_analytic = [&](const std::string& name, auto rows,
                                              const Eigen::MatrixXd& value, const Eigen::MatrixXd& dx,
                                              const Eigen::MatrixXd& du, auto&& fn) {
    constexpr int kRows = decltype(rows)::value;
    Eigen::Matrix<Jet, kNx, 1> xj;
    Eigen::Matrix<Jet, kNu, 1> uj;
    Eigen::Matrix<Jet, kRows, 1> yj;
    for (int i = 0; i < kNx; ++i) xj[i] = Jet(x[i], i);
    for (int i = 0; i < kNu; ++i) uj[i] = Jet(u[i], kNx + i);
    if (ok && fn(xj.data(), uj.data(), yj.data())) {
      Eigen::MatrixXd jets(kRows, kNx + kNu);
      Eigen::MatrixXd values(kRows, 1);
      for (int i = 0; i < kRows; ++i) {
        jets.row(i) = yj[i].v.transpose();
        values(i, 0) = yj[i].a;
      }
      out.push_back({name + "_jet_vs_analytic_x", CompareJacobians(dx, jets.leftCols(kNx))});
      out.push_back({name + "_jet_vs_analytic_u", CompareJacobians(du, jets.rightCols(kNu))});
      out.push_back({name + "_jet_vs_analytic_value", CompareJacobians(value, values)});
    } else {
      for (const char* part : {"_x", "_u", "_value"}) {
        out.push_back({name + "_jet_vs_analytic" + part, failed()});
      }
    }
  };
  if constexpr (Traits::kHasDynamicsJacobian) {
    jet_vs_analytic("dynamics", std::integral_constant<int, kNx>{}, f, A, B,
                    [&](const Jet* xs, const Jet* us, Jet* y) {
                      return problem.Dynamics(xs, us, pd, y);
                    });
  }
  if constexpr (Traits::kHasResidualJacobian) {
    jet_vs_analytic("residual", std::integral_constant<int, kNr>{}, r, Jx, Ju,
                    [&](const Jet* xs, const Jet* us, Jet* y) {
                      return problem.Residual(xs, us, pd, y);
                    });
  }
  if constexpr (Traits::kConstantResidualJacobian) {
    const typename Traits::State x2 = x + 0.5 * (1.0 + x.array().abs()).matrix();
    const typename Traits::Input u2 = u - 0.5 * (1.0 + u.array().abs()).matrix();
    const typename Traits::Parameter p2 = p + 0.5 * (1.0 + p.array().abs()).matrix();
    typename Traits::State f2;
    typename Ev::Residual r2;
    typename Ev::Path h2;
    typename Ev::StateMatrix A2;
    typename Ev::InputMatrix B2;
    typename Ev::ResidualX Jx2;
    typename Ev::ResidualU Ju2;
    typename Ev::PathX Hx2;
    typename Ev::PathU Hu2;
    if (ok && ev.Evaluate(x2, u2, Traits::kNp > 0 ? p2.data() : nullptr, &f2, &r2, &h2, &A2, &B2,
                          &Jx2, &Ju2, &Hx2, &Hu2)) {
      Eigen::MatrixXd R2(kNr, kNx + kNu);
      R2 << Jx2, Ju2;
      out.push_back({"residual_jacobian_constant", CompareJacobians(R2, R)});
    } else {
      out.push_back({"residual_jacobian_constant", failed()});
    }
  }
  if constexpr (kNrN > 0 || kNhN > 0) {
    typename Ev::TerminalResidual rN;
    typename Ev::Terminal hN;
    typename Ev::TerminalResidualX JN;
    typename Ev::TerminalX HN;
    const bool okN = ev.EvaluateTerminal(x, pd, &rN, &hN, &JN, &HN);
    auto terminal = [&](const std::string& name, int rows, const Eigen::MatrixXd& exact,
                        auto&& fn) {
      const VectorFunction vf = [&](const Eigen::VectorXd& q, Eigen::VectorXd* y) {
        y->resize(rows);
        return fn(q.data(), y->data()) && y->allFinite();
      };
      Eigen::MatrixXd fd;
      const Eigen::VectorXd xv = x;
      if (!okN || !CentralDifference(vf, xv, rows, &fd, step)) {
        out.push_back({name, failed()});
      } else {
        out.push_back({name, CompareJacobians(exact, fd)});
      }
    };
    if constexpr (kNrN > 0) {
      terminal("terminal_residual_x", kNrN, JN, [&](const double* xs, double* y) {
        return problem.TerminalResidual(xs, pd, y);
      });
    }
    if constexpr (kNhN > 0) {
      terminal("terminal_constraint_x", kNhN, HN, [&](const double* xs, double* y) {
        return problem.TerminalConstraint(xs, pd, y);
      });
    }
  }
  return out;
}

}  // namespace nmpc

#endif  // NMPC_CHECK_OCP_JACOBIAN_CHECK_H_
