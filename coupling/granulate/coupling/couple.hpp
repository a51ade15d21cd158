#pragma once
// `granulate couple CONFIG [--out DIR] [--overwrite]`: a two-way coupled DEM-PBM run (docs/coupling.md,
// "Coupled runs"). CONFIG names a DEM scene with a `coupling` section and a population balance whose grid
// is the coupling's classes; the PBM holds the process clock and asks the DEM for a window at its start and
// at every trigger (triggers.* of the PBM configuration, triggers.interval for fixed-interval coupling).
#include <optional>
#include <string>
#include <vector>

#include "granulate/config.hpp"
#include "granulate/coupling/config.hpp"
#include "granulate/dem/config.hpp"

namespace granulate::coupling {

using cfg::Spec;

/// One change of the impeller speed in the process schedule.
struct RpmChange {
  double time = 0, rpm = 0;
  template <class V>
  void describe(V& v) {
    v.num("time", time, Spec("Process time of the change").unit("s").gt(0).required());
    v.num("rpm", rpm, Spec("Impeller speed from then on (every rotating mesh of the scene)").unit("1/min").gt(0).required());
  }
};

/// The process schedule the PBM's clock follows (docs/coupling.md, "Process clock"): liquid addition from
/// spray_start to spray_stop, wet massing from there to the PBM's end_time, impeller speed changes. Each
/// switch is a process event: a root of the PBM and a DEM window.
struct ProcessConfig {
  double spray_start = 0;
  std::optional<double> spray_stop;  // s; default spray_start + the scene's spraying time
  std::optional<double> spray_rate;  // m^3/s of liquid; default the scene's nozzles
  std::vector<RpmChange> rpm;
  template <class V>
  void describe(V& v) {
    v.num("spray_start", spray_start, Spec("Process time the liquid addition starts").unit("s").ge(0));
    v.opt_num("spray_stop", spray_stop,
              Spec("Process time it stops (wet massing from then to the PBM's end_time); default: spray_start + the scene's nozzles' "
                   "stop_time - start_time").unit("s").gt(0));
    v.opt_num("spray_rate", spray_rate,
              Spec("Liquid volume sprayed per second into the PBM (shared between its compartments by the DEM's spray split); default: the "
                   "scene's nozzles' mass_rate / liquid density").unit("m^3/s").gt(0));
    v.list("rpm", rpm, Spec("Impeller speed changes, ascending in time"));
  }
};

struct CoupleConfig {
  std::string scene, pbm;
  std::string mode = "two-way";
  std::string kernel = "wet-stokes";
  std::string coalescing_pairs = "auto";
  std::string exchange = "balanced";
  double density = 1557, restitution = 0.575, asperity = 1e-5;  // Stokes coalescence (table 2.4; asperities 10 um)
  double settle_chunk = 0.005, settle_tolerance = 0.1, settle_max = 0.05;
  double growth_stage = 0.02;
  long long growth_steps = 20;
  double growth_overlap = 0.25;
  long long growth_relax_max = 5000;
  ProcessConfig process;
  std::optional<CouplingConfig> coupling;  // replaces the scene's coupling section
  std::optional<dem::SafetyConfig> safety;  // replaces the scene's safety section
  long long dem_seed = -1;                 // replaces the scene's simulation.seed (>= 0)
  template <class V>
  void describe(V& v) {
    v.text("scene", scene, Spec("DEM scene file (relative to this file) with a `coupling` section"));
    v.text("pbm", pbm, Spec("Population balance file (relative to this file) whose grid is the coupling's classes; its initial "
                            "distributions are replaced by the DEM's bed"));
    v.choice("mode", mode, {"two-way", "dem-only"},
             Spec("two-way: a DEM window at the start and at every PBM trigger (triggers.interval: fixed intervals); dem-only: the "
                  "DEM runs its scene to simulation.end_time with the coupling's windows, then the PBM runs on their time-weighted mean "
                  "kernels (no triggers, no updates of the bed): the comparison case"));
    v.choice("kernel", kernel, {"wet-stokes", "wet", "all"},
             Spec("Aggregation kernel from a window: wet pairs' collisions x the Stokes coalescence efficiency, wet pairs' collisions, or "
                  "every collision (dry tests)"));
    v.choice("coalescing_pairs", coalescing_pairs, {"auto", "all", "liquid", "liquid-share"},
             Spec("Which pairs a window's kernel is per and how the PBM applies it: all (per pair of granules, held until the next "
                  "window), liquid (per pair of liquid-carrying granules, and only the PBM's granules above the dry liquid class "
                  "coalesce), liquid-share (per pair of liquid-carrying granules, times the PBM's liquid-carrying shares of the two "
                  "classes, acting on every granule: the kernel follows the PBM's wetting between windows); liquid and liquid-share "
                  "need a solid x liquid PBM and a wet kernel. auto: liquid-share where they hold and the compartments are static, all otherwise (dynamic compartments are the liquid state, which the PBM's exchange does not keep). docs/coupling.md, "
                  "\"Kernels for a PBM\""));
    v.choice("exchange", exchange, {"balanced", "measured"},
             Spec("Exchange rates from a window: balanced (the mean of the two directions' transitions over the source's population: the "
                  "DEM's population split is the PBM's steady state) or measured (each direction's own rate)"));
    v.num("density", density, Spec("Granule density of the Stokes number").unit("kg/m^3").gt(0));
    v.num("restitution", restitution, Spec("Restitution coefficient of the critical Stokes number").gt(0).le(1));
    v.num("asperity", asperity, Spec("Surface asperity height h_a: no coalescence on thinner liquid layers").unit("m").gt(0));
    v.num("settle_chunk", settle_chunk, Spec("DEM time per kinetic-energy sample while the bed settles after an update").unit("s").gt(0));
    v.num("settle_tolerance", settle_tolerance, Spec("Settled when two consecutive samples differ by less than this (relative)").gt(0));
    v.num("settle_max", settle_max, Spec("Longest settling after an update").unit("s").gt(0));
    v.num("growth_stage", growth_stage, Spec("Largest relative radius change per stage when the bed takes new sizes").gt(0).le(1));
    v.integer("growth_steps", growth_steps, Spec("DEM steps after each growth stage (repeated while overlaps exceed growth_overlap)").ge(1).le(1000000));
    v.num("growth_overlap", growth_overlap,
          Spec("After a growth stage the bed relaxes until the largest overlap is below this x the smaller radius").gt(0).lt(1));
    v.integer("growth_relax_max", growth_relax_max, Spec("Most DEM steps of relaxation after one growth stage (reached: logged)").ge(1).le(100000000));
    v.section("process", process, Spec("The process schedule: liquid addition, wet massing, impeller speed changes"));
    v.integer("dem_seed", dem_seed,
              Spec("The DEM's random seed (particle placement, spray, split-off placement) instead of the scene's simulation.seed; -1: the "
                   "scene's (repeats of one study with other seeds)").ge(-1));
    v.optional_section("coupling", coupling,
                       Spec("The coupling section (compartments, classes, windows; keys as the scene's `coupling`) used instead of the "
                            "scene's: one scene, several coupled studies"));
    v.optional_section("safety", safety,
                       Spec("The DEM's safety limits (keys as the scene's `safety`) used instead of the scene's: e.g. a larger "
                            "max_overlap_ratio where the coupling grows single-sphere granules that the impeller squeezes small spheres "
                            "against (docs/performance.md \"Coupling\", measurement 3)"));
  }
};

/// Exit codes: 0 done, 2 bad configuration or input, 3 unstable DEM or solver failure (what was reached is
/// written), 4 I/O error, 130 interrupted.
/// `resume`: continue the run in out_dir from its checkpoint. `stop_after_windows` > 0: stop (resumable) once
/// that many windows ran in this invocation. `start_from` (a run folder holding couple.start.chk, or that
/// file): the DEM's state at coupling.window.start from an earlier run of the same scene, seed, safety limits
/// and window.start (start_hash) instead of running the DEM there again; every new run writes its own
/// couple.start.chk. Bit-identical to a run that prepares its own start. `start_only`: write
/// couple.start.chk (and couple.log) and stop, exit 0: the shared start of a study's runs.
int run_couple(const std::string& config_path, const std::string& out_dir, bool overwrite, bool resume = false, long long stop_after_windows = 0,
               const std::string& start_from = "", bool start_only = false);

/// `granulate couple CONFIG --replay RUN --out DIR [--kernel-noise SEED]` (coupling/replay.cpp): the PBM of
/// the complete run in RUN (made from CONFIG: its fingerprint is checked) again without the DEM, on the
/// kernels, exchange and spray split its windows recorded, each applied at its window's time. noise_seed
/// >= 0: every window's kernel entries multiplied by Gamma factors of mean 1 and their recorded relative
/// statistical error. Exit codes as run_couple's.
/// every > 1: only the start window and every every-th after it; `at` (non-empty): the start window and
/// the latest at or before each of those process times; their kernels held to the next kept window, or
/// (interpolate) linear in time between two kept windows at every recorded window's time (coupling/replay.hpp).
struct ReplayOptions {
  long long noise_seed = -1;
  std::size_t every = 1;
  std::vector<double> at;
  bool interpolate = false;
};
int run_replay(const std::string& config_path, const std::string& run_dir, const std::string& out_dir, bool overwrite, const ReplayOptions& o);

}  // namespace granulate::coupling
