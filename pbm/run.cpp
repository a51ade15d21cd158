#include "granulate/pbm/run.hpp"

#include <H5Cpp.h>

#include <algorithm>
#include <charconv>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "granulate/errors.hpp"
#include "granulate/text.hpp"
#include "granulate/log.hpp"
#include "granulate/outdir.hpp"
#include "granulate/pbm/integrate.hpp"
#include "granulate/pbm/liquid.hpp"
#include "granulate/pbm/model.hpp"
#include "granulate/pbm/output.hpp"
#include "granulate/stop.hpp"
#include "granulate/version.hpp"

namespace granulate::pbm {

namespace fs = std::filesystem;

PbmConfig load_pbm_config(const std::string& file) {
  auto loc = std::make_shared<cfg::Locations>();
  cfg::Diagnostics d(file, loc);
  PbmConfig c = cfg::load_file<PbmConfig>(file, d);
  d.throw_if_errors();
  c.source_file = file;
  c.locations = loc;
  c.base_dir = fs::path(file).parent_path().string();
  if (c.base_dir.empty()) c.base_dir = ".";
  std::set<std::string> names;
  for (std::size_t i = 0; i < c.compartments.size(); ++i) {
    const auto& cc = c.compartments[i];
    const std::string p = "compartments[" + std::to_string(i) + "]";
    if (!names.insert(cc.name).second) d.error(p + ".name", cc.name, "a compartment name not used before");
    if (cc.kernel.type == "table") {
      fs::path f = cc.kernel.file;
      if (f.is_relative()) f = fs::path(c.base_dir) / f;
      if (cc.kernel.file.empty() || !fs::exists(f)) d.error(p + ".kernel.file", cc.kernel.file, "an existing kernel file for type = table");
    }
    if (cc.stokes && !(cc.stokes->asperity < cc.stokes->layer))
      d.error(p + ".stokes.asperity", cfg::format_number(cc.stokes->asperity), "an asperity height below the liquid layer");
  }
  double total = 0;
  for (const auto& cc : c.compartments) total += cc.initial.distribution == "none" ? 0.0 : cc.initial.number;
  if (!(total > 0)) d.error("compartments", "", "at least one compartment with an initial distribution and number > 0");
  for (std::size_t i = 0; i < c.exchange.size(); ++i) {
    const auto& e = c.exchange[i];
    const std::string p = "exchange[" + std::to_string(i) + "]";
    if (!names.count(e.from)) d.error(p + ".from", e.from, "a compartment name");
    if (!names.count(e.to)) d.error(p + ".to", e.to, "a compartment name");
    if (e.from == e.to) d.error(p + ".to", e.to, "a compartment other than `from` (self-exchange changes nothing)");
  }
  if (c.output_interval > c.end_time) d.error("output_interval", cfg::format_number(c.output_interval), "an interval <= end_time");
  else if (c.end_time / c.output_interval + 1 > double(c.max_outputs))
    d.error("output_interval", cfg::format_number(c.output_interval),
            "an interval giving at most max_outputs = " + std::to_string(c.max_outputs) + " outputs up to end_time = " +
                cfg::format_number(c.end_time) + " s (it gives " + cfg::format_number(std::floor(c.end_time / c.output_interval) + 1) +
                "; raise max_outputs to allow more)");
  // Floating-point range: squares and products of class volumes (second moments, the product kernel)
  // must stay normal finite doubles, so every edge must lie in [1e-100, 1e100] m^3.
  auto range_check = [&](const std::string& key, double lo, double ratio, int classes) {
    const double top = std::log10(lo) + double(classes) * std::log10(ratio);
    if (std::log10(lo) < -100 || top > 100)
      d.error(key, "", "a grid whose edges lie in [1e-100, 1e100] m^3 (this one spans 1e" + cfg::format_number(std::floor(std::log10(lo))) +
                           " .. 1e" + cfg::format_number(std::floor(top)) + "; squares and products of volumes must stay finite)");
  };
  range_check("grid", c.grid.v_min, c.grid.ratio, c.grid.classes);
  if (c.liquid_grid) range_check("liquid_grid", c.liquid_grid->l_min, c.liquid_grid->ratio, c.liquid_grid->classes);
  // A trigger threshold below the solver's resolution fires at every step and the run never ends.
  for (auto [key, value] : {std::pair{"triggers.mean_size_change", c.triggers.mean_size_change},
                            std::pair{"triggers.class_number_change", c.triggers.class_number_change},
                            std::pair{"triggers.liquid_content_change", c.triggers.liquid_content_change},
                            std::pair{"triggers.d50_change", c.triggers.d50_change}, std::pair{"triggers.population_change", c.triggers.population_change}})
    if (value > 0 && value < std::max(1e-6, 10 * c.solver.rtol))
      d.error(key, cfg::format_number(value), "0 (off) or a relative change >= max(1e-6, 10 x solver.rtol) = " +
                                                  cfg::format_number(std::max(1e-6, 10 * c.solver.rtol)) + " (smaller ones fire at every solver step)");
  // A clock trigger fires end_time / interval times: no more often than the outputs may be written.
  if (c.triggers.interval > 0 && c.triggers.interval * double(c.max_outputs) < c.end_time)
    d.error("triggers.interval", cfg::format_number(c.triggers.interval),
            "0 (off) or at least end_time / max_outputs = " + cfg::format_number(c.end_time / double(c.max_outputs)) + " s");
  if (c.triggers.liquid_content_change > 0 && !c.liquid_grid)
    d.error("triggers.liquid_content_change", cfg::format_number(c.triggers.liquid_content_change), "a liquid_grid section");
  if (c.spray_droplet_volume > 0 && !c.liquid_grid)
    d.error("spray_droplet_volume", cfg::format_number(c.spray_droplet_volume), "a liquid_grid section (droplets land on the liquid coordinate)");
  for (std::size_t i = 0; i < c.compartments.size(); ++i) {
    const auto& cc = c.compartments[i];
    const std::string p = "compartments[" + std::to_string(i) + "]";
    if (cc.spray_rate > 0 && !c.liquid_grid) d.error(p + ".spray_rate", cfg::format_number(cc.spray_rate), "a liquid_grid section (spray needs the liquid coordinate)");
    if (cc.spray_stop && !(*cc.spray_stop > cc.spray_start))
      d.error(p + ".spray_stop", cfg::format_number(*cc.spray_stop), "a time after spray_start = " + cfg::format_number(cc.spray_start));
    if ((cc.spray_start > 0 || cc.spray_stop) && !(cc.spray_rate > 0))
      d.error(p + ".spray_start", cfg::format_number(cc.spray_start), "a spray_rate > 0 (a schedule for a compartment that is not sprayed)");
    if (cc.consolidation && !c.liquid_grid) d.error(p + ".consolidation", "", "a liquid_grid section (consolidation acts on the 2-D model)");
    if (cc.consolidation && cc.consolidation->minimum > cc.consolidation->porosity)
      d.error(p + ".consolidation.minimum", cfg::format_number(cc.consolidation->minimum), "a minimum <= the initial porosity");
  }
  d.throw_if_errors();
  return c;
}

std::vector<double> read_kernel_table(const std::string& path, std::size_t n) {
  std::vector<double> t;
  const std::string ext = fs::path(path).extension().string();
  if (ext == ".h5" || ext == ".hdf5") {
    try {
      H5::Exception::dontPrint();
      H5::H5File f(path, H5F_ACC_RDONLY);
      H5::DataSet ds = f.openDataSet("/collision_frequency");
      hsize_t dims[2] = {0, 0};
      if (ds.getSpace().getSimpleExtentNdims() != 2) throw std::runtime_error(path + ": /collision_frequency must be 2-D");
      ds.getSpace().getSimpleExtentDims(dims);
      if (dims[0] != n || dims[1] != n)
        throw std::runtime_error(path + ": /collision_frequency is " + std::to_string(dims[0]) + " x " + std::to_string(dims[1]) +
                                 ", the grid has " + std::to_string(n) + " classes");
      t.resize(n * n);
      ds.read(t.data(), H5::PredType::NATIVE_DOUBLE);
    } catch (const H5::Exception& e) {
      throw std::runtime_error(path + ": cannot read /collision_frequency (" + e.getDetailMsg() + ")");
    }
  } else {
    std::ifstream in(path);
    if (!in) throw std::runtime_error(path + ": cannot open kernel file");
    std::string line;
    int lineno = 0;
    while (std::getline(in, line)) {
      ++lineno;
      if (text::is_blank_or_comment(line)) continue;  // blank lines and (indented) comments
      std::size_t cols = 0;
      for (const std::string& c : text::split(text::trim(line), ',')) {
        double v = 0;
        if (!text::parse_number(c, v))
          throw std::runtime_error(path + ":" + std::to_string(lineno) + ": not a number: '" + clip(c, 60) + "' (column " + std::to_string(cols) +
                                   ", 0-based)");
        t.push_back(v);
        ++cols;
      }
      if (cols != n)
        throw std::runtime_error(path + ":" + std::to_string(lineno) + ": " + std::to_string(cols) + " values, expected " +
                                 std::to_string(n) + " (one per size class)");
    }
    if (t.size() != n * n)
      throw std::runtime_error(path + ": " + std::to_string(t.size() / n) + " rows, expected " + std::to_string(n));
  }
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = 0; j < n; ++j) {
      const double a = t[i * n + j], b = t[j * n + i];
      if (!(a >= 0) || !std::isfinite(a))
        throw std::runtime_error(path + ": entry (" + std::to_string(i) + ", " + std::to_string(j) + ") (0-based row, column) = " + cfg::format_number(a) +
                                 ": collision frequencies must be finite and >= 0");
      if (std::fabs(a - b) > 1e-9 * std::max(std::fabs(a), std::fabs(b)))
        throw std::runtime_error(path + ": the matrix is not symmetric at (" + std::to_string(i) + ", " + std::to_string(j) + ") (0-based): " +
                               cfg::format_number(a) + " against " + cfg::format_number(b));
    }
  return t;
}



