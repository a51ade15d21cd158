#include "granulate/dem/output.hpp"

#include <H5Cpp.h>

#include <algorithm>
#include <cmath>
#include <optional>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <type_traits>
#include <unordered_map>

#include "granulate/dem/binder_solution.hpp"
#include "granulate/errors.hpp"
#include "granulate/h5.hpp"
#include "granulate/outdir.hpp"
#include "granulate/version.hpp"

namespace granulate::dem {

namespace {

const char* kColumns[] = {"time", "step", "kinetic_energy", "rotational_energy", "mean_speed", "max_speed",
                          "particle_count", "pp_contacts", "pw_contacts", "removed_total", "max_overlap_ratio",
                          "impeller_torque", "impeller_power"};
constexpr int kNumColumns = sizeof(kColumns) / sizeof(kColumns[0]);
// Wet scenes add the water and binder balances (SPEC §5, kg) and the liquid event counters.
const char* kWetColumns[] = {"water_sprayed", "binder_sprayed", "water_external", "water_internal", "water_bridges", "water_droplets",
                             "water_lost", "binder_powder", "binder_external", "binder_internal", "binder_bridges", "binder_droplets",
                             "binder_lost", "water_balance_error", "binder_balance_error", "bridges", "droplets", "absorbed_total", "bounced_total", "dissolved_particles_total",
                             "bridges_formed_total", "bridges_ruptured_total", "viscous_implicit_limited_total",
                             // SPEC §7 diagnostics (docs/output.md)
                             "fraction_high_viscosity", "fraction_low_viscosity", "fraction_dry", "viscosity_high", "viscosity_low",
                             "viscosity_mean", "liquid_external_fraction", "liquid_internal_fraction", "liquid_droplets_fraction",
                             "liquid_bridges_fraction", "undissolved_binder_fraction", "speed_high", "speed_low", "speed_dry",
                             "capillary_number_mean", "capillary_number_max", "bridge_force_per_api", "bridges_per_api",
                             "collision_frequency_high", "collision_frequency_low", "collision_frequency_dry"};
const char* kProfiles[] = {"viscosity_vs_height", "viscosity_vs_radius", "velocity_field"};

template <class T>
const H5::PredType& h5type();
template <>
const H5::PredType& h5type<double>() { return H5::PredType::NATIVE_DOUBLE; }
template <>
const H5::PredType& h5type<int>() { return H5::PredType::NATIVE_INT; }
template <>
const H5::PredType& h5type<std::int64_t>() { return H5::PredType::NATIVE_INT64; }

template <class T>
void write_array(H5::Group& g, const std::string& name, const T* data, hsize_t rows, hsize_t cols) {
  hsize_t dims[2] = {rows, cols};
  H5::DataSpace sp(cols == 1 ? 1 : 2, dims);
  H5::DataSet ds = g.createDataSet(name, h5type<T>(), sp);
  if (rows > 0) ds.write(data, h5type<T>());
}
void write_vec3(H5::Group& g, const std::string& name, const std::vector<Vec3>& v) {
  static_assert(sizeof(Vec3) == 3 * sizeof(double));
  write_array<double>(g, name, v.empty() ? nullptr : &v[0].x, v.size(), 3);
}

std::string snap_name(long long k) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "s%06lld", k);
  return buf;
}

}  // namespace

