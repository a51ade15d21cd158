// SPEC §7 diagnostics of the wet model (the data behind the thesis' figures 3.1-3.14).
#include <algorithm>
#include <cmath>

#include "granulate/dem/binder_solution.hpp"
#include "granulate/dem/system.hpp"

namespace granulate::dem {

void System::tally_api_collisions(CollisionTally& t) const {
  if (!wet.enabled) return;
  for (const ContactEvent& e : contact_events) {
    if (e.i < 0 || e.j < 0) continue;  // (none since remove_particles drops the events of removed particles)
    if (wet.kind(p.mat[std::size_t(e.i)]) != Kind::Api || wet.kind(p.mat[std::size_t(e.j)]) != Kind::Api) continue;
    ++t.api[wet.viscosity_class(std::size_t(e.i))];
    ++t.api[wet.viscosity_class(std::size_t(e.j))];
  }
}

WetDiagnostics System::wet_diagnostics(double bin_height, double bin_radius, const WetBalance& b, const CollisionTally& tally) const {
  WetDiagnostics d;
  const int nb = WetDiagnostics::kBins;
  d.mu_height.assign(nb, 0.0);
  d.mu_radius.assign(nb, 0.0);
  d.velocity_field.assign(std::size_t(nb) * nb * 3, 0.0);
  if (!wet.enabled) return d;
  const LiquidState& L = wet.L;
  // Bin extents: the bowl when given, else the API bounding box (from the axis z for radius).
  if (!(bin_height > 0) || !(bin_radius > 0)) {
    for (std::size_t i = 0; i < p.size(); ++i) {
      if (wet.kind(p.mat[i]) != Kind::Api) continue;
      bin_height = std::max(bin_height, p.x[i].z + p.r[i]);
      bin_radius = std::max(bin_radius, std::hypot(p.x[i].x, p.x[i].y) + p.r[i]);
    }
  }
  d.bin_height = bin_height;
  d.bin_radius = bin_radius;
  long long n_api = 0, cls_n[3] = {0, 0, 0};
  double mu_sum[3] = {0, 0, 0}, sp_sum[3] = {0, 0, 0};
  std::vector<double> h_sum(nb, 0.0), r_sum(nb, 0.0), vf_n(std::size_t(nb) * nb, 0.0);
  std::vector<long long> h_n(nb, 0), r_n(nb, 0);
  auto bin = [nb](double v, double ext) { return std::clamp(int(v / ext * nb), 0, nb - 1); };
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (wet.kind(p.mat[i]) != Kind::Api) continue;
    ++n_api;
    const double ext = L.ew[i] + L.eb[i];
    const double mu = ext > 0 ? binder::viscosity(L.eb[i] / ext) : 0.0;
    const int c = wet.viscosity_class(i);
    ++cls_n[c];
    mu_sum[c] += mu;
    sp_sum[c] += norm(p.v[i]);
    const double rad = std::hypot(p.x[i].x, p.x[i].y);
    const int bh = bin(p.x[i].z, bin_height), br = bin(rad, bin_radius);
    if (ext > 0) {
      h_sum[bh] += mu; ++h_n[bh];
      r_sum[br] += mu; ++r_n[br];
    }
    // Cylindrical velocity components about the vertical axis through the origin (the impeller axis).
    const Vec3 er = rad > 0 ? Vec3{p.x[i].x / rad, p.x[i].y / rad, 0} : Vec3{1, 0, 0};
    const Vec3 et{-er.y, er.x, 0};
    double* v = &d.velocity_field[(std::size_t(br) * nb + bh) * 3];
    v[0] += dot(p.v[i], er);
    v[1] += dot(p.v[i], et);
    v[2] += p.v[i].z;
    vf_n[std::size_t(br) * nb + bh] += 1;
  }
  for (std::size_t q = 0; q < vf_n.size(); ++q)
    if (vf_n[q] > 0)
      for (int k = 0; k < 3; ++k) d.velocity_field[q * 3 + k] /= vf_n[q];
  for (int k = 0; k < nb; ++k) {
    d.mu_height[k] = h_n[k] ? h_sum[k] / double(h_n[k]) : 0.0;
    d.mu_radius[k] = r_n[k] ? r_sum[k] / double(r_n[k]) : 0.0;
  }
  if (n_api > 0) {
    d.frac_high = double(cls_n[0]) / double(n_api);
    d.frac_low = double(cls_n[1]) / double(n_api);
    d.frac_dry = double(cls_n[2]) / double(n_api);
  }
  d.mu_high = cls_n[0] ? mu_sum[0] / double(cls_n[0]) : 0.0;
  d.mu_low = cls_n[1] ? mu_sum[1] / double(cls_n[1]) : 0.0;
  d.mu_all = cls_n[0] + cls_n[1] ? (mu_sum[0] + mu_sum[1]) / double(cls_n[0] + cls_n[1]) : 0.0;
  d.speed_high = cls_n[0] ? sp_sum[0] / double(cls_n[0]) : 0.0;
  d.speed_low = cls_n[1] ? sp_sum[1] / double(cls_n[1]) : 0.0;
  d.speed_dry = cls_n[2] ? sp_sum[2] / double(cls_n[2]) : 0.0;
  // Liquid content relative to the liquid sprayed (solution mass), from the balance's totals: only APIs hold
  // external and internal liquid (binder dissolves into its holder's liquid and stays dry).
  const double sprayed = b.water_sprayed + b.binder_sprayed;
  if (sprayed > 0) {
    d.liquid_external = (b.water_external + b.binder_external) / sprayed;
    d.liquid_internal = (b.water_internal + b.binder_internal) / sprayed;
    d.liquid_droplets = (b.water_droplets + b.binder_droplets) / sprayed;
    d.liquid_bridges = (b.water_bridges + b.binder_bridges) / sprayed;
  }
  d.undissolved_binder = wet.powder_initial > 0 ? b.binder_powder / wet.powder_initial : 0.0;
  double ca = 0, force = 0;
  long long ends = 0;  // bridge ends on particles: a particle pair's bridge pulls on both
  std::size_t live = 0;
  for (const Bridge& br : wet.bridges) {
    if (br.broken == kDead) continue;  // (a ruptured bridge's slot, awaiting the compaction)
    ++live;
    ca += br.ca;
    d.capillary_number_max = std::max(d.capillary_number_max, br.ca);
    const int e = br.j >= 0 ? 2 : 1;
    force += norm(br.fi) * e;
    ends += e;
  }
  d.capillary_number = live == 0 ? 0.0 : ca / double(live);
  if (n_api > 0) {
    d.bridge_force_per_api = force / double(n_api);
    d.bridges_per_api = double(ends) / double(n_api);
  }
  const double span = time - tally.since;
  if (span > 0) {
    d.collisions_high = double(tally.api[0]) / span;
    d.collisions_low = double(tally.api[1]) / span;
    d.collisions_dry = double(tally.api[2]) / span;
  }
  return d;
}

}  // namespace granulate::dem
