#include "granulate/stop.hpp"

#include <atomic>
#include <csignal>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <thread>

namespace granulate {

namespace {
std::atomic<int> g_signal{0};
extern "C" void on_signal(int sig) { g_signal.store(sig); }
}  // namespace

void install_stop_handlers() {
  g_signal.store(0);
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
}

int stop_signal() { return g_signal.load(); }

void test_hold_point() {
  // Testing aid (docs/verification.md): GRANULATE_TEST_HOLD_AT=n and GRANULATE_TEST_HOLD_FILE=path make the
  // n-th call write `path` and wait for a stop signal, so a test can send SIGINT/SIGTERM at a known point
  // of a run instead of after a guessed delay. Without the variables this is one branch per call.
  static const long at = [] {
    const char* a = std::getenv("GRANULATE_TEST_HOLD_AT");
    return a ? std::atol(a) : -1L;
  }();
  static long calls = 0;
  if (at < 0 || ++calls != at) return;
  if (const char* f = std::getenv("GRANULATE_TEST_HOLD_FILE")) {
    if (std::FILE* fp = std::fopen(f, "w")) {
      std::fputs("holding\n", fp);
      std::fclose(fp);
    }
  }
  // Waits for the signal (bounded: ten minutes, then the run goes on).
  for (int k = 0; k < 600000 && g_signal.load() == 0; ++k) std::this_thread::sleep_for(std::chrono::milliseconds(1));
}

std::string human_seconds(double s) {
  char buf[64];
  if (!std::isfinite(s) || s < 0) return "?";
  if (s >= 100 * 86400.0) return "> 100 days";
  if (s < 60) std::snprintf(buf, sizeof buf, "%.0fs", s);
  else if (s < 3600) std::snprintf(buf, sizeof buf, "%dm%02ds", int(s) / 60, int(s) % 60);
  else std::snprintf(buf, sizeof buf, "%dh%02dm", int(s) / 3600, (int(s) % 3600) / 60);
  return buf;
}

}  // namespace granulate
