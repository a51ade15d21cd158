#pragma once
// Checkpoints: the complete dynamic state (particles, forces of the last evaluation, per-contact tangential
// history of particle pairs and walls, clocks and counters) in one binary file, written atomically
// (temporary file + rename). Restoring it and continuing gives results bit-identical to a run that was
// never interrupted (tests/test_checkpoint.cpp).
#include <cstdint>
#include <string>

#include "granulate/dem/system.hpp"

namespace granulate::dem {

/// Run-loop counters that belong in the checkpoint alongside the system state.
struct RunCounters {
  long long outputs_written = 0;      // index of the next output time
  long long checkpoints_written = 0;  // index of the next checkpoint time
  long long snapshots_written = 0;    // index of the next snapshot time
  CollisionTally collisions;          // wet scenes: API collisions since the last time-series row
};

std::uint64_t fnv1a(const std::string& text);

void save_checkpoint(const std::string& path, const System& s, const RunCounters& rc, std::uint64_t config_hash);
/// Restores into a system built from the same configuration (walls, materials). Throws InputError (exit 2)
/// if the file is damaged or was written for another configuration.
void load_checkpoint(const std::string& path, System& s, RunCounters& rc, std::uint64_t config_hash, std::uint64_t legacy_hash = 0);

}  // namespace granulate::dem
