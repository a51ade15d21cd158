// The batched Hertz-Mindlin pair kernel (pair_batch.hpp). Branch-free: every lane computes both sides of
// each of pair_contact's branches and selects, so that GCC vectorises the loop. Two function attributes
// make that happen without changing any result:
//  - no-trapping-math lets the vectoriser evaluate divisions and square roots in lanes whose value is then
//    not selected (this code never traps on floating-point exceptions, so nothing observable changes);
//  - target_clones builds an AVX2 copy beside the baseline (SSE2) one and picks it at load time where the
//    CPU has AVX2 (4 lanes instead of 2). AVX2 brings no fused multiply-add (that is the separate FMA
//    flag), and the build contracts nothing (-std=c++20), so every lane rounds as the scalar code does.
// Measured: docs/performance.md "The pair kernel in batches".
#include "granulate/dem/pair_batch.hpp"

#include <cmath>

namespace granulate::dem {

__attribute__((target_clones("avx2", "default"), optimize("no-trapping-math"))) void hertz_batch(PairBatch& b, int n, double dt) {
  for (int l = 0; l < n; ++l) {
    const double ri = b.ri[l], rk = b.rk[l];
    const double rs = ri + rk;
    const double d2 = b.dx[l] * b.dx[l] + b.dy[l] * b.dy[l] + b.dz[l] * b.dz[l];
    const double dist = std::sqrt(d2);
    const double nx = b.dx[l] / dist, ny = b.dy[l] / dist, nz = b.dz[l] / dist;
    const double delta = rs - dist;
    const double rmin = rk < ri ? rk : ri;  // std::min(ri, rk)
    b.ov[l] = delta / rmin;
    // pair_contact
    const double si = -(ri - 0.5 * delta), sk = rk - 0.5 * delta;
    const double aix = nx * si, aiy = ny * si, aiz = nz * si;
    const double akx = nx * sk, aky = ny * sk, akz = nz * sk;
    const double c1x = b.wiy[l] * aiz - b.wiz[l] * aiy, c1y = b.wiz[l] * aix - b.wix[l] * aiz, c1z = b.wix[l] * aiy - b.wiy[l] * aix;
    const double c2x = b.wky[l] * akz - b.wkz[l] * aky, c2y = b.wkz[l] * akx - b.wkx[l] * akz, c2z = b.wkx[l] * aky - b.wky[l] * akx;
    const double vrx = b.vix[l] + c1x - b.vkx[l] - c2x, vry = b.viy[l] + c1y - b.vky[l] - c2y, vrz = b.viz[l] + c1z - b.vkz[l] - c2z;
    const double R = ri * rk / rs, m = b.mi[l] * b.mk[l] / (b.mi[l] + b.mk[l]);
    // contact_force<HertzMindlin>
    const double a = std::sqrt(R * delta);
    const double Sn = 2.0 * b.E[l] * a;
    const double St = 8.0 * b.G[l] * a;
    const double fn_el = (4.0 / 3.0) * b.E[l] * a * delta;
    const double cn = -2.0 * kSqrt5_6 * b.beta[l] * std::sqrt(Sn * m);
    const double kt = St;
    const double ct = -2.0 * kSqrt5_6 * b.beta[l] * std::sqrt(St * m);
    const double vn = vrx * nx + vry * ny + vrz * nz;
    b.approach[l] = -vn;  // (the contact event's approach speed, -(v_rel . n))
    const double fn = fn_el - cn * vn;
    const double vtx = vrx - nx * vn, vty = vry - ny * vn, vtz = vrz - nz * vn;
    double xx = b.sx[l], xy = b.sy[l], xz = b.sz[l];
    const double xl2 = xx * xx + xy * xy + xz * xz;
    const double xn = xx * nx + xy * ny + xz * nz;
    const double px = xx - nx * xn, py = xy - ny * xn, pz = xz - nz * xn;
    const double pl2 = px * px + py * py + pz * pz;
    const double sc = std::sqrt(xl2 / pl2);
    const bool keep = pl2 > 0;
    const double qx = keep ? px * sc : 0.0, qy = keep ? py * sc : 0.0, qz = keep ? pz * sc : 0.0;
    const bool turn = xl2 > 0;
    xx = turn ? qx : xx;
    xy = turn ? qy : xy;
    xz = turn ? qz : xz;
    xx += vtx * dt;
    xy += vty * dt;
    xz += vtz * dt;
    const double mkt = -kt;
    double ftx = xx * mkt - vtx * ct, fty = xy * mkt - vty * ct, ftz = xz * mkt - vtz * ct;
    const double ft_max = b.mus[l] * fn_el;
    const double ft2 = ftx * ftx + fty * fty + ftz * ftz;
    const bool slide = ft2 > ft_max * ft_max;
    const double cap = ft_max / std::sqrt(ft2);
    const double gx = ftx * cap, gy = fty * cap, gz = ftz * cap;
    ftx = slide ? gx : ftx;
    fty = slide ? gy : fty;
    ftz = slide ? gz : ftz;
    const double ikt = -1.0 / kt;
    b.sx[l] = slide ? ftx * ikt : xx;
    b.sy[l] = slide ? fty * ikt : xy;
    b.sz[l] = slide ? ftz * ikt : xz;
    const double Fx = nx * fn + ftx, Fy = ny * fn + fty, Fz = nz * fn + ftz;
    double tix = aiy * Fz - aiz * Fy, tiy = aiz * Fx - aix * Fz, tiz = aix * Fy - aiy * Fx;
    const double mFx = -Fx, mFy = -Fy, mFz = -Fz;
    double tkx = aky * mFz - akz * mFy, tky = akz * mFx - akx * mFz, tkz = akx * mFy - aky * mFx;
    // rolling resistance
    const double wrx = b.wix[l] - b.wkx[l], wry = b.wiy[l] - b.wky[l], wrz = b.wiz[l] - b.wkz[l];
    const double wn = std::sqrt(wrx * wrx + wry * wry + wrz * wrz);
    const double Mraw = b.mur[l] * fn_el;
    const double mcap = wn / (dt * (ri * b.iIi[l] + rk * b.iIk[l]));
    const double M = Mraw < mcap ? Mraw : mcap;
    const double hx = wrx / wn, hy = wry / wn, hz = wrz / wn;
    const bool roll = (b.mur[l] > 0) & (wn > 0);
    const double Mi = M * ri, Mk = M * rk;
    tix = roll ? tix - hx * Mi : tix;
    tiy = roll ? tiy - hy * Mi : tiy;
    tiz = roll ? tiz - hz * Mi : tiz;
    tkx = roll ? tkx + hx * Mk : tkx;
    tky = roll ? tky + hy * Mk : tky;
    tkz = roll ? tkz + hz * Mk : tkz;
    b.fx[l] = Fx; b.fy[l] = Fy; b.fz[l] = Fz;
    b.tix[l] = tix; b.tiy[l] = tiy; b.tiz[l] = tiz;
    b.tkx[l] = tkx; b.tky[l] = tky; b.tkz[l] = tkz;
  }
}

}  // namespace granulate::dem
