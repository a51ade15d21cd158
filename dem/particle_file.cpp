#include "granulate/dem/particle_file.hpp"

#include <H5Cpp.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>

#include "granulate/dem/wet.hpp"
#include "granulate/errors.hpp"
#include "granulate/text.hpp"

namespace granulate::dem {

namespace fs = std::filesystem;

namespace {

std::string at(const std::string& name, long long line) { return name + ":" + std::to_string(line) + ": "; }

/// A time for messages: 9 significant digits, so an accumulated 0.005000000000000011 reads 0.005.
std::string t_str(double t) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.9g", t);
  return buf;
}

bool known_material(const std::vector<std::string>& materials, const std::string& m) {
  return std::find(materials.begin(), materials.end(), m) != materials.end();
}

std::string material_list(const std::vector<std::string>& materials) {
  std::string s;
  for (const auto& m : materials) s += (s.empty() ? "" : ", ") + m;
  return s.empty() ? "none" : s;
}

/// Checks a particle read from line `line` of `name`: finite state, radius > 0.
void check_particle(const ExplicitParticle& e, const std::string& name, long long line) {
  if (!(e.radius && *e.radius > 0 && std::isfinite(*e.radius)))
    throw InputError(at(name, line) + "radius " + cfg::format_number(e.radius ? *e.radius : 0) + ": expected a finite radius > 0 (m)");
  if (!isfinite(e.position) || !isfinite(e.velocity) || !isfinite(e.angular_velocity))
    throw InputError(at(name, line) + "a position, velocity or angular velocity is not finite");
}

/// Column lookup by name with aliases: the index of the first alias present, or -1.
int column(const std::map<std::string, int>& cols, std::initializer_list<const char*> names) {
  for (const char* n : names) {
    const auto it = cols.find(n);
    if (it != cols.end()) return it->second;
  }
  return -1;
}

}  // namespace

ParticleFilePath resolve_particle_file(const ParticleFileConfig& f, const std::string& base_dir) {
  auto full = [&](const std::string& p) {
    fs::path q = p;
    if (q.is_relative()) q = fs::path(base_dir) / q;
    return q.string();
  };
  ParticleFilePath r{full(f.file), std::nullopt};
  if (fs::exists(r.path)) return r;
  const auto atpos = f.file.rfind('@');
  if (atpos == std::string::npos || atpos == 0) return r;
  return ParticleFilePath{full(f.file.substr(0, atpos)), f.file.substr(atpos + 1)};
}

std::string particle_file_format(const ParticleFileConfig& f, const std::string& base_dir) {
  if (f.format != "auto") return f.format;
  // The extension of the file itself, after the '@' selector is split off the same way it is read.
  const std::string ext = fs::path(resolve_particle_file(f, base_dir).path).extension().string();
  if (ext == ".csv" || ext == ".CSV") return "csv";
  if (ext == ".h5" || ext == ".hdf5") return "run";
  return "liggghts";
}


