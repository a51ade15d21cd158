#include "granulate/dem/checkpoint.hpp"

#include <array>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "granulate/errors.hpp"

namespace granulate::dem {

namespace {
constexpr char kMagic[8] = {'G', 'R', 'N', 'L', 'C', 'K', 'P', 'T'};
constexpr std::uint32_t kVersion = 10;  // 4: wet model state; 5: payload length and CRC-32C; 6: snapshot counter, pair contact flags, collision tally of the run; 7: liquid set by a coupled PBM, nozzle schedule, impeller speed changes; 8: the dampers' scale count; 9: the droplets' kick widths; 10: bridges may be dead slots (Bridge::broken == kDead)

// CRC-32C (Castagnoli, reflected polynomial 0x82F63B78), table-driven: every bit flip in the payload and
// every burst up to 32 bits is detected.
std::uint32_t crc32c(const char* data, std::size_t n) {
  static const auto table = [] {
    std::array<std::uint32_t, 256> t{};
    for (std::uint32_t i = 0; i < 256; ++i) {
      std::uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? (c >> 1) ^ 0x82F63B78u : c >> 1;
      t[i] = c;
    }
    return t;
  }();
  std::uint32_t c = 0xFFFFFFFFu;
  for (std::size_t i = 0; i < n; ++i) c = table[(c ^ static_cast<unsigned char>(data[i])) & 0xFFu] ^ (c >> 8);
  return c ^ 0xFFFFFFFFu;
}

class Out {
 public:
  explicit Out(std::ostream& o) : o_(o) {}
  template <class T>
  void pod(const T& v) { o_.write(reinterpret_cast<const char*>(&v), sizeof(T)); }
  template <class T>
  void vec(const std::vector<T>& v) {
    pod<std::uint64_t>(v.size());
    if (!v.empty()) o_.write(reinterpret_cast<const char*>(v.data()), std::streamsize(v.size() * sizeof(T)));
  }

 private:
  std::ostream& o_;
};

class In {
 public:
  In(std::istream& i, const std::string& path) : i_(i), path_(path) {}
  template <class T>
  void pod(T& v) {
    i_.read(reinterpret_cast<char*>(&v), sizeof(T));
    if (!i_) throw InputError(path_ + ": checkpoint is truncated");
  }
  template <class T>
  void vec(std::vector<T>& v) {
    std::uint64_t n = 0;
    pod(n);
    if (n > (1ull << 34)) throw InputError(path_ + ": checkpoint is damaged (absurd array size)");
    v.resize(n);
    if (n) i_.read(reinterpret_cast<char*>(v.data()), std::streamsize(n * sizeof(T)));
    if (!i_) throw InputError(path_ + ": checkpoint is truncated");
  }

