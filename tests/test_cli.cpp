// End-to-end checks of the `granulate` program: exit codes, the output files, and an interrupted run
// (SIGINT) resumed to the same final state as an uninterrupted one.
#include <gtest/gtest.h>

#include "cli_helpers.hpp"

#include <H5Cpp.h>
#include <signal.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

namespace fs = std::filesystem;
using namespace granulate::test;

namespace {
// 600 particles falling into a box onto each other: enough work to interrupt half way.
const std::string kScene = box_scene("0.12", 600, "0.01", "  progress_interval: 0.01\n");
}  // namespace

TEST(Cli, BadConfigurationExitsTwoAndWritesNothing) {
  const std::string d = cli_dir("bad");
  std::string text = kScene;
  text.replace(text.find("    radius: 0.002"), 17, "    radius: -0.002");
  const std::string cfg = write_file(d + "/bad.yaml", text);
  EXPECT_EQ(run_program({"run", cfg, "--out", d + "/out"}, d + "/log.txt"), 2);
  const std::string log = slurp(d + "/log.txt");
  EXPECT_NE(log.find("bad.yaml:8"), std::string::npos) << log;
  EXPECT_NE(log.find("materials[0].radius"), std::string::npos) << log;
  EXPECT_FALSE(fs::exists(d + "/out"));
  EXPECT_EQ(run_program({"check", cfg}, d + "/log2.txt"), 2);
  EXPECT_EQ(run_program({"run"}, d + "/log3.txt"), 2);
  EXPECT_EQ(run_program({"run", "--help"}, d + "/log4.txt"), 0);
}

TEST(Cli, InterruptedRunResumesToTheSameState) {
  const std::string d = cli_dir("resume");
  const std::string cfg = write_file(d + "/box.yaml", kScene);
  // Uninterrupted reference.
  ASSERT_EQ(run_program({"run", cfg, "--out", d + "/full", "--quiet"}, d + "/full.txt"), 0) << slurp(d + "/full.txt");
  EXPECT_EQ(h5_rows(d + "/full/run.h5"), 13u);  // t = 0, 0.01, ..., 0.12
  EXPECT_TRUE(fs::exists(d + "/full/run.xmf"));

  // Interrupted at step 2500 of 6000 (the run holds there until the signal arrives), then resumed.
  const int code = run_and_signal({"run", cfg, "--out", d + "/part"}, d + "/part.txt", 2500, SIGINT);
  ASSERT_EQ(code, 130) << slurp(d + "/part.txt");
  ASSERT_TRUE(fs::exists(d + "/part/checkpoint.bin"));
  EXPECT_NE(slurp(d + "/part.txt").find("--resume"), std::string::npos);
  EXPECT_GE(h5_rows(d + "/part/run.h5"), 1u);  // readable after the interruption
  // Another configuration (here the grains' shear modulus) is refused, nothing written; the safety guards
  // that only stop a run are not part of the configuration a checkpoint must match: the run resumes with
  // them changed (a run a guard stopped goes on from its last checkpoint with the guard relaxed) and ends
  // in the same state, bit for bit, as the run that never stopped.
  std::string other = kScene;
  other.replace(other.find("shear_modulus: 1.0e6"), 20, "shear_modulus: 2.0e6");
  const std::string before = slurp(d + "/part/checkpoint.bin");
  EXPECT_EQ(run_program({"run", write_file(d + "/other.yaml", other), "--resume", d + "/part", "--quiet"}, d + "/other.txt"), 2);
  EXPECT_NE(slurp(d + "/other.txt").find("different configuration"), std::string::npos) << slurp(d + "/other.txt");
  EXPECT_TRUE(slurp(d + "/part/checkpoint.bin") == before);
  const std::string relaxed = write_file(d + "/relaxed.yaml", kScene + "safety: {max_overlap_ratio: 0.9, max_speed: 40}\n");
  ASSERT_EQ(run_program({"run", relaxed, "--resume", d + "/part", "--quiet"}, d + "/resume.txt"), 0) << slurp(d + "/resume.txt");
  EXPECT_EQ(h5_rows(d + "/part/run.h5"), 13u);
  EXPECT_TRUE(slurp(d + "/part/checkpoint.bin") == slurp(d + "/full/checkpoint.bin")) << "final states differ";
  // The log holds both segments, the second saying where it started (the step the signal stopped at).
  const std::string log = slurp(d + "/part/run.log");
  EXPECT_NE(log.find("granulate resuming"), std::string::npos) << log;
  EXPECT_NE(log.find("from the checkpoint at t = 0.05 s (step 2500)"), std::string::npos) << log;
}

