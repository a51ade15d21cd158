#pragma once
// DEM-native granules (docs/coupling.md): the connected components of the graph whose edges are the
// particle-particle liquid bridges that have lived at least a persistence time. The thesis had no such
// measure; it is the first check of a PBM's aggregation against the DEM itself.
#include <cstddef>
#include <vector>

namespace granulate::coupling {

struct BridgeLink {
  int i = 0, j = 0;  // nodes (particle slots); links to other nodes than 0..n-1 are ignored
  double age = 0;    // s since the bridge formed
};

/// Component label of each node 0..n-1: the smallest node index of its component, over the links at
/// least `persistence` old. Isolated nodes are their own component.
std::vector<int> bridge_components(std::size_t n, const std::vector<BridgeLink>& links, double persistence);

}  // namespace granulate::coupling
