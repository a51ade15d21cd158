// The scale-down calculator against thesis table 2.2 (10 L -> 1 L).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <map>

#include "granulate/dem/scale.hpp"

using namespace granulate::dem;

TEST(Scale, ReproducesThesisTable22) {
  const auto rows = scale_down(ScaleConfig{});
  std::map<std::string, ScaleRow> by;
  for (const auto& r : rows) by[r.name] = r;
  // Table 2.2, scaled column (the original column is the input, or a count from it).
  struct Expect {
    const char* name;
    double original, scaled, tol;
  };
  const Expect table[] = {
      {"impeller length", 110.00, 52.56, 0.005},
      {"filling level", 52.83, 25.25, 0.005},
      {"total mass of API and binder", 1.664, 0.281, 0.005},
      {"total number of API and binder particles", 32263, 5457, 0.005},
      {"number of API particles", 30623, 5180, 0.005},
      {"number of binder particles", 1642, 278, 0.005},
      {"impeller speed", 306, 443, 0.005},
      {"liquid addition rate", 400, 274.02, 0.005},
      // The one row the thesis' own numbers do not give within 0.5 %: at the liquid-to-solid ratio of the
      // original (1200 g on 1.664 kg) the 0.2816 kg batch needs 203 g, 44.47 s at 274 g/min; the table
      // rounds the run length (spray from 2 s to 44 s, 42 s). 1.1 % is the tolerance for this row.
      {"liquid addition time", 180, 44, 0.011},
  };
  for (const Expect& e : table) {
    ASSERT_TRUE(by.count(e.name)) << e.name;
    const ScaleRow& r = by[e.name];
    std::printf("measured: %-42s original %10.5g (table %8.5g, %+.2f %%)  scaled %10.5g (table %8.5g, %+.2f %%)\n", e.name, r.original,
                e.original, 100 * (r.original / e.original - 1), r.scaled, e.scaled, 100 * (r.scaled / e.scaled - 1));
    EXPECT_NEAR(r.original / e.original, 1, 0.005) << e.name;
    EXPECT_NEAR(r.scaled / e.scaled, 1, e.tol) << e.name;
  }
  // The invariants themselves: Froude number and liquid-to-solid ratio are the same at both scales.
  EXPECT_NEAR(by["Froude number D N^2 / g (D = 2 x impeller length)"].scaled, by["Froude number D N^2 / g (D = 2 x impeller length)"].original,
              1e-9);
}