TEST(Cli, PbmRunWritesItsFileAndRejectsBadInput) {
  const std::string d = cli_dir("pbm");
  const char* good = R"(grid: {v_min: 1.0e-4, ratio: 1.5, classes: 40}
compartments:
  - name: a
    kernel: {type: table, file: kernel.csv}
    initial: {distribution: exponential, number: 1, mean_volume: 1}
  - name: b
    aggregation: false
    initial: {distribution: exponential, number: 1, mean_volume: 1}
exchange:
  - {from: a, to: b, rate: 0.5}
  - {from: b, to: a, rate: 0.5}
end_time: 2
output_interval: 0.5
)";
  {
    std::ofstream k(d + "/kernel.csv");
    k << "# constant kernel 1 as a table\n";
    for (int i = 0; i < 40; ++i)
      for (int j = 0; j < 40; ++j) k << "1.0" << (j + 1 < 40 ? "," : "\n");
  }
  const std::string cfg = write_file(d + "/two.yaml", good);
  ASSERT_EQ(run_program({"pbm", cfg, "--out", d + "/out"}, d + "/log.txt"), 0) << slurp(d + "/log.txt");
  H5::H5File f(d + "/out/pbm.h5", H5F_ACC_RDONLY);
  hsize_t dims[3] = {0, 0, 0};
  f.openDataSet("/number").getSpace().getSimpleExtentDims(dims);
  EXPECT_EQ(dims[0], 5u);  // t = 0, 0.5, 1, 1.5, 2
  EXPECT_EQ(dims[1], 2u);
  EXPECT_EQ(dims[2], 40u);
  std::vector<double> err(5);
  f.openDataSet("/mass_balance/relative_error").read(err.data(), H5::PredType::NATIVE_DOUBLE);
  EXPECT_LT(std::fabs(err.back()), 1e-9);

  // A kernel file with a negative entry: a named error, exit 2 (a table of the wrong size is checked too:
  // see the grid case below, where the table would no longer fit).
  {
    std::ofstream k(d + "/kernel.csv");
    for (int i = 0; i < 40; ++i)
      for (int j = 0; j < 40; ++j) k << (i == 3 && j == 3 ? "-1" : "1") << (j + 1 < 40 ? "," : "\n");
  }
  EXPECT_EQ(run_program({"pbm", cfg, "--out", d + "/out2"}, d + "/log2.txt"), 2);
  EXPECT_NE(slurp(d + "/log2.txt").find(">= 0"), std::string::npos) << slurp(d + "/log2.txt");
  // An exchange naming an unknown compartment.
  std::string bad = good;
  bad.replace(bad.find("to: b, rate"), 5, "to: c");
  EXPECT_EQ(run_program({"pbm", write_file(d + "/bad.yaml", bad), "--out", d + "/out3"}, d + "/log3.txt"), 2);
  EXPECT_NE(slurp(d + "/log3.txt").find("exchange[0].to"), std::string::npos) << slurp(d + "/log3.txt");
  // A grid too small for the initial distribution.
  std::string small = good;
  small.replace(small.find("classes: 40"), 11, "classes: 10");
  small.replace(small.find("{type: table, file: kernel.csv}"), 31, "{type: constant, beta0: 1}");
  EXPECT_EQ(run_program({"pbm", write_file(d + "/small.yaml", small), "--out", d + "/out4"}, d + "/log4.txt"), 2);
  EXPECT_NE(slurp(d + "/log4.txt").find("holds the initial distribution"), std::string::npos) << slurp(d + "/log4.txt");
}

