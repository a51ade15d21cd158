// DEM throughput on the dry granulator (configs/dry-mix.yaml): settle, start the impeller, then time a
// window of steps with the impeller running, with 1 thread and with all threads. Last line:
// "particle-steps/s: N" (all threads). Usage: granulate_bench_dem CONFIG [steps] [dt]
#include <omp.h>
#include <sys/resource.h>

#include <cstdio>
#include <cstdlib>
#include <string>

#include "granulate/dem/config.hpp"
#include "granulate/dem/setup.hpp"

using namespace granulate;
using namespace granulate::dem;

namespace {
struct Window {
  double seconds, particle_steps_per_s;
  Timers t;
  long long builds;
  double contacts_per_particle;
};

Window measure(System s, long long steps) {  // by value: each window starts from the same state
  s.timers = Timers{};
  const long long b0 = s.list.builds;
  const double t0 = omp_get_wtime();
  for (long long k = 0; k < steps; ++k) s.step();
  const double el = omp_get_wtime() - t0;
  const Diagnostics d = s.diagnostics();
  return {el, double(steps) * double(s.p.size()) / el, s.timers, s.list.builds - b0,
          double(2 * d.pp_contacts + d.pw_contacts) / double(s.p.size())};
}

void print(const char* label, const Window& w, long long steps) {
  std::printf("%s: %.3f s for %lld steps, %.4g particle-steps/s, %lld list builds, %.2f contacts/particle\n", label, w.seconds, steps,
              w.particle_steps_per_s, w.builds, w.contacts_per_particle);
  std::printf("  time split: contacts (pairs) %.3f s, walls+gather %.3f s, neighbour search %.3f s, integration %.3f s, output %.3f s\n",
              w.t.pairs, w.t.walls_gather, w.t.neighbor, w.t.integrate, w.t.output);
}
}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s CONFIG [steps=3000] [dt=1e-5] [skin=from CONFIG]\n", argv[0]);
    return 2;
  }
  const long long steps = argc > 2 ? std::atoll(argv[2]) : 3000;
  const double dt = argc > 3 ? std::atof(argv[3]) : 1e-5;
  SceneConfig c = load_scene(argv[1]);
  c.simulation.timestep = dt;
  if (argc > 4) c.neighbor.skin = std::atof(argv[4]);
  SetupReport rep;
  System s = build_system(c, rep);
  const int nthreads = omp_get_max_threads();
  const double t_start = c.granulator ? c.granulator->impeller.start_time : 0.0;
  std::printf("scene %s: %zu particles, dt = %g s, skin = %g m; settling to t = %.2f s and running the impeller 0.05 s first\n", argv[1],
              s.p.size(), dt, c.neighbor.skin, t_start);
  const double ts = omp_get_wtime();
  s.initialize();
  s.advance_to(t_start + 0.05);
  std::printf("settling took %.1f s (%.4g particle-steps/s)\n", omp_get_wtime() - ts,
              double(s.step_count) * double(s.p.size()) / (omp_get_wtime() - ts));
  omp_set_num_threads(1);
  const Window one = measure(s, steps);
  omp_set_num_threads(nthreads);
  const Window all = measure(s, steps);
  print("1 thread", one, steps);
  char label[32];
  std::snprintf(label, sizeof label, "%d threads", nthreads);
  print(label, all, steps);
  struct rusage ru;
  getrusage(RUSAGE_SELF, &ru);
  std::printf("speed-up %.2f; peak memory %.1f MiB\n", all.particle_steps_per_s / one.particle_steps_per_s, ru.ru_maxrss / 1024.0);
  std::printf("particle-steps/s: %.4g\n", all.particle_steps_per_s);
  return 0;
}
