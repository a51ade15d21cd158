// `granulate couple CONFIG --replay RUN --out DIR [--kernel-noise SEED]` (docs/coupling.md, "Replay and the
// kernels' error bar"): the population balance of a finished coupled run once more, without the DEM, on
// the kernels, exchange and spray split its windows recorded, applied at the recorded windows' times.
// Without noise it reproduces the run's PBM to the solver's tolerance (the bed updates are the PBM -> DEM
// direction only: nothing the DEM does between windows feeds the PBM except through those records). With
// noise every kernel entry of every window is multiplied by a Gamma-distributed factor of mean 1 and the
// entry's recorded relative statistical error (kernel_err / kernel, counting_error of the coalescing
// impacts), independently per window and pair: the spread of a set of such replays is the error bar the
// kernels' counting statistics give a result such as d50.
//
// With `--replay-every K` only the start window and every K-th window after it are kept: the run's PBM as a
// sparser coupling would have seen it from the same DEM beds (the kernels' time discretisation error alone,
// without the bed hand-over a sparser run also changes). The kept windows' kernels are held until the next
// kept one, or with `--replay-interpolate` taken linearly in time between two kept windows, applied at every
// recorded window's time (what a scheme that measured both ends of a stretch could apply: a
// predictor-corrector in the kernels).
#include <H5Cpp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <random>
#include <sstream>
#include <stdexcept>

#include "couple_inputs.hpp"
#include "granulate/coupling/couple.hpp"
#include "granulate/coupling/driver.hpp"
#include "granulate/coupling/pbm_kernels.hpp"
#include "granulate/coupling/replay.hpp"
#include "granulate/errors.hpp"
#include "granulate/h5.hpp"
#include "granulate/log.hpp"
#include "granulate/outdir.hpp"
#include "granulate/pbm/output.hpp"
#include "granulate/stop.hpp"

namespace granulate::coupling {

namespace fs = std::filesystem;

namespace {

/// The recorded windows as a window source: the latest window at or before the asked time.
class ReplaySource : public WindowSource {
 public:
  ReplaySource(std::vector<RecordedWindow> rec, bool spray, long long noise_seed) : rec_(std::move(rec)), spray_(spray) {
    // Noisy kernels drawn once per window, in window order: a seed gives one replay whatever asks when.
    if (noise_seed < 0) return;
    std::mt19937_64 rng((std::uint64_t)noise_seed);
    for (RecordedWindow& r : rec_) {
      const std::size_t n = r.k.classes;
      for (std::size_t c = 0; c < r.k.compartments; ++c) {
        std::vector<double>& beta = r.k.beta[c];
        for (std::size_t i = 0; i < n; ++i)
          for (std::size_t j = i; j < n; ++j) {
            const std::size_t q = i * n + j, qt = j * n + i;
            const double b = beta[q], rel = b > 0 ? r.kernel_err[c * n * n + q] / b : 0.0;
            if (!(rel > 0)) continue;
            // Gamma with shape 1/rel^2 and scale rel^2: mean 1, standard deviation rel, never negative.
            std::gamma_distribution<double> g(1 / (rel * rel), rel * rel);
            const double f = g(rng);
            beta[q] = b * f;
            if (qt != q) beta[qt] *= f;  // the pair's other cell (the same unordered pair)
          }
      }
    }
  }
  WindowReport window(double t, const std::vector<double>&, const std::string&) override {
    std::size_t k = 0;
    for (std::size_t w = 0; w < rec_.size(); ++w)
      if (rec_[w].t <= t + 1e-6 * std::max(1.0, std::fabs(t))) k = w;
    WindowReport rep;
    // As the DEM source makes its update (a 1-D PBM takes no spray).
    rep.update = kernel_update(rec_[k].k, rec_[k].spray_rate);
    if (!spray_) rep.update.spray_rates.clear();
    rep.note = "replay of window " + std::to_string(k);
    return rep;
  }
  const std::vector<RecordedWindow>& records() const { return rec_; }