std::vector<ExplicitParticle> parse_particle_csv(std::istream& in, const std::string& name, const std::string& default_material,
                                                 const std::vector<std::string>& materials) {
  std::string line;
  long long lineno = 0;
  std::map<std::string, int> cols;
  std::size_t ncols = 0;
  while (std::getline(in, line)) {  // header: the first line that is not blank or a comment
    ++lineno;
    if (text::is_blank_or_comment(line)) continue;
    const auto names = text::split(text::trim(line), ',');
    static const std::vector<std::string> recognised = {"id", "x", "y", "z", "r", "radius", "material", "vx", "vy", "vz", "wx", "wy", "wz"};
    for (std::size_t k = 0; k < names.size(); ++k) {
      std::string n = names[k];
      std::transform(n.begin(), n.end(), n.begin(), [](unsigned char ch) { return char(std::tolower(ch)); });
      double dummy = 0;
      if (text::parse_number(n, dummy))
        throw InputError(at(name, lineno) + "the first line must name the columns (x, y, z, r, material, vx, vy, vz, wx, wy, wz), found a number");
      if (std::find(recognised.begin(), recognised.end(), n) == recognised.end())
        throw InputError(at(name, lineno) + "unknown column '" + clip(names[k], 40) + "'; the columns are id (ignored), x, y, z, r (or radius), material, vx, vy, vz, wx, wy, wz");
      if (!cols.emplace(n, int(k)).second) throw InputError(at(name, lineno) + "column '" + n + "' appears twice");
    }
    ncols = names.size();
    break;
  }
  if (ncols == 0) throw InputError(name + ": no header line (the first line names the columns: x, y, z, r, material, ...)");
  const int cx = column(cols, {"x"}), cy = column(cols, {"y"}), cz = column(cols, {"z"}), cr = column(cols, {"r", "radius"});
  const int cm = column(cols, {"material"});
  if (cx < 0 || cy < 0 || cz < 0 || cr < 0) throw InputError(at(name, lineno) + "the columns x, y, z and r (or radius) are required");
  if (cols.count("r") && cols.count("radius")) throw InputError(at(name, lineno) + "give one of the columns r and radius");
  if (cm < 0 && default_material.empty())
    throw InputError(at(name, lineno) + "no `material` column: add one, or give `material:` in the configuration's from_file entry");
  const int cv[3] = {column(cols, {"vx"}), column(cols, {"vy"}), column(cols, {"vz"})};
  const int cw[3] = {column(cols, {"wx"}), column(cols, {"wy"}), column(cols, {"wz"})};
  std::vector<ExplicitParticle> out;
  while (std::getline(in, line)) {
    ++lineno;
    if (text::is_blank_or_comment(line)) continue;
    const auto cells = text::split(text::trim(line), ',');
    if (cells.size() != ncols)
      throw InputError(at(name, lineno) + std::to_string(cells.size()) + " values, expected " + std::to_string(ncols) + " (one per header column)");
    auto num = [&](int c, const char* what) {
      double v = 0;
      if (!text::parse_number(cells[std::size_t(c)], v))
        throw InputError(at(name, lineno) + "column " + what + ": '" + clip(cells[std::size_t(c)], 40) + "' is not a finite number");
      return v;
    };
    ExplicitParticle e;
    e.material = cm >= 0 ? cells[std::size_t(cm)] : default_material;
    if (!known_material(materials, e.material))
      throw InputError(at(name, lineno) + "material '" + clip(e.material, 40) + "' is not a particle material of this scene (" + material_list(materials) + ")");
    e.position = {num(cx, "x"), num(cy, "y"), num(cz, "z")};
    e.radius = num(cr, "r");
    static const char* vn[3] = {"vx", "vy", "vz"};
    static const char* wn[3] = {"wx", "wy", "wz"};
    double v[3] = {0, 0, 0}, w[3] = {0, 0, 0};
    for (int a = 0; a < 3; ++a) {
      if (cv[a] >= 0) v[a] = num(cv[a], vn[a]);
      if (cw[a] >= 0) w[a] = num(cw[a], wn[a]);
    }
    e.velocity = {v[0], v[1], v[2]};
    e.angular_velocity = {w[0], w[1], w[2]};
    check_particle(e, name, lineno);
    out.push_back(std::move(e));
  }
  if (out.empty()) throw InputError(name + ": a header but no particles");
  return out;
}

