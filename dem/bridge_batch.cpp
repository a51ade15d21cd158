// The batched geometry and capillary force of particle-particle bridges (bridge_batch.hpp). The function
// attributes are pair_batch.cpp's, for the same reasons: no-trapping-math lets GCC vectorise a loop whose
// lanes clamp the gap by a select, target_clones adds an AVX2 copy (4 lanes, no FMA: nothing is
// contracted, every lane rounds as the scalar code does). Measured: docs/performance.md "Bridges in
// batches".
#include "granulate/dem/bridge_batch.hpp"

#include <cmath>

#include "granulate/dem/bridge.hpp"

namespace granulate::dem {

__attribute__((target_clones("avx2", "default"), optimize("no-trapping-math"))) void bridge_batch(BridgeBatch& b, int n, double cos_theta) {
  for (int l = 0; l < n; ++l) {
    const double ri = b.ri[l], rj = b.rj[l];
    // dist = norm(d), nrm = d / dist, S = dist - r_i - r_j
    const double dist = std::sqrt(b.dx[l] * b.dx[l] + b.dy[l] * b.dy[l] + b.dz[l] * b.dz[l]);
    const double nx = b.dx[l] / dist, ny = b.dy[l] / dist, nz = b.dz[l] / dist;
    const double S = dist - ri - rj;
    const double Rs = ri * rj / (ri + rj);  // bridge::reduced_radius
    b.ms[l] = b.mi[l] * b.mj[l] / (b.mi[l] + b.mj[l]);
    // arm_i = nrm * -(r_i + S/2), arm_j = nrm * (r_j + S/2); vrel = v_i + w_i x arm_i - v_j - w_j x arm_j
    const double si = -(ri + 0.5 * S), sj = rj + 0.5 * S;
    const double aix = nx * si, aiy = ny * si, aiz = nz * si;
    const double ajx = nx * sj, ajy = ny * sj, ajz = nz * sj;
    const double c1x = b.wiy[l] * aiz - b.wiz[l] * aiy, c1y = b.wiz[l] * aix - b.wix[l] * aiz, c1z = b.wix[l] * aiy - b.wiy[l] * aix;
    const double c2x = b.wjy[l] * ajz - b.wjz[l] * ajy, c2y = b.wjz[l] * ajx - b.wjx[l] * ajz, c2z = b.wjx[l] * ajy - b.wjy[l] * ajx;
    b.vrx[l] = b.vix[l] + c1x - b.vjx[l] - c2x;
    b.vry[l] = b.viy[l] + c1y - b.vjy[l] - c2y;
    b.vrz[l] = b.viz[l] + c1z - b.vjz[l] - c2z;
    // bridge::capillary_pp_cos: s = std::max(S, kMinGap), i.e. (S < kMinGap ? kMinGap : S)
    const double s = S < bridge::kMinGap ? bridge::kMinGap : S;
    b.fcap[l] = 4 * M_PI * Rs * b.gamma[l] * cos_theta * (1 - 1 / std::sqrt(1 + b.V[l] / (M_PI * Rs * s * s)));
    b.nx[l] = nx;
    b.ny[l] = ny;
    b.nz[l] = nz;
    b.S[l] = S;
    b.Rs[l] = Rs;
  }
}

}  // namespace granulate::dem
