#pragma once
// Configuration of a standalone population balance run (`granulate pbm CONFIG`), read and documented by
// the same cfg framework as the DEM scenes. SI units: volumes in m^3, rates in 1/s.
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "granulate/config.hpp"

namespace granulate::pbm {

using cfg::Spec;

struct GridConfig {
  double v_min = 1e-12;  // m^3 (a 62 um sphere)
  double ratio = 1.5;
  int classes = 40;
  template <class V>
  void describe(V& v) {
    v.num("v_min", v_min, Spec("Lower edge of the smallest class (granule solid volume)").unit("m^3").gt(0));
    v.num("ratio", ratio, Spec("Edge ratio of the geometric grid").gt(1).le(4));
    v.integer("classes", classes, Spec("Number of size classes").ge(2).le(2000));
  }
};

struct KernelConfig {
  std::string type = "constant";
  double beta0 = 1e-10;
  std::string file;
  template <class V>
  void describe(V& v) {
    v.choice("type", type, {"constant", "sum", "product", "table"},
             Spec("Aggregation kernel: beta0, beta0 (u+v), beta0 u v, or a collision-frequency matrix from `file`"));
    v.num("beta0", beta0, Spec("Kernel constant (m^3/s for constant; per m^3 more for sum and product)").ge(0));
    v.text("file", file, Spec("type = table: CSV (n lines of n values) or HDF5 (dataset /collision_frequency, n x n), m^3/s; docs/kernels.md"));
  }
};

struct StokesConfig {
  double density = 1557, velocity = 0.5, viscosity = 0.05, restitution = 0.575, layer = 1e-5, asperity = 1e-6;
  template <class V>
  void describe(V& v) {
    v.num("density", density, Spec("Granule density rho").unit("kg/m^3").gt(0));
    v.num("velocity", velocity, Spec("Collision velocity u (from the DEM)").unit("m/s").ge(0));
    v.num("viscosity", viscosity, Spec("Binder viscosity mu of the compartment").unit("Pa s").gt(0));
    v.num("restitution", restitution, Spec("Coefficient of restitution e").gt(0).le(1));
    v.num("layer", layer, Spec("Liquid layer thickness h").unit("m").gt(0));
    v.num("asperity", asperity, Spec("Surface asperity height h_a (< h)").unit("m").gt(0));
  }
};

struct BreakageConfig {
  double selection_rate = 0;  // S0
  double exponent = 1;
  std::string daughter = "uniform";
  template <class V>
  void describe(V& v) {
    v.num("selection_rate", selection_rate, Spec("S0 of the selection function S(x) = S0 x^exponent (x in m^3)").ge(0));
    v.num("exponent", exponent, Spec("Exponent of the selection function"));
    v.choice("daughter", daughter, {"uniform", "parabolic"}, Spec("Binary daughter distribution"));
  }
};

struct InitialConfig {
  std::string distribution = "none";
  std::string discretisation = "conserving";
  double number = 0;
  double mean_volume = 1e-10;
  template <class V>
  void describe(V& v) {
    v.choice("distribution", distribution, {"none", "exponential", "monodisperse"},
             Spec("Initial number density: none, exponential (N/v0) e^{-v/v0}, or all particles in the class of v0"));
    v.choice("discretisation", discretisation, {"conserving", "pivot"},
             Spec("How a continuous initial density becomes class numbers: conserving = each cell's exact number and volume "
                  "integrals placed on the two nearest pivots (number and volume exact); pivot = the cell's number on its pivot "
                  "(volume off by the pivot's error, e.g. +0.9 % at ratio 1.5)"));
    v.num("number", number, Spec("Number of particles (per unit volume of the compartment, or in total)").ge(0));
    v.num("mean_volume", mean_volume, Spec("Mean solid volume v0").unit("m^3").gt(0));
  }
};

struct LiquidGridConfig {
  double l_min = 1e-12;  // m^3
  double ratio = 2.0;
  int classes = 12;
  template <class V>
  void describe(V& v) {
    v.num("l_min", l_min, Spec("Upper edge of the dry class = lower edge of the first wet class (liquid volume per granule)").unit("m^3").gt(0));
    v.num("ratio", ratio, Spec("Edge ratio of the liquid grid").gt(1).le(10));
    v.integer("classes", classes, Spec("Liquid classes, the dry class included").ge(2).le(200));
  }
};

struct ConsolidationConfig {
  double porosity = 0.3, minimum = 0.1, rate = 0.0;
  template <class V>
  void describe(V& v) {
    v.num("porosity", porosity, Spec("Initial intragranular porosity").ge(0).lt(1));
    v.num("minimum", minimum, Spec("Porosity reached after full consolidation").ge(0).lt(1));
    v.num("rate", rate, Spec("Consolidation rate k: d(eps)/dt = -k (eps - minimum)").unit("1/s").ge(0));
  }
};

struct CompartmentConfig {
  std::string name;
  bool aggregation = true;
  double spray_rate = 0;  // m^3/s
  double spray_start = 0;  // s
  std::optional<double> spray_stop;  // s; none: to the end
  KernelConfig kernel;
  std::optional<StokesConfig> stokes;
  std::optional<BreakageConfig> breakage;
  std::optional<ConsolidationConfig> consolidation;
  InitialConfig initial;
  template <class V>
  void describe(V& v) {
    v.text("name", name, Spec("Compartment name").required());
    v.flag("aggregation", aggregation, Spec("Aggregation on in this compartment"));
    v.num("spray_rate", spray_rate, Spec("Liquid sprayed into this compartment (needs liquid_grid)").unit("m^3/s").ge(0));
    v.num("spray_start", spray_start, Spec("Process time the spray starts (a trigger fires there)").unit("s").ge(0));
    v.opt_num("spray_stop", spray_stop, Spec("Process time the spray stops (a trigger fires there); default: it runs to the end").unit("s").ge(0));
    v.section("kernel", kernel, Spec("Collision frequency / aggregation kernel"));
    v.optional_section("stokes", stokes, Spec("Multiply the kernel by the viscous Stokes coalescence efficiency (0 or 1 per class pair)"));
    v.optional_section("breakage", breakage, Spec("Breakage in this compartment"));
    v.optional_section("consolidation", consolidation,
                       Spec("Porosity decay (needs liquid_grid): one porosity per compartment, mixed by the exchanged solid volume"));
    v.section("initial", initial, Spec("Initial distribution"));
  }
};

struct ExchangeConfig {
  std::string from, to;
  double rate = 0;
  template <class V>
  void describe(V& v) {
    v.text("from", from, Spec("Source compartment").required());
    v.text("to", to, Spec("Target compartment").required());
    v.num("rate", rate, Spec("Fraction of the source's particles moving per second").unit("1/s").ge(0));
  }
};

struct SolverConfig {
  double rtol = 1e-6, atol = 1e-10;
  std::string linear = "auto";
  long long max_steps = 100000;
  template <class V>
  void describe(V& v) {
    v.num("rtol", rtol, Spec("CVODE relative tolerance").gt(0).lt(1));
    v.num("atol", atol, Spec("Absolute tolerance on numbers scaled by the initial total").gt(0));
    v.choice("linear", linear, {"auto", "dense", "spgmr"}, Spec("Newton linear solver; auto = dense up to 200 unknowns"));
    v.integer("max_steps", max_steps, Spec("Maximum internal steps per output interval").ge(1));
  }
};

struct TriggerConfig {
  double mean_size_change = 0, class_number_change = 0, liquid_content_change = 0, interval = 0, d50_change = 0, population_change = 0;
  template <class V>
  void describe(V& v) {
    v.num("interval", interval, Spec("Fire every this long since the last firing (fixed-interval coupling); 0 = off, else at least end_time / max_outputs").unit("s").ge(0));
    v.num("mean_size_change", mean_size_change, Spec("Relative change of the mean volume that fires a trigger; 0 = off").ge(0));
    v.num("class_number_change", class_number_change, Spec("Relative change of any class's number that fires a trigger; 0 = off").ge(0));
    v.num("liquid_content_change", liquid_content_change,
          Spec("Relative change of the liquid held by the granules of any compartment (from dry: relative to its solid volume); 0 = off; needs liquid_grid").ge(0));
    v.num("d50_change", d50_change, Spec("Relative change of the bed's d50 (volume median diameter over all compartments) that fires a trigger; 0 = off").ge(0));
    v.num("population_change", population_change,
          Spec("Relative change of any compartment's number of granules that fires a trigger (an empty compartment: relative to the whole "
               "population); 0 = off").ge(0));
  }
};

struct PbmConfig {
  GridConfig grid;
  std::optional<LiquidGridConfig> liquid_grid;
  std::string method = "cell_average";
  std::vector<CompartmentConfig> compartments;
  std::vector<ExchangeConfig> exchange;
  SolverConfig solver;
  TriggerConfig triggers;
  double end_time = 60;
  double output_interval = 1;
  long long max_outputs = 100000;
  double lost_volume_warning = 0.01;
  double spray_droplet_volume = 0;  // m^3; 0: the spray is a continuous drift in the liquid coordinate
  std::string base_dir = ".", source_file;                                           // not keys
  std::shared_ptr<cfg::Locations> locations = std::make_shared<cfg::Locations>();  // line of every key read
  template <class V>
  void describe(V& v) {
    v.section("grid", grid, Spec("Size grid"));
    v.optional_section("liquid_grid", liquid_grid,
                       Spec("Second internal coordinate, liquid volume per granule (2-D solid x liquid PBM)"));
    v.choice("method", method, {"cell_average", "fixed_pivot"}, Spec("Aggregation discretisation, in both coordinates on a 2-D grid"));
    v.list("compartments", compartments, Spec("Well-mixed compartments").required());
    v.list("exchange", exchange, Spec("Exchange rates between compartments"));
    v.section("solver", solver, Spec("CVODE settings"));
    v.section("triggers", triggers, Spec("Stop conditions reported as triggers (DEM window requests in the coupling)"));
    v.num("end_time", end_time, Spec("Process time to simulate").unit("s").gt(0));
    v.num("output_interval", output_interval, Spec("Time between outputs").unit("s").gt(0));
    v.integer("max_outputs", max_outputs,
              Spec("Most outputs a run may write (end_time / output_interval + 1); a larger count is a configuration error").ge(1).le(1e9));
    v.num("spray_droplet_volume", spray_droplet_volume,
          Spec("Volume of one sprayed droplet: the spray lands in whole droplets, each granule hit at Q a / (W v) per second (a: its "
               "surface share) and its liquid raised by v, so that most granules stay dry while a few carry droplets, as in the DEM; "
               "0 = a continuous drift, every granule wetted in proportion to its surface (needs liquid_grid; docs/pbm.md \"Spray\")")
              .unit("m^3")
              .ge(0));
    v.num("lost_volume_warning", lost_volume_warning,
          Spec("Fraction of the initial solid volume leaving the top of the grid above which the run warns (run log, "
               "pbm.h5 status `complete with warnings: ...`; exit code stays 0)").ge(0).le(1));
  }
};

PbmConfig load_pbm_config(const std::string& file);

}  // namespace granulate::pbm