RunWriter::RunWriter(const std::string& dir, const System& s, const std::string& resolved_config, bool resume, long long resume_step,
                     bool contacts)
    : dir_(dir), h5_path_(dir + "/run.h5"), xmf_path_(dir + "/run.xmf"), contacts_(contacts) {
  H5::Exception::dontPrint();
  columns_.assign(kColumns, kColumns + kNumColumns);
  wet_ = s.wet.enabled;
  if (s.wet.enabled) columns_.insert(columns_.end(), std::begin(kWetColumns), std::end(kWetColumns));
  for (const auto& m : s.meshes) {
    mesh_names_.push_back(m.name);
    mesh_vertices_.push_back((long long)m.mesh.vertices.size());
    mesh_triangles_.push_back((long long)m.mesh.triangles.size());
  }
  if (resume && std::filesystem::exists(h5_path_)) {
    file_ = std::make_unique<H5::H5File>(h5_path_, H5F_ACC_RDWR);
    truncate_after(resume_step);
    write_xdmf();
    return;
  }
  file_ = std::make_unique<H5::H5File>(h5_path_, H5F_ACC_TRUNC);
  H5::Group root = file_->openGroup("/");
  h5::attr(root, "format", std::string("granulate-dem-run"));
  h5::attr(root, "format_version", 1LL);
  h5::attr(root, "granulate_version", std::string(kVersion));
  h5::text(root, "config", resolved_config);  // a dataset: any size (docs/output.md)
  std::string names;
  for (const auto& m : s.materials) names += (names.empty() ? "" : ",") + m.name;
  h5::attr(root, "material_names", names);
  h5::attr(root, "timestep", s.dt);
  // Time series: one extendible 1-D dataset per column.
  H5::Group ts = file_->createGroup("/timeseries");
  for (const std::string& col : columns_) series_.push_back(h5::Series(ts, col, {}));
  if (wet_) {
    const hsize_t nb = WetDiagnostics::kBins;
    profiles_.push_back(h5::Series(ts, kProfiles[0], {nb}));
    profiles_.push_back(h5::Series(ts, kProfiles[1], {nb}));
    profiles_.push_back(h5::Series(ts, kProfiles[2], {nb, nb, 3}));
    H5::DataSet vf = ts.openDataSet(kProfiles[2]);
    h5::attr(vf, "axes", std::string("time, radius bin, height bin, (v_r, v_theta, v_z)"));
  }
  file_->createGroup("/snapshots");
  H5::Group meshes = file_->createGroup("/meshes");
  for (const auto& m : s.meshes) {
    H5::Group g = meshes.createGroup(m.name);
    write_vec3(g, "vertices_body", m.mesh.vertices);
    std::vector<int> tri;
    for (const auto& t : m.mesh.triangles) tri.insert(tri.end(), t.begin(), t.end());
    write_array<int>(g, "triangles", tri.data(), m.mesh.triangles.size(), 3);
    h5::attr(g, "rotating", (long long)m.rotating);
  }
  file_->flush(H5F_SCOPE_GLOBAL);
}

RunWriter::~RunWriter() {
  try {
    if (file_) {
      file_->flush(H5F_SCOPE_GLOBAL);
      file_->close();
    }
  } catch (...) {
  }
}

void RunWriter::truncate_after(long long step) {
  H5::Group ts = file_->openGroup("/timeseries");
  H5::DataSet steps = ts.openDataSet("step");
  hsize_t n = 0;
  steps.getSpace().getSimpleExtentDims(&n);
  std::vector<double> st(n);
  if (n) steps.read(st.data(), H5::PredType::NATIVE_DOUBLE);
  hsize_t keep = 0;
  while (keep < n && st[keep] <= double(step)) ++keep;
  for (const std::string& col : columns_) {
    series_.push_back(h5::Series::open(ts, col));
    series_.back().truncate(keep);
  }
  if (wet_)
    for (const char* pr : kProfiles) {
      profiles_.push_back(h5::Series::open(ts, pr));
      profiles_.back().truncate(keep);
    }
  nrows_ = (long long)keep;
  // Snapshots: keep those at or before the checkpoint.
  H5::Group sg = file_->openGroup("/snapshots");
  const hsize_t ng = sg.getNumObjs();
  std::vector<std::string> names;
  for (hsize_t i = 0; i < ng; ++i) names.push_back(sg.getObjnameByIdx(i));
  std::sort(names.begin(), names.end());
  for (const auto& nm : names) {
    H5::Group g = sg.openGroup(nm);
    long long sstep = 0;
    double t = 0;
    g.openAttribute("step").read(H5::PredType::NATIVE_LLONG, &sstep);
    g.openAttribute("time").read(H5::PredType::NATIVE_DOUBLE, &t);
    hsize_t np = 0, nc = 0;
    g.openDataSet("id").getSpace().getSimpleExtentDims(&np);
    const bool has_contacts = g.nameExists("contact_forces");
    if (has_contacts) g.openDataSet("contact_forces/pp_overlap").getSpace().getSimpleExtentDims(&nc);
    g.close();
    if (sstep > step) {
      sg.unlink(nm);
    } else {
      snaps_.push_back({nm, t, (long long)np, has_contacts ? (long long)nc : -1});
      ++nsnap_;
    }
  }
  file_->flush(H5F_SCOPE_GLOBAL);
}

