// The process-wide lock around every call that can reach MUMPS (not
// thread-safe), defined in ipopt_solver.cc and shared by every Ipopt solver
// of the library. Private to lib/src/ipopt/.
#ifndef NMPC_SRC_IPOPT_MUMPS_LOCK_H_
#define NMPC_SRC_IPOPT_MUMPS_LOCK_H_

#include <mutex>

namespace nmpc {

std::mutex& MumpsLock();

}  // namespace nmpc

#endif  // NMPC_SRC_IPOPT_MUMPS_LOCK_H_
