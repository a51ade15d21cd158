// Closed-form checks of the pure contact functions (SPEC §2).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>

#include "granulate/dem/contact_law.hpp"
#include "granulate/dem/pair_batch.hpp"

#include "lcg.hpp"

using namespace granulate;
using namespace granulate::dem;

TEST(ContactLaw, MixingRulesMatchHandValues) {
  // Two identical materials: E* = E / (2 (1 - nu^2)), G* = E / (4 (2 - nu)(1 + nu)).
  const double G = 1e6, nu = 0.3, E = youngs_modulus(G, nu);
  EXPECT_DOUBLE_EQ(E, 2.6e6);
  EXPECT_NEAR(effective_youngs(E, nu, E, nu), E / (2 * (1 - nu * nu)), 1e-9 * E);
  EXPECT_NEAR(effective_shear(E, nu, E, nu), E / (4 * (2 - nu) * (1 + nu)), 1e-9 * E);
}

TEST(ContactLaw, DampingBetaLimits) {
  EXPECT_DOUBLE_EQ(damping_beta(1.0), 0.0);
  const double l = std::log(0.575);
  EXPECT_NEAR(damping_beta(0.575), l / std::sqrt(l * l + M_PI * M_PI), 1e-15);
  EXPECT_LT(damping_beta(0.3), damping_beta(0.9));
}

TEST(ContactLaw, RayleighTimeOfThesisDroplet) {
  // SPEC §2: the thesis step 2.70734e-6 s is ~25 % of the droplet Rayleigh time (r = 1 mm, rho = 1000,
  // G = 1e8 Pa, nu = 0.25): T_R = pi 1e-3 sqrt(1e-5) / (0.1631 * 0.25 + 0.8766) = 1.0829e-5 s.
  const double tr = rayleigh_time(1e-3, 1000, 1e8, 0.25);
  EXPECT_NEAR(tr, M_PI * 1e-3 * std::sqrt(1e-5) / (0.1631 * 0.25 + 0.8766), 1e-18);
  EXPECT_NEAR(2.70734e-6 / tr, 0.25, 0.001);
}

TEST(ContactLaw, HertzCoefficientsClosedForm) {
  const PairParams p = make_pair_params(1e8, 0.3, 1e8, 0.3, 0.5, 0.3, 0.0);
  const double R = 5e-4, m = 1e-5, d = 1e-6;
  const auto c = HertzMindlin::coefficients(p, d, R, m);
  EXPECT_NEAR(c.fn_elastic, 4.0 / 3.0 * p.E_star * std::sqrt(R) * std::pow(d, 1.5), 1e-12 * c.fn_elastic);
  const double Sn = 2 * p.E_star * std::sqrt(R * d), St = 8 * p.G_star * std::sqrt(R * d);
  EXPECT_NEAR(c.cn, -2 * std::sqrt(5.0 / 6.0) * p.beta * std::sqrt(Sn * m), 1e-12 * c.cn);
  EXPECT_NEAR(c.kt, St, 1e-12 * St);
}

TEST(ContactLaw, CoulombCapAndSpringRescale) {
  const PairParams p = make_pair_params(1e8, 0.3, 1e8, 0.3, 1.0, 0.2, 0.0);  // no damping
  Vec3 xi{};
  const Vec3 n{0, 0, 1};
  // Large tangential slip in one step: the force must sit exactly on the cone.
  const auto f = contact_force<HertzMindlin>(p, n, 1e-6, {1.0, 0, 0}, 5e-4, 1e-5, 1e-4, xi);
  EXPECT_TRUE(f.sliding);
  EXPECT_NEAR(std::hypot(f.force.x, f.force.y), 0.2 * f.fn_elastic, 1e-12 * f.fn);
  EXPECT_LT(f.force.x, 0);  // opposes the slip
  const auto c = HertzMindlin::coefficients(p, 1e-6, 5e-4, 1e-5);
  EXPECT_NEAR(norm(xi) * c.kt, 0.2 * f.fn_elastic, 1e-9 * f.fn);  // stored spring carries the capped force
}