void RunWriter::append_row(const System& s, const CollisionTally& collisions) {
  const Diagnostics d = s.diagnostics();
  std::vector<double> row = {d.time, double(d.step), d.kinetic_energy, d.rotational_energy, d.mean_speed, d.max_speed,
                             double(d.particles), double(d.pp_contacts), double(d.pw_contacts), double(d.removed),
                             d.max_overlap_ratio, d.impeller_torque, d.impeller_power};
  std::optional<WetDiagnostics> wd;
  if (s.wet.enabled) {
    const WetBalance b = s.wet_balance();
    long long droplets = 0;
    for (std::size_t i = 0; i < s.p.size(); ++i) droplets += s.wet.kind(s.p.mat[i]) == Kind::Droplet;
    row.insert(row.end(), {b.water_sprayed, b.binder_sprayed, b.water_external, b.water_internal, b.water_bridges, b.water_droplets,
                           b.water_lost, b.binder_powder, b.binder_external, b.binder_internal, b.binder_bridges, b.binder_droplets,
                           b.binder_lost, b.water_error, b.binder_error, double(s.wet.live_bridges()), double(droplets),
                           double(s.wet.absorbed), double(s.wet.bounced), double(s.wet.dissolved_particles), double(s.wet.bridges_formed), double(s.wet.bridges_ruptured),
                           double(s.wet.implicit_limited)});
    wd.emplace(s.wet_diagnostics(s.bowl_height, s.bowl_radius, b, collisions));
    const WetDiagnostics& g = *wd;
    row.insert(row.end(), {g.frac_high, g.frac_low, g.frac_dry, g.mu_high, g.mu_low, g.mu_all, g.liquid_external, g.liquid_internal,
                           g.liquid_droplets, g.liquid_bridges, g.undissolved_binder, g.speed_high, g.speed_low, g.speed_dry,
                           g.capillary_number, g.capillary_number_max, g.bridge_force_per_api, g.bridges_per_api, g.collisions_high,
                           g.collisions_low, g.collisions_dry});
    if (nrows_ == 0) {
      H5::Group tsg = file_->openGroup("/timeseries");
      h5::attr(tsg, "profile_height", g.bin_height);
      h5::attr(tsg, "profile_radius", g.bin_radius);
      h5::attr(tsg, "profile_bins", (long long)WetDiagnostics::kBins);
    }
  }
  for (std::size_t c = 0; c < series_.size(); ++c)
    if (!std::isfinite(row[c])) {
      std::ostringstream os;
      os << "non-finite diagnostic '" << columns_[c] << "' = " << row[c] << " at t = " << s.time << " s (step " << s.step_count
         << "): the state has left the floating-point range; nothing of this output was written";
      throw InstabilityError(os.str());
    }
  for (std::size_t c = 0; c < series_.size(); ++c) series_[c].append(&row[c]);
  if (wd) {
    profiles_[0].append(wd->mu_height);
    profiles_[1].append(wd->mu_radius);
    profiles_[2].append(wd->velocity_field);
  }
  ++nrows_;
}

