#pragma once
// An axis-aligned box as a configuration section (insertion regions, the removal domain, a coupling zone).
#include "granulate/config.hpp"
#include "granulate/vec3.hpp"

namespace granulate {

struct BoxRegion {
  Vec3 min{0, 0, 0}, max{0, 0, 0};
  template <class V>
  void describe(V& v) {
    v.vec3("min", min, cfg::Spec("Lower corner").unit("m"));
    v.vec3("max", max, cfg::Spec("Upper corner").unit("m"));
  }
};

}  // namespace granulate