std::vector<ExplicitParticle> parse_liggghts_dump(std::istream& in, const std::string& name, const std::vector<std::string>& types,
                                                  std::optional<long long> step, long long& chosen) {
  std::string line;
  long long lineno = 0;
  auto next = [&](const char* what) -> std::string {
    if (!std::getline(in, line)) throw InputError(name + ": the file ends inside a block (expected " + what + ")");
    ++lineno;
    return line;
  };
  std::vector<ExplicitParticle> result;
  bool found = false;
  long long timesteps = 0;
  std::vector<long long> seen;  // for the message when `step` is absent
  while (std::getline(in, line)) {
    ++lineno;
    if (text::trim(line).empty()) continue;
    if (text::trim(line) != "ITEM: TIMESTEP")
      throw InputError(at(name, lineno) + "expected 'ITEM: TIMESTEP' (a LIGGGHTS/LAMMPS text dump written by `dump ... custom`), found '" +
                       clip(std::string(text::trim(line)), 60) + "'");
    long long ts = 0;
    if (!text::parse_integer(next("the timestep"), ts)) throw InputError(at(name, lineno) + "the timestep is not an integer");
    ++timesteps;
    if (seen.size() < 1000) seen.push_back(ts);
    if (text::trim(next("ITEM: NUMBER OF ATOMS")) != "ITEM: NUMBER OF ATOMS") throw InputError(at(name, lineno) + "expected 'ITEM: NUMBER OF ATOMS'");
    long long natoms = 0;
    if (!text::parse_integer(next("the number of atoms"), natoms) || natoms < 0) throw InputError(at(name, lineno) + "the number of atoms is not an integer >= 0");
    if (!std::string_view(text::trim(next("ITEM: BOX BOUNDS"))).starts_with("ITEM: BOX BOUNDS")) throw InputError(at(name, lineno) + "expected 'ITEM: BOX BOUNDS'");
    for (int k = 0; k < 3; ++k) next("the box bounds");
    const std::string header(text::trim(next("ITEM: ATOMS")));
    if (!header.starts_with("ITEM: ATOMS")) throw InputError(at(name, lineno) + "expected 'ITEM: ATOMS id type radius x y z ...'");
    const auto names = text::split(std::string_view(header).substr(11), ' ');
    std::map<std::string, int> cols;
    for (std::size_t k = 0; k < names.size(); ++k) cols.emplace(names[k], int(k));
    const long long header_line = lineno;
    const bool wanted = !step || *step == ts;
    const int ct = column(cols, {"type"}), cr = column(cols, {"radius"}), cd = column(cols, {"diameter"});
    const int cx = column(cols, {"x", "xu"}), cy = column(cols, {"y", "yu"}), cz = column(cols, {"z", "zu"});
    const int cv[3] = {column(cols, {"vx"}), column(cols, {"vy"}), column(cols, {"vz"})};
    const int cw[3] = {column(cols, {"omegax"}), column(cols, {"omegay"}), column(cols, {"omegaz"})};
    if (wanted) {
      if (cx < 0 && cols.count("xs"))
        throw InputError(at(name, header_line) + "scaled coordinates (xs ys zs) are not read: dump the positions as x y z");
      if (ct < 0 || (cr < 0 && cd < 0) || cx < 0 || cy < 0 || cz < 0)
        throw InputError(at(name, header_line) + "the ATOMS columns must include type, radius (or diameter), x, y and z (found: " + clip(header.substr(11), 120) + ")");
    }
    std::vector<ExplicitParticle> block;
    for (long long a = 0; a < natoms; ++a) {
      next("an atom line");
      if (!wanted) continue;  // other timesteps: only their structure is read
      const auto cells = text::split(line, ' ');
      if (cells.size() != names.size())
        throw InputError(at(name, lineno) + std::to_string(cells.size()) + " values, expected " + std::to_string(names.size()) + " (the ATOMS header's columns)");
      auto num = [&](int c) {
        double v = 0;
        if (!text::parse_number(cells[std::size_t(c)], v))
          throw InputError(at(name, lineno) + "column " + names[std::size_t(c)] + ": '" + clip(cells[std::size_t(c)], 40) + "' is not a finite number");
        return v;
      };
      long long type = 0;
      if (!text::parse_integer(cells[std::size_t(ct)], type) || type < 1 || type > (long long)types.size())
        throw InputError(at(name, lineno) + "atom type '" + clip(cells[std::size_t(ct)], 20) + "' has no material: `types` names " +
                         std::to_string(types.size()) + " type(s), 1 to " + std::to_string(types.size()));
      ExplicitParticle e;
      e.material = types[std::size_t(type - 1)];
      e.radius = cr >= 0 ? num(cr) : 0.5 * num(cd);
      e.position = {num(cx), num(cy), num(cz)};
      double v[3] = {0, 0, 0}, w[3] = {0, 0, 0};
      for (int k = 0; k < 3; ++k) {
        if (cv[k] >= 0) v[k] = num(cv[k]);
        if (cw[k] >= 0) w[k] = num(cw[k]);
      }
      e.velocity = {v[0], v[1], v[2]};
      e.angular_velocity = {w[0], w[1], w[2]};
      check_particle(e, name, lineno);
      block.push_back(std::move(e));
    }
    if (wanted) {
      result = std::move(block);
      chosen = ts;
      found = true;
      if (step) break;
    }
  }
  if (timesteps == 0) throw InputError(name + ": no 'ITEM: TIMESTEP' block (not a LIGGGHTS/LAMMPS text dump?)");
  if (!found) {
    std::string list;
    for (std::size_t k = 0; k < seen.size() && k < 20; ++k) list += (k ? ", " : "") + std::to_string(seen[k]);
    if (seen.size() > 20) list += ", ...";
    throw InputError(name + ": no timestep " + std::to_string(*step) + " (the file holds " + list + ")");
  }
  if (result.empty()) throw InputError(name + ": timestep " + std::to_string(chosen) + " has no atoms");
  return result;
}

