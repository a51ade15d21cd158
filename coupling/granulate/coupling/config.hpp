#pragma once
// The `coupling` section of a DEM scene (docs/coupling.md): how the bed is split into compartments, the
// PBM's size classes, and the windows over which the DEM statistics (collision frequencies, aggregation
// rate constants, exchange rates) are gathered and written to kernels.h5. A plain config struct (this
// header only); the statistics themselves are in statistics.hpp.
#include <optional>
#include <string>
#include <vector>

#include "granulate/box.hpp"
#include "granulate/config.hpp"

namespace granulate::coupling {

using cfg::Spec;

/// An annulus about the z axis (the bowl's), e.g. the ring the bed forms against the wall at speed.
struct CylinderZone {
  double r_min = 0, r_max = 1, z_min = -1, z_max = 1;  // m
  template <class V>
  void describe(V& v) {
    v.num("r_min", r_min, Spec("Inner radius (0: a full cylinder)").unit("m").ge(0));
    v.num("r_max", r_max, Spec("Outer radius").unit("m").gt(0));
    v.num("z_min", z_min, Spec("Bottom").unit("m"));
    v.num("z_max", z_max, Spec("Top").unit("m"));
  }
};

struct StaticZoneConfig {
  std::optional<double> upper_fraction;  // SPEC §8: the upper 30 % of the bed height is the spray / viscous zone
  std::vector<double> cuts;              // N layers: fractions of the bed height where they meet
  bool spray = false;                    // the spray cone's footprint on the upper part of the bed
  std::optional<BoxRegion> box;
  std::optional<CylinderZone> cylinder;
  /// The upper fraction in force (0.3 unless given).
  double upper() const { return upper_fraction ? *upper_fraction : 0.3; }
  template <class V>
  void describe(V& v) {
    v.opt_num("upper_fraction", upper_fraction,
              Spec("Zone = the upper fraction of the bed height (bed height: 99th percentile of the granule centres' heights at the "
                   "window's start); default 0.3. With `spray`: the depth of the footprint")
                  .gt(0)
                  .lt(1));
    v.num_list("cuts", cuts,
               Spec("N >= 2 compartments as layers instead: ascending fractions of the bed height in (0, 1) where consecutive layers "
                    "meet; compartment 0 is the bottom layer (e.g. [0.35, 0.7]: three)"));
    v.flag("spray", spray,
           Spec("Zone = the spray cone's footprint: granules inside the cone of a nozzle (its disc widened by the half angle) within "
                "the upper fraction of the bed under it (its height: the 99th percentile of the heights of the granules in the cones)"));
    v.optional_section("box", box, Spec("Zone = this box instead (fixed in the lab frame)"));
    v.optional_section("cylinder", cylinder, Spec("Zone = this annulus about the z axis instead (give at most one of cuts, spray, box, cylinder)"));
  }
};

struct CompartmentConfig {
  std::string mode = "static";
  StaticZoneConfig zone;
  std::optional<double> viscosity;  // Pa s; default liquid.high_viscosity
  std::vector<double> viscosities;  // Pa s, ascending: N >= 2 dynamic compartments
  double hysteresis = 0.05;
  /// Number of compartments this definition makes.
  std::size_t count() const {
    if (mode == "dynamic") return viscosities.empty() ? 2 : viscosities.size() + 1;
    return zone.cuts.empty() ? 2 : zone.cuts.size() + 1;
  }
  template <class V>
  void describe(V& v) {
    v.choice("mode", mode, {"static", "dynamic"},
             Spec("`static`: compartment 1 is a fixed zone of the bowl, 0 the rest (or layers, `zone.cuts`); `dynamic`: compartment 1 "
                  "holds the granules whose external liquid is at least `viscosity`, 0 the rest (the thesis' viscous compartments; "
                  "or N by `viscosities`)"));
    v.section("zone", zone, Spec("The zone of the static mode"));
    v.opt_num("viscosity", viscosity, Spec("Dynamic mode threshold; default liquid.high_viscosity").unit("Pa s").gt(0));
    v.num_list("viscosities", viscosities,
               Spec("Dynamic mode with N >= 2 compartments: ascending thresholds (Pa s); compartment k holds the granules at or above "
                    "k of them (dry granules: 0)"));
    v.num("hysteresis", hysteresis,
          Spec("Half-width of the band around a boundary inside which a granule keeps its compartment (static: fraction of the bed height "
               "or of the box's smallest side; dynamic: fraction of the threshold), so that rattling on a boundary is no exchange")
              .ge(0)
              .lt(0.5));
  }
};

/// A further compartment definition measured in the same run (`coupling.compare`).
struct NamedCompartments : CompartmentConfig {
  std::string name;
  template <class V>
  void describe(V& v) {
    v.text("name", name, Spec("Name of this definition: its statistics go to /partitions/NAME in kernels.h5 (letters, digits, _ and -)"));
    CompartmentConfig::describe(v);
  }
};

struct ClassesConfig {
  double v_min = 1e-9;  // m^3, lower edge of the first class
  double ratio = 2;     // edge ratio
  long long count = 1;
  template <class V>
  void describe(V& v) {
    v.num("v_min", v_min, Spec("Lower edge of the first solid-volume class (a 0.5 mm sphere: 5.2e-10)").unit("m^3").gt(0));
    v.num("ratio", ratio, Spec("Ratio of consecutive class edges (the PBM grid's)").gt(1));
    v.integer("count", count, Spec("Number of classes; granules outside [v_min, v_min ratio^count) are counted as out of range").ge(1).le(1000));
  }
};

struct WindowConfig {
  double start = 0;
  double length = 0.1;
  long long batches = 10;
  double max_relative_error = 0;  // 0: windows of fixed length
  long long min_collisions = 100;
  double max_length = 1.0;
  template <class V>
  void describe(V& v) {
    v.num("start", start, Spec("Simulated time of the first window's start").unit("s").ge(0));
    v.num("length", length, Spec("Window length (windows follow each other until end_time)").unit("s").gt(0));
    v.integer("batches", batches, Spec("Sub-windows of the batch-means error estimate").ge(2).le(1000));
    v.num("max_relative_error", max_relative_error,
          Spec("Convergence rule: a window goes on past `length` (up to `max_length`) until every C_ij with at least `min_collisions` "
               "collisions has a batch-means relative standard error below this; 0 = fixed length")
              .ge(0));
    v.integer("min_collisions", min_collisions, Spec("Collisions a class pair needs for the convergence rule and for a measured beta").ge(1));
    v.num("max_length", max_length, Spec("Longest window under the convergence rule").unit("s").gt(0));
  }
};

/// The `coupling` section.
struct CouplingConfig {
  CompartmentConfig compartments;
  std::vector<NamedCompartments> compare;
  ClassesConfig classes;
  WindowConfig window;
  double separation_time = 1e-4;  // s
  double solid_fraction = 0.6;
  double persistence_time = 0.005;  // s
  long long sample_interval = 10;   // steps
  long long evaluation_interval = 5;  // steps
  long long speed_bins = 20;
  double speed_max = 5;  // m/s
  template <class V>
  void describe(V& v) {
    v.section("compartments", compartments, Spec("Compartment definition (the one a coupled PBM uses): two compartments 0 and 1, or N"));
    v.list("compare", compare,
           Spec("Further compartment definitions measured in the same run and written beside the first (e.g. the dynamic mode "
                "next to the static one); each entry: `name` and the keys of `compartments`"));
    v.section("classes", classes, Spec("Solid-volume size classes of the statistics (the PBM grid)"));
    v.section("window", window, Spec("Statistics windows"));
    v.num("separation_time", separation_time,
          Spec("A contact is a new collision only if the same pair's previous contact began at least this long before (chatter within one "
               "impact counts once)")
              .unit("s")
              .ge(0));
    v.num("persistence_time", persistence_time,
          Spec("DEM granules: particles joined by liquid bridges that have lived at least this long are one granule").unit("s").ge(0));
    v.integer("evaluation_interval", evaluation_interval,
              Spec("Compartment membership is evaluated every this many steps (SPEC §8 allows an interval: a granule moves far less "
                   "than the hysteresis band in a few steps; the exchange counted does not depend on it beyond its statistical error)")
                  .ge(1)
                  .le(1000000));
    v.integer("sample_interval", sample_interval,
              Spec("Class populations and the wet per-class means are sampled every this many steps (compartments, exchange and "
                   "collisions are evaluated every step)")
                  .ge(1)
                  .le(1000000));
    v.num("solid_fraction", solid_fraction, Spec("Solid fraction of the bed: a compartment's volume is its solid volume / solid_fraction").gt(0).le(1));
    v.integer("speed_bins", speed_bins, Spec("Bins of the impact-speed histograms, uniform on [0, speed_max]").ge(1).le(1000));
    v.num("speed_max", speed_max, Spec("Upper end of the impact-speed histograms (faster impacts fall in the last bin)").unit("m/s").gt(0));
  }
};

}  // namespace granulate::coupling
