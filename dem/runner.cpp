#include "granulate/dem/runner.hpp"

#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <sstream>

#include "granulate/dem/checkpoint.hpp"
#include "granulate/dem/config.hpp"
#include "granulate/dem/output.hpp"
#include "granulate/dem/setup.hpp"
#include "granulate/dem/window.hpp"
#include "granulate/errors.hpp"
#include "granulate/log.hpp"
#include "granulate/outdir.hpp"
#include "granulate/stop.hpp"

namespace granulate::dem {

namespace fs = std::filesystem;


int check_scene(const std::string& config_path) {
  try {
    SceneConfig c = load_scene(config_path);
    std::cout << "# " << config_path << ": valid. Resolved configuration (defaults filled in):\n" << cfg::to_yaml(c) << "\n";
    SetupReport rep;
    System s = build_system(c, rep);
    std::cout << "# " << s.p.size() << " particles, " << s.wall_count() << " walls\n";
    for (const auto& n : rep.notes) std::cout << "# " << n << "\n";
    for (const auto& line : pair_coefficient_lines(s, c)) std::cout << "# " << line << "\n";
    for (const auto& w : rep.warnings) Log::get().warn(w);
    return 0;
  } catch (...) {
    const int code = report_exception(config_path);
    return code == exit_code::kInternal ? code : exit_code::kInput;  // check reports input problems as such
  }
}

std::vector<std::string> pair_coefficient_lines(const System& s, const SceneConfig& c) {
  // The material pairs that can meet in this scene (particle-particle among the materials in use, and each
  // particle material with each wall material), with the coefficients that apply: nobody should run on
  // the defaults without knowing it.
  std::vector<int> used(s.materials.size(), 0);
  for (int m : s.p.mat) used[std::size_t(m)] |= 1;
  for (const auto& ins : c.particles.insert) used[std::size_t(s.material_index(ins.material))] |= 1;
  for (const auto& nz : s.wet.nozzles) used[std::size_t(nz.material)] |= 1;
  for (const auto& w : s.planes) used[std::size_t(w.material)] |= 2;
  for (const auto& w : s.cylinders) used[std::size_t(w.material)] |= 2;
  for (const auto& w : s.meshes) used[std::size_t(w.material)] |= 2;
  std::vector<std::string> out;
  const std::size_t limit = 200;
  std::size_t count = 0;
  for (std::size_t a = 0; a < used.size(); ++a)
    for (std::size_t b = a; b < used.size(); ++b) {
      const bool pp = (used[a] & 1) && (used[b] & 1), pw = ((used[a] & 1) && (used[b] & 2)) || ((used[a] & 2) && (used[b] & 1));
      if (!pp && !pw) continue;
      if (++count > limit) continue;
      const PairCoeffs k = s.pairs.coeffs(int(a), int(b));
      std::ostringstream os;
      os << "pair " << s.materials[a].name << " - " << s.materials[b].name << ": restitution " << k.restitution << ", sliding friction "
         << k.sliding_friction << ", rolling friction " << k.rolling_friction
         << (s.pairs.overridden(int(a), int(b)) ? " (interactions.pairs)" : " (interactions.default)");
      out.push_back(os.str());
    }
  if (count > limit) out.push_back("... and " + std::to_string(count - limit) + " more pairs");
  return out;
}

namespace {
/// How OpenMP threads wait at barriers, as the environment set it (the `granulate` program sets
/// GOMP_SPINCOUNT=1000 unless the user chose: app/main.cpp, docs/performance.md "Threads on a shared
/// machine"): " (OpenMP wait: ...)", or "" where nothing is set.
std::string openmp_wait_note() {
  std::string out;
  for (const char* name : {"OMP_WAIT_POLICY", "GOMP_SPINCOUNT"})
    if (const char* v = std::getenv(name)) out += std::string(out.empty() ? "" : ", ") + name + "=" + v;
  return out.empty() ? out : " (OpenMP wait: " + out + ")";
}

// ---- the observers `granulate run` is made of (window.hpp) -------------------------------------------------

/// Due times are counted (index x interval), never accumulated, so they do not drift; a step that ends
/// within half a step of a due time writes it.
bool due(const System& s, double t, long long index, double interval) { return t >= double(index) * interval - 0.5 * s.dt; }

/// Time-series rows every output.interval, snapshots every output.snapshot_interval (with their contacts
/// when output.contacts: captured by the step that ends at the snapshot), and the wet collision tally.
class OutputObserver : public StepObserver {
 public:
  OutputObserver(RunWriter& w, const OutputConfig& c, RunCounters& rc, bool wet) : w_(w), c_(c), rc_(rc), wet_(wet) {}
  bool wants_contact_events() const override { return wet_; }  // the collision tally of the wet time series
  void write_initial(System& s) {
    w_.write(s, true, c_.snapshots, rc_.collisions);
    rc_.outputs_written = 1;
    rc_.snapshots_written = c_.snapshots ? 1 : 0;
    rc_.collisions = CollisionTally{{0, 0, 0}, s.time};
  }
  void before_step(System& s) override {
    // The same arithmetic as the test after the step (time += dt), so the prediction cannot disagree.
    s.capture_contacts = c_.snapshots && c_.contacts && due(s, s.time + s.dt, rc_.snapshots_written, c_.snapshot_dt());
  }
  bool after_step(System& s) override {
    s.tally_api_collisions(rc_.collisions);
    const bool row = due(s, s.time, rc_.outputs_written, c_.interval);
    const bool snap = c_.snapshots && due(s, s.time, rc_.snapshots_written, c_.snapshot_dt());
    if (row || snap) {
      const double ta = omp_get_wtime();
      w_.write(s, row, snap, rc_.collisions);
      s.timers.output += omp_get_wtime() - ta;
      rc_.outputs_written += row;
      rc_.snapshots_written += snap;
      if (row) rc_.collisions = CollisionTally{{0, 0, 0}, s.time};
    }
    return true;
  }

