#include "nmpc/model/autodiff_dynamics.h"

namespace nmpc {

// The explicit instantiation the header declares extern.
template class AutoDiffDynamics<TwoLinkArm>;

}  // namespace nmpc