std::string solver_advice(const std::string& message) {
  if (message.find("TOO_MUCH_WORK") != std::string::npos)
    return "the step budget ran out: raise solver.max_steps (steps per output interval), loosen (raise) solver.rtol, or shorten output_interval";
  if (message.find("TOO_MUCH_ACC") != std::string::npos) return "the tolerances cannot be met in double precision: raise solver.rtol or solver.atol";
  if (message.find("CONV_FAIL") != std::string::npos || message.find("ERR_FAIL") != std::string::npos)
    return "the problem is stiff or badly scaled: check the kernel scale (beta0 x number), try solver.linear: dense";
  if (message.find("CONSTR_FAIL") != std::string::npos)
    return "a number would turn negative at every step size: check the kernel and breakage rates for sign and scale";
  return "check the kernel scale and the solver settings";
}

PbmModel build_model(const PbmConfig& c, const std::string& config_path) {
  PbmModel m;
  m.config = c;
  Grid& grid = m.grid;
  std::vector<Network::Compartment> comps;
  std::vector<std::optional<Kernel>> kernels;  // per compartment, for the 2-D model
  std::vector<double>& N0 = m.N0;
  AggregationMethod method = AggregationMethod::CellAverage;
  {
    grid = Grid::geometric(c.grid.v_min, c.grid.ratio, std::size_t(c.grid.classes));
    const std::size_t n = grid.size();
    method = c.method == "fixed_pivot" ? AggregationMethod::FixedPivot : AggregationMethod::CellAverage;
    for (const auto& cc : c.compartments) {
      Network::Compartment comp;
      if (cc.aggregation) {
        Kernel k;
        k.beta0 = cc.kernel.beta0;
        if (cc.kernel.type == "sum") k.kind = KernelKind::Sum;
        else if (cc.kernel.type == "product") k.kind = KernelKind::Product;
        else if (cc.kernel.type == "table") {
          fs::path f = cc.kernel.file;
          if (f.is_relative()) f = fs::path(c.base_dir) / f;
          k.kind = KernelKind::Tabulated;
          k.n = n;
          k.table = read_kernel_table(f.string(), n);
        }
        if (cc.stokes) {  // kernel x coalescence efficiency, as a table
          Kernel t;
          t.kind = KernelKind::Tabulated;
          t.n = n;
          t.table.resize(n * n);
          const auto& s = *cc.stokes;
          for (std::size_t i = 0; i < n; ++i)
            for (std::size_t j = 0; j < n; ++j) {
              const double ri = std::cbrt(3 * grid.x[i] / (4 * M_PI)), rj = std::cbrt(3 * grid.x[j] / (4 * M_PI));
              t.table[i * n + j] = k(i, j, grid.x[i], grid.x[j]) *
                                   stokes_efficiency(s.density, s.velocity, ri, rj, s.viscosity, s.restitution, s.layer, s.asperity);
            }
          k = t;
        }
        comp.agg = Aggregation(grid, k, method);
        kernels.push_back(k);
      } else {
        kernels.push_back(std::nullopt);
      }
      if (cc.breakage && cc.breakage->selection_rate > 0)
        comp.brk = Breakage(grid, cc.breakage->selection_rate, cc.breakage->exponent,
                            cc.breakage->daughter == "parabolic" ? Daughter::Parabolic : Daughter::Uniform);
      comps.push_back(std::move(comp));
      std::vector<double> init(n, 0.0);
      if (cc.initial.distribution == "exponential")
        init = cc.initial.discretisation == "pivot" ? exponential_classes(grid, cc.initial.number, cc.initial.mean_volume)
                                                    : exponential_classes_conserving(grid, cc.initial.number, cc.initial.mean_volume);
      if (cc.initial.distribution == "monodisperse") {
        const long i = grid.locate(cc.initial.mean_volume);
        if (i < 0 || i >= long(n))
          throw cfg::ConfigError({cfg::Issue{config_path, c.locations->line("compartments"), "compartments[].initial.mean_volume", cfg::format_number(cc.initial.mean_volume),
                                             "a volume inside the grid [" + cfg::format_number(grid.edge.front()) + ", " +
                                                 cfg::format_number(grid.edge.back()) + ") m^3"}});
        init[std::size_t(i)] = cc.initial.number;
      }
      // The grid must hold the initial distribution: less than 1e-6 of its volume may fall outside.
      if (cc.initial.distribution == "exponential") {
        const double v0 = cc.initial.mean_volume;
        const double outside = std::exp(-grid.edge.back() / v0) * (grid.edge.back() / v0 + 1) + (1 - std::exp(-grid.edge.front() / v0) * (grid.edge.front() / v0 + 1));
        if (outside > 1e-6)
          throw cfg::ConfigError({cfg::Issue{config_path, c.locations->line("grid"), "grid", "", "a grid that holds the initial distribution of '" + cc.name + "' (" +
                                                                            cfg::format_number(outside) + " of its volume lies outside [" +
                                                                            cfg::format_number(grid.edge.front()) + ", " +
                                                                            cfg::format_number(grid.edge.back()) + "] m^3)"}});
      }
      N0.insert(N0.end(), init.begin(), init.end());
    }
  }
  const std::size_t n = grid.size(), nc = comps.size();
  std::vector<std::vector<double>> E(nc, std::vector<double>(nc, 0.0));
  auto index = [&](const std::string& name) {
    for (std::size_t i = 0; i < nc; ++i)
      if (c.compartments[i].name == name) return i;
    return std::size_t(0);
  };
  for (const auto& e : c.exchange) E[index(e.from)][index(e.to)] += e.rate;
  const bool two_d = bool(c.liquid_grid);
  std::optional<Network>& net1 = m.net1;
  std::optional<Network2D>& net2 = m.net2;
  std::size_t nl = 1;
  if (two_d) {
    const LiquidGrid lg = LiquidGrid::make(c.liquid_grid->l_min, c.liquid_grid->ratio, std::size_t(c.liquid_grid->classes));
    nl = lg.size();
    std::vector<Network2D::Compartment> c2(nc);
    for (std::size_t q = 0; q < nc; ++q) {
      c2[q].kernel = kernels[q];
      c2[q].spray_rate = spray_rate_at(c.compartments[q], 0.0);
      c2[q].spray_droplet = c.spray_droplet_volume;
      c2[q].breakage = comps[q].brk;
      if (const auto& cons = c.compartments[q].consolidation) {
        c2[q].porosity = cons->porosity;
        c2[q].porosity_min = cons->minimum;
        c2[q].consolidation_rate = cons->rate;
      }
    }
    net2.emplace(grid, lg, c2, E, std::vector<double>{}, method);
    std::vector<double> dry(nc * n * nl, 0.0);  // granules start dry
    for (std::size_t q = 0; q < nc * n; ++q) dry[q * nl] = N0[q];
    N0 = std::move(dry);
  } else {
    net1.emplace(grid, comps, E);
  }
  SolverOptions& opt = m.solver;
  opt.rtol = c.solver.rtol;
  opt.atol_scale = c.solver.atol;
  opt.max_steps = c.solver.max_steps;
  if (c.solver.linear == "dense") opt.linear = LinearSolver::Dense;
  if (c.solver.linear == "spgmr") opt.linear = LinearSolver::Spgmr;
  m.triggers = Triggers{c.triggers.mean_size_change, c.triggers.class_number_change, c.triggers.liquid_content_change, c.triggers.interval, {}};
  m.triggers.d50_change = c.triggers.d50_change;
  m.triggers.population_change = c.triggers.population_change;
  // Process events: every spray start and stop inside the run (a root there; the schedule's hook switches
  // the rates, spray_schedule).
  for (const auto& cc : c.compartments) {
    if (!(cc.spray_rate > 0)) continue;
    if (cc.spray_start > 0 && cc.spray_start < c.end_time) m.triggers.events.push_back(cc.spray_start);
    if (cc.spray_stop && *cc.spray_stop < c.end_time) m.triggers.events.push_back(*cc.spray_stop);
  }
  std::sort(m.triggers.events.begin(), m.triggers.events.end());
  m.triggers.events.erase(std::unique(m.triggers.events.begin(), m.triggers.events.end()), m.triggers.events.end());
  return m;
}

