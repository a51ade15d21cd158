// PBM run time against error: the constant-kernel (Scott) case over grid sizes, tolerances and methods.
// Writes a CSV (argv[1]); last line:
// "pbm constant-kernel N=40 tau=100: <seconds> s, M0 error <e0>, M2 error <e2>" (default method, rtol 1e-6).
#include <chrono>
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
  analytic::ConstantKernelRun r;
  const double s = seconds_of(AggregationMethod::CellAverage, 40, 1e-6, r);
  std::printf("wrote %s\n", csv.c_str());
  std::printf("pbm constant-kernel N=40 tau=100: %.3g s, M0 error %.2e, M2 error %.2e\n", s, r.err.m0, r.err.m2);
  return 0;
}
