// The dynamic-size Riccati engine, compiled once: RiccatiQp uses it for
// problems above the fixed-size threshold (riccati_qp.h).
#include "nmpc/ocp/riccati_qp.h"

namespace nmpc {
namespace internal {

template class RiccatiEngine<Eigen::Dynamic, Eigen::Dynamic, Eigen::Dynamic>;

}  // namespace internal
}  // namespace nmpc
