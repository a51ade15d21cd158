#pragma once
// One particle pair in contact, evaluated singly (pair_contact) or as a batch of Hertz-Mindlin contacts in
// structure-of-arrays form that the compiler vectorises (hertz_batch: the same operations in the same order
// per lane, hence the same bits; tests/test_contact_law.cpp compares them). The physics is contact_law.hpp's.
#include "granulate/dem/contact_law.hpp"

namespace granulate::dem {

/// One particle pair in contact (overlap delta > 0, unit normal nrm from k towards i): the contact force on
/// i (k receives its opposite), the torques on i and k and the relative velocity of the contact points,
/// with the pair's tangential spring advanced over dt (the pair pass and the droplets' sub-cycle).
template <class Law>
inline void pair_contact(const PairParams& pp, const Vec3& nrm, double delta, double ri, double rk, double mi, double mk,
                         const Vec3& vi, const Vec3& wi, const Vec3& vk, const Vec3& wk, double inv_Ii, double inv_Ik, double dt,
                         Vec3& spring, Vec3& fi, Vec3& ti, Vec3& tk, Vec3& vrel) {
  const double rs = ri + rk;
  const Vec3 arm_i = nrm * -(ri - 0.5 * delta), arm_k = nrm * (rk - 0.5 * delta);
  vrel = vi + cross(wi, arm_i) - vk - cross(wk, arm_k);
  const ContactForce cf = contact_force<Law>(pp, nrm, delta, vrel, ri * rk / rs, mi * mk / (mi + mk), dt, spring);
  ti = cross(arm_i, cf.force);
  tk = cross(arm_k, -cf.force);
  if (pp.mu_r > 0) {
    const Vec3 wrel = wi - wk;
    const double wn = norm(wrel);
    if (wn > 0) {
      const double M = rolling_moment(pp.mu_r, cf.fn_elastic, wn, dt, ri * inv_Ii, rk * inv_Ik);
      const Vec3 what = wrel / wn;
      ti -= what * (M * ri);
      tk += what * (M * rk);
    }
  }
  fi = cf.force;
}

/// A batch of Hertz-Mindlin pair contacts in structure-of-arrays form (inputs as pair_contact takes them,
/// the normal from the centre difference d = x_i - x_k; PairParams' E*, G*, beta, mu_s, mu_r per lane).
struct PairBatch {
  static constexpr int kB = 32;
  double dx[kB], dy[kB], dz[kB], ri[kB], rk[kB], mi[kB], mk[kB], iIi[kB], iIk[kB];
  double vix[kB], viy[kB], viz[kB], wix[kB], wiy[kB], wiz[kB], vkx[kB], vky[kB], vkz[kB], wkx[kB], wky[kB], wkz[kB];
  double sx[kB], sy[kB], sz[kB];  // tangential spring in, updated out
  double E[kB], G[kB], beta[kB], mus[kB], mur[kB];
  // out
  double fx[kB], fy[kB], fz[kB], tix[kB], tiy[kB], tiz[kB], tkx[kB], tky[kB], tkz[kB], ov[kB], approach[kB];
};

/// pair_contact<HertzMindlin> for lanes [0, n) of b (n <= kB): outputs force on i, torques on i and k, the
/// overlap over the smaller radius and the approach speed -(v_rel . n); the springs updated in place.
void hertz_batch(PairBatch& b, int n, double dt);

}  // namespace granulate::dem
