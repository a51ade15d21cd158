#pragma once
// Clean stops for long runs: SIGINT and SIGTERM set a flag that the run loops poll, so that they close
// their files (and write a checkpoint) before exiting with code 130.
#include <string>

namespace granulate {

/// Installs the SIGINT/SIGTERM handlers and clears the flag.
void install_stop_handlers();
/// 0, or the number of the signal that asked the run to stop.
int stop_signal();
/// Testing aid: with GRANULATE_TEST_HOLD_AT=n set, the n-th call writes GRANULATE_TEST_HOLD_FILE and
/// waits for a stop signal (deterministic signal tests). A no-op otherwise.
void test_hold_point();
/// "42s", "3m05s", "2h10m": for progress lines and ETAs.
std::string human_seconds(double s);

}  // namespace granulate
