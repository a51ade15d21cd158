// Wet-model throughput on the quick WBA / DBA systems: run each to its spray start plus a warm-up, then
// time a window of spraying. Prints the time per model term and, last, "wet particle-steps/s: N" with N
// counting every element present (API, binder, droplets) over the timed windows of all systems given.
// Usage: granulate_bench_wet WINDOW_S CONFIG... (environment GRANULATE_BENCH_WARM: seconds of spraying
// before the window, default 0.02; GRANULATE_BENCH_BULK_STEPS: simulation.bulk_steps for every scene)
// The coupling's statistics (coupling::KernelStatistics: static, dynamic and spray-footprint compartments) watch the timed
// window as they would in a run with a `coupling` section; their own time is measured around their calls
// and reported as a share of the window ("extraction").
#include <omp.h>
#include <sys/resource.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "granulate/coupling/statistics.hpp"
#include "granulate/dem/config.hpp"
#include "granulate/dem/setup.hpp"

using namespace granulate;
using namespace granulate::dem;

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: %s WINDOW_S CONFIG...\n", argv[0]);
    return 2;
  }
  const double window = std::atof(argv[1]);
  double total_ps = 0, total_s = 0;
  std::string thesis;  // "WBA H h, DBA H h": the projections, labelled by the spray (binder in it: WBA)
  for (int a = 2; a < argc; ++a) {
    SceneConfig c = load_scene(argv[a]);
    // GRANULATE_BENCH_BULK_STEPS: the multi-rate setting to time instead of the scene's (docs/performance.md).
    if (const char* n = std::getenv("GRANULATE_BENCH_BULK_STEPS")) c.simulation.bulk_steps = std::atoll(n);
    SetupReport rep;
    System s = build_system(c, rep);
    s.initialize();
    double spray = c.simulation.end_time;
    for (const auto& nz : c.nozzles) spray = std::min(spray, nz.start_time);
    const char* warm_env = std::getenv("GRANULATE_BENCH_WARM");
    const double warm = spray + (warm_env ? std::atof(warm_env) : 0.02);  // droplets in flight, first absorptions
    const double w0 = omp_get_wtime();
    s.advance_to(warm);
    std::printf("%s: %zu elements at t = %.3f s (reached in %.1f s), dt = %.6g s (bulk_steps %d)\n", argv[a], s.p.size(), s.time,
                omp_get_wtime() - w0, s.dt, s.substeps);
    s.timers = Timers{};
    s.wet.timers = WetTimers{};
    const long long b0 = s.list.builds, f0 = s.wet.bridges_formed, a0 = s.wet.absorbed;
    double ps = 0;
    const double t0 = omp_get_wtime();
    const double t_end = std::min(warm + window, c.simulation.end_time);
    long long steps = 0;
    coupling::CouplingConfig stat;
    stat.classes = coupling::ClassesConfig{1e-8, 2, 8};  // 2 mm MCC (3.35e-8 m^3) in class 1
    stat.window.start = 0;
    stat.window.length = window / 2;
    coupling::KernelStatistics by_zone(stat, s, "", false, 0);
    stat.compartments.zone.spray = true;  // the spray cone's footprint (a scene with nozzles)
    coupling::KernelStatistics by_spray(stat, s, "", false, 0);
    stat.compartments.zone.spray = false;
    stat.compartments.mode = "dynamic";
    coupling::KernelStatistics by_viscosity(stat, s, "", false, 0);
    s.record_contact_events = true;  // as the window runner does for them (a wet scene records anyway)
    double t_stats[3] = {0, 0, 0};
    while (s.time < t_end - 0.5 * s.dt) {
      ps += double(s.p.size());
      s.step();
      ++steps;
      double ta = omp_get_wtime();
      by_zone.after_step(s);
      const double tb = omp_get_wtime();
      by_viscosity.after_step(s);
      const double tc = omp_get_wtime();
      by_spray.after_step(s);
      t_stats[0] += tb - ta;
      t_stats[1] += tc - tb;
      t_stats[2] += omp_get_wtime() - tc;
    }
    const double el = omp_get_wtime() - t0;
    const Timers& t = s.timers;
    const WetTimers& w = s.wet.timers;
    const double step_time = el - t_stats[0] - t_stats[1] - t_stats[2];  // the wet step alone (the rates below)
    const double other = el - (t.pairs + t.walls_gather + t.neighbor + t.integrate + w.bridges + w.transfer + w.spray + t_stats[0] + t_stats[1] + t_stats[2]);
    std::printf("  window %.3f s of spraying: %lld steps in %.2f s, %.4g element-steps/s; %zu elements, %zu bridges at the end\n",
                s.time - warm, steps, step_time, ps / step_time, s.p.size(), s.wet.live_bridges());
    std::printf("  per term (s): contacts %.2f (pairs %.2f, walls+gather %.2f), bridges %.2f, liquid transfer %.2f, spray %.2f, "
                "neighbour search %.2f (%lld builds), integration %.2f, other %.2f\n",
                t.pairs + t.walls_gather, t.pairs, t.walls_gather, w.bridges, w.transfer, w.spray, t.neighbor, s.list.builds - b0,
                t.integrate, other);
    std::printf("  events: %lld bridges formed, %lld droplets absorbed\n", s.wet.bridges_formed - f0, s.wet.absorbed - a0);
    std::printf("  extraction (coupling statistics, %zu windows each, per compartment definition): static compartments %.3f s = %.2f %% of a "
                "wet step, dynamic %.3f s = %.2f %%, spray footprint %.3f s = %.2f %%\n",
                by_zone.windows().size(), t_stats[0], 100 * t_stats[0] / step_time, t_stats[1], 100 * t_stats[1] / step_time, t_stats[2],
                100 * t_stats[2] / step_time);
    const double full_steps = 44.0 / s.dt;
    const double hours = full_steps * double(s.p.size()) / (ps / step_time) / 3600;
    std::printf("  projected full 44 s run at this rate with %zu elements: %.1f h\n", s.p.size(), hours);
    const bool wba = std::any_of(c.nozzles.begin(), c.nozzles.end(), [](const NozzleConfig& n) { return n.concentration > 0; });
    char buf[64];
    std::snprintf(buf, sizeof buf, "%s%s %.1f h", thesis.empty() ? "" : ", ", wba ? "WBA" : "DBA", hours);
    thesis += buf;
    total_ps += ps;
    total_s += step_time;
  }
  struct rusage ru;
  getrusage(RUSAGE_SELF, &ru);
  std::printf("threads %d, peak memory %.1f MiB\n", omp_get_max_threads(), ru.ru_maxrss / 1024.0);
  // The thesis' 44 s runs at the timed windows' rates (early in the spray: a lower bound while the bridges
  // are tens, not thousands; docs/performance.md "Wet model").
  std::printf("thesis 44 s projected: %s\n", thesis.c_str());
  std::printf("wet particle-steps/s: %.4g\n", total_ps / total_s);
  return 0;
}