TEST(Cli, PbmSolidLiquidRunKeepsTheLiquidBalance) {
  const std::string d = cli_dir("pbm2d");
  const std::string cfg = write_file(d + "/wet.yaml", R"(grid: {v_min: 1.0e-4, ratio: 2.0, classes: 20}
liquid_grid: {l_min: 1.0e-2, ratio: 2.0, classes: 8}
compartments:
  - name: spray
    spray_rate: 0.05
    kernel: {type: constant, beta0: 1}
    initial: {distribution: exponential, number: 1, mean_volume: 1}
  - name: bulk
    aggregation: false
    initial: {distribution: exponential, number: 1, mean_volume: 1}
exchange:
  - {from: spray, to: bulk, rate: 1}
  - {from: bulk, to: spray, rate: 1}
solver: {rtol: 1.0e-9, atol: 1.0e-13}
end_time: 4
output_interval: 1
)");
  ASSERT_EQ(run_program({"pbm", cfg, "--out", d + "/out"}, d + "/log.txt"), 0) << slurp(d + "/log.txt");
  H5::H5File f(d + "/out/pbm.h5", H5F_ACC_RDONLY);
  hsize_t dims[4] = {0, 0, 0, 0};
  f.openDataSet("/number_solid_liquid").getSpace().getSimpleExtentDims(dims);
  EXPECT_EQ(dims[0], 5u);
  EXPECT_EQ(dims[1], 2u);
  EXPECT_EQ(dims[2], 20u);
  EXPECT_EQ(dims[3], 8u);
  std::vector<double> lerr(5), sprayed(5);
  f.openDataSet("/mass_balance/liquid_relative_error").read(lerr.data(), H5::PredType::NATIVE_DOUBLE);
  f.openDataSet("/mass_balance/liquid_sprayed").read(sprayed.data(), H5::PredType::NATIVE_DOUBLE);
  EXPECT_NEAR(sprayed.back(), 0.2, 1e-9);
  EXPECT_LT(std::fabs(lerr.back()), 1e-6);
  // Spray without a liquid grid is a configuration error.
  std::string text = slurp(cfg);
  text.erase(text.find("liquid_grid"), text.find("compartments") - text.find("liquid_grid"));
  EXPECT_EQ(run_program({"pbm", write_file(d + "/nolg.yaml", text), "--out", d + "/out2"}, d + "/log2.txt"), 2);
  EXPECT_NE(slurp(d + "/log2.txt").find("compartments[0].spray_rate"), std::string::npos) << slurp(d + "/log2.txt");
  // So are droplets without one (the key, its value and what it needs named).
  EXPECT_EQ(run_program({"pbm", write_file(d + "/nolg2.yaml", text + "spray_droplet_volume: 4.2e-9\n"), "--out", d + "/out3"}, d + "/log3.txt"), 2);
  EXPECT_NE(slurp(d + "/log3.txt").find("spray_droplet_volume"), std::string::npos) << slurp(d + "/log3.txt");
  EXPECT_NE(slurp(d + "/log3.txt").find("a liquid_grid section"), std::string::npos) << slurp(d + "/log3.txt");
  EXPECT_FALSE(std::filesystem::exists(d + "/out3/pbm.h5"));
}

TEST(Cli, PbmSolverFailureKeepsTheOutputsReached) {
  // A step budget (solver.max_steps per output interval) too small for the product kernel's growth: CVODE
  // gives up part-way (CV_TOO_MUCH_WORK after the t = 0.1 output); the run stops with exit code 3 and pbm.h5
  // holds the outputs reached, marked failed.
  const std::string d = cli_dir("pbmfail");
  const std::string cfg = write_file(d + "/gel.yaml", R"(grid: {v_min: 1.0e-4, ratio: 1.5, classes: 40}
compartments:
  - name: a
    kernel: {type: product, beta0: 1}
    initial: {distribution: exponential, number: 1, mean_volume: 1}
solver: {max_steps: 50}
end_time: 5
output_interval: 0.1
)");
  const int code = run_program({"pbm", cfg, "--out", d + "/out"}, d + "/log.txt");
  ASSERT_EQ(code, 3) << slurp(d + "/log.txt");
  EXPECT_NE(slurp(d + "/log.txt").find("solver failure"), std::string::npos);
  H5::H5File f(d + "/out/pbm.h5", H5F_ACC_RDONLY);
  hsize_t nt = 0;
  f.openDataSet("/times").getSpace().getSimpleExtentDims(&nt);
  EXPECT_GE(nt, 2u);
  EXPECT_LT(nt, 51u);
  std::string status(256, '\0');
  H5::Attribute a = f.openAttribute("status");
  a.read(a.getStrType(), status);
  EXPECT_EQ(status.rfind("failed", 0), 0u) << status;
}

