#include "nmpc/control/tracking_residual.h"

namespace nmpc {

// The explicit instantiation the header declares extern.
template class TrackingResidual<TwoLinkArm>;

}  // namespace nmpc
