#include "couple_inputs.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <memory>
#include <sstream>

#include "granulate/config.hpp"
#include "granulate/dem/checkpoint.hpp"
#include "granulate/h5.hpp"
#include "granulate/log.hpp"

namespace granulate::coupling {

namespace fs = std::filesystem;

namespace {

std::string resolve(const std::string& base, const std::string& f) {
  fs::path p = f;
  if (p.is_relative()) p = fs::path(base) / p;
  return p.string();
}

}  // namespace

std::string read_text(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::ostringstream os;
  os << f.rdbuf();
  return os.str();
}

std::uint64_t config_hash(const std::string& config_path, const std::string& scene_path, const std::string& pbm_path) {
  return dem::fnv1a(read_text(config_path) + "\n--\n" + read_text(scene_path) + "\n--\n" + read_text(pbm_path));
}

std::string config_fingerprint(std::uint64_t hash) {
  std::ostringstream os;
  os << std::hex << std::setw(16) << std::setfill('0') << hash;
  return os.str();
}

std::uint64_t start_hash(const CoupleInputs& in) {
  const dem::SafetyConfig& sf = in.scene.safety;
  std::ostringstream os;
  os.precision(17);
  os << read_text(in.scene_path) << "\n--\nseed " << in.scene.simulation.seed << "\nmax_speed " << sf.max_speed << "\nmax_overlap_ratio "
     << sf.max_overlap_ratio;
  if (sf.domain)
    os << "\ndomain " << sf.domain->min.x << ' ' << sf.domain->min.y << ' ' << sf.domain->min.z << ' ' << sf.domain->max.x << ' ' << sf.domain->max.y
       << ' ' << sf.domain->max.z;
  os << "\nwindow.start " << (in.scene.coupling ? in.scene.coupling->window.start : 0.0);
  return dem::fnv1a(os.str());
}

void apply_coalescing_pairs(pbm::PbmModel& model, const std::string& pairs) {
  if (!model.net2) return;
  for (std::size_t c = 0; c < model.net2->compartments(); ++c) {
    model.net2->set_aggregation_share(c, pairs == "liquid-share");
    std::vector<double> w;
    if (pairs == "liquid") {
      w.assign(model.net2->liquid_grid().size(), 1.0);
      w[0] = 0.0;  // the dry class: granules without liquid do not coalesce
    }
    model.net2->set_aggregation_weight(c, w);
  }
}

CoupleInputs load_couple_inputs(const std::string& config_path) {
  CoupleInputs in;
  CoupleConfig& cc = in.cc;
  dem::SceneConfig& scene = in.scene;
  pbm::PbmConfig& pc = in.pc;
  pbm::PbmModel& model = in.model;
  std::string &scene_path = in.scene_path, &pbm_path = in.pbm_path;
  Schedule& sched = in.sched;
  auto loc = std::make_shared<cfg::Locations>();
  cfg::Diagnostics d(config_path, loc);
  cc = cfg::load_file<CoupleConfig>(config_path, d);
  std::string base = fs::path(config_path).parent_path().string();
  if (base.empty()) base = ".";
  scene_path = resolve(base, cc.scene);
  pbm_path = resolve(base, cc.pbm);
  if (cc.scene.empty() || !fs::is_regular_file(scene_path)) d.error("scene", cc.scene, "an existing DEM scene file (looked for " + scene_path + ")");
  if (cc.pbm.empty() || !fs::is_regular_file(pbm_path)) d.error("pbm", cc.pbm, "an existing population balance file (looked for " + pbm_path + ")");
  d.throw_if_errors();
  scene = dem::load_scene(scene_path);
  if (cc.dem_seed >= 0) scene.simulation.seed = cc.dem_seed;
  // The couple file's coupling and safety sections replace the scene's, checked as a scene's would be
  // (their key paths and lines are this file's).
  if (cc.safety) scene.safety = *cc.safety;
  if (cc.coupling) scene.coupling = cc.coupling;
  if (cc.safety || cc.coupling) {
    dem::validate_scene(scene, d);
    d.throw_if_errors();
  }
  pc = pbm::load_pbm_config(pbm_path);
  model = pbm::build_model(pc, pbm_path);
  // The two must describe the same classes and compartments.
  if (!scene.coupling) d.error("scene", cc.scene, "a scene with a `coupling` section (docs/coupling.md)");
  else {
    const ClassesConfig& k = scene.coupling->classes;
    const bool same = std::size_t(k.count) == model.grid.size() && std::fabs(k.v_min / pc.grid.v_min - 1) < 1e-9 &&
                      std::fabs(k.ratio / pc.grid.ratio - 1) < 1e-9;
    if (!same)
      d.error("pbm", cc.pbm,
              "a grid equal to the scene's coupling.classes (v_min " + cfg::format_number(k.v_min) + ", ratio " + cfg::format_number(k.ratio) +
                  ", " + std::to_string(k.count) + " classes; the PBM has " + cfg::format_number(pc.grid.v_min) + ", " +
                  cfg::format_number(pc.grid.ratio) + ", " + std::to_string(pc.grid.classes) + ")");
    if (scene.coupling->compartments.count() != model.compartments())
      d.error("pbm", cc.pbm,
              std::to_string(scene.coupling->compartments.count()) + " compartments, as the scene's coupling.compartments makes (the PBM has " +
                  std::to_string(model.compartments()) + ")");
  }
  // The process schedule: couple.process, resolved against the scene's nozzles; the PBM file keeps no
  // schedule of its own (two would contradict each other).
  for (std::size_t q = 0; q < pc.compartments.size(); ++q) {
    const pbm::CompartmentConfig& k = pc.compartments[q];
    if (k.spray_rate > 0 || k.spray_start > 0 || k.spray_stop)
      d.error("pbm", cc.pbm,
              "a PBM without a spray schedule of its own (compartments[" + std::to_string(q) + "] has spray_rate " + cfg::format_number(k.spray_rate) +
                  "): a coupled run's spray is `process` in " + config_path + ", shared between the compartments by the DEM's spray split");
  }
  double scene_rate = 0, scene_time = 0;
  for (const auto& nz : scene.nozzles) {
    scene_rate += nz.mass_rate / 60000.0 / (scene.liquid ? scene.liquid->density : 1000.0);
    scene_time = std::max(scene_time, nz.stop_time - nz.start_time);
  }
  const ProcessConfig& pr = cc.process;
  if (pr.spray_rate && scene.nozzles.empty())
    d.error("process.spray_rate", cfg::format_number(*pr.spray_rate), "a scene with nozzles (the DEM measures where the spray goes); " + scene_path + " has none");
  sched.start = pr.spray_start;
  sched.rate = scene.nozzles.empty() ? 0.0 : pr.spray_rate.value_or(scene_rate);
  sched.stop = pr.spray_stop.value_or(sched.start + scene_time);
  sched.rpm = pr.rpm;
  if (sched.rate > 0) {
    if (!(sched.stop > sched.start))
      d.error("process.spray_stop", cfg::format_number(sched.stop), "a time after process.spray_start = " + cfg::format_number(sched.start));
    else if (sched.stop > pc.end_time * (1 + 1e-12))
      d.error("process.spray_stop", cfg::format_number(sched.stop), "at most the PBM's end_time = " + cfg::format_number(pc.end_time) + " s");
  }
  for (std::size_t q = 0; q < pr.rpm.size(); ++q) {
    const std::string key = "process.rpm[" + std::to_string(q) + "].time";
    if (!(pr.rpm[q].time < pc.end_time)) d.error(key, cfg::format_number(pr.rpm[q].time), "a time before the PBM's end_time = " + cfg::format_number(pc.end_time) + " s");
    else if (q > 0 && !(pr.rpm[q].time > pr.rpm[q - 1].time))
      d.error(key, cfg::format_number(pr.rpm[q].time), "a time after the change before it (" + cfg::format_number(pr.rpm[q - 1].time) + " s)");
  }
  if (!pr.rpm.empty() && !scene.granulator) {
    bool rotating = false;
    for (const auto& w : scene.walls) rotating = rotating || (w.mesh && w.mesh->rotation);
    if (!rotating) d.error("process.rpm", std::to_string(pr.rpm.size()) + " changes", "a scene with an impeller or a rotating mesh");
  }
  // Which pairs a kernel is per (couple.coalescing_pairs): those carrying liquid needs the PBM's liquid
  // classes and a kernel that counts wet pairs (docs/coupling.md, "Kernels for a PBM").
  // auto: liquid-share for static compartments. Dynamic compartments are themselves the liquid state (a
  // granule is in the viscous one while its surface liquid is), which the PBM's exchange, per solid class
  // and blind to liquid, does not keep: the PBM's liquid-carrying shares per compartment then say nothing
  // of the DEM's (measured: the quick WBA study's dynamic run did not grow, docs/performance.md "Coupling",
  // measurement 12), so there the kernel stays per pair of granules.
  if (cc.coalescing_pairs == "auto") {
    const bool dynamic = scene.coupling && scene.coupling->compartments.mode == "dynamic";
    cc.coalescing_pairs = model.net2 && cc.kernel != "all" && !dynamic ? "liquid-share" : "all";
  }
  const bool per_liquid = cc.coalescing_pairs != "all";
  if (per_liquid && !model.net2)
    d.error("coalescing_pairs", cc.coalescing_pairs, "all for a PBM without a liquid_grid: " + pbm_path + " has no liquid classes to tell the granules that carry liquid");
  else if (per_liquid && cc.kernel == "all")
    d.error("coalescing_pairs", cc.coalescing_pairs, "all with kernel: all (every collision coalesces, wet or dry)");
  d.throw_if_errors();
  apply_coalescing_pairs(model, cc.coalescing_pairs);
  // The PBM's spray against the DEM's: droplets land whole on the granules they hit. A PBM that sprays as a
  // continuous drift (or with other droplets) wets other granules than the DEM's windows measure; said, not
  // refused (a user may compare the two).
  if (model.net2 && sched.rate > 0) {
    double vd = 0;
    for (const auto& nz : scene.nozzles)
      for (const auto& m : scene.materials)
        if (m.name == nz.material) vd = std::max(vd, 4.0 / 3.0 * M_PI * m.radius * m.radius * m.radius);
    const double v = pc.spray_droplet_volume;
    if (vd > 0 && !(std::fabs(v / vd - 1) < 0.01))
      Log::get().warn(pbm_path + ": spray_droplet_volume " + cfg::format_number(v) + " m^3" + (v == 0 ? " (a continuous drift, every granule wetted)" : "") +
                      ", but the scene's droplets are " + cfg::format_number(vd) + " m^3: the PBM and the DEM wet different granules (docs/pbm.md, spray in whole droplets)");
  }
  return in;
}

double finish_couple_output(pbm::PbmWriter& writer, const pbm::Solution& sol, const std::string& status, double wall, double dem_wall,
                            std::size_t windows) {
  H5::Group root = writer.file().openGroup("/");
  h5::attr(root, "wall_seconds", wall);
  h5::attr(root, "dem_wall_seconds", dem_wall);
  h5::attr(root, "windows", (long long)windows);
  return writer.finish(sol, status);
}

std::optional<CoupleInputs> load_couple_inputs_or_report(const std::string& config_path) {
  try {
    return load_couple_inputs(config_path);
  } catch (const cfg::ConfigError& e) {
    Log::get().error(e.what());
  } catch (const std::exception& e) {
    Log::get().error(config_path + ": " + e.what());
  }
  return std::nullopt;
}

}  // namespace granulate::coupling
