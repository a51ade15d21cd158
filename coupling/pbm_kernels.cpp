#include "granulate/coupling/pbm_kernels.hpp"

#include <stdexcept>
#include <string>

#include <algorithm>
#include <cmath>

#include "granulate/coupling/rates.hpp"
#include "granulate/pbm/liquid.hpp"

namespace granulate::coupling {

double critical_speed(const CoalescenceParams& p, double r_i, double r_j, double mu, double h) {
  if (!(h > p.asperity) || !(mu > 0)) return 0;
  const double rt = 2 * r_i * r_j / (r_i + r_j);
  const double st_crit = (1 + 1 / p.restitution) * std::log(h / p.asperity);
  return st_crit * 9 * mu / (8 * p.density * rt);
}

double fraction_below(const double* hist, std::size_t bins, double speed_max, double u_crit) {
  double total = 0, below = 0;
  const double width = speed_max / double(bins);
  for (std::size_t b = 0; b < bins; ++b) {
    total += hist[b];
    const double lo = double(b) * width;
    const double f = std::clamp((u_crit - lo) / width, 0.0, 1.0);
    below += f * hist[b];
  }
  return total > 0 ? below / total : 0.0;
}

double counting_error(double events, double batch_err, double poisson_err) {
  if (!(events > 0)) return 0.0;
  const double over = poisson_err > 0 && batch_err > poisson_err ? batch_err / poisson_err : 1.0;
  return over / std::sqrt(events);
}

std::vector<double> carrier_share_of(const std::vector<double>& N, std::size_t compartments, std::size_t classes, std::size_t liquid_classes) {
  if (N.size() != compartments * classes * liquid_classes)
    throw std::invalid_argument("carrier_share_of: a state of " + std::to_string(N.size()) + " numbers for " + std::to_string(compartments) + " x " +
                                std::to_string(classes) + " x " + std::to_string(liquid_classes) + " classes");
  std::vector<double> g(compartments * classes, 0.0);
  for (std::size_t c = 0; c < compartments; ++c)
    pbm::liquid_carrying_shares(N.data() + c * classes * liquid_classes, classes, liquid_classes, g.data() + c * classes);
  return g;
}

PbmKernels pbm_kernels(const WindowStats& w, const std::vector<double>& pivots, const CoalescenceParams& p, double speed_max,
                       bool liquid_pairs, const std::vector<double>* carrier_share) {
  PbmKernels out;
  const std::size_t n = pivots.size(), nn = n * n, nc = w.comp.size();
  out.classes = n;
  out.compartments = nc;
  std::vector<double> radius(n);
  for (std::size_t i = 0; i < n; ++i) radius[i] = std::cbrt(3 * pivots[i] / (4 * M_PI));
  const double T = w.end - w.start;
  for (std::size_t k = 0; k < nc; ++k) {
    const WindowStats::Compartment& c = w.comp[k];
    std::vector<double> beta(nn, 0.0), psi(nn, 0.0), bw(nn, 0.0), rel(nn, 0.0), ev(nn, 0.0);
    const bool wet = !c.C_wet.empty();
    // The pairs the rate is per: every pair of granules, or (liquid_pairs) those that both carry liquid,
    // the PBM's where its shares are given (g_i g_j <N_i N_j>), else the DEM's (NNL_mean).
    const bool shares = liquid_pairs && carrier_share && carrier_share->size() == nc * n && c.N_mean.size() == n;
    std::vector<double> own;
    if (shares) {
      std::vector<double> g(n);
      for (std::size_t i = 0; i < n; ++i) {
        g[i] = (*carrier_share)[k * n + i];
        if (!(g[i] > 0)) g[i] = c.N_mean[i] > 0 && c.NL_mean.size() == n ? std::clamp(c.NL_mean[i] / c.N_mean[i], 0.0, 1.0) : 0.0;
        out.carrier_share.push_back(g[i]);
      }
      own.resize(nn);
      for (std::size_t q = 0; q < nn; ++q) own[q] = g[q / n] * g[q % n] * c.NN_mean[q];
    }
    const std::vector<double>& pairs = shares ? own : liquid_pairs && c.NNL_mean.size() == nn ? c.NNL_mean : c.NN_mean;
    const std::size_t bins = n > 0 ? c.speed_hist.size() / nn : 0;
    for (std::size_t i = 0; i < n; ++i)
      for (std::size_t j = 0; j < n; ++j) {
        const std::size_t q = i * n + j;
        if (!wet) continue;  // a dry scene: no liquid, no coalescence
        bw[q] = aggregation_rate_constant(T > 0 ? c.wet_collisions[q] / T : 0.0, c.volume, pairs[q], i == j);
        // The pair's liquid: the means of its classes' over their wet granules (a wet pair is two granules
        // that carry external liquid: the dry granules of a class, in the mean over all of them, would thin
        // the layer of the pairs that collide wet by the class's wet share), viscosity and layer (external
        // liquid per wet granule spread over the pivot sphere's surface). Windows without the per-wet-granule
        // mean (synthetic ones) take the mean over all granules.
        const double mu = 0.5 * (c.viscosity_mean[i] + c.viscosity_mean[j]);
        const std::vector<double>& ext = c.liquid_external_wet.size() == n ? c.liquid_external_wet : c.liquid_external;
        auto layer = [&](std::size_t a) { return ext[a] / p.liquid_density / (4 * M_PI * radius[a] * radius[a]); };
        const double h = 0.5 * (layer(i) + layer(j));
        const double u = critical_speed(p, radius[i], radius[j], mu, h);
        psi[q] = bins > 0 ? fraction_below(&c.speed_hist[q * bins], bins, speed_max, u) : 0.0;
        beta[q] = bw[q] * psi[q];
        ev[q] = c.wet_collisions[q] * psi[q];
        rel[q] = counting_error(ev[q], c.C_err.empty() ? 0.0 : c.C_err[q], c.C_poisson_err.empty() ? 0.0 : c.C_poisson_err[q]);
      }
    out.beta.push_back(std::move(beta));
    out.psi.push_back(std::move(psi));
    out.beta_wet.push_back(std::move(bw));
    out.beta_rel_err.push_back(std::move(rel));
    out.events.push_back(std::move(ev));
  }
  out.exchange = w.exchange;
  out.spray_split = w.spray_split;
  return out;
}

KernelPrecision kernel_precision(const PbmKernels& k) {
  KernelPrecision p;
  const std::size_t n = k.classes;
  double var = 0;
  for (std::size_t c = 0; c < k.events.size() && c < k.beta_rel_err.size(); ++c)
    for (std::size_t i = 0; i < n; ++i)
      for (std::size_t j = i; j < n; ++j) {
        const std::size_t q = i * n + j;
        const double e = k.events[c][q];
        p.impacts += e;
        var += e * e * k.beta_rel_err[c][q] * k.beta_rel_err[c][q];
      }
  p.relative_error = p.impacts > 0 ? std::sqrt(var) / p.impacts : 0.0;
  return p;
}

std::vector<double> balanced_exchange(const std::vector<double>& transitions, const std::vector<double>& population, double T) {
  const std::size_t nc = population.size();
  if (transitions.size() != nc * nc) throw std::invalid_argument("balanced_exchange: transitions are not nc x nc");
  std::vector<double> e(nc * nc, 0.0);
  for (std::size_t a = 0; a < nc; ++a)
    for (std::size_t b = 0; b < nc; ++b)
      if (a != b && population[a] > 0 && T > 0) e[a * nc + b] = 0.5 * (transitions[a * nc + b] + transitions[b * nc + a]) / T / population[a];
  return e;
}

pbm::KernelUpdate kernel_update(const PbmKernels& k, double sprayed_volume_rate) {
  pbm::KernelUpdate u;
  for (std::size_t c = 0; c < k.compartments; ++c) {
    pbm::Kernel kern;
    kern.kind = pbm::KernelKind::Tabulated;
    kern.n = k.classes;
    kern.table = k.beta[c];
    u.kernels.emplace_back(c, std::move(kern));
  }
  if (k.exchange.size() == k.compartments * k.compartments && k.compartments > 1) {
    std::vector<std::vector<double>> ex(k.compartments, std::vector<double>(k.compartments, 0.0));
    for (std::size_t a = 0; a < k.compartments; ++a)
      for (std::size_t b = 0; b < k.compartments; ++b) ex[a][b] = a == b ? 0.0 : k.exchange[a * k.compartments + b];
    u.exchange = std::move(ex);
  }
  if (!k.spray_split.empty())
    for (std::size_t c = 0; c < k.compartments; ++c) u.spray_rates.emplace_back(c, sprayed_volume_rate * k.spray_split[c]);
  return u;
}

}  // namespace granulate::coupling
