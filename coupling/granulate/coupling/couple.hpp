#pragma once
// `granulate couple CONFIG [--out DIR] [--overwrite]`: a two-way coupled DEM-PBM run (docs/coupling.md,
// "Coupled runs"). CONFIG names a DEM scene with a `coupling` section and a population balance whose grid
// is the coupling's classes; the PBM holds the process clock and asks the DEM for a window at its start and
// at every trigger (triggers.* of the PBM configuration, triggers.interval for fixed-interval coupling).
#include <optional>
#include <string>

#include "granulate/config.hpp"

namespace granulate::coupling {

using cfg::Spec;

struct CoupleConfig {
  std::string scene, pbm;
  std::string mode = "two-way";
  std::string kernel = "wet-stokes";
  double density = 1557, restitution = 0.575, asperity = 1e-5;  // Stokes coalescence (table 2.4; asperities 10 um)
  double settle_chunk = 0.005, settle_tolerance = 0.1, settle_max = 0.05;
  double growth_stage = 0.02;
  long long growth_steps = 20;
  template <class V>
  void describe(V& v) {
    v.text("scene", scene, Spec("DEM scene file (relative to this file) with a `coupling` section"));
    v.text("pbm", pbm, Spec("Population balance file (relative to this file) whose grid is the coupling's classes; its initial "
                            "distributions are replaced by the DEM's bed"));
    v.choice("mode", mode, {"two-way", "dem-only"},
             Spec("two-way: a DEM window at the start and at every PBM trigger (triggers.interval: fixed intervals); dem-only: the "
                  "DEM runs its scene to simulation.end_time with the coupling's windows, then the PBM runs on their time-weighted mean "
                  "kernels (no triggers, no updates of the bed): the comparison case"));
    v.choice("kernel", kernel, {"wet-stokes", "wet", "all"},
             Spec("Aggregation kernel from a window: wet pairs' collisions x the Stokes coalescence efficiency, wet pairs' collisions, or "
                  "every collision (dry tests)"));
    v.num("density", density, Spec("Granule density of the Stokes number").unit("kg/m^3").gt(0));
    v.num("restitution", restitution, Spec("Restitution coefficient of the critical Stokes number").gt(0).le(1));
    v.num("asperity", asperity, Spec("Surface asperity height h_a: no coalescence on thinner liquid layers").unit("m").gt(0));
    v.num("settle_chunk", settle_chunk, Spec("DEM time per kinetic-energy sample while the bed settles after an update").unit("s").gt(0));
    v.num("settle_tolerance", settle_tolerance, Spec("Settled when two consecutive samples differ by less than this (relative)").gt(0));
    v.num("settle_max", settle_max, Spec("Longest settling after an update").unit("s").gt(0));
    v.num("growth_stage", growth_stage, Spec("Largest relative radius change per stage when the bed takes new sizes").gt(0).le(1));
    v.integer("growth_steps", growth_steps, Spec("DEM steps after each growth stage").ge(1).le(1000000));
  }
};

/// Exit codes: 0 done, 2 bad configuration or input, 3 unstable DEM or solver failure (what was reached is
/// written), 4 I/O error, 130 interrupted.
int run_couple(const std::string& config_path, const std::string& out_dir, bool overwrite);

}  // namespace granulate::coupling
