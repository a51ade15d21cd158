// granulate: command-line entry point.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include <unistd.h>

#include "granulate/config.hpp"
#include "granulate/errors.hpp"
#include "granulate/log.hpp"
#include "granulate/dem/config.hpp"
#include "granulate/coupling/couple.hpp"
#include "granulate/coupling/export.hpp"
#include "granulate/coupling/statistics.hpp"
#include "granulate/dem/runner.hpp"
#include "granulate/dem/scale.hpp"
#include "granulate/pbm/config.hpp"
#include "granulate/pbm/run.hpp"
#include "granulate/version.hpp"

namespace {

const char* kMainHelp = R"(granulate — coupled DEM / population-balance framework for wet granulation

usage: granulate <command> [options]

commands:
  run CONFIG      run a DEM scene (see `granulate run --help`)
  check CONFIG    validate a scene and print the resolved configuration
  pbm CONFIG      run a standalone population balance (see `granulate pbm --help`)
  scale [CONFIG]  scale-down calculator of thesis section 2.2 (see `granulate scale --help`)
  couple CONFIG   a two-way coupled DEM-PBM run (see `granulate couple --help`)
  export-kernel RUN_DIR
                  one kernel of a run's kernels.h5 for other PBM codes (see `granulate export-kernel --help`)
  config-docs     print the reference of every configuration key (Markdown, docs/config.md);
                  `config-docs pbm` / `config-docs scale` for the population balance and scale keys

options:
  --help          this help
  --version       print the version
)";

const char* kRunHelp = R"(usage: granulate run CONFIG [--out DIR] [--overwrite] [--resume DIR [--end-time T]] [--threads N] [--quiet]

Runs the DEM scene CONFIG (YAML, keys in docs/config.md). Writes into the output folder:
  run.h5        particle snapshots and time series (docs/output.md)
  run.xmf       XDMF index: open it in ParaView
  run.log       log of the run
  checkpoint.bin  restart state (at output.checkpoint_interval, at the end, on SIGINT/SIGTERM)
  *.stl         granulator meshes (when granulator.export_stl)

options:
  --out DIR       output folder (default runs/<config name>); a folder holding an earlier run is
                  refused unless --overwrite
  --overwrite     replace the earlier run in the output folder (its files are removed, never truncated
                  in place: a program still reading them keeps its copy)
  --resume DIR    continue the run in DIR from its checkpoint (same CONFIG); bit-identical to an
                  uninterrupted run
  --end-time T    end at T seconds instead of simulation.end_time: with --resume, extends a finished or
                  interrupted run; with --resume, +W ends W seconds after the checkpoint (a window of a
                  long run, e.g. to time it)
  --threads N     OpenMP threads (overrides simulation.threads; results do not depend on it)
  --quiet         no progress lines

exit codes: 0 done, 1 internal error, 2 bad configuration or input, 3 unstable run, 4 I/O error,
130 interrupted
)";

const char* kCheckHelp = R"(usage: granulate check CONFIG

Validates CONFIG (unknown keys, types, ranges, names) and prints the resolved configuration with every
default filled in; for a DEM scene also the particle count, the time step and its stability margin. A
population balance configuration (one with a `compartments` list) is checked as such. Exit code 2 on errors.
)";

const char* kPbmHelp = R"(usage: granulate pbm CONFIG [--out DIR] [--overwrite]

Runs a standalone population balance (keys: `granulate config-docs pbm`, docs/config.md): N well-mixed
compartments on a geometric volume grid with aggregation (cell average or fixed pivot), breakage and
exchange, integrated with CVODE. Writes DIR/pbm.h5 (number per class and compartment at the output
times, moments, mean volume, d10/d50/d90, volume balance, trigger times, solver statistics; see
docs/output.md) and DIR/pbm.log. Default DIR: runs/<config name>; a folder holding an earlier pbm.h5 is
refused unless --overwrite. SIGINT/SIGTERM stop the run at once, even inside the solver (exit 130, the
outputs reached kept, status `interrupted ...`).

exit codes: 0 done (status `complete`, or `complete with warnings: ...` when more than
lost_volume_warning of the volume left the grid), 1 internal error, 2 bad configuration, 3 solver
failure, 4 I/O error, 130 interrupted
)";

