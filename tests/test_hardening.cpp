// Regression tests of the hardening issue: every input that crashed, destroyed data or gave a silently
// wrong result before, and the class of problem behind it. Each test failed before its fix.
#include <gtest/gtest.h>

#include <H5Cpp.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include "cli_helpers.hpp"
#include "granulate/config.hpp"
#include "granulate/dem/checkpoint.hpp"
#include "granulate/dem/pair_table.hpp"
#include "granulate/errors.hpp"
#include "granulate/log.hpp"
#include "granulate/pbm/integrate.hpp"
#include "granulate/pbm/model.hpp"
#include "granulate/pbm/run.hpp"
#include "granulate/stop.hpp"
#include "granulate/dem/config.hpp"
#include "helpers.hpp"

namespace fs = std::filesystem;
using namespace granulate::test;
using namespace granulate::pbm;

namespace {

// 200 particles falling into a box: a short scene for the output-folder and checkpoint tests.
const std::string kBox = box_scene("0.02", 200, "0.005");

std::string replaced(std::string text, const std::string& from, const std::string& to) {
  const auto at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

std::string pbm_config(const std::string& grid, const std::string& kernel, const std::string& extra = "") {
  return "grid: " + grid + "\ncompartments:\n  - name: a\n    kernel: " + kernel +
         "\n    initial: {distribution: exponential, number: 1, mean_volume: 1}\n" + extra;
}

/// Volume balance (M1 on the grid + volume off the grid) / M1(0) - 1 at the last output.
double balance(const Network& net, const std::vector<double>& N0, double T, SolverOptions o) {
  const Solution s = integrate(net, N0, {0.0, T}, o);
  double v0 = 0, v = 0;
  const std::size_t n = net.grid().size();
  for (std::size_t q = 0; q < N0.size(); ++q) {
    v0 += N0[q] * net.grid().x[q % n];
    v += s.N.back()[q] * net.grid().x[q % n];
  }
  return (v + s.lost_volume(s.times.size() - 1)) / v0 - 1;
}

Network one_compartment(const Grid& g, KernelKind kind) {
  Kernel k;
  k.kind = kind;
  k.beta0 = 1;
  return Network(g, Aggregation(g, k, AggregationMethod::CellAverage), std::nullopt);
}

}  // namespace

// ---- crashes ---------------------------------------------------------------------------------------------

TEST(Hardening, GridsAtTheFloatingPointEdgesAreSafeOrRejected) {
  // Pivots as edge * sqrt(ratio): the product of two edges near 1e-300 underflowed to a zero pivot, and
  // the aggregation then wrote to class -1. Any representable grid now has pivots strictly inside its cells
  // and every aggregation target in [j, n].
  for (auto [vmin, ratio, n] : {std::tuple{1e-300, 2.0, 1000}, std::tuple{1e-200, 4.0, 400}, std::tuple{1e-11, 4.0, 500}}) {
    const Grid g = Grid::geometric(vmin, ratio, std::size_t(n));
    for (std::size_t i = 0; i < g.size(); ++i) ASSERT_TRUE(g.x[i] > g.edge[i] && g.x[i] < g.edge[i + 1]) << vmin << " class " << i;
    EXPECT_EQ(g.locate(std::nan("")), -1);
    EXPECT_EQ(g.locate(g.edge.back() * 2), long(g.size()));
    Kernel k;
    const Aggregation agg(g, k, AggregationMethod::CellAverage);  // the constructor indexed class -1 before
    std::vector<double> N(g.size(), 1.0), dn(g.size(), 0.0), scratch(2 * g.size());
    EXPECT_TRUE(std::isfinite(agg.add_rhs(N.data(), dn.data(), scratch.data())));
  }
  // The top edge overflowing (v_min 1e-11, ratio 4, 600 classes) cannot be built at all ...
  EXPECT_THROW(Grid::geometric(1e-11, 4.0, 600), std::invalid_argument);
  // ... and the configuration names the range: edges must stay in [1e-100, 1e100] m^3.
  const std::string d = cli_dir("hard_grid");
  for (const char* grid : {"{v_min: 1.0e-200, ratio: 4, classes: 400}", "{v_min: 1.0e-300, ratio: 2, classes: 1000}",
                           "{v_min: 1.0e-11, ratio: 4, classes: 600}"}) {
    const std::string cfg = write_file(d + "/g.yaml", pbm_config(grid, "{type: constant, beta0: 1}", "end_time: 1\noutput_interval: 1\n"));
    EXPECT_EQ(run_program({"check", cfg}, d + "/check.txt"), 2) << grid;
    EXPECT_EQ(run_program({"pbm", cfg, "--out", d + "/out", "--overwrite"}, d + "/log.txt"), 2) << grid;
    EXPECT_NE(slurp(d + "/log.txt").find("[1e-100, 1e100]"), std::string::npos) << slurp(d + "/log.txt");
  }
}

TEST(Hardening, EveryCommandReportsBadPathsWithoutAnUncaughtException) {
  const std::string d = cli_dir("hard_paths");
  // A folder given as the configuration.
  EXPECT_EQ(run_program({"check", d}, d + "/a.txt"), 2);
  EXPECT_NE(slurp(d + "/a.txt").find("this is a folder"), std::string::npos) << slurp(d + "/a.txt");
  EXPECT_EQ(run_program({"pbm", d}, d + "/b.txt"), 2);
  EXPECT_EQ(run_program({"run", d}, d + "/c.txt"), 2);
  // An output path that is a file: exit 4 (I/O), for both commands, nothing written into it.
  const std::string file = write_file(d + "/plain.txt", "keep me");
  const std::string pcfg = write_file(d + "/p.yaml", pbm_config("{v_min: 1.0e-4, ratio: 1.5, classes: 40}", "{type: constant, beta0: 1}",
                                                                "end_time: 1\noutput_interval: 0.5\n"));
  EXPECT_EQ(run_program({"pbm", pcfg, "--out", file}, d + "/e.txt"), 4);
  EXPECT_NE(slurp(d + "/e.txt").find("not a folder"), std::string::npos) << slurp(d + "/e.txt");
  const std::string dcfg = write_file(d + "/box.yaml", kBox);
  EXPECT_EQ(run_program({"run", dcfg, "--out", file}, d + "/f.txt"), 4);
  // A folder that cannot be created (below a plain file): exit 4, as the README's table says.
  EXPECT_EQ(run_program({"run", dcfg, "--out", file + "/sub"}, d + "/g.txt"), 4) << slurp(d + "/g.txt");
  EXPECT_EQ(run_program({"pbm", pcfg, "--out", file + "/sub"}, d + "/h.txt"), 4) << slurp(d + "/h.txt");
  EXPECT_EQ(slurp(file), "keep me");
  // Bad command-line values are usage errors (2), not exceptions.
  EXPECT_EQ(run_program({"run", dcfg, "--threads", "two"}, d + "/i.txt"), 2);
  EXPECT_EQ(run_program({"run", dcfg, "--end-time", "-1"}, d + "/j.txt"), 2);
  std::printf("measured: check DIR -> 2, pbm/run --out FILE -> 4, uncreatable folder -> 4\n");
}

TEST(Hardening, AFullDiskStopsWithExitFourAndKeepsWhatWasWritten) {
  // RLIMIT_FSIZE makes every write past 3 MB fail (EFBIG), as a full disk does. The writers check the room
  // before each output, so the run stops between two outputs with a readable file.
  const std::string d = cli_dir("hard_disk");
  const std::string dcfg = write_file(d + "/box.yaml", replaced(kBox, "end_time: 0.02", "end_time: 0.5"));
  EXPECT_EQ(run_program({"run", dcfg, "--out", d + "/dem"}, d + "/dem.txt", {}, 3000000), 4) << slurp(d + "/dem.txt");
  const std::string log = slurp(d + "/dem.txt");
  EXPECT_NE(log.find("not enough room"), std::string::npos) << log;
  EXPECT_NE(log.find("checkpoint"), std::string::npos) << log;
  EXPECT_GE(h5_rows(d + "/dem/run.h5"), 1u);  // what was flushed stays readable
  const std::string pcfg = write_file(d + "/p.yaml", "grid: {v_min: 1.0e-4, ratio: 1.5, classes: 40}\nliquid_grid: {l_min: 1.0e-3, ratio: 1.6, classes: 10}\n"
                                                     "compartments:\n  - name: a\n    spray_rate: 0.01\n    kernel: {type: constant, beta0: 0.05}\n"
                                                     "    initial: {distribution: exponential, number: 1, mean_volume: 1}\nend_time: 5000\noutput_interval: 1\n");
  EXPECT_EQ(run_program({"pbm", pcfg, "--out", d + "/pbm"}, d + "/pbm.txt", {}, 3000000), 4) << slurp(d + "/pbm.txt");
  EXPECT_EQ(h5_status(d + "/pbm/pbm.h5").rfind("failed: I/O", 0), 0u) << h5_status(d + "/pbm/pbm.h5");
  EXPECT_GE(h5_rows(d + "/pbm/pbm.h5", "/times"), 1u);
  std::printf("measured: full disk: run -> 4 with %llu rows kept, pbm -> 4 with %llu outputs kept\n",
              (unsigned long long)h5_rows(d + "/dem/run.h5"), (unsigned long long)h5_rows(d + "/pbm/pbm.h5", "/times"));
}

// ---- data loss -------------------------------------------------------------------------------------------

TEST(Hardening, AnEarlierRunIsNeverOverwrittenSilentlyNorTruncatedInPlace) {
  const std::string d = cli_dir("hard_overwrite");
  const std::string cfg = write_file(d + "/box.yaml", kBox);
  ASSERT_EQ(run_program({"run", cfg, "--out", d + "/r", "--quiet"}, d + "/1.txt"), 0) << slurp(d + "/1.txt");
  const std::string before = slurp(d + "/r/checkpoint.bin");
  // Same folder again: refused, nothing touched.
  EXPECT_EQ(run_program({"run", cfg, "--out", d + "/r", "--quiet"}, d + "/2.txt"), 2);
  EXPECT_NE(slurp(d + "/2.txt").find("--overwrite"), std::string::npos) << slurp(d + "/2.txt");
  EXPECT_EQ(slurp(d + "/r/checkpoint.bin"), before);
  // --overwrite while another program holds the old run.h5 open: the new run writes a new file, and the
  // reader still sees its complete old one.
  H5::H5File held(d + "/r/run.h5", H5F_ACC_RDONLY);
  EXPECT_EQ(run_program({"run", cfg, "--out", d + "/r", "--overwrite", "--quiet"}, d + "/3.txt"), 0) << slurp(d + "/3.txt");
  hsize_t n = 0;
  held.openDataSet("/timeseries/time").getSpace().getSimpleExtentDims(&n);
  EXPECT_EQ(n, 5u);
  EXPECT_EQ(h5_rows(d + "/r/run.h5"), 5u);
  // The same for pbm.
  const std::string pcfg = write_file(d + "/p.yaml", pbm_config("{v_min: 1.0e-4, ratio: 1.5, classes: 40}", "{type: constant, beta0: 1}",
                                                                "end_time: 1\noutput_interval: 0.5\n"));
  ASSERT_EQ(run_program({"pbm", pcfg, "--out", d + "/p"}, d + "/4.txt"), 0);
  EXPECT_EQ(run_program({"pbm", pcfg, "--out", d + "/p"}, d + "/5.txt"), 2);
  EXPECT_EQ(run_program({"pbm", pcfg, "--out", d + "/p", "--overwrite"}, d + "/6.txt"), 0);
}

TEST(Hardening, ResumeRefusesAMissingRunFileAndADamagedCheckpoint) {
  const std::string d = cli_dir("hard_resume");
  const std::string cfg = write_file(d + "/box.yaml", kBox);
  ASSERT_EQ(run_program({"run", cfg, "--out", d + "/r", "--quiet", "--end-time", "0.01"}, d + "/1.txt"), 0) << slurp(d + "/1.txt");
  const std::string ck = slurp(d + "/r/checkpoint.bin");
  // run.h5 gone: refused (it would have held only the rows after the checkpoint).
  fs::rename(d + "/r/run.h5", d + "/r/run.h5.aside");
  EXPECT_EQ(run_program({"run", cfg, "--resume", d + "/r", "--quiet"}, d + "/2.txt"), 2);
  EXPECT_NE(slurp(d + "/2.txt").find("run.h5 is missing"), std::string::npos) << slurp(d + "/2.txt");
  fs::rename(d + "/r/run.h5.aside", d + "/r/run.h5");
  // Single-bit flips anywhere in the checkpoint, and trailing junk: every one refused (CRC-32C).
  int refused = 0, tried = 0;
  for (std::size_t k = 0; k < 45; ++k) {
    std::string bad = ck;
    const std::size_t byte = (k * 7919 + 13) % bad.size();
    bad[byte] = char(bad[byte] ^ (1 << (k % 8)));
    write_file(d + "/r/checkpoint.bin", bad);
    ++tried;
    refused += run_program({"run", cfg, "--resume", d + "/r", "--quiet"}, d + "/flip.txt") == 2;
  }
  EXPECT_EQ(refused, tried);
  write_file(d + "/r/checkpoint.bin", ck + "junk");
  EXPECT_EQ(run_program({"run", cfg, "--resume", d + "/r", "--quiet"}, d + "/3.txt"), 2);
  EXPECT_NE(slurp(d + "/3.txt").find("unexpected bytes"), std::string::npos) << slurp(d + "/3.txt");
  std::printf("measured: %d of %d single-bit flips refused; trailing junk refused\n", refused, tried);
}

TEST(Hardening, AFinishedRunIsExtendedWithEndTimeToTheSameState) {
  const std::string d = cli_dir("hard_extend");
  const std::string cfg = write_file(d + "/box.yaml", kBox);
  ASSERT_EQ(run_program({"run", cfg, "--out", d + "/full", "--quiet"}, d + "/full.txt"), 0);
  ASSERT_EQ(run_program({"run", cfg, "--out", d + "/part", "--quiet", "--end-time", "0.01"}, d + "/part.txt"), 0);
  EXPECT_EQ(h5_rows(d + "/part/run.h5"), 3u);
  ASSERT_EQ(run_program({"run", cfg, "--resume", d + "/part", "--quiet"}, d + "/ext.txt"), 0) << slurp(d + "/ext.txt");
  EXPECT_EQ(h5_rows(d + "/part/run.h5"), 5u);
  EXPECT_TRUE(slurp(d + "/part/checkpoint.bin") == slurp(d + "/full/checkpoint.bin")) << "extended run differs";
  // An end time before the checkpoint is refused.
  EXPECT_EQ(run_program({"run", cfg, "--resume", d + "/part", "--end-time", "0.001"}, d + "/back.txt"), 2);
  // run.xmf is appended snapshot by snapshot and stays a complete document.
  const std::string xmf = slurp(d + "/part/run.xmf");
  std::size_t grids = 0;
  for (std::size_t at = xmf.find("<Time Value"); at != std::string::npos; at = xmf.find("<Time Value", at + 1)) ++grids;
  EXPECT_EQ(grids, 5u);
  EXPECT_NE(xmf.rfind("</Xdmf>"), std::string::npos);
  EXPECT_EQ(xmf.find("</Xdmf>"), xmf.rfind("</Xdmf>"));
  EXPECT_EQ(xmf, slurp(d + "/full/run.xmf"));
}

TEST(Hardening, EndTimePlusWEndsWSecondsAfterTheCheckpoint) {
  // `--end-time +W` (a window of a long run, bench/thesis-late.sh): the same state as the uninterrupted
  // run, whatever time the checkpoint is at; refused without --resume and for anything but W > 0.
  const std::string d = cli_dir("hard_window");
  const std::string cfg = write_file(d + "/box.yaml", kBox);
  ASSERT_EQ(run_program({"run", cfg, "--out", d + "/full", "--quiet"}, d + "/full.txt"), 0);
  ASSERT_EQ(run_program({"run", cfg, "--out", d + "/part", "--quiet", "--end-time", "0.01"}, d + "/part.txt"), 0);
  ASSERT_EQ(run_program({"run", cfg, "--resume", d + "/part", "--quiet", "--end-time", "+0.005"}, d + "/w1.txt"), 0) << slurp(d + "/w1.txt");
  EXPECT_EQ(h5_rows(d + "/part/run.h5"), 4u);
  ASSERT_EQ(run_program({"run", cfg, "--resume", d + "/part", "--quiet", "--end-time", "+0.005"}, d + "/w2.txt"), 0) << slurp(d + "/w2.txt");
  EXPECT_EQ(h5_rows(d + "/part/run.h5"), 5u);
  EXPECT_TRUE(slurp(d + "/part/checkpoint.bin") == slurp(d + "/full/checkpoint.bin")) << "windowed run differs";
  const std::string log = slurp(d + "/part/run.log");
  EXPECT_NE(log.find("from the checkpoint at t = 0.015 s"), std::string::npos) << log;
  for (const char* bad : {"+0", "+-0.01", "+", "++1", "+abc", "0.01x"}) {
    EXPECT_EQ(run_program({"run", cfg, "--resume", d + "/part", "--quiet", "--end-time", bad}, d + "/bad.txt"), 2) << bad;
    EXPECT_NE(slurp(d + "/bad.txt").find("--end-time needs a time > 0"), std::string::npos) << bad << ": " << slurp(d + "/bad.txt");
  }
  EXPECT_EQ(run_program({"run", cfg, "--out", d + "/new", "--quiet", "--end-time", "+0.01"}, d + "/nores.txt"), 2);
  EXPECT_NE(slurp(d + "/nores.txt").find("needs --resume"), std::string::npos) << slurp(d + "/nores.txt");
  EXPECT_FALSE(fs::exists(d + "/new"));
  // The step budget is checked against the end the window reaches, not against W: at t = 0.02 s, +0.005
  // ends at 0.025 s, 1250 steps of 2e-5 s, beyond max_steps = 1000 (W alone would be 250).
  const std::string capped = write_file(d + "/capped.yaml", replaced(kBox, "end_time: 0.02", "end_time: 0.02\n  max_steps: 1000"));
  EXPECT_EQ(run_program({"run", capped, "--resume", d + "/part", "--quiet", "--end-time", "+0.005"}, d + "/cap.txt"), 2);
  EXPECT_NE(slurp(d + "/cap.txt").find("simulation.max_steps = 1000 steps (this one needs 1249.9"), std::string::npos) << slurp(d + "/cap.txt");
  EXPECT_TRUE(slurp(d + "/part/checkpoint.bin") == slurp(d + "/full/checkpoint.bin")) << "a refused call changed the run";
}

// ---- silently wrong results ------------------------------------------------------------------------------

TEST(Hardening, VolumeBalanceStaysWithinTenTimesRtolInTheHardCases) {
  struct Case {
    const char* name;
    Network net;
    std::vector<double> N0;
    double T;
    SolverOptions o;
  };
  auto opts = [](double rtol, std::optional<LinearSolver> ls) {
    SolverOptions o;
    o.rtol = rtol;
    o.linear = ls;
    return o;
  };
  const Grid gp = Grid::spanning(1e-4, 1e4, 101);
  const Grid gc = Grid::spanning(1e-4, 1e4, 27);
  const Grid gs = Grid::geometric(1e-4, 1.07, 300);
  std::vector<Case> cases;
  for (double rtol : {1e-4, 1e-6})
    for (LinearSolver ls : {LinearSolver::Dense, LinearSolver::Spgmr}) {
      cases.push_back({"product kernel, t = 1e4 (post-gelation)", one_compartment(gp, KernelKind::Product), exponential_classes(gp, 1, 1), 1e4, opts(rtol, ls)});
      cases.push_back({"constant kernel, tau = 1e4", one_compartment(gc, KernelKind::Constant), exponential_classes(gc, 1, 1), 1e4, opts(rtol, ls)});
    }
  cases.push_back({"sum kernel, N = 300 (SPGMR chosen)", one_compartment(gs, KernelKind::Sum), exponential_classes(gs, 1, 1), 2, opts(1e-6, std::nullopt)});
  {
    Kernel k;
    k.beta0 = 1;
    std::vector<Network::Compartment> comps(2);
    comps[0].agg = Aggregation(gc, k, AggregationMethod::CellAverage);
    Network net(gc, comps, {{0, 1e8}, {1e8, 0}});
    std::vector<double> N0(2 * gc.size(), 0.0);
    const auto e = exponential_classes(gc, 1, 1);
    std::copy(e.begin(), e.end(), N0.begin());
    cases.push_back({"exchange 1e8 /s", net, N0, 10, opts(1e-6, std::nullopt)});
  }
  for (auto& c : cases) {
    const double err = balance(c.net, c.N0, c.T, c.o);
    std::printf("measured: %-40s rtol %.0e %-6s volume balance %.3e\n", c.name, c.o.rtol,
                !c.o.linear ? "auto" : *c.o.linear == LinearSolver::Dense ? "dense" : "spgmr", err);
    EXPECT_LE(std::fabs(err), 10 * c.o.rtol) << c.name;
  }
}

TEST(Hardening, ConservingInitialDiscretisationKeepsNumberAndVolume) {
  // The pivot discretisation added 0.9 % of volume at ratio 1.5 (M1(0) = 1.0089); the default one places
  // each cell's exact number and volume on the two pivots around its mean volume.
  const Grid g = Grid::geometric(1e-4, 1.5, 40);
  const auto a = exponential_classes(g, 1, 1), b = exponential_classes_conserving(g, 1, 1);
  const Moments ma = moments(g, a), mb = moments(g, b);
  // Exact integrals over [edge_0, edge_n] of n(v) = e^{-v}: number e^{-a} - e^{-b}, volume (a+1)e^{-a} - (b+1)e^{-b}.
  const double lo = g.edge.front(), hi = g.edge.back();
  const double n_exact = std::exp(-lo) - std::exp(-hi), v_exact = (lo + 1) * std::exp(-lo) - (hi + 1) * std::exp(-hi);
  std::printf("measured: M1(0) pivot %.6f, conserving %.12f (exact %.12f); M0 conserving %.12f (exact %.12f)\n", ma.m1, mb.m1, v_exact,
              mb.m0, n_exact);
  EXPECT_GT(std::fabs(ma.m1 / v_exact - 1), 5e-3);  // the old discretisation's error, for the record
  EXPECT_NEAR(mb.m1 / v_exact, 1, 1e-12);
  EXPECT_NEAR(mb.m0 / n_exact, 1, 2e-7);  // the first half-cell keeps volume, not number (its share ~1e-4 x 1e-3)
}

TEST(Hardening, DuplicateKeysAndSecondDocumentsAreErrorsWithTheLine) {
  const std::string d = cli_dir("hard_yaml");
  // A later invalid value hidden by an earlier valid one, at the top level and nested.
  write_file(d + "/top.yaml", pbm_config("{v_min: 1.0e-4, ratio: 1.5, classes: 40}", "{type: constant, beta0: 1}",
                                         "end_time: 2\noutput_interval: 1\nend_time: -7\n"));
  EXPECT_EQ(run_program({"check", d + "/top.yaml"}, d + "/1.txt"), 2);
  EXPECT_NE(slurp(d + "/1.txt").find("top.yaml:8: key 'end_time'"), std::string::npos) << slurp(d + "/1.txt");
  write_file(d + "/nested.yaml", replaced(kBox, "    radius: 0.002\n", "    radius: 0.002\n    radius: 0.003\n"));
  EXPECT_EQ(run_program({"run", d + "/nested.yaml", "--out", d + "/o"}, d + "/2.txt"), 2);
  EXPECT_NE(slurp(d + "/2.txt").find("nested.yaml:9: key 'materials[0].radius'"), std::string::npos) << slurp(d + "/2.txt");
  EXPECT_FALSE(fs::exists(d + "/o"));
  write_file(d + "/two.yaml", std::string(kBox) + "---\nsimulation: {end_time: 5}\n");
  EXPECT_EQ(run_program({"check", d + "/two.yaml"}, d + "/3.txt"), 2);
  EXPECT_NE(slurp(d + "/3.txt").find("one YAML document"), std::string::npos) << slurp(d + "/3.txt");
  // A 1 MB value is cut in the message.
  write_file(d + "/long.yaml", replaced(kBox, "radius: 0.002", "radius: " + std::string(1 << 20, '7') + "x"));
  EXPECT_EQ(run_program({"check", d + "/long.yaml"}, d + "/4.txt"), 2);
  EXPECT_LT(slurp(d + "/4.txt").size(), 2000u);
  EXPECT_NE(slurp(d + "/4.txt").find("characters)"), std::string::npos);
}

TEST(Hardening, NonFiniteValuesNeverReachTheStateOrTheOutput) {
  const std::string d = cli_dir("hard_finite");
  // max_speed above the speed of light is a configuration error (its square used to overflow).
  EXPECT_EQ(run_program({"check", write_file(d + "/ms.yaml", std::string(kBox) + "safety: {max_speed: 1.0e200}\n")}, d + "/1.txt"), 2);
  // A particle at 1e170 m/s: v^2 overflows to inf, which the old check accepted.
  granulate::dem::SceneConfig c = granulate::dem::test::basic_scene();
  granulate::dem::test::add_particle(c, {0, 0, 0}, {1e170, 0, 0});
  c.safety.max_speed = 3e8;
  granulate::dem::SetupReport rep;
  granulate::dem::System s = granulate::dem::build_system(c, rep);
  EXPECT_THROW(s.step(), granulate::dem::InstabilityError);
  // radius: 1e100 gives an infinite mass: the run stops with exit 3 before it writes any number.
  const std::string big = replaced(kBox, "  insert:\n    - material: grain\n      count: 200\n      region: {box: {min: [0, 0, 0.0], max: [0.05, 0.05, 0.08]}}\n",
                                   "  explicit:\n    - {material: grain, position: [0.02, 0.02, 0.02], radius: 1.0e100}\n");
  EXPECT_EQ(run_program({"run", write_file(d + "/big.yaml", big), "--out", d + "/big"}, d + "/2.txt"), 3)
      << slurp(d + "/2.txt");
  // An insertion region of 1e28 m (a fuzz case): the placement grid's cell index must stay defined
  // (UBSan: out-of-range conversion before); the scene is refused as an insertion that cannot be placed.
  EXPECT_EQ(run_program({"check", write_file(d + "/far.yaml", replaced(kBox, "max: [0.05, 0.05, 0.08]", "max: [1.9e+28, 0.05, 0.08]"))}, d + "/5.txt"), 2)
      << slurp(d + "/5.txt");
  // A density of 1e308 overflowed the derived masses (a fuzz case; the wall-mesh grid then asked for a vector
  // beyond max_size): densities are bounded at 1e6 kg/m^3, and a mesh grid refuses a non-finite reach.
  EXPECT_EQ(run_program({"check", write_file(d + "/dense.yaml", replaced(kBox, "    radius: 0.002\n", "    radius: 0.002\n    density: 1.0e308\n"))}, d + "/6.txt"), 2);
  granulate::dem::MeshWall mw;
  EXPECT_THROW(mw.prepare(std::numeric_limits<double>::infinity()), granulate::InputError);
  // A step that cannot advance the clock, or needs more than simulation.max_steps steps.
  EXPECT_EQ(run_program({"check", write_file(d + "/dt.yaml", replaced(kBox, "timestep: 2.0e-5", "timestep: 1.0e-300"))}, d + "/3.txt"), 2);
  EXPECT_NE(slurp(d + "/3.txt").find("simulation.max_steps"), std::string::npos) << slurp(d + "/3.txt");
  // PBM output counts: bounded at load, never allocated up front.
  for (const char* extra : {"end_time: 1.0e308\noutput_interval: 1\n", "end_time: 10\noutput_interval: 1.0e-9\n"}) {
    const std::string cfg = write_file(d + "/o.yaml", pbm_config("{v_min: 1.0e-4, ratio: 1.5, classes: 40}", "{type: constant, beta0: 1}", extra));
    EXPECT_EQ(run_program({"check", cfg}, d + "/4.txt"), 2) << extra;
    EXPECT_NE(slurp(d + "/4.txt").find("max_outputs"), std::string::npos) << slurp(d + "/4.txt");
  }
  const OutputTimes t = OutputTimes::uniform(0.3, 1.0);
  ASSERT_EQ(t.size(), 5u);
  EXPECT_DOUBLE_EQ(t[3], 0.9);
  EXPECT_DOUBLE_EQ(t[4], 1.0);
}

TEST(Hardening, LostVolumeAboveTheWarningFractionIsSaidInTheStatus) {
  const std::string d = cli_dir("hard_lost");
  const std::string cfg = write_file(d + "/gel.yaml", pbm_config("{v_min: 1.0e-4, ratio: 1.5, classes: 40}", "{type: product, beta0: 1}",
                                                                 "end_time: 3\noutput_interval: 0.5\n"));
  ASSERT_EQ(run_program({"pbm", cfg, "--out", d + "/o"}, d + "/log.txt"), 0) << slurp(d + "/log.txt");
  const std::string st = h5_status(d + "/o/pbm.h5");
  EXPECT_EQ(st.rfind("complete with warnings:", 0), 0u) << st;
  EXPECT_NE(slurp(d + "/log.txt").find("warning:"), std::string::npos);
  std::printf("measured: status '%s'\n", st.c_str());
}

TEST(Hardening, CvodeCodesAndAdviceAreNamedRight) {
  EXPECT_EQ(cvode_flag_name(-15), "CV_CONSTR_FAIL");
  EXPECT_EQ(cvode_flag_name(-1), "CV_TOO_MUCH_WORK");
  const std::string a = solver_advice("CVode failed with code -1 (CV_TOO_MUCH_WORK)");
  EXPECT_NE(a.find("raise solver.max_steps"), std::string::npos) << a;
  EXPECT_NE(a.find("loosen"), std::string::npos) << a;
  EXPECT_EQ(a.find("smaller solver.rtol"), std::string::npos) << a;
}

TEST(Hardening, ManyMaterialsNeedMemoryLinearInTheirCount) {
  // Above the dense limit the pair coefficients are derived per contact: the same numbers as the table.
  std::vector<double> G, nu;
  for (int m = 0; m < 300; ++m) {
    G.push_back(1e6 * (1 + m));
    nu.push_back(0.2 + 0.001 * m);
  }
  granulate::dem::PairTable dense, derived;
  const granulate::dem::PairCoeffs def{0.6, 0.3, 0.01};
  const std::vector<granulate::dem::PairTable::Override> over = {{3, 7, {0.9, 0.1, 0.0}}};
  dense.build(std::vector<double>(G.begin(), G.begin() + 10), std::vector<double>(nu.begin(), nu.begin() + 10), def, over, 0, 2.0 / 7);
  derived.build(G, nu, def, over, 0, 2.0 / 7);
  ASSERT_NE(dense.row(0), nullptr);
  ASSERT_EQ(derived.row(0), nullptr);
  for (int a = 0; a < 10; ++a)
    for (int b = 0; b < 10; ++b) {
      const auto p = dense.get(a, b), q = derived.get(a, b);
      EXPECT_EQ(p.E_star, q.E_star);
      EXPECT_EQ(p.beta, q.beta);
      EXPECT_EQ(p.mu_s, q.mu_s);
    }
  EXPECT_EQ(derived.get(7, 3).mu_s, 0.1);
  EXPECT_EQ(derived.get(3, 4).mu_s, 0.3);
}

TEST(Hardening, ChecksPrintTheCoefficientsOfEveryPairInTheScene) {
  const std::string d = cli_dir("hard_pairs");
  const std::string cfg = write_file(d + "/box.yaml", kBox);
  ASSERT_EQ(run_program({"check", cfg}, d + "/out.txt"), 0) << slurp(d + "/out.txt");
  const std::string out = slurp(d + "/out.txt");
  EXPECT_NE(out.find("pair grain - grain: restitution 0.575, sliding friction 0.176, rolling friction 0.01 (interactions.default)"), std::string::npos)
      << out;
  EXPECT_NE(out.find("pair grain - steel"), std::string::npos) << out;
}

TEST(Hardening, ALargeResolvedConfigurationIsStoredAsADataset) {
  // 3,000 explicit particles: the resolved configuration is over 64 KiB, more than an HDF5 attribute holds.
  const std::string d = cli_dir("hard_bigcfg");
  std::string text = replaced(kBox, "  insert:\n    - material: grain\n      count: 200\n      region: {box: {min: [0, 0, 0.0], max: [0.05, 0.05, 0.08]}}\n", "");
  text += "particles:\n  explicit:\n";
  text = replaced(text, "particles:\noutput:", "output:");
  for (int k = 0; k < 3000; ++k) {
    char line[160];
    std::snprintf(line, sizeof line, "    - {material: grain, position: [%.4f, %.4f, %.4f]}\n", 0.003 + 0.0045 * (k % 10), 0.003 + 0.0045 * ((k / 10) % 10),
                  0.003 + 0.0045 * (k / 100));
    text += line;
  }
  text = replaced(text, "end_time: 0.02", "end_time: 0.001");
  const std::string cfg = write_file(d + "/many.yaml", text);
  ASSERT_EQ(run_program({"run", cfg, "--out", d + "/o", "--quiet"}, d + "/log.txt"), 0) << slurp(d + "/log.txt");
  H5::H5File f(d + "/o/run.h5", H5F_ACC_RDONLY);
  H5::DataSet ds = f.openDataSet("/config");
  std::string stored;
  ds.read(stored, ds.getStrType());
  EXPECT_GT(stored.size(), 65536u);
  EXPECT_NE(stored.find("explicit"), std::string::npos);
}

TEST(Hardening, ALogThatCannotBeOpenedIsAnIoError) {
  const std::string d = cli_dir("hard_log");
  fs::create_directories(d + "/o/run.log/x");  // a folder, not removable, where the log file should go
  EXPECT_THROW(granulate::Log::get().open_file(d + "/o/run.log", false), granulate::IoError);
  const std::string cfg = write_file(d + "/box.yaml", kBox);
  EXPECT_EQ(run_program({"run", cfg, "--out", d + "/o", "--overwrite"}, d + "/1.txt"), 4) << slurp(d + "/1.txt");
}

TEST(Hardening, YoungsModulusAndRigidWallsAreAcceptedAsUsersThinkOfThem) {
  const std::string d = cli_dir("hard_moduli");
  // E given instead of G: converted at load, G = E / (2 (1 + nu)); both given is an error.
  std::string text = replaced(kBox, "    shear_modulus: 1.0e6\n", "    youngs_modulus: 2.6e6\n    poisson_ratio: 0.3\n");
  text = replaced(text, "walls:\n", "  - {name: wall, shear_modulus: 1.0e6, rigid: true}\nwalls:\n");
  text = replaced(text, "  - plane: {point: [0, 0, 0], normal: [0, 0, 1]}\n", "  - {material: wall, plane: {point: [0, 0, 0], normal: [0, 0, 1]}}\n");
  const std::string cfg = write_file(d + "/e.yaml", text);
  auto c = granulate::dem::load_scene(cfg);
  EXPECT_NEAR(c.materials[0].shear_modulus, 1.0e6, 1e-6);
  granulate::dem::SetupReport rep;
  granulate::dem::System s = granulate::dem::build_system(c, rep);
  const int g = s.material_index("grain"), w = s.material_index("wall");
  // Rigid: 1/E* = (1 - nu^2)/E of the particle alone (E = 2.6e6 Pa, nu = 0.3).
  EXPECT_NEAR(s.pair(g, w).E_star, 2.6e6 / (1 - 0.09), 1e-3);
  EXPECT_NEAR(s.pair(g, g).E_star, 2.6e6 / (2 * (1 - 0.09)), 1e-3);
  EXPECT_EQ(run_program({"check", write_file(d + "/both.yaml", replaced(text, "youngs_modulus: 2.6e6\n", "youngs_modulus: 2.6e6\n    shear_modulus: 1.0e6\n"))},
                        d + "/1.txt"),
            2);
  EXPECT_NE(slurp(d + "/1.txt").find("either youngs_modulus or shear_modulus"), std::string::npos) << slurp(d + "/1.txt");
  // A rigid material cannot be a particle's.
  EXPECT_EQ(run_program({"check", write_file(d + "/rp.yaml", replaced(text, "    - material: grain\n", "    - material: wall\n"))}, d + "/2.txt"), 2);
  // And the scene runs.
  EXPECT_EQ(run_program({"run", cfg, "--out", d + "/o", "--quiet"}, d + "/3.txt"), 0) << slurp(d + "/3.txt");
}

TEST(Hardening, KernelTablesRejectTrailingJunkAndAllowCommentsAnywhere) {
  const std::string d = cli_dir("hard_table");
  auto table = [&](const std::string& cell01, const std::string& between) {
    std::string t = "# 3 classes\n";
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) t += (j ? ", " : "") + std::string((i + j == 1) ? cell01 : "1.0");
      t += "\n" + between;
    }
    return write_file(d + "/k.csv", t);
  };
  EXPECT_EQ(read_kernel_table(table("2.0", "\n   # indented comment\n  \n"), 3).size(), 9u);
  try {
    read_kernel_table(table("1.23xyz", ""), 3);
    ADD_FAILURE() << "1.23xyz accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("not a number: '1.23xyz'"), std::string::npos) << e.what();
  }
  try {
    read_kernel_table(table("-1e-7", ""), 3);
    ADD_FAILURE() << "negative entry accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("= -1e-07"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("0-based"), std::string::npos) << e.what();
  }
}