 private:
  RunWriter& w_;
  const OutputConfig& c_;
  RunCounters& rc_;
  bool wet_;
};

/// A checkpoint every output.checkpoint_interval (0: none during the run).
class CheckpointObserver : public StepObserver {
 public:
  CheckpointObserver(std::string path, double interval, RunCounters& rc, std::uint64_t hash)
      : path_(std::move(path)), dt_(interval), rc_(rc), hash_(hash) {}
  bool after_step(System& s) override {
    if (dt_ > 0 && due(s, s.time, rc_.checkpoints_written, dt_)) {
      ++rc_.checkpoints_written;
      save_checkpoint(path_, s, rc_, hash_);
    }
    return true;
  }

 private:
  std::string path_;
  double dt_;
  RunCounters& rc_;
  std::uint64_t hash_;
};

/// SIGINT / SIGTERM: checkpoint, say how to continue, end the window.
class SignalObserver : public StepObserver {
 public:
  SignalObserver(std::string path, RunCounters& rc, std::uint64_t hash, std::string resume_command)
      : path_(std::move(path)), rc_(rc), hash_(hash), resume_(std::move(resume_command)) {}
  bool after_step(System& s) override {
    if (stop_signal() == 0) return true;
    signal_ = stop_signal();
    save_checkpoint(path_, s, rc_, hash_);
    Log::get().warn("interrupted by signal " + std::to_string(signal_) + " at step " + std::to_string(s.step_count) + ", t = " +
                    std::to_string(s.time) + " s; checkpoint written. Continue with: " + resume_);
    return false;
  }
  int signal() const { return signal_; }