const char* kCoupleHelp = R"(usage: granulate couple CONFIG [--out DIR | --resume DIR] [--start-from RUN | --start-only] [--overwrite] [--stop-after-windows N] [--quiet]
       granulate couple CONFIG --replay RUN [--out DIR] [--kernel-noise SEED]
                        [--replay-every K | --replay-at T1,T2,...] [--replay-interpolate]
                        [--overwrite] [--quiet]

Runs a population balance whose kernels come from DEM windows (docs/coupling.md, "Coupled runs"). CONFIG
names a DEM scene with a `coupling` section and a PBM whose grid is the coupling's classes (keys in
docs/config.md, `granulate config-docs couple`). The PBM starts from the DEM's bed and holds the process
clock; the DEM runs a window at the start and at every PBM trigger (triggers.* of the PBM file;
triggers.interval for fixed-interval coupling), its bed first brought to the PBM's sizes. Writes:
  couple.h5     the PBM state over time (the layout of pbm.h5) and /coupling/windows (one group per window:
                when and why it ran, DEM steps and wall time, the kernels, exchange and bed update)
  couple.log    the log, one line per window
  couple.chk, couple.dem.chk   the checkpoint (at the start and after every window) that --resume reads
  couple.start.chk   the DEM at coupling.window.start (after settling and the impeller's start), that
                other runs of the same scene can start from (--start-from)

options:
  --out DIR     output folder (default runs/<config name>); an earlier run there is refused unless --overwrite
  --resume DIR  continue the interrupted (or stopped) run in DIR from its last window, with the same CONFIG:
                bit-identical to a run never interrupted where the DEM is deterministic
  --start-from RUN   take the DEM's state at coupling.window.start from RUN/couple.start.chk (or that file)
                instead of running the DEM there again: for the runs of one study or benchmark on the same
                scene, seed, safety limits and window.start (checked; anything else is refused, exit 2).
                Bit-identical to a run that prepares its own start; the PBM, the coupling's classes,
                compartments and schedule may differ
  --start-only  write couple.start.chk (the DEM at coupling.window.start) and couple.log, then stop: the
                shared start that a study's runs then take with --start-from
  --overwrite   replace the earlier run's files
  --stop-after-windows N   stop (status "stopped", exit 130) once N windows are done in this invocation:
                a long study split into sessions, each continued with --resume
  --replay RUN  no DEM: the PBM of the complete run in RUN (made from CONFIG) again, on the kernels, exchange
                and spray split its windows recorded, each applied at its window's time (default --out:
                RUN/replay); reproduces the run's PBM to the solver tolerance
  --kernel-noise SEED   with --replay: each window's kernel entries times a Gamma factor of mean 1 and the
                entry's recorded relative statistical error (kernel_err); the spread of replays with several
                seeds is the error bar the kernels' counting statistics give (bench/coupling_report.py)
  --replay-every K      with --replay: only the start window and every K-th after it, their kernels held to
                the next kept one: a sparser coupling on the same DEM beds (the kernels' time error alone)
  --replay-at T1,T2,... with --replay: only the start window and the latest window at or before each of
                these process times (e.g. the window times of a sparser run), held as above
  --replay-interpolate  with --replay-every or --replay-at: the kept windows' kernels, exchange and spray
                split linear in time between them, applied at every recorded window's time
  --quiet       no progress lines

exit codes: 0 done, 2 bad configuration or input, 3 unstable DEM or solver failure (what was reached is
written), 4 I/O error, 130 interrupted
)";

const char* kExportHelp = R"(usage: granulate export-kernel RUN_DIR --out FILE [--window K|mean] [--compartment C]
                                [--partition NAME] [--format csv|hdf5|json] [--per-pair] [--fill] [--overwrite]

Writes the aggregation kernel beta of one compartment, measured by a run with a `coupling` section
(RUN_DIR/kernels.h5, docs/coupling.md), in a versioned schema (docs/kernels.md). CSV holds beta alone and
is read by `granulate pbm` as a table; HDF5 and JSON add its errors, C, the populations, the exchange
rates, the grid and the provenance.

options:
  --out FILE        the file to write (refused if it exists, unless --overwrite)
  --window K|mean   window K (0-based) or the mean of all windows (default: mean)
  --compartment C   0 to N-1 of the definition's N compartments (default 0)
  --partition NAME  a compartment definition of coupling.compare (default: coupling.compartments)
  --format F        csv, hdf5 or json (default: from the extension of FILE)
  --per-pair        beta / compartment volume: 1/s per pair, for numbers per compartment (default m^3/s)
  --fill            class pairs with fewer than window.min_collisions collisions from a power law
                    beta = K (d_i + d_j)^p fitted to the measured pairs (default: as counted, flagged)
  --overwrite       replace FILE

