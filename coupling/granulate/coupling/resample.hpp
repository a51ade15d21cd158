#pragma once
// PBM -> DEM: the sizes a DEM bed takes from a population balance's state, brought about in place (the
// bed is not refilled). A pure plan over solid volumes (docs/coupling.md, "From the PBM to the DEM"):
//
//  1. The volume to place is the bed's solid volume plus the residual carried from the last update.
//  2. The PBM's class numbers are scaled to that volume, and rounded to whole granules of the classes'
//     pivot volumes: floors first, then one more granule at a time to the class with the largest
//     remainder among those not larger than twice what is left, until less than half the smallest class
//     is left. What is left (|residual| below one granule's volume) is carried to the next update, so it
//     never accumulates.
//  3. Fewer granules than the bed has (they grew: aggregation): the granules evenly spaced in the bed's
//     size order are removed, merged into the others (their volume is part of what the rest receive).
//     More (breakage): every granule is kept and the extra target volumes are new granules for the caller
//     to insert (split off next to a kept one).
//  4. The kept granules receive the target volumes in the order of their present sizes (the smallest the
//     smallest), so that a granule's rank in the size distribution survives the update.
#include <cstddef>
#include <vector>

#include "granulate/pbm/grid.hpp"

namespace granulate::coupling {

struct ResamplePlan {
  std::vector<std::size_t> keep;     // indices into `current` of the granules kept, ascending
  std::vector<double> volume;        // their new solid volumes, m^3 (parallel to keep)
  std::vector<std::size_t> removed;  // indices merged away, ascending
  std::vector<double> added;         // solid volumes of new granules to insert, m^3
  double residual = 0;               // volume not placed, m^3 (carry it to the next update)
  double placed = 0;                 // volume placed: sum of volume and added
};

/// The plan for a bed of granules of solid volumes `current` (m^3) to take the PBM state N (numbers per
/// class, any scale; n classes of pivot volumes `pivots`, m^3) with `carried` residual (m^3) from the last
/// update. Throws std::invalid_argument for an empty or non-finite state, or pivots and N of different
/// lengths.
/// `order` (optional, one value per granule): the order the granules are ranked in instead of their volumes
/// (the coupled run ranks by size class, then height in the bed: see dem_source.cpp).
ResamplePlan resample_bed(const std::vector<double>& current, const std::vector<double>& pivots, const std::vector<double>& N,
                          double carried, const std::vector<double>* order = nullptr);

/// A liquid volume l (m^3) on liquid pivots y (ascending, y[0] = 0: dry) by the fixed-pivot split: a
/// share `a` of the number on pivot `lo`, 1 - a on lo + 1, so that number and liquid are both conserved.
/// Beyond the last pivot: all on the last one (the excess is the caller's to report).
using LiquidSplit = pbm::PivotSplit;  // (pbm::pivot_split, which the PBM's own liquid terms use)
LiquidSplit split_liquid(double l, const std::vector<double>& y);

/// PBM -> DEM for the liquid of one size class: `current` liquid of the class's granules (m^3, any order),
/// the PBM's numbers per liquid class (`number`, any scale) on pivots y. The granules take the pivots by
/// rank: the wettest now the wettest of the PBM's distribution, each granule the pivot of its quantile
/// (j + 1/2) / m counted from the top, so who is wet survives the update where the PBM allows. The caller
/// scales the result to the PBM's total (rounding to whole granules moves the mean).
std::vector<double> assign_liquid(const std::vector<double>& current, const std::vector<double>& number, const std::vector<double>& y);

}  // namespace granulate::coupling