 private:
  std::istream& i_;
  std::string path_;
};
}  // namespace

std::uint64_t fnv1a(const std::string& text) {
  std::uint64_t h = 1469598103934665603ull;
  for (unsigned char c : text) {
    h ^= c;
    h *= 1099511628211ull;
  }
  return h;
}

inline void rng_state(Out& o, const std::mt19937_64& g) {
  std::ostringstream os;
  os << g;
  const std::string t = os.str();
  o.vec(std::vector<char>(t.begin(), t.end()));
}
inline void rng_state(In& i, std::mt19937_64& g) {
  std::vector<char> v;
  i.vec(v);
  std::istringstream is(std::string(v.begin(), v.end()));
  is >> g;
}

/// The checkpoint's fields, in file order: one list for writing (Out, const system) and reading (In).
template <class IO, class Sys, class Counters, class History>
void state_fields(IO& io, Sys& s, Counters& rc, History& history) {
  io.pod(s.time);
  io.pod(s.step_count);
  io.pod(s.removed);
  io.pod(s.next_id);
  io.pod(s.dt);
  io.pod(rc.outputs_written);
  io.pod(rc.checkpoints_written);
  io.pod(rc.snapshots_written);
  s.p.fields([&](const FieldInfo&, auto& a) { io.vec(a); });
  io.vec(history);
  io.vec(s.wall_hist.wall); io.vec(s.wall_hist.feature); io.vec(s.wall_hist.xi); io.vec(s.wall_hist.force);
  io.vec(s.wall_hist.torque);
  // Wet model: liquid per particle, bridges, balances' counters, nozzles (their random streams as text).
  auto& w = s.wet;
  w.L.fields([&](const FieldInfo&, auto& a) { io.vec(a); });
  io.vec(w.bridges);
  io.pod(w.water_lost); io.pod(w.binder_lost); io.pod(w.binder_initial); io.pod(w.water_initial);
  io.pod(w.powder_initial); io.pod(w.water_coupled); io.pod(w.binder_coupled); io.pod(rc.collisions.api[0]); io.pod(rc.collisions.api[1]); io.pod(rc.collisions.api[2]); io.pod(rc.collisions.since);
  io.pod(w.absorbed); io.pod(w.bounced); io.pod(w.dissolved_particles); io.pod(w.bridges_formed); io.pod(w.bridges_ruptured); io.pod(w.implicit_limited); io.pod(w.damper_scaled);
  for (auto& m : s.meshes) { io.pod(m.omega); io.pod(m.speed_since); io.pod(m.speed_angle0); }
  for (auto& nz : w.nozzles) {
    io.pod(nz.inserted_mass); io.pod(nz.inserted); io.pod(nz.deferred); io.pod(nz.next_insert); io.pod(nz.start); io.pod(nz.stop);
    rng_state(io, nz.rng);
  }
}

// Layout (version 5 and later): magic, version (u32), configuration hash (u64), payload length (u64), payload (the
// state fields), CRC-32C of the payload (u32), magic. A file of any other length, or whose CRC differs, is
// refused: a flipped bit or trailing junk can never resume into different results.
void save_checkpoint(const std::string& path, const System& s, const RunCounters& rc, std::uint64_t config_hash) {
  std::ostringstream payload(std::ios::binary);
  {
    Out w(payload);
    const std::vector<PairList::HistoryEntry> h = s.list.history();
    state_fields(w, s, rc, h);
  }
  const std::string data = payload.str();
  const std::string tmp = path + ".tmp";
  {
    std::ofstream o(tmp, std::ios::binary | std::ios::trunc);
    if (!o) throw IoError(tmp + ": cannot write the checkpoint");
    Out w(o);
    o.write(kMagic, 8);
    w.pod(kVersion);
    w.pod(config_hash);
    w.pod(std::uint64_t(data.size()));
    o.write(data.data(), std::streamsize(data.size()));
    w.pod(crc32c(data.data(), data.size()));
    o.write(kMagic, 8);  // trailer: a complete file ends with the magic again
    o.flush();
    if (!o) {
      o.close();
      std::error_code ec;
      std::filesystem::remove(tmp, ec);  // never leave a partial file; the previous checkpoint stays
      throw IoError(tmp + ": error while writing the checkpoint (disk full?); the previous checkpoint is kept");
    }
  }
  std::filesystem::rename(tmp, path);
}

void load_checkpoint(const std::string& path, System& s, RunCounters& rc, std::uint64_t config_hash, std::uint64_t legacy_hash) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw InputError(path + ": cannot open checkpoint");
  const std::string file((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  constexpr std::size_t kHead = 8 + 4 + 8 + 8, kTail = 4 + 8;
  if (file.size() < 8 || std::memcmp(file.data(), kMagic, 8) != 0) throw InputError(path + ": not a granulate checkpoint");
  std::uint32_t version = 0;
  if (file.size() >= 12) std::memcpy(&version, file.data() + 8, 4);
  if (version != kVersion)
    throw InputError(path + ": checkpoint format version " + std::to_string(version) + " is not supported (this granulate writes version " +
                     std::to_string(kVersion) + (version < kVersion ? "; resume it with the granulate that wrote it, or start the run again" : "") + ")");
  if (file.size() < kHead + kTail) throw InputError(path + ": checkpoint is truncated");
  std::uint64_t hash = 0, len = 0;
  std::memcpy(&hash, file.data() + 12, 8);
  std::memcpy(&len, file.data() + 20, 8);
  if (len > file.size() - kHead - kTail) throw InputError(path + ": checkpoint is truncated (or its length field is damaged)");
  if (file.size() != kHead + len + kTail)
    throw InputError(path + ": checkpoint has " + std::to_string(file.size() - kHead - len - kTail) + " unexpected bytes after its end");
  std::uint32_t crc = 0;
  std::memcpy(&crc, file.data() + kHead + len, 4);
  if (std::memcmp(file.data() + kHead + len + 4, kMagic, 8) != 0) throw InputError(path + ": checkpoint is damaged (no trailer)");
  if (crc != crc32c(file.data() + kHead, len))
    throw InputError(path + ": checkpoint is damaged (CRC-32C of its data does not match); it cannot be resumed");
  if (hash != config_hash && !(legacy_hash != 0 && hash == legacy_hash)) {
    char ids[80];
    std::snprintf(ids, sizeof ids, " (checkpoint %016llx, this configuration %016llx)", (unsigned long long)hash, (unsigned long long)config_hash);
    throw InputError(path + ": checkpoint was written for a different configuration (resolved configuration differs" + std::string(ids) +
                     "); resume with the configuration of the original run");
  }
  std::istringstream i(file.substr(kHead, len), std::ios::binary);
  In r(i, path);
  std::vector<PairList::HistoryEntry> h;
  state_fields(r, s, rc, h);
  if (i.peek() != std::char_traits<char>::eof()) throw InputError(path + ": checkpoint is inconsistent (data left over)");
  const auto& p = s.p;
  const std::size_t n = p.x.size(), ns = n * WallHistory::kSlots;
  if (!p.consistent() || s.wall_hist.wall.size() != ns || s.wall_hist.feature.size() != ns || s.wall_hist.xi.size() != ns || s.wall_hist.force.size() != ns ||
      s.wall_hist.torque.size() != ns)
    throw InputError(path + ": checkpoint is inconsistent (array sizes differ)");
  for (int m : p.mat)
    if (m < 0 || std::size_t(m) >= s.materials.size()) throw InputError(path + ": checkpoint is inconsistent (material index)");
  if (s.wet.enabled && (s.wet.L.size() != n || !s.wet.L.consistent())) throw InputError(path + ": checkpoint is inconsistent (liquid state size)");
  for (const auto& b : s.wet.bridges)
    if (b.i < 0 || std::size_t(b.i) >= n || b.j >= int(n)) throw InputError(path + ": checkpoint is inconsistent (bridge index)");
  s.wet.incidence_stale = true;
  s.list = PairList{};
  s.list.set_history(h);  // applied at the first list build
  for (auto& m : s.meshes) m.set_time(s.time);
  s.fit_meshes_to_radii();  // a bed whose particles grew (a coupled run) needs the meshes' reach
  s.mark_initialized();
}

}  // namespace granulate::dem
