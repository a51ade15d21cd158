#include "granulate/dem/checkpoint.hpp"

#include <cstring>
#include <filesystem>
#include <fstream>
#include <stdexcept>

namespace granulate::dem {

namespace {
constexpr char kMagic[8] = {'G', 'R', 'N', 'L', 'C', 'K', 'P', 'T'};
constexpr std::uint32_t kVersion = 1;

class Out {
 public:
  explicit Out(std::ofstream& o) : o_(o) {}
  template <class T>
  void pod(const T& v) { o_.write(reinterpret_cast<const char*>(&v), sizeof(T)); }
  template <class T>
  void vec(const std::vector<T>& v) {
    pod<std::uint64_t>(v.size());
    if (!v.empty()) o_.write(reinterpret_cast<const char*>(v.data()), std::streamsize(v.size() * sizeof(T)));
  }

 private:
  std::ofstream& o_;
};

class In {
 public:
  In(std::ifstream& i, const std::string& path) : i_(i), path_(path) {}
  template <class T>
  void pod(T& v) {
    i_.read(reinterpret_cast<char*>(&v), sizeof(T));
    if (!i_) throw std::runtime_error(path_ + ": checkpoint is truncated");
  }
  template <class T>
  void vec(std::vector<T>& v) {
    std::uint64_t n = 0;
    pod(n);
    if (n > (1ull << 34)) throw std::runtime_error(path_ + ": checkpoint is damaged (absurd array size)");
    v.resize(n);
    if (n) i_.read(reinterpret_cast<char*>(v.data()), std::streamsize(n * sizeof(T)));
    if (!i_) throw std::runtime_error(path_ + ": checkpoint is truncated");
  }

 private:
  std::ifstream& i_;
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

void save_checkpoint(const std::string& path, const System& s, const RunCounters& rc, std::uint64_t config_hash) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream o(tmp, std::ios::binary | std::ios::trunc);
    if (!o) throw std::runtime_error(tmp + ": cannot write checkpoint");
    Out w(o);
    o.write(kMagic, 8);
    w.pod(kVersion);
    w.pod(config_hash);
    w.pod(s.time);
    w.pod(s.step_count);
    w.pod(s.removed);
    w.pod(s.next_id);
    w.pod(s.dt);
    w.pod(rc.outputs_written);
    w.pod(rc.checkpoints_written);
    const auto& p = s.p;
    w.vec(p.x); w.vec(p.v); w.vec(p.w); w.vec(p.f); w.vec(p.t);
    w.vec(p.r); w.vec(p.m); w.vec(p.inv_m); w.vec(p.inv_I);
    w.vec(p.mat); w.vec(p.id); w.vec(p.contacts);
    w.vec(s.list.history());
    w.vec(s.wall_hist.wall); w.vec(s.wall_hist.feature); w.vec(s.wall_hist.xi);
    o.write(kMagic, 8);  // trailer: a complete file ends with the magic again
    if (!o) throw std::runtime_error(tmp + ": error while writing checkpoint");
  }
  std::filesystem::rename(tmp, path);
}

void load_checkpoint(const std::string& path, System& s, RunCounters& rc, std::uint64_t config_hash) {
  std::ifstream i(path, std::ios::binary);
  if (!i) throw std::runtime_error(path + ": cannot open checkpoint");
  In r(i, path);
  char magic[8];
  i.read(magic, 8);
  if (!i || std::memcmp(magic, kMagic, 8) != 0) throw std::runtime_error(path + ": not a granulate checkpoint");
  std::uint32_t version = 0;
  r.pod(version);
  if (version != kVersion) throw std::runtime_error(path + ": checkpoint format version " + std::to_string(version) + " is not supported");
  std::uint64_t hash = 0;
  r.pod(hash);
  if (hash != config_hash)
    throw std::runtime_error(path + ": checkpoint was written for a different configuration (resolved configuration differs); "
                                    "resume with the configuration of the original run");
  r.pod(s.time);
  r.pod(s.step_count);
  r.pod(s.removed);
  r.pod(s.next_id);
  r.pod(s.dt);
  r.pod(rc.outputs_written);
  r.pod(rc.checkpoints_written);
  auto& p = s.p;
  r.vec(p.x); r.vec(p.v); r.vec(p.w); r.vec(p.f); r.vec(p.t);
  r.vec(p.r); r.vec(p.m); r.vec(p.inv_m); r.vec(p.inv_I);
  r.vec(p.mat); r.vec(p.id); r.vec(p.contacts);
  std::vector<PairList::HistoryEntry> h;
  r.vec(h);
  r.vec(s.wall_hist.wall); r.vec(s.wall_hist.feature); r.vec(s.wall_hist.xi);
  i.read(magic, 8);
  if (!i || std::memcmp(magic, kMagic, 8) != 0) throw std::runtime_error(path + ": checkpoint is truncated (no trailer)");
  const std::size_t n = p.x.size();
  if (p.v.size() != n || p.r.size() != n || p.id.size() != n || s.wall_hist.wall.size() != n * WallHistory::kSlots)
    throw std::runtime_error(path + ": checkpoint is inconsistent (array sizes differ)");
  s.list = PairList{};
  s.list.set_history(h);  // applied at the first list build
  for (auto& m : s.meshes) m.set_time(s.time);
  s.mark_initialized();
}

}  // namespace granulate::dem