 private:
  std::string path_;
  RunCounters& rc_;
  std::uint64_t hash_;
  std::string resume_;
  int signal_ = 0;
};

/// A progress line every progress_interval wall-clock seconds.
class ProgressObserver : public StepObserver {
 public:
  ProgressObserver(double interval, double t_end) : interval_(interval), t_end_(t_end) {}
  void start(const System& s) {
    wall0_ = last_ = std::chrono::steady_clock::now();
    step0_ = s.step_count;
    time0_ = s.time;
  }
  bool after_step(System& s) override {
    const auto now = std::chrono::steady_clock::now();
    if (std::chrono::duration<double>(now - last_).count() < interval_) return true;
    last_ = now;
    const double el = std::chrono::duration<double>(now - wall0_).count();
    const double sps = double(s.step_count - step0_) / el;
    const double eta = (t_end_ - s.time) / (s.time - time0_) * el;
    char buf[256];
    std::snprintf(buf, sizeof buf, "t = %.4f / %.4f s (%5.1f %%)  %.0f steps/s  %.3g particle-steps/s  %zu particles  ETA %s", s.time,
                  t_end_, 100 * s.time / t_end_, sps, sps * double(s.p.size()), s.p.size(), human_seconds(eta).c_str());
    Log::get().progress(buf);
    return true;
  }
  double elapsed() const { return std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0_).count(); }
  long long first_step() const { return step0_; }