TEST(Cli, PbmInterruptedRunKeepsAValidFile) {
  // pbm.h5 grows by one flushed row per output: a run stopped by SIGINT part-way exits 130 and leaves a
  // readable file holding the outputs reached, status "interrupted ...".
  const std::string d = cli_dir("pbmint");
  const std::string cfg = write_file(d + "/long.yaml", R"(grid: {v_min: 1.0e-4, ratio: 1.6, classes: 40}
liquid_grid: {l_min: 1.0e-3, ratio: 1.6, classes: 16}
compartments:
  - name: spray
    spray_rate: 0.01
    kernel: {type: constant, beta0: 0.05}
    initial: {distribution: exponential, number: 1, mean_volume: 1}
  - name: bulk
    kernel: {type: constant, beta0: 0.01}
    initial: {distribution: exponential, number: 1, mean_volume: 1}
exchange:
  - {from: spray, to: bulk, rate: 1}
  - {from: bulk, to: spray, rate: 1}
end_time: 5000
output_interval: 1
)");
  // The signal arrives inside CVODE, at its 300th right-hand side evaluation (of ~900): it stops at once.
  const int code = run_and_signal({"pbm", cfg, "--out", d + "/out"}, d + "/log.txt", 300, SIGINT);
  ASSERT_EQ(code, 130) << slurp(d + "/log.txt");
  H5::H5File f(d + "/out/pbm.h5", H5F_ACC_RDONLY);
  hsize_t nt = 0, nb = 0;
  f.openDataSet("/times").getSpace().getSimpleExtentDims(&nt);
  f.openDataSet("/mass_balance/relative_error").getSpace().getSimpleExtentDims(&nb);
  EXPECT_GE(nt, 1u);
  EXPECT_LT(nt, 5001u);
  EXPECT_EQ(nb, nt);
  std::string status(256, '\0');
  H5::Attribute a = f.openAttribute("status");
  a.read(a.getStrType(), status);
  EXPECT_EQ(status.rfind("interrupted", 0), 0u) << status;
  std::printf("measured: PBM interrupted with %llu outputs written, status '%s'\n", (unsigned long long)nt, status.c_str());
}

TEST(Cli, InterruptedWetRunResumesToTheSameState) {
  // examples/wet-cup.yaml (spray, absorption, bridges, penetration, dissolution) stopped by SIGTERM once it
  // is under way, then resumed: the final checkpoint (liquid state, bridges, nozzle streams included) is
  // byte-identical to an uninterrupted run's, and so is the wet time series.
  const std::string d = cli_dir("wetresume");
  const std::string cfg = std::string(GRANULATE_SOURCE_DIR) + "/examples/wet-cup.yaml";
  ASSERT_EQ(run_program({"run", cfg, "--out", d + "/full", "--quiet"}, d + "/full.txt"), 0) << slurp(d + "/full.txt");
  const int code = run_and_signal({"run", cfg, "--out", d + "/part"}, d + "/part.txt", 40000, SIGTERM);
  ASSERT_EQ(code, 130) << slurp(d + "/part.txt");
  ASSERT_EQ(run_program({"run", cfg, "--resume", d + "/part", "--quiet"}, d + "/resume.txt"), 0) << slurp(d + "/resume.txt");
  EXPECT_TRUE(slurp(d + "/part/checkpoint.bin") == slurp(d + "/full/checkpoint.bin")) << "final states differ";
  H5::H5File a(d + "/full/run.h5", H5F_ACC_RDONLY), b(d + "/part/run.h5", H5F_ACC_RDONLY);
  for (const char* col : {"water_internal", "bridges", "binder_external", "collision_frequency_low", "water_balance_error"}) {
    auto read = [&](H5::H5File& f) {
      H5::DataSet ds = f.openDataSet(std::string("/timeseries/") + col);
      hsize_t n = 0;
      ds.getSpace().getSimpleExtentDims(&n);
      std::vector<double> v(n);
      ds.read(v.data(), H5::PredType::NATIVE_DOUBLE);
      return v;
    };
    EXPECT_EQ(read(a), read(b)) << col;
  }
}

