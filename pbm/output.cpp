#include "granulate/pbm/output.hpp"

#include "granulate/errors.hpp"

#include "granulate/pbm/model.hpp"
#include "granulate/pbm/run.hpp"
#include "granulate/outdir.hpp"
#include "granulate/version.hpp"

namespace granulate::pbm {

namespace {
H5::H5File create(const std::string& path) {
  H5::Exception::dontPrint();
  return H5::H5File(path, H5F_ACC_TRUNC);
}
}  // namespace

void PbmWriter::references(const std::vector<double>& N0) {
  // The balances' references (solid and liquid of the initial state) and the size of one output row.
  const std::size_t n = grid_.size(), nl = lgrid_ ? lgrid_->size() : 1;
  for (std::size_t q = 0; q < N0.size(); ++q) {
    solid0_ += N0[q] * grid_.x[(q / nl) % n];
    if (lgrid_) liquid0_ += N0[q] * lgrid_->y[q % nl];
  }
  row_bytes_ = 8 * (nc_ * n * (lgrid_ ? nl + 1 : 1) + 16 * nc_ + 16);
}

template <class F>
void PbmWriter::each_series(F&& f) {
  // Every time series of the file: its member, whether it is under /mass_balance, its name, its row shape,
  // and whether it holds one row per trigger (not per output). One list for creating and for reopening.
  const hsize_t n = grid_.size(), nc = nc_, nl = lgrid_ ? lgrid_->size() : 1;
  f(times_, false, "times", {}, false);
  f(number_, false, "number", {nc, n}, false);
  f(moments_, false, "moments", {nc, 3}, false);
  f(mean_, false, "mean_volume", {nc}, false);
  f(d10_, false, "d10", {nc}, false);
  f(d50_, false, "d50", {nc}, false);
  f(d90_, false, "d90", {nc}, false);
  f(triggers_, false, "trigger_times", {}, true);
  f(solid_, true, "solid_volume", {}, false);
  f(lost_, true, "lost_volume", {}, false);
  f(error_, true, "relative_error", {}, false);
  if (!lgrid_) return;
  f(number2_, false, "number_solid_liquid", {nc, n, nl}, false);
  f(liquid_, false, "liquid_volume", {nc}, false);
  f(porosity_, false, "porosity", {nc}, false);
  f(sprayed_, true, "liquid_sprayed", {}, false);
  f(overflow_, true, "liquid_overflow", {}, false);
  f(liquid_error_, true, "liquid_relative_error", {}, false);
}

PbmWriter::PbmWriter(const std::string& path, const PbmConfig& c, const Grid& grid, const LiquidGrid* lgrid, const std::vector<double>& N0)
    : path_(path), file_(create(path)),
      grid_(grid), lgrid_(lgrid ? std::optional<LiquidGrid>(*lgrid) : std::nullopt), nc_(c.compartments.size()) {
  H5::Group root = file_.openGroup("/");
  h5::attr(root, "format", "granulate-pbm-run");
  h5::attr(root, "format_version", 1LL);
  h5::attr(root, "granulate_version", std::string(kVersion));
  h5::attr(root, "status", "running");
  PbmConfig copy = c;
  h5::text(root, "config", cfg::to_yaml(copy));  // a dataset: any size
  std::string names;
  for (const auto& cc : c.compartments) names += (names.empty() ? "" : ",") + cc.name;
  h5::attr(root, "compartment_names", names);
  const hsize_t n = grid.size();
  H5::Group g = file_.createGroup("/grid");
  h5::dataset(g, "pivots", grid.x, {n});
  h5::dataset(g, "edges", grid.edge, {n + 1});
  const std::size_t nl = lgrid ? lgrid->size() : 1;
  references(N0);
  H5::Group mb = file_.createGroup("/mass_balance");
  if (lgrid) {
    H5::Group lg = file_.createGroup("/liquid_grid");
    h5::dataset(lg, "pivots", lgrid->y, {nl});
    h5::dataset(lg, "edges", lgrid->edge, {nl + 1});
  }
  each_series([&](h5::Series& s, bool balance, const char* name, std::vector<hsize_t> dims, bool) {
    s = h5::Series(balance ? mb : root, name, std::move(dims));
  });
  file_.createGroup("/solver");
  stats(CvodeStats{});
  file_.flush(H5F_SCOPE_GLOBAL);
}

PbmWriter::PbmWriter(const std::string& path, const PbmConfig& c, const Grid& grid, const LiquidGrid* lgrid, const std::vector<double>& N0,
                     std::size_t rows, std::size_t triggers)
    : path_(path), grid_(grid), lgrid_(lgrid ? std::optional<LiquidGrid>(*lgrid) : std::nullopt), nc_(c.compartments.size()) {
  try {
    file_.openFile(path, H5F_ACC_RDWR);
  } catch (const H5::Exception&) {
    throw IoError(path + ": cannot open the run's output to continue it");
  }
  references(N0);
  H5::Group root = file_.openGroup("/");
  H5::Group mb = file_.openGroup("/mass_balance");
  h5::attr(root, "status", "running");
  // Outputs and triggers after the restart point are produced again (identically, where the DEM is
  // deterministic): the series keep what came before it.
  each_series([&](h5::Series& s, bool balance, const char* name, std::vector<hsize_t>, bool trigger) {
    s = h5::Series::open(balance ? mb : root, name);
    s.truncate(trigger ? triggers : rows);
  });
  written_ = rows;
  triggers_written_ = triggers;
  file_.flush(H5F_SCOPE_GLOBAL);
}

void PbmWriter::append(const std::vector<double>& N, const std::vector<double>& ex, double t) {
  const std::size_t n = grid_.size(), nc = nc_, nl = lgrid_ ? lgrid_->size() : 1;
  // Solid marginal per compartment (the 1-D numbers themselves without a liquid grid).
  std::vector<double> marg(nc * n, 0.0), liquid(nc, 0.0);
  for (std::size_t q = 0; q < nc * n * nl; ++q) {
    marg[q / nl] += N[q];
    if (lgrid_) liquid[q / (n * nl)] += N[q] * lgrid_->y[q % nl];
  }
  std::vector<double> mom, mean, d10, d50, d90;
  double sv = 0;
  for (std::size_t c = 0; c < nc; ++c) {
    const double* Nc = marg.data() + c * n;
    const Moments m = moments(grid_, std::vector<double>(Nc, Nc + n));
    mom.insert(mom.end(), {m.m0, m.m1, m.m2});
    mean.push_back(m.m0 > 0 ? m.m1 / m.m0 : 0.0);
    d10.push_back(percentile_diameter(grid_, Nc, 0.1));
    d50.push_back(percentile_diameter(grid_, Nc, 0.5));
    d90.push_back(percentile_diameter(grid_, Nc, 0.9));
    sv += m.m1;
  }
  const double lost = ex.empty() ? 0.0 : ex[0];  // the first extra of every model: solid volume off the grid
  last_error_ = (sv + lost) / solid0_ - 1;
  times_.append(&t);
  number_.append(marg);
  moments_.append(mom);
  mean_.append(mean);
  d10_.append(d10);
  d50_.append(d50);
  d90_.append(d90);
  solid_.append(&sv);
  lost_.append(&lost);
  error_.append(&last_error_);
  if (lgrid_) {
    number2_.append(N);
    liquid_.append(liquid);
    porosity_.append(ex.data() + 4);
    sprayed_.append(&ex[3]);
    overflow_.append(&ex[2]);
    double lv = 0;
    for (double l : liquid) lv += l;
    // Liquid held + carried off the grid + overflowed against what the granules started with + sprayed.
    const double lin = liquid0_ + ex[3];
    const double lerr = lin > 0 ? (lv + ex[1] + ex[2]) / lin - 1 : 0.0;
    liquid_error_.append(&lerr);
  }
}

void PbmWriter::stats(const CvodeStats& s) {
  H5::Group st = file_.openGroup("/solver");
  h5::attr(st, "steps", (long long)s.steps);
  h5::attr(st, "rhs_evals", (long long)s.rhs_evals);
  h5::attr(st, "jac_evals", (long long)s.jac_evals);
  h5::attr(st, "linear_iterations", (long long)s.lin_iters);
  h5::attr(st, "error_test_failures", (long long)s.err_test_fails);
  h5::attr(st, "nonlinear_failures", (long long)s.nonlin_fails);
}

void PbmWriter::write(const Solution& sol, const CvodeStats& s) {
  // Room first (see RunWriter::write): a full disk stops the run between outputs, never half-way.
  const std::uintmax_t rows = sol.first + sol.times.size() > written_ ? sol.first + sol.times.size() - written_ : 0;
  ensure_room(path_, rows * row_bytes_ * 2 + 65536 * 24 + (1u << 20), "the next output");
  for (written_ = std::max(written_, sol.first); written_ < sol.first + sol.times.size(); ++written_)
    append(sol.N[written_ - sol.first], sol.extras[written_ - sol.first], sol.times[written_ - sol.first]);
  for (; triggers_written_ < sol.trigger_times.size(); ++triggers_written_) triggers_.append(&sol.trigger_times[triggers_written_]);
  stats(s);
  file_.flush(H5F_SCOPE_GLOBAL);
}

double PbmWriter::finish(const Solution& sol, const std::string& status) {
  H5::Group root = file_.openGroup("/");
  h5::attr(root, "status", status);
  write(sol, sol.stats);
  return last_error_;
}

}  // namespace granulate::pbm
