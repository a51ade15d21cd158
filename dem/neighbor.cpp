#include "granulate/dem/neighbor.hpp"

#include "granulate/dem/thread_parts.hpp"

#include <algorithm>
#include <cmath>

#include <omp.h>

namespace granulate::dem {

void PairList::build(const std::vector<Vec3>& x, const std::vector<double>& r, double skin_, const std::uint8_t* no_pair) {
  skin = skin_;
  const std::size_t n = x.size();
  // The previous list goes to the old_* buffers (their storage is reused for the new list next build).
  std::swap(offset, old_offset_);
  std::swap(j, old_j_);
  std::swap(xi, old_xi_);
  std::swap(active, old_active_);
  const std::vector<int>& old_offset = old_offset_;
  const std::vector<int>& old_j = old_j_;
  const std::vector<Vec3>& old_xi = old_xi_;
  const std::vector<std::uint8_t>& old_active = old_active_;
  offset.assign(n + 1, 0);
  x_ref = x;
  r_ref = r;
  max_growth = 0;
  ++builds;
  if (n == 0) {
    j.clear();
    xi.clear();
    active.clear();
    build_incidence(0);
    return;
  }
  double rmax = 0;
  Vec3 lo = x[0], hi = x[0];
  for (std::size_t i = 0; i < n; ++i) {
    rmax = std::max(rmax, r[i]);
    lo = {std::min(lo.x, x[i].x), std::min(lo.y, x[i].y), std::min(lo.z, x[i].z)};
    hi = {std::max(hi.x, x[i].x), std::max(hi.y, x[i].y), std::max(hi.z, x[i].z)};
  }
  double cell = 2 * rmax + skin;
  const Vec3 ext = hi - lo;
  // Bound the grid size when a few particles are far apart (cells only need to be >= the cut-off).
  while ((ext.x / cell + 1) * (ext.y / cell + 1) * (ext.z / cell + 1) > 8.0 * n + 1000) cell *= 1.5;
  const int nx = int(ext.x / cell) + 1, ny = int(ext.y / cell) + 1, nz = int(ext.z / cell) + 1;
  const std::size_t ncell = std::size_t(nx) * ny * nz;
  // Scratch kept between builds (no allocation per build once sized).
  cid_.resize(n);
  sorted_.resize(n);
  xs_.resize(n);
  rs_.resize(n);
  start_.assign(ncell + 1, 0);
  for (std::size_t i = 0; i < n; ++i) {
    const int cx = std::min(nx - 1, int((x[i].x - lo.x) / cell)), cy = std::min(ny - 1, int((x[i].y - lo.y) / cell)),
              cz = std::min(nz - 1, int((x[i].z - lo.z) / cell));
    cid_[i] = int((std::size_t(cz) * ny + cy) * nx + cx);
    ++start_[cid_[i] + 1];
  }
  for (std::size_t c = 0; c < ncell; ++c) start_[c + 1] += start_[c];
  fill_.assign(start_.begin(), start_.end() - 1);
  for (std::size_t i = 0; i < n; ++i) {  // ascending i within a cell
    const int q = fill_[cid_[i]]++;
    sorted_[q] = int(i);
    // Positions and radii in cell order: the search below reads each neighbour cell as one contiguous run.
    xs_[q] = x[i];
    rs_[q] = r[i];
  }

  // Each thread fills the partner lists of a contiguous block of particles; blocks are concatenated in order,
  // so the list does not depend on the thread count. The blocks follow the team the runtime gives (it may
  // be smaller than asked for, e.g. with OMP_DYNAMIC), not the request.
  const int nthreads = n >= kMinParallel ? omp_get_max_threads() : 1;
  if (int(part_j_.size()) < nthreads) {
    part_j_.resize(nthreads);
    part_count_.resize(nthreads);
  }
  int team = 1;
#pragma omp parallel num_threads(nthreads)
  {
    const int t = omp_get_thread_num(), T = omp_get_num_threads();
#pragma omp single nowait
    team = T;
    const std::size_t block_lo[2] = {n * std::size_t(t) / std::size_t(T), n * std::size_t(t + 1) / std::size_t(T)};
    // (borrowed: no two threads push to vector objects that share a cache line; thread_parts.hpp)
    Borrowed<std::vector<int>> bj(part_j_[t]), bc(part_count_[t]);
    std::vector<int>& pj = bj.get();
    std::vector<int>& pc = bc.get();
    pj.clear();
    pc.clear();
    std::vector<int> cand;  // (one per thread and build: its capacity is kept from particle to particle)
    for (std::size_t i = block_lo[0]; i < block_lo[1]; ++i) {
      const int c = cid_[i];
      const int cx = c % nx, cy = (c / nx) % ny, cz = c / (nx * ny);
      const Vec3 xi_ = x[i];
      const double ri = r[i];
      const bool npi = no_pair && no_pair[i];
      // The cells cx-1 .. cx+1 of one row are consecutive, so their particles are one run of sorted_.
      const int x0 = std::max(cx - 1, 0), x1 = std::min(cx + 1, nx - 1);
      int run_lo[9], run_hi[9], runs = 0, scanned = 0;
      for (int dz = -1; dz <= 1; ++dz) {
        const int z = cz + dz;
        if (z < 0 || z >= nz) continue;
        for (int dy = -1; dy <= 1; ++dy) {
          const int y = cy + dy;
          if (y < 0 || y >= ny) continue;
          const std::size_t row = (std::size_t(z) * ny + y) * nx;
          run_lo[runs] = start_[row + x0];
          run_hi[runs] = start_[row + x1 + 1];
          scanned += run_hi[runs] - run_lo[runs];
          ++runs;
        }
      }
      // Every scanned particle is written and the count advanced only for a pair: no branch on the
      // outcome (k > i and the distance test each go either way for about half the scanned particles;
      // their mispredictions were a third of the build, docs/performance.md "Branch-free scans").
      if (cand.size() < std::size_t(scanned)) cand.resize(std::size_t(scanned));
      int* out = cand.data();
      int cnt = 0;
      const int self = int(i);
      for (int u = 0; u < runs; ++u)
        for (int q = run_lo[u]; q < run_hi[u]; ++q) {
          const int k = sorted_[q];
          const double cut = ri + rs_[q] + skin;
          bool take = (k > self) & (norm2(xi_ - xs_[q]) < cut * cut);
          if (npi) take = take & !no_pair[k];
          out[cnt] = k;
          cnt += take;
        }
      std::sort(out, out + cnt);
      pc.push_back(cnt);
      pj.insert(pj.end(), out, out + cnt);
    }
  }
  // The blocks' offsets (O(n)), then each block copied into j and its pairs' springs and flags cleared by
  // one thread each: these were serial passes over every pair, a tenth of a build at two threads. resize,
  // not assign: the storage of the list before is reused, and only what it grew by is zero-filled.
  if (part_base_.size() < std::size_t(team) + 1) part_base_.resize(std::size_t(team) + 1);
  std::size_t total = 0, i = 0;
  for (int t = 0; t < team; ++t) {
    part_base_[t] = total;
    total += part_j_[t].size();
    for (int cnt : part_count_[t]) {
      offset[i + 1] = offset[i] + cnt;
      ++i;
    }
  }
  j.resize(total);
  xi.resize(total);
  active.resize(total);
#pragma omp parallel for schedule(static, 1) num_threads(team) if (team > 1)
  for (int t = 0; t < team; ++t) {
    const std::size_t b = part_base_[t], e = b + part_j_[t].size();
    std::copy(part_j_[t].begin(), part_j_[t].end(), j.begin() + std::ptrdiff_t(b));
    std::fill(xi.begin() + std::ptrdiff_t(b), xi.begin() + std::ptrdiff_t(e), Vec3{});
    std::fill(active.begin() + std::ptrdiff_t(b), active.begin() + std::ptrdiff_t(e), std::uint8_t(0));
  }
  // A pair with a stored spring was in contact: it is flagged too, so that the force pass clears the spring
  // if the contact has just ended (the pass only clears flagged pairs). carry_history flags as it carries.
  if (has_pending_) {
    set_history(pending_);
    pending_.clear();
    has_pending_ = false;
    for (std::size_t q = 0; q < j.size(); ++q)
      if (norm2(xi[q]) > 0) active[q] = 1;
  } else if (old_offset.size() >= 2 && old_offset.size() <= n + 1) {  // same particles, maybe some appended
    carry_history(old_offset, old_j, old_xi, old_active);
  }
  // Per-pair results are written by the force pass before they are read (only for pairs in contact), so
  // they need no clearing here; resize keeps the old storage.
  res.resize(j.size());
  build_incidence(n);
}

void PairList::carry_history(const std::vector<int>& old_offset, const std::vector<int>& old_j, const std::vector<Vec3>& old_xi,
                             const std::vector<std::uint8_t>& old_active) {
  const bool flags = old_active.size() == old_j.size();
  const std::size_t n = old_offset.size() - 1;  // particles appended since have no history
#pragma omp parallel for schedule(static) if (n >= kMinParallel)
  for (std::size_t i = 0; i < n; ++i) {
    int a = old_offset[i], b = offset[i];
    const int ae = old_offset[i + 1], be = offset[i + 1];
    while (a < ae && b < be) {  // both sorted by partner
      if (old_j[a] == j[b]) {
        xi[b] = old_xi[a];
        active[b] = (flags && old_active[a]) || norm2(old_xi[a]) > 0 ? 1 : 0;
        ++a;
        ++b;
      }
      else if (old_j[a] < j[b]) ++a;  // pair left the list: it was not in contact (history zero)
      else ++b;
    }
  }
}

void PairList::build_incidence(std::size_t n) {
  // Particle k's entries: the pairs (i, k), i < k, in ascending i, then its own block (k, j) in ascending j
  // (ascending partner index). Each thread takes a contiguous block of i and counts, per particle, the pairs
  // of its block in which the particle is the second member; the blocks' counts, in block order, place
  // every entry where the serial fill in ascending i put it, so the incidence does not depend on the team.
  inc_offset.assign(n + 1, 0);
  incidence.resize(2 * j.size());
  const int nthreads = n >= kMinParallel ? omp_get_max_threads() : 1;
  if (int(inc_count_.size()) < nthreads) inc_count_.resize(std::size_t(nthreads));
#pragma omp parallel num_threads(nthreads)
  {
    const int t = omp_get_thread_num(), T = omp_get_num_threads();
    const std::size_t lo = n * std::size_t(t) / std::size_t(T), hi = n * std::size_t(t + 1) / std::size_t(T);
    std::vector<int>& cnt = inc_count_[std::size_t(t)];
    cnt.assign(n, 0);
    for (std::size_t i = lo; i < hi; ++i)
      for (int p = offset[i]; p < offset[i + 1]; ++p) ++cnt[std::size_t(j[p])];
#pragma omp barrier
#pragma omp for schedule(static)
    for (std::size_t k = 0; k < n; ++k) {
      int c = offset[k + 1] - offset[k];
      for (int u = 0; u < T; ++u) c += inc_count_[std::size_t(u)][k];
      inc_offset[k + 1] = c;
    }
#pragma omp single
    for (std::size_t k = 0; k < n; ++k) inc_offset[k + 1] += inc_offset[k];
    // (the single's barrier) Each block's first slot in every particle's second-member run.
#pragma omp for schedule(static)
    for (std::size_t k = 0; k < n; ++k) {
      int at = inc_offset[k];
      for (int u = 0; u < T; ++u) {
        const int c = inc_count_[std::size_t(u)][k];
        inc_count_[std::size_t(u)][k] = at;
        at += c;
      }
    }
    for (std::size_t i = lo; i < hi; ++i) {
      int own = inc_offset[i + 1] - (offset[i + 1] - offset[i]);
      for (int p = offset[i]; p < offset[i + 1]; ++p) {
        incidence[std::size_t(own++)] = p << 1;
        incidence[std::size_t(cnt[std::size_t(j[p])]++)] = (p << 1) | 1;
      }
    }
  }
}

bool PairList::needs_rebuild(const std::vector<Vec3>& x) const {
  if (x.size() != x_ref.size()) return true;
  const double lim = rebuild_room();
  if (!(lim > 0)) return true;
  const double lim2 = lim * lim;
  bool need = false;
  const std::size_t n = x.size();
#pragma omp parallel for schedule(static) reduction(|| : need) if (n >= kMinParallel)
  for (std::size_t i = 0; i < n; ++i)
    if (norm2(x[i] - x_ref[i]) > lim2) need = true;
  return need;
}

std::vector<PairList::HistoryEntry> PairList::history() const {
  std::vector<HistoryEntry> h;
  if (has_pending_) return pending_;
  for (std::size_t i = 0; i + 1 < offset.size(); ++i)
    for (int p = offset[i]; p < offset[i + 1]; ++p)
      if (norm2(xi[p]) > 0 || (p < int(active.size()) && active[p])) {
        HistoryEntry e;
        e.i = int(i);
        e.j = j[p];
        e.xi = xi[p];
        e.in_contact = p < int(active.size()) && active[p] ? 1 : 0;
        h.push_back(e);
      }
  return h;
}

void PairList::set_history(const std::vector<HistoryEntry>& h) {
  if (offset.empty()) {  // not built yet: keep for the first build
    pending_ = h;
    has_pending_ = true;
    return;
  }
  for (const auto& e : h) {
    if (e.i < 0 || std::size_t(e.i) + 1 >= offset.size()) continue;
    auto b = j.begin() + offset[e.i], en = j.begin() + offset[e.i + 1];
    auto it = std::lower_bound(b, en, e.j);
    if (it != en && *it == e.j) {
      xi[it - j.begin()] = e.xi;
      if (e.in_contact && active.size() == j.size()) active[it - j.begin()] = 1;
    }
  }
}

void PairList::remap(const std::vector<int>& map) {
  std::vector<HistoryEntry> h = history();
  std::vector<HistoryEntry> out;
  for (auto e : h) {
    const int a = map[e.i], b = map[e.j];
    if (a < 0 || b < 0) continue;
    HistoryEntry m = e;
    m.i = std::min(a, b);
    m.j = std::max(a, b);
    // The spring is i's displacement against j: a pair whose members change places (a permutation,
    // System::reorder_particles; compaction keeps a < b) keeps it from the other side.
    if (a > b) m.xi = -e.xi;
    out.push_back(m);
  }
  offset.clear();
  j.clear();
  xi.clear();
  x_ref.clear();
  r_ref.clear();
  pending_ = std::move(out);
  has_pending_ = true;
}

}  // namespace granulate::dem