double spray_rate_at(const CompartmentConfig& cc, double t) {
  // At an event time the new state holds (a stop at t: off from t on), decided with a relative tolerance of
  // the root's accuracy.
  const double eps = 1e-9 * std::max(1.0, std::fabs(t));
  const bool on = t + eps >= cc.spray_start && !(cc.spray_stop && t + eps >= *cc.spray_stop);
  return on ? cc.spray_rate : 0.0;
}

std::optional<KernelUpdate> spray_schedule(const PbmConfig& c, double t) {
  KernelUpdate u;
  for (std::size_t q = 0; q < c.compartments.size(); ++q)
    if (c.compartments[q].spray_rate > 0) u.spray_rates.emplace_back(q, spray_rate_at(c.compartments[q], t));
  if (u.empty()) return std::nullopt;
  return u;
}

int run_pbm(const std::string& config_path, const std::string& out_dir, bool overwrite) {
  Log& log = Log::get();
  PbmConfig c;
  PbmModel model;
  try {
    c = load_pbm_config(config_path);
    model = build_model(c, config_path);
  } catch (const cfg::ConfigError& e) {
    log.error(e.what());
    return 2;
  } catch (const std::exception& e) {
    log.error(config_path + ": " + e.what());
    return 2;
  }
  const Grid& grid = model.grid;
  std::optional<Network>& net1 = model.net1;
  std::optional<Network2D>& net2 = model.net2;
  std::vector<double>& N0 = model.N0;
  const std::size_t n = grid.size(), nc = model.compartments();
  const bool two_d = bool(net2);
  const std::size_t nl = two_d ? net2->liquid_grid().size() : 1;
  const OutputTimes times = OutputTimes::uniform(c.output_interval, c.end_time);  // generated lazily
  SolverOptions opt = model.solver;
  const Triggers tr = model.triggers;

  opt.keep_history = false;  // the writer streams every output: the run's memory does not grow with its length
  opt.should_stop = [] {  // checked in every RHS: a signal stops even a long CVODE call at once
    test_hold_point();
    return stop_signal() != 0;
  };

  const std::string dir = out_dir.empty() ? "runs/" + fs::path(config_path).stem().string() : out_dir;
  std::unique_ptr<PbmWriter> writer;
  try {
    prepare_output_dir(dir, {"pbm.h5", "pbm.log"}, overwrite);
    log.open_file(dir + "/pbm.log", false);
    log.info("granulate pbm " + config_path + " -> " + dir + ": " + std::to_string(nc) + " compartments x " + std::to_string(n) +
             " classes" + (two_d ? " x " + std::to_string(nl) + " liquid classes" : "") + ", " + c.method);
    // The file is written as the run goes (one row per output, flushed), so a long run can be watched and
    // an interrupted or failed one keeps everything up to its last output.
    writer = std::make_unique<PbmWriter>(dir + "/pbm.h5", c, grid, two_d ? &net2->liquid_grid() : nullptr, N0);
  } catch (...) {
    return report_exception(config_path);
  }
  install_stop_handlers();
  Solution sol;
  std::string status = "complete";
  int code = 0;
  const auto w0 = std::chrono::steady_clock::now();
  auto last_progress = w0;
  const double t_end = c.end_time;
  auto on_output = [&](const Solution& so_far, const CvodeStats& st) {
    writer->write(so_far, st);
    const auto now = std::chrono::steady_clock::now();
    const double el = std::chrono::duration<double>(now - w0).count(), t = so_far.times.back();
    if (std::chrono::duration<double>(now - last_progress).count() >= 2.0 && t > 0 && t < t_end) {
      last_progress = now;
      char buf[200];
      std::snprintf(buf, sizeof buf, "t = %.4g / %.4g s (%5.1f %%)  %ld steps  %zu triggers  ETA %s", t, t_end, 100 * t / t_end, st.steps,
                    so_far.trigger_times.size(), human_seconds((t_end - t) / t * el).c_str());
      log.progress(buf);
    }
    if (stop_signal() != 0) {
      status = "interrupted at t = " + std::to_string(t) + " s (signal " + std::to_string(stop_signal()) + ")";
      code = 130;
      return false;
    }
    return true;
  };
  auto keep_written = [&](const std::string& why) {  // best effort: mark the file with what happened
    try {
      writer->finish(sol, why);
    } catch (...) {
    }
  };
  try {
    // The spray schedule's switches happen at the process events (a 1-D model has no spray).
    const TriggerHook schedule = [&](double t, const std::vector<double>&, const std::string&) { return spray_schedule(c, t); };
    sol = two_d ? integrate_model(*net2, N0, times, opt, tr, schedule, on_output) : integrate_model(*net1, N0, times, opt, tr, {}, on_output);
    if (sol.interrupted) {
      status = "interrupted at t = " + (sol.times.empty() ? std::string("0") : cfg::format_number(sol.times.back())) + " s (signal " +
               std::to_string(stop_signal()) + ", inside the solver)";
      code = 130;
    }
  } catch (const IntegrationFailure& e) {
    log.error(std::string("solver failure: ") + e.what() + " (" + solver_advice(e.what()) + "); the outputs up to t = " +
              (e.partial().times.empty() ? std::string("(none)") : cfg::format_number(e.partial().times.back())) + " s are written");
    sol = e.partial();
    status = std::string("failed: ") + e.what();
    code = 3;
  } catch (const CvodeError& e) {
    log.error(std::string("solver failure: ") + e.what());
    keep_written(std::string("failed: ") + e.what());
    return 3;
  } catch (...) {
    const int rc = report_exception(config_path);
    keep_written("failed: I/O error (see pbm.log)");
    return rc;
  }
  if (code == 0 && !sol.times.empty()) {
    const double lost = sol.lost_volume(sol.times.size() - 1), v0 = writer->initial_volume();
    if (v0 > 0 && lost > c.lost_volume_warning * v0) {
      status = "complete with warnings: " + cfg::format_number(lost / v0) + " of the initial solid volume left the top of the grid (above lost_volume_warning = " +
               cfg::format_number(c.lost_volume_warning) + "; a larger grid keeps it)";
      log.warn(status.substr(std::string("complete with warnings: ").size()));
    }
  }
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count();
  try {
    const double err = writer->finish(sol, status);
    writer.reset();
    std::ostringstream os;
    os << (code == 130 ? "interrupted after " : code ? "stopped after " : "done in ") << wall << " s: " << sol.stats.steps << " steps, "
       << sol.stats.rhs_evals << " RHS evaluations, " << sol.trigger_times.size() << " triggers; volume balance error " << err
       << ", lost volume " << (sol.times.empty() ? 0.0 : sol.lost_volume(sol.times.size() - 1)) << " m^3; output " << dir << "/pbm.h5";
    if (code == 130) log.warn(os.str());
    else log.info(os.str());
  } catch (...) {
    return report_exception(config_path);
  }
  return code;
}

}  // namespace granulate::pbm
