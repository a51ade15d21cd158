#include "granulate/coupling/export.hpp"

#include <H5Cpp.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "granulate/coupling/rates.hpp"
#include "granulate/errors.hpp"
#include "granulate/h5.hpp"
#include "granulate/log.hpp"
#include "granulate/text.hpp"
#include "granulate/version.hpp"

namespace granulate::coupling {

namespace fs = std::filesystem;

namespace {

/// "c0", "c1": a compartment's group (snprintf: GCC 12 warns falsely on "c" + std::to_string).
std::string group_of(int k) {
  char b[32];
  std::snprintf(b, sizeof b, "c%d", k);
  return b;
}

std::string num(double x) {
  char b[32];
  std::snprintf(b, sizeof b, "%.17g", x);
  return b;
}

std::string json_array(const std::vector<double>& v, std::size_t cols) {
  std::string s = "[";
  const std::size_t rows = cols ? v.size() / cols : 0;
  for (std::size_t i = 0; i < rows; ++i) {
    s += i ? ", " : "";
    if (cols > 1) s += "[";
    for (std::size_t j = 0; j < cols; ++j) s += (j ? ", " : "") + num(v[i * cols + j]);
    if (cols > 1) s += "]";
  }
  return s + "]";
}

std::string json_string(const std::string& x) {
  std::string s = "\"";
  for (char c : x) {
    if (c == '"' || c == '\\') s += '\\';
    s += c;
  }
  return s + "\"";
}

}  // namespace

ExportedKernel read_kernel(const std::string& run_dir, const std::string& window, int compartment, const std::string& partition) {
  const std::string path = run_dir + "/kernels.h5";
  if (!fs::exists(path)) throw InputError(path + ": no kernels file (run the scene with a `coupling` section, docs/coupling.md)");
  H5::Exception::dontPrint();
  ExportedKernel k;
  try {
    H5::H5File f(path, H5F_ACC_RDONLY);
    H5::Group root = f.openGroup("/");
    if (h5::read_text_attr(root, "format") != "granulate-kernels") throw InputError(path + ": not a granulate kernels file");
    k.config_hash = h5::read_text_attr(root, "config_hash");
    k.granulate_version = h5::read_text_attr(root, "granulate_version");
    // The first compartment definition sits at the root; the others of coupling.compare under
    // /partitions/NAME (schema 2).
    std::string base;
    if (!partition.empty()) {
      base = "/partitions/" + partition;
      if (!f.nameExists("/partitions") || !f.nameExists(base)) {
        std::string known;
        if (f.nameExists("/partitions")) {
          H5::Group ps = f.openGroup("/partitions");
          for (hsize_t i = 0; i < ps.getNumObjs(); ++i) known += (known.empty() ? "" : ", ") + ps.getObjnameByIdx(i);
        }
        throw InputError("--partition " + clip(partition, 40) + ": " + path + " has " +
                         (known.empty() ? std::string("no other compartment definitions (coupling.compare)") : "the definitions " + known));
      }
    }
    H5::Group def = f.openGroup(base.empty() ? "/" : base);
    k.compartment_mode = h5::read_text_attr(def, "compartment_mode");
    k.partition = partition;
    const std::size_t ncomp = def.attrExists("compartments") ? std::size_t(h5::read_attr(def, "compartments")) : 2;
    k.compartments = ncomp;
    const double min_collisions = root.attrExists("min_collisions") ? h5::read_attr(root, "min_collisions") : 100;
    k.edges = h5::read_doubles(f.openGroup("/classes"), "edges");
    k.pivots = h5::read_doubles(f.openGroup("/classes"), "pivots");
    k.n = k.pivots.size();
    H5::Group ws = f.openGroup(base + "/windows");
    std::vector<std::string> names;
    for (hsize_t i = 0; i < ws.getNumObjs(); ++i) names.push_back(ws.getObjnameByIdx(i));
    std::sort(names.begin(), names.end());
    if (names.empty()) throw InputError(path + ": no window has finished yet");
    std::vector<std::size_t> pick;
    if (window == "mean") {
      for (std::size_t i = 0; i < names.size(); ++i) pick.push_back(i);
      k.window_label = "mean of " + std::to_string(names.size()) + " windows";
    } else {
      long long w = 0;
      if (!text::parse_integer(window, w) || w < 0 || w >= (long long)names.size())
        throw InputError("--window " + clip(window, 40) + ": expected `mean` or a window index 0 to " + std::to_string(names.size() - 1));
      pick.push_back(std::size_t(w));
      k.window_label = "window " + std::to_string(w);
    }
    if (compartment < 0 || std::size_t(compartment) >= ncomp)
      throw InputError("--compartment " + std::to_string(compartment) + ": expected 0 to " + std::to_string(ncomp - 1) + " (" +
                       std::to_string(ncomp) + " compartments)");
    const std::size_t n = k.n, nn = n * n;
    const std::string cg = group_of(compartment);
    std::vector<double> coll(nn, 0.0), NN(nn, 0.0), N(n, 0.0), err2(nn, 0.0), trans(ncomp * ncomp, 0.0), pop(ncomp, 0.0);
    double T = 0, V = 0;
    k.start = 1e300;
    k.end = -1e300;
    for (std::size_t w : pick) {
      H5::Group g = ws.openGroup(names[w]);
      const double t0 = h5::read_attr(g, "start"), t1 = h5::read_attr(g, "end"), dt = t1 - t0;
      k.start = std::min(k.start, t0);
      k.end = std::max(k.end, t1);
      H5::Group c = g.openGroup(cg);
      const auto cw = h5::read_doubles(c, "collisions"), nnw = h5::read_doubles(c, "NN_mean"), nw = h5::read_doubles(c, "N_mean"), ew = h5::read_doubles(c, "C_err");
      for (std::size_t q = 0; q < nn; ++q) {
        coll[q] += cw[q];
        NN[q] += nnw[q] * dt;
        err2[q] += ew[q] * dt * ew[q] * dt;
      }
      for (std::size_t i = 0; i < n; ++i) N[i] += nw[i] * dt;
      V += h5::read_attr(c, "volume") * dt;
      const auto tr = h5::read_doubles(g, "transitions");
      for (std::size_t q = 0; q < ncomp * ncomp; ++q) trans[q] += tr[q];
      for (std::size_t a = 0; a < ncomp; ++a) pop[a] += h5::read_attr(g.openGroup(group_of(int(a))), "number") * dt;
      T += dt;
    }
    k.windows = (long long)pick.size();
    k.volume = T > 0 ? V / T : 0;
    k.collisions = coll;
    k.C.assign(nn, 0.0);
    k.C_err.assign(nn, 0.0);
    k.beta.assign(nn, 0.0);
    k.beta_err.assign(nn, 0.0);
    k.beta_measured.assign(nn, 0.0);
    k.N_mean.assign(n, 0.0);
    for (std::size_t i = 0; i < n; ++i) k.N_mean[i] = T > 0 ? N[i] / T : 0;
    for (std::size_t q = 0; q < nn; ++q) {
      k.C[q] = T > 0 ? coll[q] / T : 0;
      k.C_err[q] = T > 0 ? std::sqrt(err2[q]) / T : 0;
      const double nnm = T > 0 ? NN[q] / T : 0;
      k.beta[q] = aggregation_rate_constant(k.C[q], k.volume, nnm, q / n == q % n);
      k.beta_err[q] = proportional_error(k.beta[q], k.C[q], k.C_err[q]);
      k.beta_measured[q] = coll[q] >= min_collisions ? 1 : 0;
    }
    {
      const BetaFit fit = fit_beta(k.beta, k.beta_measured, k.collisions, k.pivots);
      k.beta_filled = fill_beta(k.beta, k.beta_measured, fit, k.pivots);
      k.fit_K = fit.K;
      k.fit_exponent = fit.p;
    }
    k.exchange.assign(ncomp * ncomp, 0.0);
    for (std::size_t a = 0; a < ncomp; ++a)
      for (std::size_t b = 0; b < ncomp; ++b)
        if (a != b && pop[a] > 0) k.exchange[a * ncomp + b] = trans[a * ncomp + b] / pop[a];
  } catch (const H5::Exception& e) {
    throw InputError(path + ": cannot read the kernels file (" + e.getDetailMsg() + ")");
  }
  return k;
}

int export_kernel(const ExportOptions& o) {
  Log& log = Log::get();
  try {
    std::string format = o.format;
    if (format.empty()) {
      const std::string ext = fs::path(o.out).extension().string();
      format = ext == ".csv" ? "csv" : ext == ".json" ? "json" : (ext == ".h5" || ext == ".hdf5") ? "hdf5" : "";
      if (format.empty()) throw InputError("--out " + o.out + ": say --format csv|hdf5|json (or use the extension .csv, .json, .h5)");
    }
    if (format != "csv" && format != "hdf5" && format != "json") throw InputError("--format " + clip(format, 20) + ": expected csv, hdf5 or json");
    if (o.out.empty()) throw InputError("--out FILE is required");
    if (fs::exists(o.out) && !o.overwrite) throw InputError(o.out + " exists: give --overwrite to replace it");
    ExportedKernel k = read_kernel(o.run_dir, o.window, o.compartment, o.partition);
    const std::size_t n = k.n;
    std::vector<double> beta = o.fill ? k.beta_filled : k.beta, beta_err = k.beta_err;
    if (o.per_pair && k.volume > 0)
      for (std::size_t q = 0; q < n * n; ++q) {
        beta[q] /= k.volume;
        beta_err[q] /= k.volume;
      }
    const std::string unit = o.per_pair ? "1/s per pair (numbers per compartment)" : "m^3/s (number densities per m^3)";
    const double ratio = n > 0 ? k.edges[1] / k.edges[0] : 0;
    const std::string tmp = o.out + ".tmp";
    if (format == "csv") {
      std::ofstream f(tmp, std::ios::trunc);
      f << "# granulate kernel v1: aggregation rate constant beta, " << unit << ", " << n << " x " << n << "\n"
        << "# grid v_min=" << num(k.edges.front()) << " ratio=" << num(ratio) << " classes=" << n << " (m^3, solid volume; rows and columns 0-based)\n"
        << "# compartment " << o.compartment << " of " << k.compartments << " (" << k.compartment_mode
        << (k.partition.empty() ? std::string() : ", partition " + k.partition) << "), " << k.window_label << ", t = [" << num(k.start) << ", "
        << num(k.end) << "] s, compartment volume " << num(k.volume) << " m^3\n"
        << "# source " << o.run_dir << "/kernels.h5, config hash " << k.config_hash << ", granulate " << k.granulate_version << "\n"
        << (o.fill ? "# pairs with fewer than min_collisions collisions filled from beta = " + num(k.fit_K) + " (d_i + d_j)^" + num(k.fit_exponent) +
                         " (d in m, fitted to the measured pairs)\n"
                   : std::string());
      for (std::size_t i = 0; i < n; ++i) {
        for (std::size_t j = 0; j < n; ++j) f << (j ? "," : "") << num(beta[i * n + j]);
        f << "\n";
      }
      f.flush();
      if (!f) throw IoError(tmp + ": cannot write (disk full?)");
    } else if (format == "json") {
      std::ofstream f(tmp, std::ios::trunc);
      f << "{\n  \"schema\": \"granulate-kernel\",\n  \"schema_version\": 2,\n"
        << "  \"units\": {\"beta\": " << json_string(unit) << ", \"C\": \"1/s\", \"volume\": \"m^3\", \"edges\": \"m^3\", \"exchange\": \"1/s\"},\n"
        << "  \"grid\": {\"v_min\": " << num(k.edges.front()) << ", \"ratio\": " << num(ratio) << ", \"classes\": " << n
        << ", \"edges\": " << json_array(k.edges, 1) << ", \"pivots\": " << json_array(k.pivots, 1) << "},\n"
        << "  \"compartment\": " << o.compartment << ", \"compartments\": " << k.compartments << ", \"compartment_mode\": "
        << json_string(k.compartment_mode) << ", \"partition\": " << json_string(k.partition) << ",\n"
        << "  \"window\": {\"label\": " << json_string(k.window_label) << ", \"start\": " << num(k.start) << ", \"end\": " << num(k.end)
        << ", \"windows\": " << k.windows << "},\n"
        << "  \"volume\": " << num(k.volume) << ",\n"
        << "  \"beta\": " << json_array(beta, n) << ",\n  \"beta_err\": " << json_array(beta_err, n) << ",\n"
        << "  \"beta_measured\": " << json_array(k.beta_measured, n) << ",\n  \"filled\": " << (o.fill ? "true" : "false")
        << ", \"fit\": {\"K\": " << num(k.fit_K) << ", \"exponent\": " << num(k.fit_exponent) << "},\n  \"C\": " << json_array(k.C, n) << ",\n"
        << "  \"C_err\": " << json_array(k.C_err, n) << ",\n  \"collisions\": " << json_array(k.collisions, n) << ",\n"
        << "  \"N_mean\": " << json_array(k.N_mean, 1) << ",\n  \"exchange\": " << json_array(k.exchange, k.compartments) << ",\n"
        << "  \"provenance\": {\"source\": " << json_string(o.run_dir + "/kernels.h5") << ", \"config_hash\": " << json_string(k.config_hash)
        << ", \"granulate_version\": " << json_string(k.granulate_version) << "}\n}\n";
      f.flush();
      if (!f) throw IoError(tmp + ": cannot write (disk full?)");
    } else {
      H5::Exception::dontPrint();
      try {
        H5::H5File f(tmp, H5F_ACC_TRUNC);
        H5::Group root = f.openGroup("/");
        h5::attr(root, "format", std::string("granulate-kernel"));
        h5::attr(root, "schema_version", 2LL);
        h5::attr(root, "beta_unit", unit);
        h5::attr(root, "compartment", (long long)o.compartment);
        h5::attr(root, "compartments", (long long)k.compartments);
        h5::attr(root, "partition", k.partition);
        h5::attr(root, "window", k.window_label);
        h5::attr(root, "start", k.start);
        h5::attr(root, "end", k.end);
        h5::attr(root, "volume", k.volume);
        h5::attr(root, "config_hash", k.config_hash);
        h5::attr(root, "granulate_version", k.granulate_version);
        h5::attr(root, "filled", (long long)(o.fill ? 1 : 0));
        h5::attr(root, "fit_K", k.fit_K);
        h5::attr(root, "fit_exponent", k.fit_exponent);
        h5::dataset(root, "collision_frequency", beta, {n, n});  // the name `granulate pbm` reads: beta
        h5::dataset(root, "beta_err", beta_err, {n, n});
        h5::dataset(root, "beta_measured", k.beta_measured, {n, n});
        h5::dataset(root, "C", k.C, {n, n});
        h5::dataset(root, "C_err", k.C_err, {n, n});
        h5::dataset(root, "collisions", k.collisions, {n, n});
        h5::dataset(root, "N_mean", k.N_mean, {n});
        h5::dataset(root, "edges", k.edges, {n + 1});
        h5::dataset(root, "pivots", k.pivots, {n});
        h5::dataset(root, "exchange", k.exchange, {k.compartments, k.compartments});
        f.close();
      } catch (const H5::Exception& e) {
        throw IoError(tmp + ": cannot write (" + e.getDetailMsg() + ")");
      }
    }
    fs::rename(tmp, o.out);
    log.info("wrote " + o.out + ": beta " + std::to_string(n) + " x " + std::to_string(n) + ", compartment " + std::to_string(o.compartment) +
             ", " + k.window_label + " (" + format + ")");
    return 0;
  } catch (...) {
    return report_exception(o.run_dir);
  }
}

}  // namespace granulate::coupling
