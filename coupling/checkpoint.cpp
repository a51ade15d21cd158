#include "granulate/coupling/checkpoint.hpp"

#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <type_traits>

#include "granulate/errors.hpp"

namespace granulate::coupling {

namespace {

constexpr char kMagic[8] = {'G', 'R', 'N', 'C', 'P', 'L', 'C', 'K'};
constexpr std::uint32_t kVersion = 2;  // 2: the penetration clock (last_dem_time, penetration_credit)

/// Binary archive of plain values and vectors (little-endian host layout: a checkpoint is read back on the
/// machine kind that wrote it, as the DEM's).
struct Out {
  std::string buf;
  template <class T>
  void pod(const T& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    buf.append(reinterpret_cast<const char*>(&v), sizeof v);
  }
  template <class T>
  void vec(const std::vector<T>& v) {
    pod(std::uint64_t(v.size()));
    if (!v.empty()) buf.append(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
  }
  void str(const std::string& s) {
    pod(std::uint64_t(s.size()));
    buf += s;
  }
};

struct In {
  const std::string& buf;
  std::size_t at = 0;
  std::string path;
  void need(std::size_t n) {
    if (at + n > buf.size()) throw InputError(path + ": the coupled checkpoint is truncated or damaged");
  }
  template <class T>
  void pod(T& v) {
    need(sizeof v);
    std::memcpy(&v, buf.data() + at, sizeof v);
    at += sizeof v;
  }
  template <class T>
  void vec(std::vector<T>& v) {
    std::uint64_t n = 0;
    pod(n);
    if (n > buf.size()) throw InputError(path + ": the coupled checkpoint is damaged (a length beyond the file)");
    need(std::size_t(n) * sizeof(T));
    v.resize(std::size_t(n));
    if (n) std::memcpy(v.data(), buf.data() + at, std::size_t(n) * sizeof(T));
    at += std::size_t(n) * sizeof(T);
  }
  void str(std::string& s) {
    std::uint64_t n = 0;
    pod(n);
    need(std::size_t(n));
    s.assign(buf.data() + at, std::size_t(n));
    at += std::size_t(n);
  }
};

template <class A, class C>
void fields(A& a, C& c) {
  a.pod(c.config_hash);
  a.pod(c.windows);
  auto& r = c.restart;
  a.pod(r.t); a.vec(r.y); a.pod(r.Nref); a.pod(r.Vref); a.pod(r.output_index); a.pod(r.outputs_done);
  a.vec(r.trigger_times);
  std::uint64_t nr = r.trigger_reasons.size();
  a.pod(nr);
  r.trigger_reasons.resize(std::size_t(nr));
  for (auto& s : r.trigger_reasons) a.str(s);
  for (long& s : r.stats) a.pod(s);
  auto& u = c.update;
  std::uint64_t nk = u.kernels.size();
  a.pod(nk);
  u.kernels.resize(std::size_t(nk));
  for (auto& [comp, k] : u.kernels) {
    a.pod(comp); a.pod(k.kind); a.pod(k.beta0); a.vec(k.table); a.pod(k.n);
  }
  std::uint8_t has_ex = u.exchange ? 1 : 0;
  a.pod(has_ex);
  if (has_ex) {
    if (!u.exchange) u.exchange.emplace();
    std::uint64_t ne = u.exchange->size();
    a.pod(ne);
    u.exchange->resize(std::size_t(ne));
    for (auto& row : *u.exchange) a.vec(row);
  }
  std::uint64_t ns = u.spray_rates.size();
  a.pod(ns);
  u.spray_rates.resize(std::size_t(ns));
  for (auto& [comp, rate] : u.spray_rates) { a.pod(comp); a.pod(rate); }
  a.vec(c.N0);
  a.pod(c.dem_wall); a.pod(c.wall);
  a.pod(c.source.residual); a.str(c.source.rng); a.vec(c.source.last_comp); a.vec(c.source.last_split); a.pod(c.source.rpm_now); a.pod(c.source.last_update); a.pod(c.source.last_dem_time); a.pod(c.source.penetration_credit);
}

}  // namespace

void save_coupled_checkpoint(const std::string& path, const CoupledCheckpoint& c) {
  Out o;
  o.buf.append(kMagic, 8);
  o.pod(kVersion);
  CoupledCheckpoint copy = c;  // fields() is shared with reading, which resizes
  fields(o, copy);
  o.buf.append(kMagic, 8);
  const std::string tmp = path + ".tmp";
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    if (!f) throw IoError(tmp + ": cannot write the coupled checkpoint");
    f.write(o.buf.data(), std::streamsize(o.buf.size()));
    f.flush();
    if (!f) {
      f.close();
      std::error_code ec;
      std::filesystem::remove(tmp, ec);
      throw IoError(tmp + ": error while writing the coupled checkpoint (disk full?); the previous checkpoint is kept");
    }
  }
  std::filesystem::rename(tmp, path);
}

CoupledCheckpoint load_coupled_checkpoint(const std::string& path, std::uint64_t expected_hash) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw InputError(path + ": no coupled checkpoint here (was the run started with this granulate, and did it reach its start window?)");
  const std::string buf((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  In in{buf, 0, path};
  if (buf.size() < 20 || std::memcmp(buf.data(), kMagic, 8) != 0 || std::memcmp(buf.data() + buf.size() - 8, kMagic, 8) != 0)
    throw InputError(path + ": not a coupled checkpoint, or damaged (its start or end marker is missing)");
  in.at = 8;
  std::uint32_t version = 0;
  in.pod(version);
  if (version != kVersion)
    throw InputError(path + ": coupled checkpoint version " + std::to_string(version) + " (this granulate reads version " + std::to_string(kVersion) + ")");
  CoupledCheckpoint c;
  fields(in, c);
  if (in.at + 8 != buf.size()) throw InputError(path + ": the coupled checkpoint is damaged (its length does not match its contents)");
  if (c.config_hash != expected_hash)
    throw InputError(path + ": written for another configuration (the couple, scene or PBM file changed since): resume with the files it was "
                     "started with, or start a new run");
  return c;
}

}  // namespace granulate::coupling