std::vector<ExplicitParticle> read_run_snapshot(const std::string& path, std::optional<double> time, const std::vector<std::string>& materials,
                                                double& chosen, std::vector<std::string>& warnings) {
  H5::Exception::dontPrint();
  std::vector<ExplicitParticle> out;
  try {
    H5::H5File file(path, H5F_ACC_RDONLY);
    H5::Group root = file.openGroup("/");
    if (!root.attrExists("format")) throw InputError(path + ": not a Granulate run file (no `format` attribute)");
    std::string format;
    {
      H5::Attribute a = root.openAttribute("format");
      a.read(a.getStrType(), format);
    }
    if (format != "granulate-dem-run") throw InputError(path + ": a '" + format + "' file, not a Granulate DEM run (granulate-dem-run)");
    std::string names_attr;
    {
      H5::Attribute a = root.openAttribute("material_names");
      a.read(a.getStrType(), names_attr);
    }
    const auto run_materials = text::split(names_attr, ',');
    double dt = 0;
    root.openAttribute("timestep").read(H5::PredType::NATIVE_DOUBLE, &dt);
    H5::Group sg = file.openGroup("/snapshots");
    std::vector<std::string> snaps;
    for (hsize_t i = 0; i < sg.getNumObjs(); ++i) snaps.push_back(sg.getObjnameByIdx(i));
    std::sort(snaps.begin(), snaps.end());
    if (snaps.empty()) throw InputError(path + ": the run holds no snapshots (was it run with output.snapshots: false?)");
    std::vector<double> times;
    for (const auto& s : snaps) {
      double t = 0;
      sg.openGroup(s).openAttribute("time").read(H5::PredType::NATIVE_DOUBLE, &t);
      times.push_back(t);
    }
    std::size_t pick = snaps.size() - 1;
    if (time) {
      std::size_t best = 0;
      for (std::size_t k = 1; k < times.size(); ++k)
        if (std::fabs(times[k] - *time) < std::fabs(times[best] - *time)) best = k;
      if (std::fabs(times[best] - *time) > 0.5 * dt + 1e-12 * std::fabs(*time)) {
        std::ostringstream os;
        os << path << ": no snapshot at t = " << t_str(*time) << " s; the nearest is at t = " << t_str(times[best])
           << " s (" << snaps.size() << " snapshots from " << t_str(times.front()) << " to " << t_str(times.back()) << " s)";
        throw InputError(os.str());
      }
      pick = best;
    }
    chosen = times[pick];
    H5::Group g = sg.openGroup(snaps[pick]);
    hsize_t n = 0;
    g.openDataSet("id").getSpace().getSimpleExtentDims(&n);
    auto read = [&](const char* ds, auto& v, hsize_t cols) {
      hsize_t dims[2] = {0, 0};
      H5::DataSet d = g.openDataSet(ds);
      const int rank = d.getSpace().getSimpleExtentDims(dims);
      if (dims[0] != n || (cols > 1 && (rank != 2 || dims[1] != cols)))
        throw InputError(path + ": snapshot " + snaps[pick] + " dataset " + ds + " has the wrong shape");
      v.resize(std::size_t(n * cols));
      if (n) {
        using T = typename std::decay_t<decltype(v)>::value_type;
        d.read(v.data(), std::is_same_v<T, int> ? H5::PredType::NATIVE_INT : H5::PredType::NATIVE_DOUBLE);
      }
    };
    std::vector<int> mat, kind;
    std::vector<double> r, x, v, w, liquid;
    read("material", mat, 1);
    read("radius", r, 1);
    read("position", x, 3);
    read("velocity", v, 3);
    read("angular_velocity", w, 3);
    const bool wet = g.nameExists("kind");
    if (wet) {
      read("kind", kind, 1);
      std::vector<double> ext, in;
      read("liquid_external", ext, 1);
      read("liquid_internal", in, 1);
      liquid.resize(std::size_t(n));
      for (std::size_t i = 0; i < n; ++i) liquid[i] = ext[i] + in[i];
    }
    long long droplets = 0;
    double liquid_total = 0;
    const std::string where = path + " snapshot " + snaps[pick] + " (t = " + t_str(chosen) + " s)";
    for (std::size_t i = 0; i < n; ++i) {
      if (wet && kind[i] == int(Kind::Droplet)) { ++droplets; continue; }
      if (wet && kind[i] == int(Kind::Api)) liquid_total += liquid[i];
      if (mat[i] < 0 || std::size_t(mat[i]) >= run_materials.size())
        throw InputError(where + ": particle " + std::to_string(i) + " has material index " + std::to_string(mat[i]) + " of " + std::to_string(run_materials.size()));
      ExplicitParticle e;
      e.material = run_materials[std::size_t(mat[i])];
      if (!known_material(materials, e.material))
        throw InputError(where + ": material '" + e.material + "' of that run is not a particle material of this scene (" + material_list(materials) + ")");
      e.radius = r[i];
      e.position = {x[3 * i], x[3 * i + 1], x[3 * i + 2]};
      e.velocity = {v[3 * i], v[3 * i + 1], v[3 * i + 2]};
      e.angular_velocity = {w[3 * i], w[3 * i + 1], w[3 * i + 2]};
      check_particle(e, where + " particle", (long long)i);
      out.push_back(std::move(e));
    }
    if (droplets > 0) warnings.push_back(where + ": " + std::to_string(droplets) + " droplets in flight left out (particles.from_file takes the bed)");
    if (liquid_total > 0)
      warnings.push_back(where + ": the particles held " + cfg::format_number(liquid_total) +
                         " kg of liquid, which is not carried over (from_file takes the dry state: positions, velocities, radii; "
                         "continue a wet run with --resume instead)");
  } catch (const H5::Exception& e) {
    throw InputError(path + ": cannot read the run file (" + e.getDetailMsg() + ")");
  }
  if (out.empty()) throw InputError(path + ": the snapshot at t = " + t_str(chosen) + " s holds no particles");
  return out;
}

