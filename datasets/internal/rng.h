// Seeded random streams for the simulators: the one implementation lives in
// factors/random.h (the same draws as before, bit for bit); this alias keeps
// the laser simulator's spelling. Internal: not installed.
#pragma once

#include "factors/random.h"

namespace splam {
namespace internal {

using Rng = splam::Rng;

}  // namespace internal
}  // namespace splam