 private:
  std::vector<RecordedWindow> rec_;
  bool spray_;
};

}  // namespace

std::vector<std::size_t> windows_every(std::size_t count, std::size_t every) {
  std::vector<std::size_t> kept;
  for (std::size_t w = 0; w < count; w += std::max<std::size_t>(every, 1)) kept.push_back(w);
  return kept;
}

std::vector<std::size_t> windows_at(const std::vector<RecordedWindow>& rec, const std::vector<double>& times) {
  std::vector<std::size_t> kept;
  if (rec.empty()) return kept;
  kept.push_back(0);
  for (double t : times) {
    std::size_t k = 0;
    for (std::size_t w = 0; w < rec.size(); ++w)
      if (rec[w].t <= t + 1e-6 * std::max(1.0, std::fabs(t))) k = w;
    kept.push_back(k);
  }
  std::sort(kept.begin(), kept.end());
  kept.erase(std::unique(kept.begin(), kept.end()), kept.end());
  return kept;
}

std::vector<RecordedWindow> thin_windows(const std::vector<RecordedWindow>& rec, const std::vector<std::size_t>& kept, bool interpolate) {
  if (kept.empty() || rec.empty()) return rec;
  if (kept.front() != 0 || !std::is_sorted(kept.begin(), kept.end()) || kept.back() >= rec.size())
    throw std::invalid_argument("thin_windows: the kept windows must ascend from the start window");
  if (!interpolate) {
    std::vector<RecordedWindow> out;
    for (std::size_t w : kept) out.push_back(rec[w]);
    return out;
  }
  auto lerp = [](std::vector<double>& a, const std::vector<double>& b, double s) {
    if (a.size() != b.size()) return;  // e.g. a window without a spray split: the earlier one's stays
    for (std::size_t q = 0; q < a.size(); ++q) a[q] = (1 - s) * a[q] + s * b[q];
  };
  std::vector<RecordedWindow> out = rec;
  auto from = [&](std::size_t w, const RecordedWindow& src) {
    out[w] = src;
    out[w].t = rec[w].t;
    out[w].spray_rate = rec[w].spray_rate;
  };
  for (std::size_t k = 0; k + 1 < kept.size(); ++k) {
    const RecordedWindow &a = rec[kept[k]], &b = rec[kept[k + 1]];
    for (std::size_t w = kept[k] + 1; w < kept[k + 1]; ++w) {
      const double s = b.t > a.t ? (rec[w].t - a.t) / (b.t - a.t) : 0.0;
      from(w, a);
      RecordedWindow& r = out[w];
      for (std::size_t c = 0; c < r.k.beta.size() && c < b.k.beta.size(); ++c) lerp(r.k.beta[c], b.k.beta[c], s);
      lerp(r.kernel_err, b.kernel_err, s);
      lerp(r.k.exchange, b.k.exchange, s);
      lerp(r.k.spray_split, b.k.spray_split, s);
    }
  }
  // After the last kept window nothing later is known: its kernels hold.
  for (std::size_t w = kept.back() + 1; w < rec.size(); ++w) from(w, rec[kept.back()]);
  return out;
}

int run_replay(const std::string& config_path, const std::string& run_dir, const std::string& out_dir, bool overwrite, const ReplayOptions& ro) {
  const long long noise_seed = ro.noise_seed;
  Log& log = Log::get();
  std::optional<CoupleInputs> loaded = load_couple_inputs_or_report(config_path);
  if (!loaded) return 2;
  CoupleInputs& in = *loaded;
  pbm::PbmModel& model = in.model;
  const pbm::PbmConfig& pc = in.pc;
  const std::size_t n = model.grid.size(), nc = model.compartments();
  const bool two_d = bool(model.net2);
  const std::size_t ny = two_d ? model.net2->liquid_grid().size() : 1;
  const std::string run_h5 = run_dir + "/couple.h5";
  std::vector<RecordedWindow> rec;
  std::size_t recorded = 0, kept_count = 0;  // the run's windows; those a sparser replay keeps (0: all)
  std::vector<double> N0;
  try {
    if (!fs::is_regular_file(run_h5)) throw InputError(run_dir + ": no couple.h5 (replay needs a finished granulate couple run)");
    H5::H5File f(run_h5, H5F_ACC_RDONLY);
    H5::Group root = f.openGroup("/");
    const std::string status = h5::read_text_attr(root, "status");
    if (status != "complete")
      throw InputError(run_h5 + ": status is '" + status + "': replay needs a complete run (its kernels after the stop are unknown)");
    const std::string fp = h5::read_text_attr(root, "config_fingerprint");
    if (fp.empty()) throw InputError(run_h5 + ": no config_fingerprint attribute (a run from before replay existed): cannot tell which configuration made it");
    if (fp != config_fingerprint(config_hash(config_path, in.scene_path, in.pbm_path)))
      throw InputError(run_h5 + ": made from other configuration files than " + config_path + " and the scene and PBM it names (fingerprint " + fp +
                       "): replay it with the files that made it");
    // The recorded kernels are per pair of the granules the run's coalescing_pairs said (a run from before
    // the attribute: every granule), and the replay applies them as the run did, whatever this version's
    // `auto` would resolve the same files to.
    std::string pairs = h5::read_text_attr(root, "coupled_coalescing_pairs");
    if (pairs.empty()) pairs = "all";
    if (pairs != "all" && pairs != "liquid" && pairs != "liquid-share")
      throw InputError(run_h5 + ": coupled_coalescing_pairs '" + pairs + "' is none of all, liquid, liquid-share");
    if (pairs != in.cc.coalescing_pairs) {
      Log::get().info(run_h5 + ": recorded with coalescing_pairs " + pairs + " (" + config_path + " resolves to " + in.cc.coalescing_pairs +
                      " with this version): replayed as recorded");
      in.cc.coalescing_pairs = pairs;
      apply_coalescing_pairs(in.model, pairs);
    }
    std::vector<hsize_t> dims;
    const std::vector<double> N = h5::read_doubles(root, two_d ? "number_solid_liquid" : "number", &dims);
    if (dims.empty() || dims[0] == 0 || N.size() / dims[0] != nc * n * ny) throw InputError(run_h5 + ": its numbers do not have this PBM's shape");
    N0.assign(N.begin(), N.begin() + std::ptrdiff_t(nc * n * ny));
    H5::Group ws = f.openGroup("/coupling/windows");
    for (hsize_t k = 0; k < ws.getNumObjs(); ++k) {
      H5::Group g = ws.openGroup(ws.getObjnameByIdx(k));
      RecordedWindow r;
      r.t = h5::read_attr(g, "t");
      const std::vector<double> kernel = h5::read_doubles(g, "kernel");
      if (kernel.size() != nc * n * n) throw InputError(run_h5 + ": window " + ws.getObjnameByIdx(k) + " has a kernel of another shape");
      r.k.classes = n;
      r.k.compartments = nc;
      for (std::size_t c = 0; c < nc; ++c)
        r.k.beta.emplace_back(kernel.begin() + std::ptrdiff_t(c * n * n), kernel.begin() + std::ptrdiff_t((c + 1) * n * n));
      r.kernel_err = g.nameExists("kernel_err") ? h5::read_doubles(g, "kernel_err") : std::vector<double>(kernel.size(), 0.0);
      r.k.exchange = h5::read_doubles(g, "exchange");
      if (g.nameExists("spray_split")) r.k.spray_split = h5::read_doubles(g, "spray_split");
      r.spray_rate = g.attrExists("spray_rate") ? h5::read_attr(g, "spray_rate") : 0.0;
      rec.push_back(std::move(r));
    }
    if (rec.empty()) throw InputError(run_h5 + ": no windows recorded");
    recorded = rec.size();
    if (ro.every > 1 || !ro.at.empty()) {
      const std::vector<std::size_t> kept = ro.at.empty() ? windows_every(rec.size(), ro.every) : windows_at(rec, ro.at);
      kept_count = kept.size();
      rec = thin_windows(rec, kept, ro.interpolate);
    }
  } catch (const InputError& e) {
    log.error(e.what());
    return 2;
  } catch (const H5::Exception& e) {
    log.error(run_h5 + ": cannot be read as a granulate couple output (" + e.getDetailMsg() + ")");
    return 2;
  }
  const std::string dir = out_dir.empty() ? run_dir + "/replay" : out_dir;
  {
    // The replay never writes over the run it reads (--overwrite included).
    std::error_code ec;
    if (fs::exists(dir) && fs::equivalent(dir, run_dir, ec)) {
      log.error(dir + ": the run being replayed; give the replay its own --out");
      return 2;
    }
  }
  std::unique_ptr<pbm::PbmWriter> writer;
  try {
    prepare_output_dir(dir, {"couple.h5", "couple.log"}, overwrite);
    log.open_file(dir + "/couple.log", false);
    log.info("granulate couple " + config_path + " --replay " + run_dir + " -> " + dir + ": " + std::to_string(recorded) + " recorded windows" +
             (noise_seed >= 0 ? ", kernels with their statistical noise (seed " + std::to_string(noise_seed) + ")" : ", kernels as recorded") +
             (kept_count > 0 ? ", " + std::to_string(kept_count) + " of them kept (" +
                                   (ro.at.empty() ? "every " + std::to_string(ro.every) + "th" : "the latest at or before each given time") +
                                   (ro.interpolate ? "), interpolated between at every recorded window's time" : "), each held to the next")
                             : ""));
    writer = std::make_unique<pbm::PbmWriter>(dir + "/couple.h5", pc, model.grid, two_d ? &model.net2->liquid_grid() : nullptr, N0);
    H5::Group root = writer->file().openGroup("/");
    h5::attr(root, "replay_of", run_dir);
    h5::attr(root, "kernel_noise_seed", noise_seed);
    h5::attr(root, "replay_every", (long long)ro.every);
    if (!ro.at.empty()) h5::dataset(root, "replay_at", ro.at, {ro.at.size()});
    h5::attr(root, "replay_interpolate", (long long)ro.interpolate);
    h5::attr(root, "coupled_mode", std::string("replay"));
    h5::attr(root, "coupled_coalescing_pairs", in.cc.coalescing_pairs);  // as the kernels were applied (the run's)
  } catch (...) {
    return report_exception(config_path);
  }
  install_stop_handlers();
  const auto w0 = std::chrono::steady_clock::now();
  ReplaySource src(std::move(rec), two_d, noise_seed);
  pbm::SolverOptions opt = model.solver;
  opt.keep_history = false;
  opt.should_stop = [] { return stop_signal() != 0; };
  const pbm::OutputTimes times = pbm::OutputTimes::uniform(pc.output_interval, pc.end_time);
  // The recorded windows' times are the roots: each update lands where the run applied it.
  pbm::Triggers triggers;
  for (const RecordedWindow& r : src.records())
    if (r.t > 1e-12 && r.t < pc.end_time) triggers.events.push_back(r.t);
  std::string status = "complete";
  int code = 0;
  pbm::Solution sol;
  auto on_output = [&](const pbm::Solution& so_far, const pbm::CvodeStats& st) {
    writer->write(so_far, st);
    return stop_signal() == 0;
  };
  std::size_t windows = 0;
  auto on_window = [&](const WindowRecord& w) {
    H5::H5File& file = writer->file();
    if (!file.nameExists("/coupling")) file.createGroup("/coupling");
    if (!file.nameExists("/coupling/windows")) file.createGroup("/coupling/windows");
    char name[48];
    std::snprintf(name, sizeof name, "/coupling/windows/w%05zu", windows++);
    H5::Group g = file.createGroup(name);
    h5::attr(g, "t", w.t);
    h5::attr(g, "why", w.why);
    h5::attr(g, "statistics_end", w.report.note);
    std::vector<double> beta;
    for (const auto& [c, k] : w.report.update.kernels) beta.insert(beta.end(), k.table.begin(), k.table.end());
    h5::dataset(g, "kernel", beta, {nc, n, n});
  };
  bool fatal = false;
  {
    const int failed = solve_reporting_failures(
        [&] {
          CoupledResult r = two_d ? run_coupled(*model.net2, N0, times, opt, triggers, src, on_output, nullptr, on_window)
                                  : run_coupled(*model.net1, N0, times, opt, triggers, src, on_output, nullptr, on_window);
          sol = std::move(r.solution);
          if (sol.interrupted) {
            status = "interrupted (signal " + std::to_string(stop_signal()) + ")";
            code = 130;
          }
        },
        sol, status, *writer, config_path, fatal);
    if (fatal) return failed;
    if (failed) code = failed;
  }
  try {
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count();
    const double err = finish_couple_output(*writer, sol, status, wall, 0.0, windows);
    std::ostringstream os;
    os << (code ? "stopped after " : "replayed in ") << wall << " s: " << windows << " recorded windows applied; PBM volume balance error " << err
       << "; output " << dir << "/couple.h5";
    if (code) log.warn(os.str());
    else log.info(os.str());
  } catch (...) {
    return report_exception(config_path);
  }
  return code;
}

}  // namespace granulate::coupling