FileParticles read_particle_file(const SceneConfig& c, std::size_t k) {
  const ParticleFileConfig& f = c.particles.from_file[k];
  const std::string key = "particles.from_file[" + std::to_string(k) + "]";
  const ParticleFilePath where = resolve_particle_file(f, c.base_dir);
  const std::string format = particle_file_format(f, c.base_dir);
  std::vector<std::string> materials;
  for (const auto& m : c.materials)
    if (!m.rigid) materials.push_back(m.name);
  FileParticles r;
  std::string which;
  const std::string ref = " (" + key + ".file in " + c.source_file + " line " + std::to_string(c.line_of(key + ".file")) + ")";
  if (format == "run") {
    std::optional<double> t;
    if (where.selector) {
      double v = 0;
      if (!text::parse_number(*where.selector, v)) throw InputError("'" + f.file + "': the part after '@' must be a time in s" + ref);
      t = v;
    }
    double chosen = 0;
    r.particles = read_run_snapshot(where.path, t, materials, chosen, r.warnings);
    which = "snapshot at t = " + t_str(chosen) + " s";
  } else {
    std::ifstream in(where.path);
    if (!in) throw IoError(where.path + ": cannot open the particle file" + ref);
    if (format == "csv") {
      if (where.selector) throw InputError("'" + f.file + "': a CSV file takes no '@' selector" + ref);
      r.particles = parse_particle_csv(in, where.path, f.material, materials);
      which = "CSV";
    } else {
      std::optional<long long> step;
      if (where.selector) {
        long long v = 0;
        if (!text::parse_integer(*where.selector, v)) throw InputError("'" + f.file + "': the part after '@' must be a timestep (an integer)" + ref);
        step = v;
      }
      long long chosen = 0;
      r.particles = parse_liggghts_dump(in, where.path, f.types, step, chosen);
      which = "LIGGGHTS dump, timestep " + std::to_string(chosen);
    }
    if (in.bad()) throw IoError(where.path + ": read error" + ref);
  }
  r.note = key + ": " + std::to_string(r.particles.size()) + " particles from " + where.path + " (" + which + ")";
  return r;
}

}  // namespace granulate::dem
