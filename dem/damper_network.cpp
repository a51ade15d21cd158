// The viscous dampers of the whole bridged network solved together (liquid.viscous_solve: network;
// docs/wet.md "The dampers' network solve").
//
// Each bridge b between i and j (or i and a wall) damps the relative velocity r_b of its members' surface
// points: F_b = -C_b r_b, C_b = c_n n n^T + c_t (1 - n n^T) (kg/s, bridge.hpp). Over the kick dt the
// step's other forces give every particle its predicted velocity v* = v + dt F_other / m (and spin
// w* = w + dt T_other / I). Backward Euler on the dampers alone, with that kick, is the linear system
//
//     M u + dt sum_b B_b^T C_b B_b u = M v* + dt sum_(wall b) B_b^T C_b v_wall,b
//
// for the next half-step velocities and spins u (6 per particle; B_b maps them to r_b, the surface
// points at the arms r + S/2 along n). The matrix is symmetric positive definite for any dt and any c, so
// the solve is stable for any number of bridges on a particle; in steady motion of a pair it is exact
// (the fixed point u = F / c); a bridged cluster moving together feels no damping (C_b r_b = 0), where the
// pair loads' per-particle limit (wet::damper_limit) left part of the cluster's relative motion undamped
// at large steps (docs/performance.md "The hard case does not pass with the pair loads"). Solved by
// conjugate gradients with the particles' 3x3 diagonal blocks (translation, rotation) as preconditioner,
// from u = v*, to a residual of liquid.network_tolerance (default 1e-4; 1e-6 before: docs/performance.md
// "The network solve's tolerance") of the undamped step's (r0 = dt F_visc(v*)) in the preconditioner's norm.
//
// Layout: the unknowns live on the nodes (the particles with an acting damper); each acting bridge has a
// 64-byte record (its members' nodes, normal, arms, dampers) and each node a row of codes of its acting
// bridges (ascending bridge order). An iteration's A d is one pass over the nodes in per-thread blocks:
// a bridge is evaluated once, by its first member (the lower node), which leaves the second member's share
// (the force on the first member and the second's torque, 48 B) where it is in the same block; a bridge across
// two blocks is evaluated by both. Every term of a bridge's force seen from its second member's side
// (normal and arms turned) is the first side's negated exactly, so the second member's -f is the bits its
// own evaluation gives, and the sums do not depend on the blocks: the same bits at any thread count (the
// earlier form evaluated every bridge twice, once in each member's row). Deterministic: every pass writes
// its own node (a result: the bridge's first member, read only by its own thread); the dot products sum
// the nodes' terms serially. Bit-identical across thread counts and through a checkpoint (nothing is kept
// between steps).
#include <algorithm>
#include <cmath>

#include <omp.h>

#include "granulate/dem/system.hpp"