 private:
  double interval_, t_end_;
  std::chrono::steady_clock::time_point wall0_, last_;
  long long step0_ = 0;
  double time0_ = 0;
};

}  // namespace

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
    if (opt.end_time && !opt.end_time_after_checkpoint) c.simulation.end_time = *opt.end_time;  // (+W: at the checkpoint)
    if (c.simulation.threads > 0) omp_set_num_threads(c.simulation.threads);
    s = build_system(c, rep);
  } catch (...) {
    return report_exception(opt.config_path);
  }
  // Neither the thread count (results do not depend on it) nor the end time or step budget (a run can be
  // extended) nor the safety guards that only stop a run (safety.max_speed, safety.max_overlap_ratio: a run
  // a guard stopped resumes from its last checkpoint with the guard relaxed, the same trajectory) is part of
  // the configuration hash that a checkpoint must match. Checkpoints written before the guards left the hash
  // (2026-12-21) carry the hash with them, which the same configuration still gives (legacy).
  SceneConfig hashed = c;
  hashed.simulation.threads = 0;
  hashed.simulation.end_time = 0;
  hashed.simulation.max_steps = 0;
  const std::uint64_t legacy_hash = fnv1a(cfg::to_yaml(hashed));
  hashed.safety.max_speed = 0;
  hashed.safety.max_overlap_ratio = 0;
  const std::uint64_t hash = fnv1a(cfg::to_yaml(hashed));
  const std::string resolved = cfg::to_yaml(c);

  const bool resume = !opt.resume_dir.empty();
  std::string dir = resume ? opt.resume_dir : opt.out_dir;
  if (dir.empty()) dir = "runs/" + fs::path(opt.config_path).stem().string();
  const std::string ckpt = dir + "/checkpoint.bin";
  // The granulator meshes a new run exports (generated once: their names guard the folder, then written).
  const std::vector<NamedMesh> stl = c.granulator && c.granulator->export_stl && !resume ? granulator_meshes(*c.granulator) : std::vector<NamedMesh>{};
  RunCounters rc;
  try {
    if (resume) {
      if (!fs::exists(ckpt)) throw InputError(ckpt + ": no checkpoint to resume from");
      if (!fs::exists(dir + "/run.h5"))
        throw InputError(dir + "/run.h5 is missing: a resumed run would hold only the rows after the checkpoint. Start a new run "
                               "(--out), or restore run.h5");
      load_checkpoint(ckpt, s, rc, hash, legacy_hash);
      if (opt.end_time_after_checkpoint) {
        c.simulation.end_time = s.time + *opt.end_time;
        check_step_budget(c, s.dt);  // (build_system checked the configuration's end time, not this one)
      }
      if (s.time > c.simulation.end_time + 0.5 * s.dt)
        throw InputError("the checkpoint in " + dir + " is at t = " + cfg::format_number(s.time) + " s, after end_time = " +
                         cfg::format_number(c.simulation.end_time) + " s; give a later --end-time");
    } else {
      std::vector<std::string> files = {"run.h5", "run.xmf", "run.log", "checkpoint.bin"};
      if (c.coupling) files.push_back("kernels.h5");
      for (const auto& nm : stl) files.push_back(nm.name + ".stl");
      prepare_output_dir(dir, files, opt.overwrite);
    }
    log.open_file(dir + "/run.log", resume);
  } catch (...) {
    return report_exception(opt.config_path);  // a damaged or foreign checkpoint is InputError: exit 2
  }
  log.info(std::string("granulate ") + (resume ? "resuming " : "running ") + opt.config_path + " -> " + dir);
  // (Where a resumed segment starts, for anyone timing or auditing the run's pieces from its log.)
  if (resume) {
    std::ostringstream from;
    from << "from the checkpoint at t = " << s.time << " s (step " << s.step_count << ")";
    log.info(from.str());
  }
  log.info(std::to_string(s.p.size()) + " particles, " + std::to_string(s.wall_count()) + " walls, " +
           std::to_string(std::min(omp_get_max_threads(), omp_get_thread_limit())) + " threads" +  // (OMP_THREAD_LIMIT caps the teams)
           openmp_wait_note());
  for (const auto& n : rep.notes) log.info(n);
  for (const auto& w : rep.warnings) log.warn(w);

  std::unique_ptr<RunWriter> writer;
  std::vector<std::unique_ptr<StepObserver>> extra;
  try {
    for (const auto& nm : stl) write_stl_binary(dir + "/" + nm.name + ".stl", nm.mesh, nm.name);
    writer = std::make_unique<RunWriter>(dir, s, resolved, resume, s.step_count, c.output.contacts);
    if (opt.observers) extra = opt.observers(c, s, dir, resume, hash);
  } catch (...) {
    log.error("cannot write the output in " + dir);
    return report_exception(opt.config_path);
  }

  install_stop_handlers();
  const double t_end = c.simulation.end_time;
  OutputObserver output(*writer, c.output, rc, s.wet.enabled);
  CheckpointObserver checkpoints(ckpt, c.output.checkpoint_interval, rc, hash);
  SignalObserver signals(ckpt, rc, hash, "granulate run " + opt.config_path + " --resume " + dir);
  ProgressObserver progress(c.output.progress_interval, t_end);
  int code = 0;
  try {
    if (!resume) {
      s.capture_contacts = c.output.snapshots && c.output.contacts;
      s.initialize();
      output.write_initial(s);
      rc.checkpoints_written = 1;
    }
    progress.start(s);
    std::vector<StepObserver*> observers = {&output};
    for (auto& e : extra) observers.push_back(e.get());
    observers.insert(observers.end(), {&checkpoints, &signals, &progress});
    const WindowResult w = run_until(s, t_end, observers);
    if (w.stopped && signals.signal() != 0) code = exit_code::kInterrupted;
    if (code == 0) save_checkpoint(ckpt, s, rc, hash);
  } catch (const InstabilityError& e) {
    log.error("run stopped, unstable: " + std::string(e.what()));
    log.error("output up to the last output time is kept in " + writer->path());
    return exit_code::kUnstable;
  } catch (...) {
    // An output that could not be written (disk full, file system gone): the state is still sound, so a
    // checkpoint is tried, and everything written so far stays readable.
    const int failed = report_exception(opt.config_path);
    try {
      save_checkpoint(ckpt, s, rc, hash);
      log.error("run stopped at t = " + cfg::format_number(s.time) + " s; checkpoint written (continue with --resume " + dir +
                " once there is room)");
    } catch (...) {
      log.error("run stopped at t = " + cfg::format_number(s.time) + " s; the checkpoint could not be written either (the last one is kept)");
    }
    return failed;
  }
  const double el = progress.elapsed();
  const long long steps = s.step_count - progress.first_step();
  std::ostringstream os;
  os << "done: t = " << s.time << " s, " << steps << " steps in " << human_seconds(el) << " ("
     << (el > 0 ? double(steps) * double(s.p.size()) / el : 0.0) << " particle-steps/s), " << s.p.size() << " particles, "
     << s.removed << " removed, " << s.list.builds << " neighbour-list builds";
  if (code == 0) log.info(os.str());
  std::ostringstream tm;
  tm << "time split (s): pairs " << s.timers.pairs << ", walls+gather " << s.timers.walls_gather << ", neighbour search "
     << s.timers.neighbor << ", integration " << s.timers.integrate << ", output " << s.timers.output;
  if (s.substeps > 1) tm << ", droplet sub-cycle " << s.timers.droplets;  // (simulation.bulk_steps > 1)
  if (s.droplet_bulk_step)
    tm << " (droplet steps: " << s.droplet_steps_coarse << " at the bulk step, " << s.droplet_steps_fine << " sub-cycled, "
       << s.droplet_stray_builds << " list builds in the sub-cycle; " << s.droplet_group_steps << " bulk steps in groups, "
       << s.droplet_group_fallbacks << " handed back to the serial sub-cycle)";
  log.info(tm.str());
  if (s.wet.enabled) {
    const WetBalance b = s.wet_balance();
    std::ostringstream wt;
    wt << "wet model: " << s.wet.absorbed << " droplets absorbed, " << s.wet.bounced << " bounced off saturated API, "
       << s.wet.dissolved_particles << " binder particles dissolved, " << s.wet.bridges_formed << " bridges formed, " << s.wet.bridges_ruptured
       << " ruptured, " << s.wet.live_bridges() << " now; balance errors water " << b.water_error << ", binder " << b.binder_error
       << "; time (s): bridges " << s.wet.timers.bridges << ", liquid transfer " << s.wet.timers.transfer << ", spray " << s.wet.timers.spray;
    log.info(wt.str());
    if (s.wet.implicit_limited > 0)
      log.warn("the viscous bridge forces were stiffer than the time step allows explicitly in " + std::to_string(s.wet.implicit_limited) +
               " bridge evaluations (c dt > m*); their implicit treatment kept the run stable (docs/wet.md)");
    if (s.wet.damper_scaled > 0)
      log.info("the viscous dampers of a particle's bridges together would have taken more than its velocity in " +
               std::to_string(s.wet.damper_scaled) + " particle-steps; they were scaled to take at most all of it (docs/wet.md \"The dampers' loads\")");
    if (s.wet.bridge_sorts > 0)
      log.info("bridges sorted into their members' order " + std::to_string(s.wet.bridge_sorts) +
               " times in this process (neighbor.bridge_sort_interval; docs/performance.md \"Bridges in their members' order\")");
    if (s.wet.network_solves > 0) {
      std::ostringstream nw;
      nw << "viscous dampers' network solve (liquid.viscous_solve: network) in this process: " << s.wet.network_solves << " solves, "
         << s.wet.network_iterations << " conjugate-gradient iterations (" << double(s.wet.network_iterations) / double(s.wet.network_solves)
         << " a solve, at most " << s.wet.network_max_iterations << ")";
      if (s.wet.network_unconverged > 0) nw << "; " << s.wet.network_unconverged << " solves stopped at the iteration limit before the tolerance";
      if (s.wet.network_unconverged > 0) log.warn(nw.str());
      else log.info(nw.str());
    }
  }
  log.info("output: " + writer->path() + " (open " + dir + "/run.xmf in ParaView)");
  return code;
}

}  // namespace granulate::dem