void RunWriter::write_snapshot(const System& s) {
  const std::string name = snap_name(nsnap_);
  H5::Group g = file_->createGroup("/snapshots/" + name);
  h5::attr(g, "time", s.time);
  h5::attr(g, "step", s.step_count);
  const auto& p = s.p;
  const hsize_t n = p.size();
  p.fields([&](const FieldInfo& f, const auto& a) {
    if (!f.snapshot) return;
    using T = typename std::decay_t<decltype(a)>::value_type;
    if constexpr (std::is_same_v<T, Vec3>) write_vec3(g, f.snapshot, a);
    else write_array<T>(g, f.snapshot, a.data(), n, 1);
  });
  if (s.wet.enabled) {
    const LiquidState& L = s.wet.L;
    std::vector<int> kind(n);
    std::vector<double> ext(n), in(n), conc(n), visc(n), gam(n);
    for (std::size_t i = 0; i < n; ++i) {
      kind[i] = int(s.wet.kind(p.mat[i]));
      ext[i] = L.ew[i] + L.eb[i];
      in[i] = L.iw[i] + L.ib[i];
      conc[i] = ext[i] > 0 ? L.eb[i] / ext[i] : 0.0;
      visc[i] = ext[i] > 0 ? binder::viscosity(conc[i]) : 0.0;
      gam[i] = ext[i] > 0 ? binder::surface_tension(conc[i]) : 0.0;
    }
    write_array<int>(g, "kind", kind.data(), n, 1);
    write_array<double>(g, "liquid_external", ext.data(), n, 1);
    write_array<double>(g, "liquid_internal", in.data(), n, 1);
    write_array<double>(g, "binder_external", L.eb.data(), n, 1);
    write_array<double>(g, "binder_internal", L.ib.data(), n, 1);
    write_array<double>(g, "concentration", conc.data(), n, 1);
    write_array<double>(g, "viscosity", visc.data(), n, 1);
    write_array<double>(g, "surface_tension", gam.data(), n, 1);
    write_array<double>(g, "solid_mass", L.solid.data(), n, 1);
    write_array<int>(g, "bridges", L.bridges.data(), n, 1);
  }
  for (const auto& m : s.meshes) write_vec3(g, "mesh_" + m.name, m.lab_vertices());
  long long ncontacts = -1;
  if (contacts_) {
    ncontacts = write_contacts(g, s);
  }
  snaps_.push_back({name, s.time, (long long)n, ncontacts});
  ++nsnap_;
}

long long RunWriter::write_contacts(H5::Group& snap, const System& s) {
  const ContactRecord& c = s.contacts;
  if (c.step != s.step_count)
    throw std::logic_error("the contacts of step " + std::to_string(s.step_count) + " were not captured for its snapshot (captured: step " +
                           std::to_string(c.step) + ")");
  // Slots of this snapshot's particle arrays by id. The wet model may have removed particles (absorbed
  // droplets) after the force evaluation: their contacts are left out, so every index is valid.
  std::unordered_map<std::int64_t, int> slot;
  slot.reserve(s.p.size());
  for (std::size_t i = 0; i < s.p.size(); ++i) slot.emplace(s.p.id[i], int(i));
  auto index_of = [&](std::int64_t id) {
    const auto it = slot.find(id);
    return it == slot.end() ? -1 : it->second;
  };
  ContactRecord k;  // the kept contacts
  std::vector<int> pp_index, pw_index;
  std::vector<double> pp_fn, pp_ft, pw_fn, pw_ft;
  for (std::size_t q = 0; q < c.pairs(); ++q) {
    const int a = index_of(c.pp_id[2 * q]), b = index_of(c.pp_id[2 * q + 1]);
    if (a < 0 || b < 0) continue;
    pp_index.insert(pp_index.end(), {a, b});
    k.pp_id.insert(k.pp_id.end(), {c.pp_id[2 * q], c.pp_id[2 * q + 1]});
    k.pp_overlap.push_back(c.pp_overlap[q]);
    k.pp_normal.push_back(c.pp_normal[q]);
    k.pp_force.push_back(c.pp_force[q]);
    const double fn = dot(c.pp_force[q], c.pp_normal[q]);
    pp_fn.push_back(fn);
    pp_ft.push_back(norm(c.pp_force[q] - c.pp_normal[q] * fn));
  }
  for (std::size_t q = 0; q < c.walls(); ++q) {
    const int a = index_of(c.pw_id[q]);
    if (a < 0) continue;
    pw_index.push_back(a);
    k.pw_id.push_back(c.pw_id[q]);
    k.pw_wall.push_back(c.pw_wall[q]);
    k.pw_overlap.push_back(c.pw_overlap[q]);
    k.pw_normal.push_back(c.pw_normal[q]);
    k.pw_point.push_back(c.pw_point[q]);
    k.pw_force.push_back(c.pw_force[q]);
    const double fn = dot(c.pw_force[q], c.pw_normal[q]);
    pw_fn.push_back(fn);
    pw_ft.push_back(norm(c.pw_force[q] - c.pw_normal[q] * fn));
  }
  H5::Group g = snap.createGroup("contact_forces");
  h5::attr(g, "description", std::string("solid contact forces of the force evaluation at this snapshot's step (no liquid bridge forces); "
                                         "pp_*: particle pairs, force on the first particle, normal from the second to the first; "
                                         "pw_*: particle-wall, force on the particle, normal from the wall to the particle (docs/output.md)"));
  const std::size_t np = k.pairs(), nw = k.walls();
  write_array<std::int64_t>(g, "pp_id", k.pp_id.data(), np, 2);
  write_array<int>(g, "pp_index", pp_index.data(), np, 2);
  write_array<double>(g, "pp_overlap", k.pp_overlap.data(), np, 1);
  write_vec3(g, "pp_normal", k.pp_normal);
  write_vec3(g, "pp_force", k.pp_force);
  write_array<double>(g, "pp_normal_force", pp_fn.data(), np, 1);
  write_array<double>(g, "pp_tangential_force", pp_ft.data(), np, 1);
  write_array<std::int64_t>(g, "pw_id", k.pw_id.data(), nw, 1);
  write_array<int>(g, "pw_index", pw_index.data(), nw, 1);
  write_array<int>(g, "pw_wall", k.pw_wall.data(), nw, 1);
  write_array<double>(g, "pw_overlap", k.pw_overlap.data(), nw, 1);
  write_vec3(g, "pw_normal", k.pw_normal);
  write_vec3(g, "pw_point", k.pw_point);
  write_vec3(g, "pw_force", k.pw_force);
  write_array<double>(g, "pw_normal_force", pw_fn.data(), nw, 1);
  write_array<double>(g, "pw_tangential_force", pw_ft.data(), nw, 1);
  return (long long)np;
}

