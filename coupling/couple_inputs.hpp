#pragma once
// What `granulate couple` and `granulate couple --replay` read before they run (coupling/couple.cpp,
// coupling/replay.cpp): the couple file, the DEM scene and the population balance it names, checked
// against each other, and the process schedule resolved against the scene's nozzles. Internal to the
// coupling library.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "granulate/coupling/couple.hpp"
#include "granulate/dem/config.hpp"
#include "granulate/dem/system.hpp"
#include "granulate/errors.hpp"
#include "granulate/log.hpp"
#include "granulate/pbm/integrate.hpp"
#include "granulate/pbm/output.hpp"
#include "granulate/pbm/run.hpp"

namespace granulate::coupling {

/// The process schedule resolved against the scene (couple.process; docs/coupling.md, "Process clock").
struct Schedule {
  double start = 0, stop = 0, rate = 0;  // process s, s, m^3/s of liquid
  std::vector<RpmChange> rpm;
  // At an event time the new state holds, decided with the root's relative accuracy (as spray_rate_at).
  static double eps(double t) { return 1e-9 * std::max(1.0, std::fabs(t)); }
  bool spraying(double t) const { return rate > 0 && t + eps(t) >= start && t + eps(t) < stop; }
  double rate_at(double t) const { return spraying(t) ? rate : 0.0; }
  double rpm_at(double t) const {
    double r = 0;
    for (const RpmChange& c : rpm)
      if (t + eps(t) >= c.time) r = c.rpm;
    return r;
  }
  /// The switches inside (0, end): the PBM's process events.
  std::vector<double> events(double end) const {
    std::vector<double> e;
    if (rate > 0 && start > 0 && start < end) e.push_back(start);
    if (rate > 0 && stop < end) e.push_back(stop);
    for (const RpmChange& c : rpm)
      if (c.time < end) e.push_back(c.time);
    std::sort(e.begin(), e.end());
    e.erase(std::unique(e.begin(), e.end()), e.end());
    return e;
  }
};

/// The couple file and what it names, validated (throws cfg::ConfigError with every problem found, or
/// std::exception for a file that cannot be read).
struct CoupleInputs {
  CoupleConfig cc;
  dem::SceneConfig scene;
  pbm::PbmConfig pc;
  pbm::PbmModel model;
  std::string scene_path, pbm_path;
  Schedule sched;
};
CoupleInputs load_couple_inputs(const std::string& config_path);
/// How the PBM applies the windows' kernels (a resolved coalescing_pairs: all, liquid, liquid-share): the
/// aggregation weight of the dry liquid class or the liquid-carrying shares, in every compartment of a
/// solid x liquid model (a 1-D model: nothing).
void apply_coalescing_pairs(pbm::PbmModel& model, const std::string& pairs);
/// The same, its errors logged: nothing when the inputs are refused (the caller exits 2).
std::optional<CoupleInputs> load_couple_inputs_or_report(const std::string& config_path);

/// The end of a coupled (or replayed) run's couple.h5: root attributes wall_seconds, dem_wall_seconds and
/// windows, then the final status; returns the PBM's last volume balance error.
double finish_couple_output(pbm::PbmWriter& writer, const pbm::Solution& sol, const std::string& status, double wall, double dem_wall,
                            std::size_t windows);

/// Runs `solve` (the coupled or replayed PBM) and turns its failures into the run's outcome: an unstable
/// DEM, a CVODE failure (the outputs reached in `sol`) logged, `status` "failed: ...", returns 3; 0 when
/// `solve` returned. Any other exception is reported (report_exception, with `context`), couple.h5 closed
/// with status "failed (see couple.log)", `fatal` set and report_exception's code returned: the caller
/// stops there.
template <class F>
int solve_reporting_failures(F&& solve, pbm::Solution& sol, std::string& status, pbm::PbmWriter& writer, const std::string& context, bool& fatal) {
  Log& log = Log::get();
  fatal = false;
  try {
    solve();
    return 0;
  } catch (const dem::InstabilityError& e) {
    log.error(std::string("DEM unstable in a window: ") + e.what() + "; the outputs reached are written");
    status = std::string("failed: DEM unstable: ") + e.what();
  } catch (const pbm::IntegrationFailure& e) {
    log.error(std::string("solver failure: ") + e.what() + " (" + pbm::solver_advice(e.what()) + ")");
    sol = e.partial();
    status = std::string("failed: ") + e.what();
  } catch (const pbm::CvodeError& e) {
    log.error(std::string("solver failure: ") + e.what());
    status = std::string("failed: ") + e.what();
  } catch (...) {
    const int rc = report_exception(context);
    try {
      writer.finish(sol, "failed (see couple.log)");
    } catch (...) {
    }
    fatal = true;
    return rc;
  }
  return 3;
}

/// A file's bytes ("" if it cannot be read).
std::string read_text(const std::string& path);

/// The hash of the couple file's, the scene's and the PBM's text (FNV-1a): the checkpoint's key, and as 16
/// hex digits couple.h5's `config_fingerprint`, which a replay checks.
std::uint64_t config_hash(const std::string& config_path, const std::string& scene_path, const std::string& pbm_path);
std::string config_fingerprint(std::uint64_t hash);

/// The key of a coupled run's DEM start (couple.start.chk, `granulate couple --start-from`): what decides the
/// DEM's state at coupling.window.start, before any window: the scene's text, the DEM seed in force, the
/// safety limits in force (they stop the run or remove particles) and window.start. Not the PBM, the
/// coupling's classes, compartments or schedule, which act from the start window on. Files the scene names
/// (a bed file, STL meshes) enter by their path only, as in the resume checkpoint's key.
std::uint64_t start_hash(const CoupleInputs& in);

}  // namespace granulate::coupling
