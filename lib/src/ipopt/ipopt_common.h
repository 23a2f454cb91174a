// What every Ipopt solver of the library shares, private to lib/src/ipopt/
// (defined in ipopt_solver.cc): the process-wide lock around every call
// that can reach MUMPS (not thread-safe), the one mapping of IpoptOptions
// onto an IpoptApplication, and of Ipopt's return status onto Status.
#ifndef NMPC_SRC_IPOPT_IPOPT_COMMON_H_
#define NMPC_SRC_IPOPT_IPOPT_COMMON_H_

#include <mutex>

#include <IpIpoptApplication.hpp>
#include <IpIpoptCalculatedQuantities.hpp>
#include <IpTNLP.hpp>

#include "nmpc/ipopt/ipopt_solver.h"

namespace nmpc {

std::mutex& MumpsLock();

// Sets every option of `o` (the named ones, then string_options,
// numeric_options, integer_options) and initialises Ipopt under the lock.
// Throws std::invalid_argument naming an option Ipopt rejects,
// std::runtime_error when Ipopt cannot be initialised.
void ConfigureAndInitialize(const Ipopt::SmartPtr<Ipopt::IpoptApplication>& app,
                            const IpoptOptions& o);

// Ipopt's return status as the toolkit's, with a static message (empty
// when solved): acceptable-level and too-small-direction solves are
// converged, iteration and CPU caps kMaxIterations, invalid numbers
// kModelFailure, the rest kSolverFailure.
Status MapIpoptStatus(Ipopt::ApplicationReturnStatus s, const char** message);

// One solve under the lock, warm (Ipopt's warm_start_init_point and the
// options' warm mu_init) or cold (mu_init 0.1); an exception from Ipopt or
// the problem becomes NonIpopt_Exception_Thrown.
Ipopt::ApplicationReturnStatus OptimizeUnderLock(const Ipopt::SmartPtr<Ipopt::IpoptApplication>& app,
                                                 const Ipopt::SmartPtr<Ipopt::TNLP>& tnlp,
                                                 const IpoptOptions& o, bool warm);

// IpoptOptions::cost_resolution's rule at an iterate, from what Ipopt's
// intermediate callback is given: true when the solve should stop there.
// Only in Ipopt's regular mode (the restoration phase's quantities are its
// own problem's, and a stop there returns the iterate before it), never at
// iteration 0 (whose trials are the previous solve's), and only after a
// line search of more than kCostResolutionHalvings halvings: then the
// accepted point is as good as the one the direction started from, and
// Ipopt's first-order change along that direction (the barrier objective's
// gradient times it) at the new iterate is the change it predicted there.
// That change at most cost_resolution |f| (scaled objective), the primal
// infeasibility at most `tolerance`, the complementarity at most
// kCostResolutionComplementarity (Ipopt's acceptable_compl_inf_tol default).
constexpr int kCostResolutionHalvings = 10;
constexpr double kCostResolutionComplementarity = 1e-2;
bool StopAtCostResolution(const IpoptOptions& o, Ipopt::AlgorithmMode mode, int iteration,
                          double inf_pr, double alpha_pr, int ls_trials,
                          Ipopt::IpoptCalculatedQuantities* cq);

// MapIpoptStatus, except that a solve whose problem failed to evaluate and
// that did not converge is kModelFailure, and one that the intermediate
// callback stopped by StopAtCostResolution is kConverged.
Status StatusOfSolve(Ipopt::ApplicationReturnStatus s, bool evaluation_failed,
                     bool stopped_at_resolution, const char** message);

}  // namespace nmpc

#endif  // NMPC_SRC_IPOPT_IPOPT_COMMON_H_