void RunWriter::write(const System& s, bool row, bool snapshot, const CollisionTally& collisions) {
  // Room first: what this output may add (the last output's growth twice, at least one chunk per series and
  // the snapshot's arrays) plus 1 MiB, so that a full disk stops the run between outputs, never half-way.
  std::error_code ec;
  const std::uintmax_t size = std::filesystem::file_size(h5_path_, ec);
  const std::uintmax_t snap = snapshot ? std::uintmax_t(s.p.size()) * 30 * 8 + (contacts_ ? std::uintmax_t(s.contacts.pairs() + s.contacts.walls()) * 20 * 8 : 0) : 0;
  const std::uintmax_t need = std::max<std::uintmax_t>(2 * last_growth_, snap + 65536 * (series_.size() + profiles_.size() + 4)) + (1u << 20);
  ensure_room(h5_path_, need, "the next output");
  if (row) append_row(s, collisions);
  if (snapshot) write_snapshot(s);
  file_->flush(H5F_SCOPE_GLOBAL);
  if (snapshot) append_xdmf();
  const std::uintmax_t now = std::filesystem::file_size(h5_path_, ec);
  if (!ec && now > size) last_growth_ = now - size;
}

namespace {
const char* kXdmfFooter = "  </Grid>\n </Domain>\n</Xdmf>\n";
}