TEST(ContactLaw, TangentialSpringRotatesWithContactPlane) {
  const PairParams p = make_pair_params(1e8, 0.3, 1e8, 0.3, 1.0, 10.0, 0.0);
  Vec3 xi{1e-7, 0, 0};
  const double a = 0.1;
  const Vec3 n{std::sin(a), 0, std::cos(a)};  // plane tilted: the old spring has a normal component
  contact_force<HertzMindlin>(p, n, 1e-6, {0, 0, 0}, 5e-4, 1e-5, 1e-4, xi);
  EXPECT_NEAR(dot(xi, n), 0.0, 1e-20);
  EXPECT_NEAR(norm(xi), 1e-7, 1e-20);  // length preserved
}

TEST(ContactLaw, RollingMomentGuard) {
  // Uncapped: mu_r |F_n|. Capped so that dt M (R_i/I_i + R_j/I_j) = |w_rel|.
  EXPECT_DOUBLE_EQ(rolling_moment(0.01, 2.0, 100.0, 1e-6, 10.0, 0.0), 0.02);
  const double M = rolling_moment(0.01, 2.0, 1e-4, 1e-3, 10.0, 5.0);
  EXPECT_LT(M, 0.02);
  EXPECT_NEAR(1e-3 * M * 15.0, 1e-4, 1e-18);
}