TEST(Cli, TheProgramLimitsOpenMpsSpinUnlessTheUserChose) {
  // libgomp's default spin made a 2-thread run on a shared 2-core machine ~30x slower than 1 thread: the
  // program starts itself again with GOMP_SPINCOUNT=1000 where neither OMP_WAIT_POLICY nor GOMP_SPINCOUNT
  // is set (app/main.cpp), and the run log says how the threads wait. A user's setting is kept as given.
  const std::string d = cli_dir("spin");
  const std::string cfg = write_file(d + "/box.yaml", box_scene("0.002", 20, "0.001"));
  ASSERT_EQ(run_program({"run", cfg, "--out", d + "/a", "--quiet"}, d + "/a.txt", {"-OMP_WAIT_POLICY", "-GOMP_SPINCOUNT"}), 0) << slurp(d + "/a.txt");
  const std::string a = slurp(d + "/a/run.log");
  EXPECT_NE(a.find("threads (OpenMP wait: GOMP_SPINCOUNT=1000)"), std::string::npos) << a;
  EXPECT_EQ(a.find("OMP_WAIT_POLICY"), std::string::npos) << a;
  ASSERT_EQ(run_program({"run", cfg, "--out", d + "/b", "--quiet"}, d + "/b.txt", {"-OMP_WAIT_POLICY", "GOMP_SPINCOUNT=77"}), 0);
  EXPECT_NE(slurp(d + "/b/run.log").find("threads (OpenMP wait: GOMP_SPINCOUNT=77)"), std::string::npos);
  ASSERT_EQ(run_program({"run", cfg, "--out", d + "/c", "--quiet"}, d + "/c.txt", {"-GOMP_SPINCOUNT", "OMP_WAIT_POLICY=passive"}), 0);
  const std::string c = slurp(d + "/c/run.log");
  EXPECT_NE(c.find("threads (OpenMP wait: OMP_WAIT_POLICY=passive)"), std::string::npos) << c;
  EXPECT_EQ(c.find("GOMP_SPINCOUNT"), std::string::npos) << c;
}

TEST(Cli, RunLogRateReadsTheSegmentsOfARunAndLeavesPausesOut) {
  // scripts/run_log_rate.py on a run.log of two segments (1 thread with a 280 s pause, then 2 threads
  // resumed): 30 s of wall for 0.3 s simulated (the paused interval's 0.05 s left out with it) is 1.67
  // min per simulated second; 12 s for 0.2 s is 1.00; 99.5 s more at 1.00 is 1.7 h.
  const std::string d = cli_dir("lograte");
  write_file(d + "/run.log",
             "2026-12-18 10:00:00 granulate running box.yaml -> out\n"
             "2026-12-18 10:00:00 600 particles, 5 walls, 1 threads\n"
             "2026-12-18 10:00:00 t = 0.0000 / 100.0000 s (  0.0 %)  1 steps/s\n"
             "2026-12-18 10:00:10 t = 0.1000 / 100.0000 s (  0.1 %)  1 steps/s\n"
             "2026-12-18 10:00:20 t = 0.2000 / 100.0000 s (  0.2 %)  1 steps/s\n"
             "2026-12-18 10:05:00 t = 0.2500 / 100.0000 s (  0.2 %)  1 steps/s\n"
             "2026-12-18 10:05:10 t = 0.3500 / 100.0000 s (  0.3 %)  1 steps/s\n"
             "2026-12-18 11:00:00 granulate resuming box.yaml -> out\n"
             "2026-12-18 11:00:00 from the checkpoint at t = 0.3 s (step 15000)\n"
             "2026-12-18 11:00:00 600 particles, 5 walls, 2 threads (OpenMP wait: GOMP_SPINCOUNT=1000)\n"
             "2026-12-18 11:00:00 t = 0.3000 / 100.0000 s (  0.3 %)  1 steps/s\n"
             "2026-12-18 11:00:06 t = 0.4000 / 100.0000 s (  0.4 %)  1 steps/s\n"
             "2026-12-18 11:00:12 t = 0.5000 / 100.0000 s (  0.5 %)  1 steps/s\n");
  const std::string cmd = std::string("/usr/bin/python3 ") + GRANULATE_SOURCE_DIR + "/scripts/run_log_rate.py " + d + " > " + d + "/out.txt 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << slurp(d + "/out.txt");
  const std::string out = slurp(d + "/out.txt");
  EXPECT_NE(out.find("      1       1    0.000    0.350        0.5          4.7     1.67"), std::string::npos) << out;
  EXPECT_NE(out.find("      2       2    0.300    0.500        0.2          0.0     1.00"), std::string::npos) << out;
  EXPECT_NE(out.find("1.7 h more to t = 100 s"), std::string::npos) << out;
  const std::string bad = std::string("/usr/bin/python3 ") + GRANULATE_SOURCE_DIR + "/scripts/run_log_rate.py " + d + "/none > " + d + "/bad.txt 2>&1";
  EXPECT_NE(std::system(bad.c_str()), 0);
  EXPECT_NE(slurp(d + "/bad.txt").find("does not exist"), std::string::npos) << slurp(d + "/bad.txt");
}