exit codes: 0 done, 2 bad input (no kernels.h5, no such window), 4 cannot write
)";

const char* kScaleHelp = R"(usage: granulate scale [CONFIG]

Scale-down calculator (thesis section 2.2): from a production granulator to the DEM-sized one at constant
Froude number, constant dimensionless spray flux (times a rate multiplier), constant fill fraction and
liquid-to-solid ratio; particle counts from masses and sizes. Prints thesis table 2.2. Without CONFIG the
defaults are the 10 L -> 1 L case of the thesis (keys: `granulate config-docs scale`, docs/config.md).

exit codes: 0 done, 2 bad configuration
)";

bool has_help(const std::vector<std::string>& a) {
  for (const auto& s : a)
    if (s == "--help" || s == "-h") return true;
  return false;
}

/// `text` as a whole number of at least `least` (all of it digits), or nothing.
std::optional<long long> whole_number(const std::string& text, long long least) {
  try {
    std::size_t used = 0;
    const long long v = std::stoll(text, &used);
    if (used == text.size() && v >= least) return v;
  } catch (const std::exception&) {
  }
  return std::nullopt;
}

int usage_error(const std::string& msg, const char* help) {
  std::cerr << "error: " << msg << "\n\n" << help;
  return 2;
}

}  // namespace