TEST(PairBatch, TheBatchedKernelGivesPairContactsBitsInEveryBranch) {
  // hertz_batch evaluates pair_contact<HertzMindlin> branch-free (and vectorised, AVX2 where the CPU has
  // it): every output must equal the scalar path's bits, over contacts that take each branch: springs zero
  // and not, turning and sliding or sticking, rolling friction off, spin difference zero, rolling capped.
  using namespace granulate::dem;
  using granulate::Vec3;
  granulate::test::Lcg u{99};
  auto vec = [&](double s) { return u.vec(s); };
  const PairParams a = make_pair_params(1e6, 0.3, 1e6, 0.3, 0.575, 0.176, 0.01);
  const PairParams b = make_pair_params(1e8, 0.25, 1e6, 0.3, 0.3, 0.5, 0.0);
  const double dt = 1e-5;
  int sliding = 0, sticking = 0, zero_spring = 0, capped = 0, rolled = 0, cases = 0;
  for (int round = 0; round < 200; ++round) {
    PairBatch bt;
    struct In {
      Vec3 d, vi, wi, vk, wk, spring;
      double ri, rk, mi, mk, iIi, iIk;
      PairParams pp;
    } in[PairBatch::kB];
    const int n = 1 + round % PairBatch::kB;
    for (int l = 0; l < n; ++l) {
      In& c = in[l];
      c.ri = 1e-3 + 2e-3 * u();
      c.rk = 1e-3 + 2e-3 * u();
      c.mi = 1557 * 4.0 / 3.0 * M_PI * c.ri * c.ri * c.ri;
      c.mk = 1210 * 4.0 / 3.0 * M_PI * c.rk * c.rk * c.rk;
      c.iIi = 1 / (0.4 * c.mi * c.ri * c.ri);
      c.iIk = 1 / (0.4 * c.mk * c.rk * c.rk);
      const Vec3 dir = granulate::normalized(vec(1.0));
      c.d = dir * ((c.ri + c.rk) * (1 - 0.2 * u()));
      c.vi = vec(2.0);
      c.vk = vec(2.0);
      c.wi = vec(300.0);
      c.wk = l % 7 == 0 ? c.wi : l % 3 == 0 ? c.wi + vec(0.05) : vec(300.0);  // none (the rolling branch skipped), a small one (capped)
      c.spring = l % 5 == 0 ? Vec3{} : vec(1e-4 * (l % 3 == 0 ? 10.0 : 0.01));
      c.pp = l % 4 == 0 ? b : a;
      bt.dx[l] = c.d.x; bt.dy[l] = c.d.y; bt.dz[l] = c.d.z;
      bt.ri[l] = c.ri; bt.rk[l] = c.rk; bt.mi[l] = c.mi; bt.mk[l] = c.mk; bt.iIi[l] = c.iIi; bt.iIk[l] = c.iIk;
      bt.vix[l] = c.vi.x; bt.viy[l] = c.vi.y; bt.viz[l] = c.vi.z; bt.wix[l] = c.wi.x; bt.wiy[l] = c.wi.y; bt.wiz[l] = c.wi.z;
      bt.vkx[l] = c.vk.x; bt.vky[l] = c.vk.y; bt.vkz[l] = c.vk.z; bt.wkx[l] = c.wk.x; bt.wky[l] = c.wk.y; bt.wkz[l] = c.wk.z;
      bt.sx[l] = c.spring.x; bt.sy[l] = c.spring.y; bt.sz[l] = c.spring.z;
      bt.E[l] = c.pp.E_star; bt.G[l] = c.pp.G_star; bt.beta[l] = c.pp.beta; bt.mus[l] = c.pp.mu_s; bt.mur[l] = c.pp.mu_r;
    }
    hertz_batch(bt, n, dt);
    auto same = [](double x, double y) { return std::memcmp(&x, &y, sizeof x) == 0; };
    for (int l = 0; l < n; ++l) {
      const In& c = in[l];
      const double dist = std::sqrt(norm2(c.d));
      const Vec3 nrm = c.d / dist;
      const double delta = c.ri + c.rk - dist;
      Vec3 spring = c.spring, fi, ti, tk, vrel;
      pair_contact<HertzMindlin>(c.pp, nrm, delta, c.ri, c.rk, c.mi, c.mk, c.vi, c.wi, c.vk, c.wk, c.iIi, c.iIk, dt, spring, fi, ti, tk, vrel);
      const double want[] = {fi.x, fi.y, fi.z, ti.x, ti.y, ti.z, tk.x, tk.y, tk.z, spring.x, spring.y, spring.z,
                             delta / std::min(c.ri, c.rk), -dot(vrel, nrm)};
      const double got[] = {bt.fx[l], bt.fy[l], bt.fz[l], bt.tix[l], bt.tiy[l], bt.tiz[l], bt.tkx[l], bt.tky[l], bt.tkz[l],
                            bt.sx[l], bt.sy[l], bt.sz[l], bt.ov[l], bt.approach[l]};
      for (int e = 0; e < 14; ++e) ASSERT_TRUE(same(want[e], got[e])) << "lane " << l << " of round " << round << ", output " << e << ": " << want[e] << " against " << got[e];
      // Which branches this contact took (the spring after a slide lies on the capped force).
      ++cases;
      if (norm2(c.spring) == 0) ++zero_spring;
      const ContactCoefficients cc = HertzMindlin::coefficients(c.pp, delta, c.ri * c.rk / (c.ri + c.rk), c.mi * c.mk / (c.mi + c.mk));
      if (norm(fi - nrm * dot(fi, nrm)) < c.pp.mu_s * cc.fn_elastic * (1 - 1e-12)) ++sticking;
      else ++sliding;
      if (c.pp.mu_r > 0 && !(c.wi == c.wk)) {
        ++rolled;
        const double wn = norm(c.wi - c.wk);
        if (wn / (dt * (c.ri * c.iIi + c.rk * c.iIk)) < c.pp.mu_r * cc.fn_elastic) ++capped;
      }
    }
  }
  std::printf("measured: %d contacts bit-identical: %d sliding, %d sticking, %d with a zero spring, %d rolling (%d capped)\n", cases, sliding,
              sticking, zero_spring, rolled, capped);
  EXPECT_GT(sliding, 100);
  EXPECT_GT(sticking, 100);
  EXPECT_GT(zero_spring, 100);
  EXPECT_GT(rolled, 100);
  EXPECT_GT(capped, 0);
}
