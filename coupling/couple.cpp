#include "granulate/coupling/couple.hpp"

#include <H5Cpp.h>
#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>

#include "couple_inputs.hpp"
#include "granulate/coupling/checkpoint.hpp"
#include "granulate/coupling/dem_source.hpp"
#include "granulate/coupling/driver.hpp"
#include "granulate/dem/checkpoint.hpp"
#include "granulate/dem/config.hpp"
#include "granulate/dem/setup.hpp"
#include "granulate/dem/window.hpp"
#include "granulate/errors.hpp"
#include "granulate/h5.hpp"
#include "granulate/log.hpp"
#include "granulate/outdir.hpp"
#include "granulate/pbm/output.hpp"
#include "granulate/pbm/run.hpp"
#include "granulate/stop.hpp"

namespace granulate::coupling {

namespace fs = std::filesystem;

namespace {

/// Forwards to the DEM source, saying on the terminal that a DEM window is running (the phase of the run).
struct AnnouncedSource : WindowSource {
  WindowSource* inner = nullptr;
  std::size_t* windows = nullptr;
  WindowReport window(double t, const std::vector<double>& N, const std::string& why) override {
    char buf[160];
    std::snprintf(buf, sizeof buf, "t = %.4g s  phase: DEM window %zu (%s)", t, *windows, why.c_str());
    Log::get().progress(buf);
    return inner->window(t, N, why);
  }
};

/// The DEM checkpoint that goes with a coupled checkpoint taken after `windows` windows: two files, used
/// in turn, so that writing the next never touches the one the current couple.chk names.
std::string ck_dem_name(std::uint64_t windows) { return windows % 2 ? "couple.dem.1.chk" : "couple.dem.0.chk"; }

/// Writes one window of the coupled run under /coupling/windows/wNNNNN of couple.h5.
void write_window(H5::H5File& file, std::size_t index, const WindowRecord& w, const DemWindowSource& src, const KernelPrecision& prec) {
  if (!file.nameExists("/coupling")) file.createGroup("/coupling");
  if (!file.nameExists("/coupling/windows")) file.createGroup("/coupling/windows");
  char name[48];
  std::snprintf(name, sizeof name, "/coupling/windows/w%05zu", index);
  H5::Group g = file.createGroup(name);
  h5::attr(g, "t", w.t);
  h5::attr(g, "why", w.why);
  h5::attr(g, "dem_steps", w.report.dem_steps);
  h5::attr(g, "dem_time", w.report.dem_time);
  h5::attr(g, "wall_seconds", w.report.wall_seconds);
  h5::attr(g, "statistics_end", w.report.note);
  const WindowStats& st = src.windows().back();
  h5::attr(g, "dem_start", st.start);
  h5::attr(g, "dem_end", st.end);
  const PbmKernels& k = src.kernels().back();
  const std::size_t n = k.classes, nc = k.compartments;
  std::vector<double> beta, psi, err;
  for (std::size_t c = 0; c < nc; ++c) {
    beta.insert(beta.end(), k.beta[c].begin(), k.beta[c].end());
    psi.insert(psi.end(), k.psi[c].begin(), k.psi[c].end());
    for (std::size_t q = 0; q < k.beta[c].size(); ++q) err.push_back(k.beta[c][q] * k.beta_rel_err[c][q]);
  }
  h5::dataset(g, "kernel", beta, {nc, n, n});
  h5::dataset(g, "kernel_err", err, {nc, n, n});
  // The statistics' error the window reached: the impacts its kernels count, and the relative standard
  // error of the coalescence rate they sum to.
  h5::attr(g, "coalescing_impacts", prec.impacts);
  h5::attr(g, "coalescing_rate_error", prec.relative_error);
  h5::dataset(g, "psi", psi, {nc, n, n});
  h5::dataset(g, "exchange", k.exchange, {nc, nc});
  if (!k.carrier_share.empty()) h5::dataset(g, "carrier_share", k.carrier_share, {nc, n});
  std::vector<double> number, viscosity;
  for (const auto& c : st.comp) {
    number.push_back(c.number);
    // The compartment's mean external-liquid viscosity over its wet granules' classes, weighted by the
    // classes' window-mean populations (Pa s; 0 without wet granules).
    double wet = 0, mu = 0;
    for (std::size_t i = 0; i < c.viscosity_mean.size() && i < c.N_mean.size(); ++i)
      if (c.viscosity_mean[i] > 0) {
        wet += c.N_mean[i];
        mu += c.N_mean[i] * c.viscosity_mean[i];
      }
    viscosity.push_back(wet > 0 ? mu / wet : 0.0);
  }
  h5::dataset(g, "dem_population", number, {nc});
  h5::dataset(g, "dem_viscosity", viscosity, {nc});
  if (w.why != "start" && !src.updates().empty()) {
    const BedUpdate& u = src.updates().back();
    h5::attr(g, "granules_before", (long long)u.granules_before);
    h5::attr(g, "granules_after", (long long)u.granules_after);
    h5::attr(g, "merged", (long long)u.merged);
    h5::attr(g, "added", (long long)u.added);
    h5::attr(g, "residual_volume", u.residual);
    h5::attr(g, "bed_volume", u.bed_volume);
    h5::attr(g, "not_placed_volume", u.not_placed);
    h5::attr(g, "settle_time", u.settle_time);
    h5::attr(g, "settled", (long long)u.settled);
    h5::attr(g, "too_large", (long long)u.too_large);
    h5::attr(g, "growth_steps", u.growth_steps);
    h5::attr(g, "relax_capped", (long long)u.relax_capped);
    if (u.solid_pbm > 0) {
      h5::attr(g, "liquid_before", u.liquid_before);
      h5::attr(g, "liquid_after", u.liquid_after);
      h5::attr(g, "liquid_pbm", u.liquid_pbm);
      h5::attr(g, "solid_pbm", u.solid_pbm);
      h5::attr(g, "droplets_removed", u.droplets_removed);
      h5::attr(g, "liquid_short", (long long)u.liquid_short);
      h5::attr(g, "liquid_penetrated", u.penetrated);
      h5::attr(g, "penetration_time", u.penetration_time);
      h5::attr(g, "dem_time_between", u.dem_time_between);
      h5::attr(g, "pores_before_set", u.pores_before);
      h5::attr(g, "pores_after_set", u.pores_after);
    }
  }
  if (!k.spray_split.empty()) h5::dataset(g, "spray_split", k.spray_split, {nc});
  // The window's DEM statistics the kernels came from (counts, populations, histograms, liquid), as
  // kernels.h5 holds them: what a user re-derives other kernels from, or pools over windows.
  H5::Group sg = g.createGroup("statistics");
  write_window_stats(sg, st);
  double rate = 0;
  for (const auto& [c, r] : w.report.update.spray_rates) rate += r;
  h5::attr(g, "spray_rate", rate);
  if (src.system().wet.enabled) {
    // The DEM's water and binder balances at the window's end (the liquid the coupling set booked in).
    const dem::WetBalance b = src.system().wet_balance();
    h5::attr(g, "dem_water_error", b.water_error);
    h5::attr(g, "dem_binder_error", b.binder_error);
    h5::attr(g, "dem_water_sprayed", b.water_sprayed);
    h5::attr(g, "dem_water_coupled", b.water_coupled);
    double bed_liquid = 0, pores = 0;  // the granules' liquid at the window's end, m^3 (surface, pores, bridges)
    const dem::System& sys = src.system();
    for (std::size_t i = 0; i < sys.p.size(); ++i)
      if (is_granule(sys, i)) {
        bed_liquid += src.granule_liquid(i);
        pores += (sys.wet.L.iw[i] + sys.wet.L.ib[i]) / sys.wet.liq.density;
      }
    h5::attr(g, "bed_liquid", bed_liquid);
    h5::attr(g, "bed_liquid_in_pores", pores);
  }
  file.flush(H5F_SCOPE_GLOBAL);
}

}  // namespace

int run_couple(const std::string& config_path, const std::string& out_dir, bool overwrite, bool resume, long long stop_after_windows,
               const std::string& start_from, bool start_only) {
  Log& log = Log::get();
  std::optional<CoupleInputs> loaded = load_couple_inputs_or_report(config_path);
  if (!loaded) return 2;
  CoupleInputs& in = *loaded;
  const CoupleConfig& cc = in.cc;
  dem::SceneConfig& scene = in.scene;
  const pbm::PbmConfig& pc = in.pc;
  pbm::PbmModel& model = in.model;
  const std::string &scene_path = in.scene_path, &pbm_path = in.pbm_path;
  const Schedule& sched = in.sched;
  const std::string dir = out_dir.empty() ? "runs/" + fs::path(config_path).stem().string() : out_dir;
  std::unique_ptr<pbm::PbmWriter> writer;
  std::unique_ptr<dem::System> sys;
  std::unique_ptr<DemWindowSource> src;
  const std::size_t n = model.grid.size(), nc = model.compartments();
  const bool two_d = bool(model.net2);
  const std::size_t ny = two_d ? model.net2->liquid_grid().size() : 1;
  std::vector<double> N0;
  WindowReport start;
  CoupledCheckpoint ck;
  // The checkpoint is valid for these files' text only.
  const std::uint64_t hash = config_hash(config_path, scene_path, pbm_path);
  const auto w0 = std::chrono::steady_clock::now();  // the wall clock of the whole run, start window included
  try {
    // The bed first: a bed the classes do not hold is refused before the output folder is touched.
    if (scene.simulation.threads > 0) omp_set_num_threads(scene.simulation.threads);
    dem::SetupReport rep;
    sys = std::make_unique<dem::System>(dem::build_system(scene, rep));
    sys->initialize();
    DemSourceOptions o;
    o.kernel = cc.kernel;
    o.liquid_pairs = cc.coalescing_pairs != "all";  // (resolved: liquid or liquid-share)
    o.balanced_exchange = cc.exchange == "balanced";
    o.coalescence.density = cc.density;
    o.coalescence.restitution = cc.restitution;
    o.coalescence.asperity = cc.asperity;
    o.settle_chunk = cc.settle_chunk;
    o.settle_tolerance = cc.settle_tolerance;
    o.settle_max = cc.settle_max;
    o.growth_stage = cc.growth_stage;
    o.stage_steps = cc.growth_steps;
    o.relax_overlap = cc.growth_overlap;
    o.relax_max_steps = cc.growth_relax_max;
    o.seed = (unsigned)scene.simulation.seed;
    if (model.net2) {
      o.liquid_pivots = model.net2->liquid_grid().y;
      o.with_spray = true;
      o.sprayed_volume_rate = [&sched](double t) { return sched.rate_at(t); };
    }
    if (cc.mode == "two-way") {  // dem-only: the DEM runs its scene's own schedule
      o.spraying = [&sched](double t) { return sched.spraying(t); };
      o.rpm = [&sched](double t) { return sched.rpm_at(t); };
    }
    const double gap = scene.granulator ? scene.granulator->impeller.clearance : 0.0;
    src = std::make_unique<DemWindowSource>(*sys, *scene.coupling, model.grid.x, o, gap);
    try {
      (void)src->class_numbers();
    } catch (const std::invalid_argument& e) {
      log.error(scene_path + ": " + e.what());
      return 2;
    }
    if (resume) {
      // Continue from the checkpoint: the DEM as it was after the last window, the window source's state,
      // the kernels in force and the PBM's exact restart point; couple.h5 keeps what came before it.
      if (cc.mode != "two-way") {
        log.error(config_path + ": mode " + cc.mode + " cannot be resumed (only two-way runs write checkpoints)");
        return 2;
      }
      for (const char* f : {"couple.h5", "couple.chk"})
        if (!fs::is_regular_file(dir + "/" + f)) {
          log.error(dir + ": no " + std::string(f) + " to resume from (start the run with --out)");
          return 2;
        }
      try {
        ck = load_coupled_checkpoint(dir + "/couple.chk", hash);
        dem::RunCounters rc;
        dem::load_checkpoint(dir + "/" + ck_dem_name(ck.windows), *sys, rc, hash);
        src->restore(ck.source);
      } catch (const InputError& e) {
        log.error(e.what());
        return 2;
      }
      log.open_file(dir + "/couple.log", true);
      log.info("granulate couple " + config_path + " --resume " + dir + ": from window " + std::to_string(ck.windows - 1) + " at t = " +
               cfg::format_number(ck.restart.t) + " s (" + std::to_string(ck.restart.outputs_done) + " outputs kept)");
      N0 = ck.N0;
      writer = std::make_unique<pbm::PbmWriter>(dir + "/couple.h5", pc, model.grid, two_d ? &model.net2->liquid_grid() : nullptr, N0,
                                                ck.restart.outputs_done, ck.restart.trigger_times.size());
      // Windows after the checkpoint ran again below.
      H5::Group ws = writer->file().openGroup("/coupling/windows");
      for (std::uint64_t k = ck.windows;; ++k) {
        char name[32];
        std::snprintf(name, sizeof name, "w%05llu", (unsigned long long)k);
        if (!ws.nameExists(name)) break;
        ws.unlink(name);
      }
      if (two_d) model.net2->apply(ck.update);
      else model.net1->apply(ck.update);
    } else {
      // The DEM's start (its state at coupling.window.start) from an earlier run: loaded and checked before
      // the output folder is touched, so that a start made for another scene writes nothing.
      const std::uint64_t skey = start_hash(in);
      std::string start_file;
      if (!start_from.empty()) {
        start_file = fs::is_directory(start_from) ? start_from + "/couple.start.chk" : start_from;
        try {
          if (!fs::is_regular_file(start_file)) throw InputError("--start-from " + start_from + ": no DEM start there (couple.start.chk, written by every coupled run)");
          dem::RunCounters rc;
          dem::load_checkpoint(start_file, *sys, rc, skey);
        } catch (const InputError& e) {
          const std::string what = e.what();
          log.error(what.find("different configuration") != std::string::npos
                        ? "--start-from " + start_file + ": made from another scene, seed, safety section or coupling.window.start than " +
                              config_path + " uses (" + what + ")"
                        : what);
          return 2;
        }
      }
      prepare_output_dir(dir, {"couple.h5", "couple.log", "couple.chk", "couple.dem.0.chk", "couple.dem.1.chk", "couple.start.chk"}, overwrite);
      log.open_file(dir + "/couple.log", false);
      log.info("granulate couple " + config_path + " -> " + dir + ": DEM " + scene_path + " (" + std::to_string(sys->p.size()) + " particles), PBM " +
               pbm_path + " (" + std::to_string(nc) + " compartments x " + std::to_string(n) + " classes), " + cc.mode + ", kernel " + cc.kernel);
      // The bed as the scene prepares it (settling, impeller start, spray start) up to coupling.window.start,
      // then the PBM starts from it: the first window's class populations per compartment. That state is
      // written (couple.start.chk) for other runs of the same scene to start from (--start-from): the runs of
      // a study or a benchmark then share the approach instead of repeating it.
      double approach_wall = 0;
      if (!start_file.empty()) {
        char t_s[32];
        std::snprintf(t_s, sizeof t_s, "%.4g", sys->time);
        log.info("DEM start from " + start_file + ": t = " + t_s + " s, step " + std::to_string(sys->step_count) +
                 " (the approach to coupling.window.start is not run again)");
      } else {
        const auto a0 = std::chrono::steady_clock::now();
        if (sys->time < scene.coupling->window.start - 0.5 * sys->dt) {
          log.info("DEM from t = " + cfg::format_number(sys->time) + " s to coupling.window.start = " + cfg::format_number(scene.coupling->window.start) +
                   " s before the first window");
          dem::run_until(*sys, scene.coupling->window.start, {});
        }
        approach_wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - a0).count();
        dem::save_checkpoint(dir + "/couple.start.chk", *sys, dem::RunCounters{}, skey);
        if (start_only) {
          char buf[200];
          std::snprintf(buf, sizeof buf, "DEM start written: %s/couple.start.chk (t = %.4g s, step %lld, %.1f s of wall time); --start-only: no windows, no PBM",
                        dir.c_str(), sys->time, sys->step_count, approach_wall);
          log.info(buf);
          return 0;
        }
      }
      log.info("start window: DEM from t = " + cfg::format_number(sys->time) + " s");
      start = src->window(0.0, {}, "start");
      const WindowStats& first = src->windows().back();
      if (two_d) {
        // Solid x liquid: the bed at the start window's end, each granule's liquid on the liquid pivots.
        double above = 0;
        N0 = src->liquid_state(&above);
        if (above > 0) {
          const auto& y = model.net2->liquid_grid().y;
          log.error(pbm_path + ": liquid_grid: the bed's granules carry up to " + cfg::format_number(above + y.back()) +
                    " m^3 of liquid, beyond the grid's last pivot " + cfg::format_number(y.back()) + " m^3: raise liquid_grid.classes or ratio");
          return 2;
        }
      } else {
        N0.assign(nc * n, 0.0);
        for (std::size_t c = 0; c < nc; ++c)
          for (std::size_t k = 0; k < n; ++k) N0[c * n + k] = first.comp[c].N_mean[k];
      }
      // The PBM holds its granules at the class pivots; a bed whose granules are not there (monodisperse 2 mm
      // spheres between two pivots) has another volume in the PBM than in the DEM, and the first update then
      // re-grains the bed (more or fewer granules of the pivot volumes) to keep the DEM's solid volume.
      {
        double v_pbm = 0;
        for (std::size_t q = 0; q < N0.size(); ++q) v_pbm += N0[q] * model.grid.x[(q / ny) % n];
        const double v_bed = src->bed_volume(), off = v_pbm / v_bed - 1;
        if (std::fabs(off) > 0.02) {
          char buf[200];
          std::snprintf(buf, sizeof buf, "the PBM's initial solid volume is %+.1f %% off the bed's %.4g m^3", 100 * off, v_bed);
          log.warn("the bed's granules are not at the class pivots: " + std::string(buf) +
                   "; the first update re-grains the bed to keep the DEM's volume (choose coupling.classes whose pivots, v_min ratio^(i + 1/2), "
                   "are the DEM's sizes)");
        }
      }
      writer = std::make_unique<pbm::PbmWriter>(dir + "/couple.h5", pc, model.grid, two_d ? &model.net2->liquid_grid() : nullptr, N0);
      H5::Group root = writer->file().openGroup("/");
      h5::attr(root, "coupled_scene", scene_path);
      h5::attr(root, "coupled_kernel", cc.kernel);
      h5::attr(root, "coupled_coalescing_pairs", cc.coalescing_pairs);
      h5::attr(root, "coupled_mode", cc.mode);
      h5::attr(root, "config_fingerprint", config_fingerprint(hash));
      h5::attr(root, "initial_bed_volume", src->bed_volume());
      // The approach to window.start: its wall time in this run (0 when the start was loaded) and where it
      // came from; wall_seconds includes the former only.
      h5::attr(root, "dem_start_from", start_file.empty() ? std::string("this run") : start_file);
      h5::attr(root, "approach_wall_seconds", approach_wall);
      h5::attr(root, "process_spray_start", sched.start);
      h5::attr(root, "process_spray_stop", sched.stop);
      h5::attr(root, "process_spray_rate", sched.rate);
    }
  } catch (const dem::InstabilityError& e) {
    log.error(std::string("DEM unstable in the start window: ") + e.what());
    return 3;
  } catch (...) {
    return report_exception(config_path);
  }
  install_stop_handlers();
  pbm::SolverOptions opt = model.solver;
  opt.keep_history = false;
  bool stop_now = false;  // --stop-after-windows reached at a checkpoint
  opt.should_stop = [&stop_now] { return stop_now || stop_signal() != 0; };
  if (resume) opt.resume = &ck.restart;
  const pbm::OutputTimes times = pbm::OutputTimes::uniform(pc.output_interval, pc.end_time);
  // Process events (spray on / off, speed changes): roots of the PBM, each a window in a two-way run.
  pbm::Triggers triggers = model.triggers;
  triggers.events = sched.events(pc.end_time);
  double dem_wall = resume ? ck.dem_wall : 0.0;
  const double wall_before = resume ? ck.wall : 0.0;
  std::size_t windows = resume ? std::size_t(ck.windows) : 0, windows_here = 0;
  std::string status = "complete";
  int code = 0;
  pbm::Solution sol;
  pbm::KernelUpdate in_force = resume ? ck.update : pbm::KernelUpdate{};
  // The checkpoint at every restart point of the PBM (its start, and after each window's kernels): the DEM
  // first, to the file the current checkpoint does not name, then couple.chk naming it, atomically: an
  // interruption at any moment leaves a consistent pair.
  opt.on_restart = [&](const pbm::RestartState& r) {
    if (cc.mode != "two-way") return;
    CoupledCheckpoint c;
    c.config_hash = hash;
    c.windows = windows;
    c.restart = r;
    c.update = in_force;
    c.N0 = N0;
    c.dem_wall = dem_wall;
    c.wall = wall_before + std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count();
    c.source = src->state();
    dem::save_checkpoint(dir + "/" + ck_dem_name(c.windows), *sys, dem::RunCounters{}, hash);
    save_coupled_checkpoint(dir + "/couple.chk", c);
    if (stop_after_windows > 0 && (long long)windows_here >= stop_after_windows) stop_now = true;
  };
  auto on_window = [&](const WindowRecord& w) {
    const KernelPrecision prec = kernel_precision(src->kernels().back());  // (the window's, in couple.h5 and the log)
    write_window(writer->file(), windows++, w, *src, prec);
    ++windows_here;
    if (!w.report.update.empty()) in_force = w.report.update;
    dem_wall += w.report.wall_seconds;
    char buf[240];
    std::snprintf(buf, sizeof buf, "window %zu at t = %.4g s (%s): %lld DEM steps, %.3g s of DEM time, %.1f s wall", windows - 1, w.t, w.why.c_str(),
                  w.report.dem_steps, w.report.dem_time, w.report.wall_seconds);
    std::string line = buf;
    std::snprintf(buf, sizeof buf, "; %.0f coalescing impacts (rate error %.1f %%)", prec.impacts, 100 * prec.relative_error);
    line += buf;
    if (w.why != "start" && !src->updates().empty()) {
      const BedUpdate& u = src->updates().back();
      std::snprintf(buf, sizeof buf, "; bed %zu -> %zu granules (%zu merged, %zu split off), residual %.3g m^3, %s in %.3g s", u.granules_before,
                    u.granules_after, u.merged, u.added, u.residual, u.settled ? "settled" : "NOT settled (settle_max)", u.settle_time);
      line += buf;
      if (u.solid_pbm > 0) {
        std::snprintf(buf, sizeof buf, "; liquid %.4g -> %.4g m^3 (PBM %.4g m^3 per %.4g m^3 of solid)", u.liquid_before, u.liquid_after, u.liquid_pbm,
                      u.solid_pbm);
        line += buf;
      }
      if (u.too_large) line += "; " + std::to_string(u.too_large) + " granules larger than the impeller-floor gap";
      if (u.relax_capped) line += "; " + std::to_string(u.relax_capped) + " growth stages still overlapping after growth_relax_max steps";
    }
    log.info(line);
  };
  auto on_output = [&](const pbm::Solution& so_far, const pbm::CvodeStats& st) {
    writer->write(so_far, st);
    const double t = so_far.times.back();
    const double here = std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count(), el = wall_before + here;
    if (t > 0 && t < pc.end_time) {
      char buf[200];
      std::snprintf(buf, sizeof buf, "t = %.4g / %.4g s (%5.1f %%)  phase: PBM  %zu windows  DEM %.0f %% of the wall time  ETA %s", t, pc.end_time,
                    100 * t / pc.end_time,
                    windows, el > 0 ? 100 * dem_wall / el : 0.0, human_seconds((pc.end_time - t) / t * el).c_str());
      log.progress(buf);
    }
    if (stop_signal() != 0) {
      status = "interrupted at t = " + std::to_string(t) + " s (signal " + std::to_string(stop_signal()) + "): continue with --resume " + dir;
      code = 130;
      return false;
    }
    return true;
  };
  AnnouncedSource announced;
  announced.inner = src.get();
  announced.windows = &windows;
  bool fatal = false;
  {
    const int failed = solve_reporting_failures(
        [&] {
          if (cc.mode == "dem-only") {
            // The DEM alone through its scene's time, window after window; the PBM afterwards on the windows'
            // time-weighted mean kernels and exchange (what a user of exported kernels would do).
            on_window(WindowRecord{0.0, "start", start});
            std::vector<WindowReport> reports{start};
            const double longest = scene.coupling->window.max_relative_error > 0 ? scene.coupling->window.max_length : scene.coupling->window.length;
            while (sys->time + longest <= scene.simulation.end_time + 0.5 * sys->dt && stop_signal() == 0) {
              reports.push_back(announced.window(0.0, {}, "dem-only"));
              on_window(WindowRecord{0.0, "dem-only", reports.back()});
            }
            pbm::KernelUpdate mean = reports[0].update;
            double T = 0;
            for (std::size_t w = 0; w < reports.size(); ++w) T += reports[w].dem_time;
            for (std::size_t c = 0; c < mean.kernels.size(); ++c) {
              std::vector<double>& table = mean.kernels[c].second.table;
              std::fill(table.begin(), table.end(), 0.0);
              for (const WindowReport& r : reports)
                for (std::size_t q = 0; q < table.size(); ++q) table[q] += r.update.kernels[c].second.table[q] * r.dem_time / T;
            }
            if (mean.exchange) {
              for (auto& row : *mean.exchange) std::fill(row.begin(), row.end(), 0.0);
              for (const WindowReport& r : reports)
                for (std::size_t a = 0; a < mean.exchange->size(); ++a)
                  for (std::size_t b = 0; b < (*mean.exchange)[a].size(); ++b) (*mean.exchange)[a][b] += (*r.update.exchange)[a][b] * r.dem_time / T;
            }
            log.info("DEM alone: " + std::to_string(reports.size()) + " windows to t = " + cfg::format_number(sys->time) +
                     " s; the PBM runs on their time-weighted mean kernels");
            // The mean spray split, applied at the process's spray switches (the only roots of this PBM).
            std::vector<double> split(nc, 0.0);
            for (std::size_t w = 0; w < reports.size(); ++w)
              for (std::size_t c = 0; c < nc && c < src->kernels()[w].spray_split.size(); ++c) split[c] += src->kernels()[w].spray_split[c] * reports[w].dem_time / T;
            auto spray_at = [&](double t) {
              pbm::KernelUpdate u;
              for (std::size_t c = 0; c < nc; ++c) u.spray_rates.emplace_back(c, sched.rate_at(t) * split[c]);
              return u;
            };
            mean.spray_rates = spray_at(0.0).spray_rates;
            if (!two_d) mean.spray_rates.clear();
            pbm::Triggers events;
            events.events = two_d ? sched.events(pc.end_time) : std::vector<double>{};
            const pbm::TriggerHook hook = [&](double t, const std::vector<double>&, const std::string&) -> std::optional<pbm::KernelUpdate> {
              return spray_at(t);
            };
            if (two_d) {
              model.net2->apply(mean);
              sol = pbm::integrate_model(*model.net2, N0, times, opt, events, hook, on_output);
            } else {
              model.net1->apply(mean);
              sol = pbm::integrate_model(*model.net1, N0, times, opt, events, {}, on_output);
            }
          } else {
            CoupledResult r = two_d ? run_coupled(*model.net2, N0, times, opt, triggers, announced, on_output, &start, on_window)
                                    : run_coupled(*model.net1, N0, times, opt, triggers, announced, on_output, &start, on_window);
            sol = std::move(r.solution);
          }
          if (sol.interrupted && stop_now) {
            status = "stopped after " + std::to_string(windows_here) + " windows (--stop-after-windows): continue with granulate couple " + config_path +
                     " --resume " + dir;
            code = 130;
          } else if (sol.interrupted) {
            status = "interrupted (signal " + std::to_string(stop_signal()) + ", inside the solver): continue with --resume " + dir;
            code = 130;
          }
        },
        sol, status, *writer, config_path, fatal);
    if (fatal) return failed;
    if (failed) code = failed;
  }
  try {
    const double wall = wall_before + std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count();
    const double err = finish_couple_output(*writer, sol, status, wall, dem_wall, windows);
    std::ostringstream os;
    os << (code ? "stopped after " : "done in ") << wall << " s: " << windows << " DEM windows (" << dem_wall << " s, "
       << (wall > 0 ? 100 * dem_wall / wall : 0.0) << " % of the wall time), " << sol.trigger_times.size() << " triggers; PBM volume balance error "
       << err << "; output " << dir << "/couple.h5";
    if (code) log.warn(os.str());
    else log.info(os.str());
  } catch (...) {
    return report_exception(config_path);
  }
  return code;
}

}  // namespace granulate::coupling