int real_main(int argc, char** argv) {
  std::vector<std::string> args(argv + 1, argv + argc);
  if (args.empty()) {
    std::cerr << kMainHelp;
    return 2;
  }
  const std::string cmd = args[0];
  std::vector<std::string> rest(args.begin() + 1, args.end());
  if (cmd == "--help" || cmd == "-h" || cmd == "help") {
    std::cout << kMainHelp;
    return 0;
  }
  if (cmd == "--version") {
    std::cout << "granulate " << granulate::kVersion << "\n";
    return 0;
  }
  if (cmd == "run") {
    if (has_help(rest)) { std::cout << kRunHelp; return 0; }
    granulate::dem::RunOptions o;
    for (std::size_t i = 0; i < rest.size(); ++i) {
      const std::string& a = rest[i];
      auto value = [&](const char* name) -> std::string {
        if (i + 1 >= rest.size()) throw std::runtime_error(std::string(name) + " needs a value");
        return rest[++i];
      };
      try {
        if (a == "--out") o.out_dir = value("--out");
        else if (a == "--resume") o.resume_dir = value("--resume");
        else if (a == "--threads") {
          const std::string v = value("--threads");
          std::size_t used = 0;
          o.threads = std::stoi(v, &used);
          if (used != v.size() || o.threads < 0) throw std::runtime_error("--threads needs a count >= 0, got '" + v + "'");
        }
        else if (a == "--quiet") o.quiet = true;
        else if (a == "--overwrite") o.overwrite = true;
        else if (a == "--end-time") {
          const std::string v = value("--end-time");
          o.end_time_after_checkpoint = !v.empty() && v[0] == '+';
          const std::string num = o.end_time_after_checkpoint ? v.substr(1) : v;
          std::size_t used = 0;
          double t = 0;
          try {
            if (!num.empty() && num[0] != '+' && num[0] != '-') t = std::stod(num, &used);
          } catch (const std::exception&) {  // (not a number: the message below says what is wanted)
          }
          if (used != num.size() || !(t > 0) || !std::isfinite(t))
            throw std::runtime_error("--end-time needs a time > 0 in seconds (or +W, W > 0 seconds after the checkpoint), got '" + v + "'");
          o.end_time = t;
        }
        else if (!a.empty() && a[0] == '-') return usage_error("unknown option " + a, kRunHelp);
        else if (o.config_path.empty()) o.config_path = a;
        else return usage_error("more than one CONFIG given", kRunHelp);
      } catch (const std::exception& e) {
        return usage_error(e.what(), kRunHelp);
      }
    }
    if (o.config_path.empty()) return usage_error("run needs a CONFIG file", kRunHelp);
    if (!o.out_dir.empty() && !o.resume_dir.empty()) return usage_error("give either --out or --resume", kRunHelp);
    if (o.overwrite && !o.resume_dir.empty()) return usage_error("--overwrite starts a new run: it cannot go with --resume", kRunHelp);
    if (o.end_time_after_checkpoint && o.resume_dir.empty())
      return usage_error("--end-time +W counts from a checkpoint: it needs --resume", kRunHelp);
    // A scene with a `coupling` section gathers the DEM statistics of a population balance (kernels.h5).
    o.observers = [](const granulate::dem::SceneConfig& c, const granulate::dem::System& s, const std::string& dir, bool resume,
                     std::uint64_t hash) {
      std::vector<std::unique_ptr<granulate::dem::StepObserver>> v;
      if (c.coupling)  // one observer per compartment definition, sharing kernels.h5
        for (auto& k : granulate::coupling::kernel_statistics(*c.coupling, s, dir + "/kernels.h5", resume, hash)) v.push_back(std::move(k));
      return v;
    };
    return granulate::dem::run_scene(o);
  }
  if (cmd == "check") {
    if (has_help(rest)) { std::cout << kCheckHelp; return 0; }
    if (rest.size() != 1) return usage_error("check needs exactly one CONFIG file", kCheckHelp);
    // A population balance configuration is recognised by its `compartments` list.
    bool is_pbm = false;
    try {
      const YAML::Node root = granulate::cfg::parse_yaml_file(rest[0]);
      is_pbm = root.IsMap() && root["compartments"];
    } catch (const granulate::cfg::ConfigError&) {
      // reported by the DEM check below, with the file and line
    }
    if (!is_pbm) return granulate::dem::check_scene(rest[0]);
    try {
      granulate::pbm::PbmConfig c = granulate::pbm::load_pbm_config(rest[0]);
      std::cout << "# " << rest[0] << ": valid population balance configuration. Resolved (defaults filled in):\n"
                << granulate::cfg::to_yaml(c) << "\n";
      return 0;
    } catch (const std::exception& e) {
      std::cerr << "error: " << e.what() << "\n";
      return 2;
    }
  }
  if (cmd == "pbm") {
    if (has_help(rest)) { std::cout << kPbmHelp; return 0; }
    std::string config, out;
    bool overwrite = false;
    for (std::size_t i = 0; i < rest.size(); ++i) {
      if (rest[i] == "--out" && i + 1 < rest.size()) out = rest[++i];
      else if (rest[i] == "--out") return usage_error("--out needs a value", kPbmHelp);
      else if (rest[i] == "--overwrite") overwrite = true;
      else if (!rest[i].empty() && rest[i][0] == '-') return usage_error("unknown option " + rest[i], kPbmHelp);
      else if (config.empty()) config = rest[i];
      else return usage_error("more than one CONFIG given", kPbmHelp);
    }
    if (config.empty()) return usage_error("pbm needs a CONFIG file", kPbmHelp);
    return granulate::pbm::run_pbm(config, out, overwrite);
  }
  if (cmd == "couple") {
    if (has_help(rest)) { std::cout << kCoupleHelp; return 0; }
    std::string config, out, resume, replay, start_from;
    bool overwrite = false, start_only = false;
    long long stop_after = 0, noise = -1, every = 1;
    bool interpolate = false;
    std::vector<double> at;
    for (std::size_t i = 0; i < rest.size(); ++i) {
      if (rest[i] == "--out" && i + 1 < rest.size()) out = rest[++i];
      else if (rest[i] == "--out") return usage_error("--out needs a value", kCoupleHelp);
      else if (rest[i] == "--replay-every" && i + 1 < rest.size()) {
        const auto v = whole_number(rest[++i], 1);
        if (!v) return usage_error("--replay-every needs a whole number >= 1, not '" + rest[i] + "'", kCoupleHelp);
        every = *v;
      } else if (rest[i] == "--replay-every") return usage_error("--replay-every needs a number", kCoupleHelp);
      else if (rest[i] == "--replay-at" && i + 1 < rest.size()) {
        // Process times, comma-separated, ascending.
        std::stringstream ss(rest[++i]);
        std::string item;
        while (std::getline(ss, item, ',')) {
          char* end = nullptr;
          const double v = std::strtod(item.c_str(), &end);
          if (item.empty() || end != item.c_str() + item.size() || !std::isfinite(v) || v < 0 || (!at.empty() && !(v > at.back())))
            return usage_error("--replay-at needs ascending process times >= 0, comma-separated, not '" + rest[i] + "'", kCoupleHelp);
          at.push_back(v);
        }
        if (at.empty()) return usage_error("--replay-at needs at least one time", kCoupleHelp);
      } else if (rest[i] == "--replay-at") return usage_error("--replay-at needs a list of times", kCoupleHelp);
      else if (rest[i] == "--replay-interpolate") interpolate = true;
      else if (rest[i] == "--resume" && i + 1 < rest.size()) resume = rest[++i];
      else if (rest[i] == "--resume") return usage_error("--resume needs a folder", kCoupleHelp);
      else if (rest[i] == "--start-from" && i + 1 < rest.size()) start_from = rest[++i];
      else if (rest[i] == "--start-from") return usage_error("--start-from needs a run folder or a couple.start.chk file", kCoupleHelp);
      else if (rest[i] == "--start-only") start_only = true;
      else if (rest[i] == "--replay" && i + 1 < rest.size()) replay = rest[++i];
      else if (rest[i] == "--replay") return usage_error("--replay needs a run folder", kCoupleHelp);
      else if (rest[i] == "--kernel-noise" && i + 1 < rest.size()) {
        const auto v = whole_number(rest[++i], 0);
        if (!v) return usage_error("--kernel-noise needs a seed, a whole number >= 0, not '" + rest[i] + "'", kCoupleHelp);
        noise = *v;
      } else if (rest[i] == "--kernel-noise") return usage_error("--kernel-noise needs a seed", kCoupleHelp);
      else if (rest[i] == "--stop-after-windows" && i + 1 < rest.size()) {
        const auto v = whole_number(rest[++i], 1);
        if (!v) return usage_error("--stop-after-windows needs a whole number >= 1, not '" + rest[i] + "'", kCoupleHelp);
        stop_after = *v;
      } else if (rest[i] == "--stop-after-windows") return usage_error("--stop-after-windows needs a number", kCoupleHelp);
      else if (rest[i] == "--overwrite") overwrite = true;
      else if (rest[i] == "--quiet") granulate::Log::get().set_quiet(true);
      else if (!rest[i].empty() && rest[i][0] == '-') return usage_error("unknown option " + rest[i], kCoupleHelp);
      else if (config.empty()) config = rest[i];
      else return usage_error("more than one CONFIG given", kCoupleHelp);
    }
    if (config.empty()) return usage_error("couple needs a CONFIG file", kCoupleHelp);
    if (!out.empty() && !resume.empty()) return usage_error("give either --out or --resume", kCoupleHelp);
    if (noise >= 0 && replay.empty()) return usage_error("--kernel-noise goes with --replay", kCoupleHelp);
    if ((every > 1 || !at.empty()) && replay.empty()) return usage_error("--replay-every and --replay-at go with --replay", kCoupleHelp);
    if (every > 1 && !at.empty()) return usage_error("give either --replay-every or --replay-at", kCoupleHelp);
    if (interpolate && every <= 1 && at.empty()) return usage_error("--replay-interpolate goes with --replay-every K (K >= 2) or --replay-at", kCoupleHelp);
    if (!replay.empty()) {
      if (!resume.empty() || stop_after > 0 || !start_from.empty() || start_only)
        return usage_error("--replay cannot go with --resume, --stop-after-windows, --start-from or --start-only", kCoupleHelp);
      granulate::coupling::ReplayOptions ro;
      ro.noise_seed = noise;
      ro.every = std::size_t(every);
      ro.at = at;
      ro.interpolate = interpolate;
      return granulate::coupling::run_replay(config, replay, out, overwrite, ro);
    }
    if (overwrite && !resume.empty()) return usage_error("--overwrite starts a new run: it cannot go with --resume", kCoupleHelp);
    if ((!start_from.empty() || start_only) && !resume.empty())
      return usage_error("--start-from and --start-only go with a new run: a resumed run continues from its own checkpoint", kCoupleHelp);
    if (start_only && (!start_from.empty() || stop_after > 0))
      return usage_error("--start-only writes a start: it cannot go with --start-from or --stop-after-windows", kCoupleHelp);
    return granulate::coupling::run_couple(config, resume.empty() ? out : resume, overwrite, !resume.empty(), stop_after, start_from, start_only);
  }
  if (cmd == "export-kernel") {
    if (has_help(rest)) { std::cout << kExportHelp; return 0; }
    granulate::coupling::ExportOptions o;
    for (std::size_t i = 0; i < rest.size(); ++i) {
      const std::string& a = rest[i];
      const bool has_value = i + 1 < rest.size();
      if ((a == "--out" || a == "--window" || a == "--compartment" || a == "--partition" || a == "--format") && !has_value)
        return usage_error(a + " needs a value", kExportHelp);
      if (a == "--out") o.out = rest[++i];
      else if (a == "--window") o.window = rest[++i];
      else if (a == "--format") o.format = rest[++i];
      else if (a == "--compartment") {
        const std::string v = rest[++i];
        if (v.size() != 1 || v[0] < '0' || v[0] > '7')
          return usage_error("--compartment needs a compartment index 0 to 7, got '" + granulate::clip(v, 20) + "'", kExportHelp);
        o.compartment = v[0] - '0';
      }
      else if (a == "--partition") o.partition = rest[++i];
      else if (a == "--per-pair") o.per_pair = true;
      else if (a == "--fill") o.fill = true;
      else if (a == "--overwrite") o.overwrite = true;
      else if (!a.empty() && a[0] == '-') return usage_error("unknown option " + a, kExportHelp);
      else if (o.run_dir.empty()) o.run_dir = a;
      else return usage_error("more than one RUN_DIR given", kExportHelp);
    }
    if (o.run_dir.empty()) return usage_error("export-kernel needs a RUN_DIR", kExportHelp);
    if (o.out.empty()) return usage_error("export-kernel needs --out FILE", kExportHelp);
    return granulate::coupling::export_kernel(o);
  }
  if (cmd == "scale") {
    if (has_help(rest)) { std::cout << kScaleHelp; return 0; }
    if (rest.size() > 1) return usage_error("scale takes at most one CONFIG file", kScaleHelp);
    return granulate::dem::run_scale(rest.empty() ? "-" : rest[0]);
  }
  if (cmd == "config-docs") {
    if (has_help(rest)) { std::cout << "usage: granulate config-docs [dem|pbm|scale|couple]\n\nPrints the configuration reference (Markdown).\n"; return 0; }
    std::cout << "| key | type | unit | default | range | meaning |\n|---|---|---|---|---|---|\n";
    granulate::cfg::DocWriter w(std::cout);
    if (!rest.empty() && rest[0] == "pbm") {
      granulate::pbm::PbmConfig c;
      c.describe(w);
    } else if (!rest.empty() && rest[0] == "scale") {
      granulate::dem::ScaleConfig c;
      c.describe(w);
    } else if (!rest.empty() && rest[0] == "couple") {
      granulate::coupling::CoupleConfig c;
      c.describe(w);
    } else {
      granulate::dem::SceneConfig c;
      c.describe(w);
    }
    return 0;
  }
  return usage_error("unknown command '" + cmd + "'", kMainHelp);
}