std::string RunWriter::xdmf_grid(const SnapInfo& sn) const {
  std::ostringstream x;
  const std::string h5 = "run.h5";
  const std::string base = h5 + ":/snapshots/" + sn.group + "/";
  x << "   <Grid Name=\"" << sn.group << "\" GridType=\"Collection\" CollectionType=\"Spatial\">\n"
    << "    <Time Value=\"" << sn.time << "\"/>\n"
    << "    <Grid Name=\"particles\" GridType=\"Uniform\">\n"
    << "     <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"" << sn.n << "\"/>\n"
    << "     <Geometry GeometryType=\"XYZ\"><DataItem Dimensions=\"" << sn.n << " 3\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">"
    << base << "position</DataItem></Geometry>\n";
  auto attr = [&](const char* name, const char* type, int cols, const char* nt, int prec) {
    x << "     <Attribute Name=\"" << name << "\" AttributeType=\"" << type << "\" Center=\"Node\"><DataItem Dimensions=\"" << sn.n;
    if (cols > 1) x << " " << cols;
    x << "\" NumberType=\"" << nt << "\" Precision=\"" << prec << "\" Format=\"HDF\">" << base << name << "</DataItem></Attribute>\n";
  };
  Particles{}.fields([&](const FieldInfo& f, const auto& a) {  // every snapshot field but the geometry
    if (!f.snapshot || std::string(f.snapshot) == "position") return;
    using T = typename std::decay_t<decltype(a)>::value_type;
    if constexpr (std::is_same_v<T, Vec3>) attr(f.snapshot, "Vector", 3, "Float", 8);
    else attr(f.snapshot, "Scalar", 1, std::is_floating_point_v<T> ? "Float" : "Int", int(sizeof(T)));
  });
  if (wet_) {
    attr("kind", "Scalar", 1, "Int", 4);
    for (const char* f : {"liquid_external", "liquid_internal", "concentration", "viscosity", "surface_tension", "solid_mass"}) attr(f, "Scalar", 1, "Float", 8);
    attr("bridges", "Scalar", 1, "Int", 4);
  }
  x << "    </Grid>\n";
  if (sn.contacts > 0) {
    // Particle-pair contacts as line segments between the two centres (force chains in ParaView).
    const std::string cb = base + "contact_forces/";
    x << "    <Grid Name=\"contacts\" GridType=\"Uniform\">\n"
      << "     <Topology TopologyType=\"Polyline\" NodesPerElement=\"2\" NumberOfElements=\"" << sn.contacts << "\"><DataItem Dimensions=\""
      << sn.contacts << " 2\" NumberType=\"Int\" Precision=\"4\" Format=\"HDF\">" << cb << "pp_index</DataItem></Topology>\n"
      << "     <Geometry GeometryType=\"XYZ\"><DataItem Dimensions=\"" << sn.n << " 3\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">"
      << base << "position</DataItem></Geometry>\n";
    for (const char* f : {"pp_normal_force", "pp_tangential_force", "pp_overlap"})
      x << "     <Attribute Name=\"" << f + 3 << "\" AttributeType=\"Scalar\" Center=\"Cell\"><DataItem Dimensions=\"" << sn.contacts
        << "\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">" << cb << f << "</DataItem></Attribute>\n";
    x << "    </Grid>\n";
  }
  for (std::size_t m = 0; m < mesh_names_.size(); ++m) {
    x << "    <Grid Name=\"" << mesh_names_[m] << "\" GridType=\"Uniform\">\n"
      << "     <Topology TopologyType=\"Triangle\" NumberOfElements=\"" << mesh_triangles_[m] << "\"><DataItem Dimensions=\""
      << mesh_triangles_[m] << " 3\" NumberType=\"Int\" Precision=\"4\" Format=\"HDF\">" << h5 << ":/meshes/" << mesh_names_[m]
      << "/triangles</DataItem></Topology>\n"
      << "     <Geometry GeometryType=\"XYZ\"><DataItem Dimensions=\"" << mesh_vertices_[m]
      << " 3\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">" << base << "mesh_" << mesh_names_[m] << "</DataItem></Geometry>\n"
      << "    </Grid>\n";
  }
  x << "   </Grid>\n";
    return x.str();
}

void RunWriter::write_xdmf() {
  // Whole file (new run, resume): header, every snapshot, footer; written to a temporary and renamed.
  std::string text = "<?xml version=\"1.0\" ?>\n<Xdmf Version=\"3.0\">\n <Domain>\n  <Grid Name=\"run\" GridType=\"Collection\" CollectionType=\"Temporal\">\n";
  for (const auto& sn : snaps_) text += xdmf_grid(sn);
  xmf_body_end_ = (long long)text.size();
  text += kXdmfFooter;
  const std::string tmp = xmf_path_ + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    out << text;
    out.flush();
    if (!out) throw IoError(tmp + ": cannot write the XDMF index (disk full?)");
  }
  std::filesystem::rename(tmp, xmf_path_);
}

void RunWriter::append_xdmf() {
  // One snapshot more: its grid overwrites the footer, and the footer follows it again. Each snapshot
  // costs its own few hundred bytes, not a rewrite of the whole index (2,000 snapshots took 132 s that way).
  std::fstream f(xmf_path_, std::ios::in | std::ios::out | std::ios::binary);
  if (!f) return write_xdmf();
  const std::string g = xdmf_grid(snaps_.back());
  f.seekp(xmf_body_end_);
  f << g << kXdmfFooter;
  f.flush();
  if (!f) throw IoError(xmf_path_ + ": cannot write the XDMF index (disk full?)");
  xmf_body_end_ += (long long)g.size();
}

}  // namespace granulate::dem
