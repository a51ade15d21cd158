// PBM run time against error: the constant-kernel (Scott) case over grid sizes, tolerances and methods.
// Writes a CSV (argv[1]); last line:
// "pbm constant-kernel N=40 tau=100: <seconds> s, M0 error <e0>, M2 error <e2>" (default method, rtol 1e-6).
#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>

#include "granulate/pbm/analytic.hpp"

using namespace granulate::pbm;

namespace {
double seconds_of(AggregationMethod m, std::size_t n, double rtol, analytic::ConstantKernelRun& out) {
  // Best of 5 (short runs: timer resolution and noise).
  double best = 1e300;
  for (int r = 0; r < 5; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    out = analytic::constant_kernel(m, n, 100, rtol);
    best = std::min(best, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
  return best;
}
}  // namespace

int main(int argc, char** argv) {
  const std::string csv = argc > 1 ? argv[1] : "pbm-bench.csv";
  FILE* f = std::fopen(csv.c_str(), "w");
  if (!f) {
    std::fprintf(stderr, "cannot write %s\n", csv.c_str());
    return 4;
  }
  std::fprintf(f, "method,grid,rtol,wall_s,rhs_evals,steps,err_m0,err_m2,err_density\n");
  std::printf("%-4s %5s %8s %10s %8s %10s %10s %10s\n", "meth", "N", "rtol", "seconds", "RHS", "M0 err", "M2 err", "dens err");
  for (auto m : {AggregationMethod::CellAverage, AggregationMethod::FixedPivot})
    for (std::size_t n : {20u, 30u, 40u, 60u, 80u, 120u, 160u})
      for (double rtol : {1e-4, 1e-6, 1e-8}) {
        analytic::ConstantKernelRun r;
        const double s = seconds_of(m, n, rtol, r);
        const char* name = m == AggregationMethod::CellAverage ? "CA" : "FP";
        std::fprintf(f, "%s,%zu,%g,%.6g,%ld,%ld,%.4g,%.4g,%.4g\n", name, n, rtol, s, r.stats.rhs_evals, r.stats.steps, r.err.m0,
                     r.err.m2, r.err.density);
        std::printf("%-4s %5zu %8.0e %10.3e %8ld %10.2e %10.2e %10.2e\n", name, n, rtol, s, r.stats.rhs_evals, r.err.m0, r.err.m2,
                    r.err.density);
      }
  std::fclose(f);
  // Solid x liquid grid: constant kernel, wet exponential start, tau = 10 (analytic::constant_kernel_2d),
  // both methods over refined grids, and the cost of one aggregation right-hand side, factorised against
  // the sum over all pairs of cells.
  const std::string csv2 = csv.substr(0, csv.rfind('.')) + "-2d.csv";
  FILE* f2 = std::fopen(csv2.c_str(), "w");
  if (!f2) {
    std::fprintf(stderr, "cannot write %s\n", csv2.c_str());
    return 4;
  }
  std::fprintf(f2, "method,nx,ny,rtol,wall_s,rhs_evals,steps,err_m00,err_m20,err_m11,err_m02\n");
  std::printf("\n2-D constant kernel tau=10\n%-4s %8s %8s %10s %8s %8s %10s %10s %10s\n", "meth", "grid", "rtol", "seconds", "steps", "RHS",
              "M20 err", "M11 err", "M02 err");
  struct Level {
    std::size_t n, m;
    double ratio;
  };
  for (auto m : {AggregationMethod::CellAverage, AggregationMethod::FixedPivot})
    for (Level lv : {Level{15, 12, 4.0}, Level{30, 23, 2.0}, Level{60, 45, std::sqrt(2.0)}})
      for (double rtol : {1e-4, 1e-6}) {
        const auto t0 = std::chrono::steady_clock::now();
        const auto r = analytic::constant_kernel_2d(m, lv.n, lv.ratio, lv.m, 10, rtol);
        const double sec = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        const char* name = m == AggregationMethod::CellAverage ? "CA" : "FP";
        std::fprintf(f2, "%s,%zu,%zu,%g,%.6g,%ld,%ld,%.4g,%.4g,%.4g,%.4g\n", name, lv.n, lv.m, rtol, sec, r.stats.rhs_evals, r.stats.steps,
                     std::fabs(r.m00), std::fabs(r.m20), std::fabs(r.m11), std::fabs(r.m02));
        std::printf("%-4s %4zux%-3zu %8.0e %10.3e %8ld %8ld %10.2e %10.2e %10.2e\n", name, lv.n, lv.m, rtol, sec, r.stats.steps, r.stats.rhs_evals,
                    std::fabs(r.m20), std::fabs(r.m11), std::fabs(r.m02));
      }
  std::fclose(f2);
  std::printf("\n2-D aggregation right-hand side, one compartment (seconds per evaluation)\n");
  for (auto [n, m] : {std::pair<std::size_t, std::size_t>{24, 10}, {48, 20}, {96, 40}}) {
    std::vector<Network2D::Compartment> comps(1);
    comps[0].kernel = Kernel{};
    const Network2D net(Grid::spanning(1e-4, 1e4, n), LiquidGrid::make(1e-3, 2.0, m), comps);
    std::vector<double> N(net.state_size()), d(N.size()), ex(net.extra_size(), 0.3), rates(net.extra_size());
    for (std::size_t q = 0; q < N.size(); ++q) N[q] = 1.0 / double(1 + q % 7);
    auto per_call = [&](bool pairwise) {
      int reps = 0;
      const auto t0 = std::chrono::steady_clock::now();
      double el = 0;
      while (el < 0.3) {
        std::fill(d.begin(), d.end(), 0.0);
        Aggregation2D::Losses loss;
        if (pairwise) net.aggregation_pairwise(0, N.data(), d.data(), loss);
        else net.model_rhs(N.data(), d.data(), ex.data(), rates.data());
        ++reps;
        el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      }
      return el / reps;
    };
    const double fast = per_call(false), slow = per_call(true);
    std::printf("%3zu x %-3zu factorised %.3e s, pairwise %.3e s, ratio %.1f\n", n, m, fast, slow, slow / fast);
  }
  std::printf("wrote %s\n", csv2.c_str());
  analytic::ConstantKernelRun r;
  const double s = seconds_of(AggregationMethod::CellAverage, 40, 1e-6, r);
  std::printf("wrote %s\n", csv.c_str());
  std::printf("pbm constant-kernel N=40 tau=100: %.3g s, M0 error %.2e, M2 error %.2e\n", s, r.err.m0, r.err.m2);
  return 0;
}