namespace granulate::dem {

namespace {

constexpr int kMaxIterations = 400;

/// Symmetric 3x3: a I + b n n^T summed over bridges, stored as its six entries.
struct Sym3 {
  double xx = 0, yy = 0, zz = 0, xy = 0, xz = 0, yz = 0;
  void add_diag(double a) { xx += a; yy += a; zz += a; }
  void add_nn(double b, const Vec3& n) {
    xx += b * n.x * n.x; yy += b * n.y * n.y; zz += b * n.z * n.z;
    xy += b * n.x * n.y; xz += b * n.x * n.z; yz += b * n.y * n.z;
  }
  Vec3 operator*(const Vec3& v) const {
    return {xx * v.x + xy * v.y + xz * v.z, xy * v.x + yy * v.y + yz * v.z, xz * v.x + yz * v.y + zz * v.z};
  }
  /// The inverse (of a positive definite matrix: the mass term keeps the determinant > 0).
  Sym3 inverse() const {
    const double cxx = yy * zz - yz * yz, cxy = xz * yz - xy * zz, cxz = xy * yz - xz * yy;
    const double det = xx * cxx + xy * cxy + xz * cxz, s = 1.0 / det;
    Sym3 r;
    r.xx = cxx * s; r.xy = cxy * s; r.xz = cxz * s;
    r.yy = (xx * zz - xz * xz) * s; r.yz = (xy * xz - xx * yz) * s; r.zz = (xx * yy - xy * xy) * s;
    return r;
  }
};

}  // namespace

void WetModel::damper_network(Particles& p, double dt) {
  const std::size_t nb = bridges.size(), np = p.size();
  // The acting bridges and their members (the nodes), in ascending bridge and particle order, and each
  // node's row length (its acting bridges, read from its incidence): counted per block of bridges and of
  // particles, the blocks' counts summed in block order, then each block numbered from its start. The
  // numbering is the serial one for any team (it was a serial pass over every bridge and particle, ~4 %
  // of the late WBA step at 2 threads). bres_ is written below for the acting bridges only; bridge_forces'
  // third pass reads it for no other.
  net_slot_.resize(np);
  net_t_.resize(nb);
  const std::size_t team_max = std::size_t(omp_get_max_threads()) + 1;
  net_blk_.assign(3 * team_max, 0);
  std::size_t na = 0, nn = 0;
#pragma omp parallel if (np >= kMinParallel || nb >= kMinParallel)
  {
    const std::size_t nt = std::size_t(omp_get_num_threads()), id = std::size_t(omp_get_thread_num());
    const std::size_t qlo = nb * id / nt, qhi = nb * (id + 1) / nt, klo = np * id / nt, khi = np * (id + 1) / nt;
    std::size_t* blk_b = net_blk_.data();                 // per block: acting bridges
    std::size_t* blk_n = net_blk_.data() + team_max;      // nodes
    std::size_t* blk_e = net_blk_.data() + 2 * team_max;  // row entries
    std::size_t c = 0;
    for (std::size_t q = qlo; q < qhi; ++q) c += net_act_[q];
    std::size_t m = 0, en = 0;
    for (std::size_t k = klo; k < khi; ++k) {
      int cnt = 0;
      for (int e = inc_offset[k]; e < inc_offset[k + 1]; ++e) cnt += net_act_[std::size_t(incidence[e] >> 1)];
      net_slot_[k] = cnt;  // (the row's length until the numbering below)
      m += cnt > 0;
      en += std::size_t(cnt);
    }
    blk_b[id + 1] = c;
    blk_n[id + 1] = m;
    blk_e[id + 1] = en;
#pragma omp barrier
#pragma omp single
    {
      for (std::size_t u = 0; u < nt; ++u) {
        blk_b[u + 1] += blk_b[u];
        blk_n[u + 1] += blk_n[u];
        blk_e[u + 1] += blk_e[u];
      }
      na = blk_b[nt];
      nn = blk_n[nt];
      net_bq_.resize(na);
      net_node_.resize(nn);
      net_off_.resize(nn + 1);
      net_off_[nn] = int(blk_e[nt]);
    }
    std::size_t t = blk_b[id];
    for (std::size_t q = qlo; q < qhi; ++q) {
      if (net_act_[q]) {
        net_bq_[t] = int(q);
        net_t_[q] = int(t++);
      } else {
        net_t_[q] = -1;
      }
    }
    std::size_t sn = blk_n[id], o = blk_e[id];
    for (std::size_t k = klo; k < khi; ++k) {
      const int cnt = net_slot_[k];
      if (cnt > 0) {
        net_node_[sn] = int(k);
        net_off_[sn] = int(o);
        o += std::size_t(cnt);
        net_slot_[k] = int(sn++);
      } else {
        net_slot_[k] = -1;
      }
    }
  }
  if (na == 0) return;
  const bool par_b = na >= kMinParallel, par_n = nn >= kMinParallel;
  net_.resize(nn);
  net_q_.resize(nn);
  net_mI_.resize(nn);
  net_d_.resize(nn);
  net_b_.resize(na);
  net_res_.resize(na);
  net_wall_.resize(na);
  // The acting bridges' records. A wall bridge's wall velocity (its surface velocity less the relative one
  // pass 1 measured) goes to net_wall_.
#pragma omp parallel for schedule(static) if (par_b)
  for (std::size_t t = 0; t < na; ++t) {
    const std::size_t q = std::size_t(net_bq_[t]);
    const Bridge& b = bridges[q];
    const BridgeEval& ev = eval_[q];
    const std::size_t i = std::size_t(b.i);
    net_b_[t] = NetBridge{net_slot_[i], b.j >= 0 ? net_slot_[std::size_t(b.j)] : -1, ev.nrm, ev.arm_i, ev.arm_j, ev.d.cn, ev.d.ct};
    if (b.j < 0) net_wall_[t] = p.v[i] + cross(p.w[i], ev.nrm * -ev.arm_i) - ev.vrel;
  }
  // The nodes' rows (their lengths and starts above): each node's acting bridges in its incidence order
  // (ascending bridge index).
  net_inc_.resize(std::size_t(net_off_[nn]));
#pragma omp parallel for schedule(static) if (par_n)
  for (std::size_t s = 0; s < nn; ++s) {
    const std::size_t k = std::size_t(net_node_[s]);
    NetNode& a = net_[s];
    const MemberLoad& L = mload_[k];  // (pass 2: the step's kick from the other forces)
    a.u = Vel6{p.v[k] + L.v, p.w[k] + L.w};
    NetInertia& mi = net_mI_[s];
    mi.m = p.m[k];
    mi.I = 1.0 / p.inv_I[k];
    // The preconditioner's blocks m + dt sum_b C_b and I + dt sum_b c_t a_b^2 (1 - n n^T), with each
    // bridge's normal turned towards this node and its arm.
    Sym3 pv, pw;
    pv.add_diag(mi.m);
    pw.add_diag(mi.I);
    int o = net_off_[s];
    for (int e = inc_offset[k]; e < inc_offset[k + 1]; ++e) {
      const int code = incidence[e];
      const std::size_t q = std::size_t(code >> 1);
      const int t = net_t_[q];
      if (t < 0) continue;
      const NetBridge& B = net_b_[std::size_t(t)];  // (its record, 64 B, not its evaluation's ~190)
      const bool second = code & 1;  // this node is the bridge's second member
      net_inc_[std::size_t(o++)] = 2 * t + int(second);
      const Vec3 n = second ? -B.n : B.n;
      const double self = second ? B.aj : B.ai, cn = B.cn, ct = B.ct;
      pv.add_diag(dt * ct);
      pv.add_nn(dt * (cn - ct), n);
      pw.add_diag(dt * ct * self * self);
      pw.add_nn(-dt * ct * self * self, n);
    }
    const Sym3 iv = pv.inverse(), iw = pw.inverse();
    a.pv = {iv.xx, iv.yy, iv.zz, iv.xy, iv.xz, iv.yz};
    a.pw = {iw.xx, iw.yy, iw.zz, iw.xy, iw.xz, iw.yz};
  }
  auto pre = [](const std::array<double, 6>& s, const Vec3& v) {
    return Vec3{s[0] * v.x + s[3] * v.y + s[4] * v.z, s[3] * v.x + s[1] * v.y + s[5] * v.z, s[4] * v.x + s[5] * v.y + s[2] * v.z};
  };
  // One bridge's dampers: the force on its first member and the torques on both, from the members'
  // velocities X (first) and Y (second; a wall: its velocity, or zero for a direction). Seen from the
  // second member the normal and both arms change sign, which negates every term exactly: its force is
  // -f to the last bit, its torque tj.
  auto bridge_force = [](const NetBridge& B, const Vel6& X, const Vec3& yv, const Vec3& yw) {
    const Vec3 as = B.n * -B.ai, ap = B.n * B.aj;
    const Vec3 r = (X.v + cross(X.w, as)) - (yv + cross(yw, ap));
    const double rn = dot(r, B.n);
    const Vec3 ft = (r - B.n * rn) * -B.ct;
    return NetResult{B.n * (-B.cn * rn) + ft, cross(B.n * -B.ai, ft), cross(B.n * B.aj, -ft)};
  };
  // Per node s of the block [lo, hi) a thread holds: the dampers' force and torque on it, its row in
  // ascending bridge order, from the velocities vel(o) of the nodes (X its own; the solution u with the
  // walls' velocities, or a search direction without them: the operator's homogeneous part). A bridge is
  // evaluated once, by its first member (the lower node: bridges keep i < j), which leaves the result for
  // its second member where that is in the same block; a bridge across two blocks is evaluated by both
  // (the second from the first member's side too: the same bits).
  auto node_force = [&](std::size_t s, std::size_t lo, std::size_t hi, const Vel6& X, bool with_wall, auto&& vel, Vec3& F, Vec3& T) {
    F = T = Vec3{};
    for (int o = net_off_[s]; o < net_off_[s + 1]; ++o) {
      const int code = net_inc_[std::size_t(o)];
      const std::size_t t = std::size_t(code >> 1);
      const NetBridge& B = net_b_[t];
      if (code & 1) {  // the second member: its first member's node is lower
        if (std::size_t(B.si) >= lo) {
          const NetShare& R = net_res_[t];
          F += -R.f;
          T += R.tj;
        } else {
          const NetResult R = bridge_force(B, vel(std::size_t(B.si)), X.v, X.w);
          F += -R.f;
          T += R.tj;
        }
      } else {
        Vec3 yv{}, yw{};
        if (B.sj >= 0) {
          const Vel6 Y = vel(std::size_t(B.sj));
          yv = Y.v;
          yw = Y.w;
        } else if (with_wall) {
          yv = net_wall_[t];
        }
        const NetResult R = bridge_force(B, X, yv, yw);
        if (B.sj >= 0 && std::size_t(B.sj) < hi) net_res_[t] = NetShare{R.f, R.tj};  // (read by this thread, later in this pass)
        F += R.f;
        T += R.ti;
      }
    }
  };
  // The iteration in one parallel region with two barriers an iteration (a libgomp barrier under
  // GOMP_SPINCOUNT=1000 sleeps and wakes: with a region and four barriers an iteration, 2 threads ran the
  // film at 8 x slower than one; a pass over the bridges before the nodes' pass, a third barrier, cost
  // more at 2 threads than evaluating each bridge once saved). The direction d = z + beta d_prev is formed
  // where it is used (a node's own and its partners', by the same expression: the same bits), into the
  // other of two buffers; the dot products go into two alternating arrays, each summed by every thread in
  // node order after the barrier that follows its pass (the same sum in every thread, so every thread
  // takes the same branches; the array it reads is not written again before the next barrier).
  net_d2_.resize(nn);
  net_z_.resize(nn);
  net_dot_.resize(nn);
  net_dot2_.resize(nn);
  int it = 0;
  double rz_final = 0, stop_final = 0;
#pragma omp parallel if (par_n)
  {
    // This thread's block of nodes (the node passes; the others are per node and take any schedule).
    const std::size_t nt = std::size_t(omp_get_num_threads()), id = std::size_t(omp_get_thread_num());
    const std::size_t lo = nn * id / nt, hi = nn * (id + 1) / nt;
    auto sum_of = [&](const std::vector<double>& x) {
      double sum = 0;
      for (std::size_t s = 0; s < nn; ++s) sum += x[s];
      return sum;
    };
    std::vector<double>& dot_a = net_dot_;
    std::vector<double>& dot_b = net_dot2_;
    // r0 = dt F_visc(v*) (the right side less A v*), z0 = P^-1 r0.
    for (std::size_t s = lo; s < hi; ++s) {
      NetNode& a = net_[s];
      Vec3 F, T;
      node_force(s, lo, hi, a.u, true, [&](std::size_t o) { return net_[o].u; }, F, T);
      a.r = Vel6{F * dt, T * dt};
      const Vel6 z{pre(a.pv, a.r.v), pre(a.pw, a.r.w)};
      net_z_[s] = z;
      dot_b[s] = dot(a.r.v, z.v) + dot(a.r.w, z.w);
    }
#pragma omp barrier
    double rz = sum_of(dot_b), beta = 0;
    const double stop = liq.network_tol * liq.network_tol * rz;
    std::vector<Vel6>* prev = &net_d_;
    std::vector<Vel6>* cur = &net_d2_;
    int k = 0;
    while (rz > stop && k < kMaxIterations) {
      ++k;
      const bool first = k == 1;
      const std::vector<Vel6>& dp = *prev;
      auto dir = [&](std::size_t o) {
        const Vel6& z = net_z_[o];
        return first ? z : Vel6{z.v + dp[o].v * beta, z.w + dp[o].w * beta};
      };
      // d = z + beta d_prev; q = A d = M d - dt F_visc,hom(d); d . q.
      std::vector<Vel6>& dc = *cur;
      for (std::size_t s = lo; s < hi; ++s) {
        const Vel6 d = dir(s);
        dc[s] = d;
        Vec3 F, T;
        node_force(s, lo, hi, d, false, dir, F, T);
        const NetInertia& mi = net_mI_[s];
        const Vel6 q{d.v * mi.m - F * dt, d.w * mi.I - T * dt};
        net_q_[s] = q;
        dot_a[s] = dot(d.v, q.v) + dot(d.w, q.w);
      }
#pragma omp barrier
      const double dq = sum_of(dot_a);
      if (!(dq > 0)) break;  // (round-off at convergence; every thread alike)
      const double alpha = rz / dq;
#pragma omp for schedule(static)
      for (std::size_t s = 0; s < nn; ++s) {
        NetNode& a = net_[s];
        const Vel6& d = dc[s];
        a.u.v += d.v * alpha;
        a.u.w += d.w * alpha;
        const Vel6& q = net_q_[s];
        a.r.v -= q.v * alpha;
        a.r.w -= q.w * alpha;
        const Vel6 z{pre(a.pv, a.r.v), pre(a.pw, a.r.w)};
        net_z_[s] = z;
        dot_b[s] = dot(a.r.v, z.v) + dot(a.r.w, z.w);
      }
      const double rz_new = sum_of(dot_b);
      beta = rz_new / rz;
      rz = rz_new;
      std::swap(prev, cur);
    }
#pragma omp single
    {
      it = k;
      rz_final = rz;
      stop_final = stop;
    }
  }
  const double rz = rz_final, stop = stop_final;
  network_iterations += it;
  ++network_solves;
  if (rz > stop) ++network_unconverged;
  network_max_iterations = std::max<long long>(network_max_iterations, it);
  // The dampers' forces at the solution, per bridge (bres_: the caller adds the capillary forces).
#pragma omp parallel for schedule(static) if (par_b)
  for (std::size_t t = 0; t < na; ++t) {
    const NetBridge& B = net_b_[t];
    const Vec3 yv = B.sj >= 0 ? net_[std::size_t(B.sj)].u.v : net_wall_[t];
    const Vec3 yw = B.sj >= 0 ? net_[std::size_t(B.sj)].u.w : Vec3{};
    const NetResult R = bridge_force(B, net_[std::size_t(B.si)].u, yv, yw);
    bres_[std::size_t(net_bq_[t])] = BridgeResult{R.f, R.ti, B.sj >= 0 ? R.tj : Vec3{}};
  }
}

}  // namespace granulate::dem
