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
// from u = v*, to a residual of `kTol` of the undamped step's (r0 = dt F_visc(v*)) in the preconditioner's
// norm.
//
// Layout: the unknowns live on the nodes (the particles with an acting damper); each node has a row of
// 64-byte records of its acting bridges (each bridge in both members' rows, its normal turned towards the
// member), so that an iteration's A d is one pass over the nodes streaming their rows and reading the
// partners' d. Deterministic: every pass writes its own node; a row runs in ascending bridge order (the
// incidence's); a bridge's force seen from its two members is negated exactly; the dot products sum the
// nodes' terms serially. Bit-identical across thread counts and through a checkpoint (nothing is kept
// between steps).
#include <algorithm>
#include <cmath>

#include <omp.h>

#include "granulate/dem/system.hpp"

namespace granulate::dem {

namespace {

constexpr double kTol = 1e-6;   // relative residual (preconditioned norm) at which the solve stops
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
  // The acting bridges and their members (the nodes), in ascending bridge and particle order.
  net_slot_.assign(np, -1);
  net_node_.clear();
  net_bq_.clear();
  for (std::size_t q = 0; q < nb; ++q) {
    const BridgeEval& e = eval_[q];
    bres_[q] = BridgeResult{};
    if (!(e.live && e.d.active)) continue;
    net_bq_.push_back(int(q));
    net_slot_[std::size_t(bridges[q].i)] = 0;
    if (bridges[q].j >= 0) net_slot_[std::size_t(bridges[q].j)] = 0;
  }
  for (std::size_t k = 0; k < np; ++k)
    if (net_slot_[k] == 0) {
      net_slot_[k] = int(net_node_.size());
      net_node_.push_back(int(k));
    }
  const std::size_t nn = net_node_.size(), na = net_bq_.size();
  if (na == 0) return;
  const bool par_b = na >= kMinParallel, par_n = nn >= kMinParallel;
  net_.resize(nn);
  net_d_.resize(nn);
  net_wall_.resize(nb);
  // The nodes' rows: each node's acting bridges in its incidence order (ascending bridge index), the
  // normal turned towards the node. A wall bridge's wall velocity (its surface velocity less the relative
  // one pass 1 measured) goes to net_wall_ at the bridge's index.
  net_off_.resize(nn + 1);
  net_off_[0] = 0;
  for (std::size_t s = 0; s < nn; ++s) {
    const std::size_t k = std::size_t(net_node_[s]);
    int c = 0;
    for (int e = inc_offset[k]; e < inc_offset[k + 1]; ++e) {
      const BridgeEval& ev = eval_[std::size_t(incidence[e] >> 1)];
      c += ev.live && ev.d.active;
    }
    net_off_[s + 1] = net_off_[s] + c;
  }
  net_e_.resize(std::size_t(net_off_[nn]));
#pragma omp parallel for schedule(static) if (par_n)
  for (std::size_t s = 0; s < nn; ++s) {
    const std::size_t k = std::size_t(net_node_[s]);
    NetNode& a = net_[s];
    const MemberLoad& L = mload_[k];  // (pass 2: the step's kick from the other forces)
    a.u = Vel6{p.v[k] + L.v, p.w[k] + L.w};
    a.m = p.m[k];
    a.I = 1.0 / p.inv_I[k];
    // The preconditioner's blocks m + dt sum_b C_b and I + dt sum_b c_t a_b^2 (1 - n n^T).
    Sym3 pv, pw;
    pv.add_diag(a.m);
    pw.add_diag(a.I);
    int o = net_off_[s];
    for (int e = inc_offset[k]; e < inc_offset[k + 1]; ++e) {
      const int code = incidence[e];
      const std::size_t q = std::size_t(code >> 1);
      const BridgeEval& ev = eval_[q];
      if (!(ev.live && ev.d.active)) continue;
      const Bridge& b = bridges[q];
      const bool second = code & 1;  // this node is the bridge's second member
      NetEdge& E = net_e_[std::size_t(o++)];
      E.other = second ? net_slot_[std::size_t(b.i)] : (b.j >= 0 ? net_slot_[std::size_t(b.j)] : -1);
      E.wall = b.j < 0 ? int(q) : -1;
      E.n = second ? -ev.nrm : ev.nrm;
      E.self = second ? ev.arm_j : ev.arm_i;
      E.partner = second ? ev.arm_i : ev.arm_j;
      E.cn = ev.d.cn;
      E.ct = ev.d.ct;
      if (b.j < 0) net_wall_[std::size_t(E.wall)] = p.v[k] + cross(p.w[k], ev.nrm * -ev.arm_i) - ev.vrel;
      pv.add_diag(dt * E.ct);
      pv.add_nn(dt * (E.cn - E.ct), E.n);
      pw.add_diag(dt * E.ct * E.self * E.self);
      pw.add_nn(-dt * E.ct * E.self * E.self, E.n);
    }
    const Sym3 iv = pv.inverse(), iw = pw.inverse();
    a.pv = {iv.xx, iv.yy, iv.zz, iv.xy, iv.xz, iv.yz};
    a.pw = {iw.xx, iw.yy, iw.zz, iw.xy, iw.xz, iw.yz};
  }
  auto pre = [](const std::array<double, 6>& s, const Vec3& v) {
    return Vec3{s[0] * v.x + s[3] * v.y + s[4] * v.z, s[3] * v.x + s[1] * v.y + s[5] * v.z, s[4] * v.x + s[5] * v.y + s[2] * v.z};
  };
  // One bridge's damper force on this member (and the tangential part, for the torque) from the members'
  // velocities X (self) and Y (partner; a wall: its velocity, or zero for a direction). Seen from the other
  // member the normal and both arms change sign, which negates every term exactly: the pair's forces are
  // equal and opposite to the last bit.
  auto edge_force = [](const NetEdge& E, const Vel6& X, const Vec3& yv, const Vec3& yw, Vec3& ft) {
    const Vec3 as = E.n * -E.self, ap = E.n * E.partner;
    const Vec3 r = (X.v + cross(X.w, as)) - (yv + cross(yw, ap));
    const double rn = dot(r, E.n);
    ft = (r - E.n * rn) * -E.ct;
    return E.n * (-E.cn * rn) + ft;
  };
  // Per node: the dampers' force and torque on it, its row in ascending bridge order, from the velocities
  // vel(o) of the nodes (the solution u with the walls' velocities, or a search direction without them:
  // the operator's homogeneous part).
  auto node_force = [&](std::size_t s, const Vel6& X, bool with_wall, auto&& vel, Vec3& F, Vec3& T) {
    F = T = Vec3{};
    for (int o = net_off_[s]; o < net_off_[s + 1]; ++o) {
      const NetEdge& E = net_e_[std::size_t(o)];
      Vec3 yv{}, yw{};
      if (E.other >= 0) {
        const Vel6 Y = vel(std::size_t(E.other));
        yv = Y.v;
        yw = Y.w;
      } else if (with_wall) {
        yv = net_wall_[std::size_t(E.wall)];
      }
      Vec3 ft;
      F += edge_force(E, X, yv, yw, ft);
      T += cross(E.n * -E.self, ft);
    }
  };
  // The iteration in one parallel region with two barriers an iteration (a libgomp barrier under
  // GOMP_SPINCOUNT=1000 sleeps and wakes: with a region and four barriers an iteration, 2 threads ran the
  // film at 8 x slower than one). The direction d = z + beta d_prev is formed where it is used (a node's
  // own and its partners', by the same expression: the same bits), into the other of two buffers; the dot
  // products go into two alternating arrays, each summed by every thread in node order after the barrier
  // that follows its pass (the same sum in every thread, so every thread takes the same branches; the
  // array it reads is not written again before the next barrier).
  net_d2_.resize(nn);
  net_dot_.resize(nn);
  net_dot2_.resize(nn);
  int it = 0;
  double rz_final = 0, stop_final = 0;
#pragma omp parallel if (par_n)
  {
    auto sum_of = [&](const std::vector<double>& x) {
      double sum = 0;
      for (std::size_t s = 0; s < nn; ++s) sum += x[s];
      return sum;
    };
    std::vector<double>& dot_a = net_dot_;
    std::vector<double>& dot_b = net_dot2_;
    // r0 = dt F_visc(v*) (the right side less A v*), z0 = P^-1 r0.
#pragma omp for schedule(static)
    for (std::size_t s = 0; s < nn; ++s) {
      NetNode& a = net_[s];
      Vec3 F, T;
      node_force(s, a.u, true, [&](std::size_t o) { return net_[o].u; }, F, T);
      a.r = Vel6{F * dt, T * dt};
      a.z = Vel6{pre(a.pv, a.r.v), pre(a.pw, a.r.w)};
      dot_b[s] = dot(a.r.v, a.z.v) + dot(a.r.w, a.z.w);
    }
    double rz = sum_of(dot_b), beta = 0;
    const double stop = kTol * kTol * rz;
    std::vector<Vel6>* prev = &net_d_;
    std::vector<Vel6>* cur = &net_d2_;
    int k = 0;
    while (rz > stop && k < kMaxIterations) {
      ++k;
      const bool first = k == 1;
      const std::vector<Vel6>& dp = *prev;
      auto dir = [&](std::size_t o) {
        const Vel6& z = net_[o].z;
        return first ? z : Vel6{z.v + dp[o].v * beta, z.w + dp[o].w * beta};
      };
      // d = z + beta d_prev; q = A d = M d - dt F_visc,hom(d); d . q.
      std::vector<Vel6>& dc = *cur;
#pragma omp for schedule(static)
      for (std::size_t s = 0; s < nn; ++s) {
        NetNode& a = net_[s];
        const Vel6 d = dir(s);
        dc[s] = d;
        Vec3 F, T;
        node_force(s, d, false, dir, F, T);
        a.q = Vel6{d.v * a.m - F * dt, d.w * a.I - T * dt};
        dot_a[s] = dot(d.v, a.q.v) + dot(d.w, a.q.w);
      }
      const double dq = sum_of(dot_a);
      if (!(dq > 0)) break;  // (round-off at convergence; every thread alike)
      const double alpha = rz / dq;
#pragma omp for schedule(static)
      for (std::size_t s = 0; s < nn; ++s) {
        NetNode& a = net_[s];
        const Vel6& d = dc[s];
        a.u.v += d.v * alpha;
        a.u.w += d.w * alpha;
        a.r.v -= a.q.v * alpha;
        a.r.w -= a.q.w * alpha;
        a.z = Vel6{pre(a.pv, a.r.v), pre(a.pw, a.r.w)};
        dot_b[s] = dot(a.r.v, a.z.v) + dot(a.r.w, a.z.w);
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
  // The dampers' forces at the solution, per bridge from its first member's row entry (bres_: the caller
  // adds the capillary forces).
#pragma omp parallel for schedule(static) if (par_b)
  for (std::size_t t = 0; t < na; ++t) {
    const std::size_t q = std::size_t(net_bq_[t]);
    const Bridge& b = bridges[q];
    const BridgeEval& ev = eval_[q];
    const std::size_t si = std::size_t(net_slot_[std::size_t(b.i)]);
    NetEdge E{b.j >= 0 ? net_slot_[std::size_t(b.j)] : -1, -1, ev.nrm, ev.arm_i, ev.arm_j, ev.d.cn, ev.d.ct};
    Vec3 yv{}, yw{};
    if (b.j >= 0) {
      yv = net_[std::size_t(E.other)].u.v;
      yw = net_[std::size_t(E.other)].u.w;
    } else {
      yv = net_wall_[q];
    }
    Vec3 ft;
    const Vec3 f = edge_force(E, net_[si].u, yv, yw, ft);
    bres_[q] = BridgeResult{f, cross(ev.nrm * -ev.arm_i, ft), b.j >= 0 ? cross(ev.nrm * ev.arm_j, -ft) : Vec3{}};
  }
}

}  // namespace granulate::dem