namespace {
/// libgomp reads its spin-wait setting once, when it loads (before main). With its default (a thread that
/// reaches a barrier first spins up to 300000 times before it sleeps) a 2-thread run on a 2-core machine
/// that also runs other work went ~30x slower than 1 thread (1.2e5 against 4.0e6 particle-steps/s): the
/// spinning thread holds a core while its partner waits for one, at each of the step's barriers. With a
/// spin of 1000 the same run kept 3.4e6, and on a quiet machine it is as fast as the default
/// (docs/performance.md "Threads on a shared machine"). Unless the user chose (OMP_WAIT_POLICY or
/// GOMP_SPINCOUNT set), set GOMP_SPINCOUNT=1000 and start this program again with it, once (the variable
/// is set then); if that fails, go on with the default.
void limit_openmp_spin(char** argv) {
  if (std::getenv("OMP_WAIT_POLICY") || std::getenv("GOMP_SPINCOUNT")) return;
  if (setenv("GOMP_SPINCOUNT", "1000", 0) != 0) return;
  execv("/proc/self/exe", argv);  // returns only if it failed
}
}  // namespace

// One error path for every command: whatever escapes a command is reported with its exit code, never a
// crash (README, "Exit codes").
int main(int argc, char** argv) {
  limit_openmp_spin(argv);
  int code = 0;
  try {
    code = real_main(argc, argv);
  } catch (...) {
    code = granulate::report_exception(argc > 2 ? argv[2] : "");
  }
  if (code == granulate::exit_code::kIo) {
    // After a failed write HDF5 1.10 cannot close the file, and its own clean-up at exit then crashes
    // (SIGSEGV in H5F__close_cb). Everything the run wrote is flushed already: leave without that clean-up.
    granulate::Log::get().close_file();
    std::fflush(nullptr);
    std::_Exit(code);
  }
  return code;
}
