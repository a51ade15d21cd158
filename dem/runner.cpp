#include "granulate/dem/runner.hpp"

#include <omp.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <sstream>

#include "granulate/dem/checkpoint.hpp"
#include "granulate/dem/config.hpp"
#include "granulate/dem/output.hpp"
#include "granulate/dem/setup.hpp"
#include "granulate/log.hpp"
#include "granulate/stop.hpp"

namespace granulate::dem {

namespace fs = std::filesystem;


int check_scene(const std::string& config_path) {
  try {
    SceneConfig c = load_scene(config_path);
    std::cout << "# " << config_path << ": valid. Resolved configuration (defaults filled in):\n" << cfg::to_yaml(c) << "\n";
    SetupReport rep;
    System s = build_system(c, rep);
    std::cout << "# " << s.p.size() << " particles, " << s.wall_count() << " walls; " << rep.notes.front() << "\n";
    for (const auto& w : rep.warnings) Log::get().warn(w);
    return 0;
  } catch (const cfg::ConfigError& e) {
    Log::get().error(e.what());
    return 2;
  } catch (const std::exception& e) {
    Log::get().error(config_path + ": " + e.what());
    return 2;
  }
}

int run_scene(const RunOptions& opt) {
  Log& log = Log::get();
  log.set_quiet(opt.quiet);
  SceneConfig c;
  System s;
  SetupReport rep;
  // Everything that can reject the input happens before the output folder is touched.
  try {
    c = load_scene(opt.config_path);
    if (opt.threads >= 0) c.simulation.threads = opt.threads;
    if (c.simulation.threads > 0) omp_set_num_threads(c.simulation.threads);
    s = build_system(c, rep);
  } catch (const cfg::ConfigError& e) {
    log.error(e.what());
    return 2;
  } catch (const std::exception& e) {
    log.error(opt.config_path + ": " + e.what());
    return 2;
  }
  // The thread count does not change results: keep it out of the configuration hash (and the run file).
  const int threads = c.simulation.threads;
  c.simulation.threads = 0;
  const std::string resolved = cfg::to_yaml(c);
  c.simulation.threads = threads;
  const std::uint64_t hash = fnv1a(resolved);

  const bool resume = !opt.resume_dir.empty();
  std::string dir = resume ? opt.resume_dir : opt.out_dir;
  if (dir.empty()) dir = "runs/" + fs::path(opt.config_path).stem().string();
  const std::string ckpt = dir + "/checkpoint.bin";
  RunCounters rc;
  try {
    if (resume) {
      if (!fs::exists(ckpt)) {
        log.error(ckpt + ": no checkpoint to resume from");
        return 2;
      }
      load_checkpoint(ckpt, s, rc, hash);
    }
    fs::create_directories(dir);
  } catch (const std::exception& e) {
    log.error(e.what());
    return 2;
  }
  log.open_file(dir + "/run.log", resume);
  log.info(std::string("granulate ") + (resume ? "resuming " : "running ") + opt.config_path + " -> " + dir);
  log.info(std::to_string(s.p.size()) + " particles, " + std::to_string(s.wall_count()) + " walls, " +
           std::to_string(omp_get_max_threads()) + " threads");
  for (const auto& n : rep.notes) log.info(n);
  for (const auto& w : rep.warnings) log.warn(w);

  std::unique_ptr<RunWriter> writer;
  try {
    if (c.granulator && c.granulator->export_stl)
      for (const auto& nm : granulator_meshes(*c.granulator)) write_stl_binary(dir + "/" + nm.name + ".stl", nm.mesh, nm.name);
    writer = std::make_unique<RunWriter>(dir, s, resolved, resume, s.step_count);
  } catch (const std::exception& e) {
    log.error(std::string("cannot write output in ") + dir + ": " + e.what());
    return 4;
  } catch (...) {
    log.error("cannot write output in " + dir + " (HDF5 error)");
    return 4;
  }

  install_stop_handlers();
  const double out_dt = c.output.interval, ck_dt = c.output.checkpoint_interval, t_end = c.simulation.end_time;
  auto wall0 = std::chrono::steady_clock::now();
  auto last_progress = wall0;
  const long long step0 = s.step_count;
  const double time0 = s.time;
  int code = 0;
  try {
    if (!resume) {
      s.initialize();
      writer->write(s, c.output.snapshots);
      rc.outputs_written = 1;
      rc.checkpoints_written = 1;
    }
    while (s.time < t_end - 0.5 * s.dt) {
      s.step();
      if (s.time >= rc.outputs_written * out_dt - 0.5 * s.dt) {
        const double ta = omp_get_wtime();
        writer->write(s, c.output.snapshots);
        s.timers.output += omp_get_wtime() - ta;
        ++rc.outputs_written;
      }
      if (ck_dt > 0 && s.time >= rc.checkpoints_written * ck_dt - 0.5 * s.dt) {
        ++rc.checkpoints_written;
        save_checkpoint(ckpt, s, rc, hash);
      }
      if (stop_signal() != 0) {
        save_checkpoint(ckpt, s, rc, hash);
        log.warn("interrupted by signal " + std::to_string(stop_signal()) + " at step " + std::to_string(s.step_count) +
                 ", t = " + std::to_string(s.time) + " s; checkpoint written. Continue with: granulate run " + opt.config_path +
                 " --resume " + dir);
        code = 130;
        break;
      }
      const auto now = std::chrono::steady_clock::now();
      const double since = std::chrono::duration<double>(now - last_progress).count();
      if (since >= c.output.progress_interval) {
        last_progress = now;
        const double el = std::chrono::duration<double>(now - wall0).count();
        const double sps = double(s.step_count - step0) / el;
        const double eta = (t_end - s.time) / (s.time - time0) * el;
        char buf[256];
        std::snprintf(buf, sizeof buf, "t = %.4f / %.4f s (%5.1f %%)  %.0f steps/s  %.3g particle-steps/s  %zu particles  ETA %s",
                      s.time, t_end, 100 * s.time / t_end, sps, sps * double(s.p.size()), s.p.size(), human_seconds(eta).c_str());
        log.progress(buf);
      }
    }
    if (code == 0) save_checkpoint(ckpt, s, rc, hash);
  } catch (const InstabilityError& e) {
    log.error("run stopped, unstable: " + std::string(e.what()));
    log.error("output up to the last output time is kept in " + writer->path());
    return 3;
  } catch (const std::exception& e) {
    log.error(std::string("run stopped: ") + e.what());
    return 4;
  }
  const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  const long long steps = s.step_count - step0;
  std::ostringstream os;
  os << "done: t = " << s.time << " s, " << steps << " steps in " << human_seconds(el) << " ("
     << (el > 0 ? double(steps) * double(s.p.size()) / el : 0.0) << " particle-steps/s), " << s.p.size() << " particles, "
     << s.removed << " removed, " << s.list.builds << " neighbour-list builds";
  if (code == 0) log.info(os.str());
  std::ostringstream tm;
  tm << "time split (s): pairs " << s.timers.pairs << ", walls+gather " << s.timers.walls_gather << ", neighbour search "
     << s.timers.neighbor << ", integration " << s.timers.integrate << ", output " << s.timers.output;
  log.info(tm.str());
  if (s.wet.enabled) {
    const WetBalance b = s.wet_balance();
    std::ostringstream wt;
    wt << "wet model: " << s.wet.absorbed << " droplets absorbed, " << s.wet.bounced << " bounced off saturated API, "
       << s.wet.dissolved_particles << " binder particles dissolved, " << s.wet.bridges_formed << " bridges formed, " << s.wet.bridges_ruptured
       << " ruptured, " << s.wet.bridges.size() << " now; balance errors water " << b.water_error << ", binder " << b.binder_error
       << "; time (s): bridges " << s.wet.timers.bridges << ", liquid transfer " << s.wet.timers.transfer << ", spray " << s.wet.timers.spray;
    log.info(wt.str());
    if (s.wet.implicit_limited > 0)
      log.warn("the viscous bridge forces were stiffer than the time step allows explicitly in " + std::to_string(s.wet.implicit_limited) +
               " bridge evaluations (c dt > m*); their implicit treatment kept the run stable (docs/wet.md)");
  }
  log.info("output: " + writer->path() + " (open " + dir + "/run.xmf in ParaView)");
  return code;
}

}  // namespace granulate::dem
