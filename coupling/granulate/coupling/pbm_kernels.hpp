#pragma once
// From one window's DEM statistics to what a population balance integrates (docs/coupling.md, "Kernels for
// a PBM"): per compartment the aggregation kernel beta_ij psi_ij, with beta from the collisions of wet
// granule pairs and psi_ij the coalescence efficiency over that pair's measured impact speeds; the exchange
// matrix; and the split of the sprayed liquid among the compartments. Pure functions of WindowStats.
#include <cstddef>
#include <vector>

#include "granulate/coupling/statistics.hpp"
#include "granulate/pbm/kernels.hpp"

namespace granulate::coupling {

/// Viscous Stokes coalescence (Ennis, Tardos & Pfeffer 1991): two wet granules coalesce when St_v =
/// 8 rho u r~ / (9 mu) < St* = (1 + 1/e) ln(h / h_a), r~ = 2 r_i r_j / (r_i + r_j) the harmonic-mean radius,
/// u the normal impact speed, mu the viscosity and h the thickness of the liquid layer, h_a the surface
/// asperities; never where h <= h_a.
struct CoalescenceParams {
  double density = 1557;    // granule density, kg/m^3
  double restitution = 0.575;
  double asperity = 1e-5;   // h_a, m
  double liquid_density = 1000;
};

/// The speed below which an impact coalesces (m/s): St* 9 mu / (8 rho r~); 0 where h <= h_a.
double critical_speed(const CoalescenceParams& p, double r_i, double r_j, double mu, double h);

/// Fraction of the impacts of a histogram (bins uniform on [0, speed_max], the last bin holding the faster
/// ones too, counted as spread over its nominal width) slower than u_crit; 0 for an empty histogram. A bin
/// cut by u_crit counts in proportion (impacts uniform within it).
double fraction_below(const double* hist, std::size_t bins, double speed_max, double u_crit);

/// The inputs a PBM takes from one window.
struct PbmKernels {
  std::size_t classes = 0, compartments = 0;
  std::vector<std::vector<double>> beta;  // per compartment n x n: wet-pair beta x psi, m^3/s
  std::vector<std::vector<double>> psi;   // per compartment n x n: the efficiency used
  std::vector<std::vector<double>> beta_wet;  // per compartment n x n: beta of the wet pairs (C_wet V / NN)
  std::vector<std::vector<double>> beta_rel_err;  // per compartment n x n: beta's relative statistical error (counting_error)
  std::vector<std::vector<double>> events;        // per compartment n x n: the impacts beta counts (wet collisions x psi; i != j in both cells)
  std::vector<double> exchange;           // nc x nc, 1/s
  std::vector<double> spray_split;        // nc, sums to 1 (or empty: no spray in the window)
  std::vector<double> carrier_share;      // nc x n: the liquid-carrying shares the pairs were counted with (liquid_pairs; empty: the DEM's)
};

/// Relative standard error of a rate counted from `events` events in a window: 1/sqrt(events) (Poisson),
/// times the window's overdispersion batch_err / poisson_err of the pair's collision frequency where the
/// batch means exceed the Poisson error (correlated collisions, docs/coupling.md "Errors"); 0 for no events
/// (the rate is 0 and carries no error the counting can state).
double counting_error(double events, double batch_err, double poisson_err);

/// From a window: per compartment and class pair, beta_wet = C_wet V_c / <N_i N_j> (2 C V / <N_i(N_i-1)> on
/// the diagonal), psi from the pair's impact-speed histogram against critical_speed, with the pair's
/// viscosity and liquid layer the means of its two classes' (layer = external liquid volume / surface of
/// the class's pivot sphere), r from the pivots; beta_rel_err from the coalescing impacts counted,
/// wet_collisions x psi (counting_error). `speed_max` is the histograms' (coupling.speed_max).
/// `liquid_pairs`: beta_wet per pair of granules that carry liquid, for a PBM that applies it times its own
/// liquid-carrying shares g_i g_j (liquid-share) or between its liquid-carrying granules only (liquid).
/// With `carrier_share` (nc x n, row-major: the PBM's liquid-carrying share of each class in each
/// compartment at the window, carrier_share_of) the pairs are the PBM's, g_i g_j <N_i N_j>, so that the
/// PBM's rate at the window's state, beta g_i g_j N_i N_j, is the rate the DEM measured; a class the PBM
/// holds no carrier of takes the window's own share NL_mean / N_mean. Without it: <N^L_i N^L_j> (NNL_mean)
/// of the DEM's granules that carry liquid at all, bridges included (more than the PBM's, whose spray puts
/// each droplet on one granule: measured 4.5 x in class 0 of the quick WBA bed at 0.1 s, docs/performance.md
/// "Coupling", measurement 13). A window without NNL_mean (synthetic) falls back to NN_mean.
PbmKernels pbm_kernels(const WindowStats& w, const std::vector<double>& pivots, const CoalescenceParams& p, double speed_max,
                       bool liquid_pairs = false, const std::vector<double>* carrier_share = nullptr);

/// The liquid-carrying share of each class in each compartment of a solid x liquid PBM state N (layout
/// compartment x class x liquid class, as Network2D's): the numbers above the dry liquid class over all of
/// the class's, 0 for an empty class; nc x n: pbm::liquid_carrying_shares per compartment, the share
/// Network2D's aggregation applies (liquid-share).
std::vector<double> carrier_share_of(const std::vector<double>& N, std::size_t compartments, std::size_t classes, std::size_t liquid_classes);

/// The statistics' error a window reached, for its record: the impacts its kernels count over every
/// compartment and class pair (each unordered pair once) and the relative standard error of the rate they
/// sum to, sqrt(sum_q (E_q r_q)^2) / sum_q E_q with r_q the entry's counting_error (Poisson times the
/// pair's overdispersion); 0 impacts: error 0 (nothing coalesced, nothing to state).
struct KernelPrecision {
  double impacts = 0, relative_error = 0;
};
KernelPrecision kernel_precision(const PbmKernels& k);

/// The exchange a coupled PBM uses from a window, "balanced" (the default): the flux between compartments a
/// and b is the mean of the two directions' measured transitions, (t_ab + t_ba) / 2T, and each rate is that
/// flux over the source's window-mean population, so that the DEM's population split is a steady state of
/// the PBM's exchange. A short window's net transitions are noise and the zone's redefinition at its start
/// (measured: applied for 15 s of process time, the raw rates of 0.06 s windows emptied a compartment of the
/// quick WBA bed). nc x nc, 1/s; 0 where the source compartment was empty.
std::vector<double> balanced_exchange(const std::vector<double>& transitions, const std::vector<double>& population, double T);

/// The KernelUpdate of integrate_model: tabulated kernels per compartment, the exchange matrix, and the
/// spray rates (sprayed liquid volume rate, m^3/s, times the split; none when the split is empty).
pbm::KernelUpdate kernel_update(const PbmKernels& k, double sprayed_volume_rate);

}  // namespace granulate::coupling
