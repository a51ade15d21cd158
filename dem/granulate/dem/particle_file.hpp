#pragma once
// Particles from files (`particles.from_file`, docs/particle-files.md): a bed settled by an earlier run or
// by another DEM code is placed as given. Three formats:
//   csv       header line naming the columns (x y z r material vx vy vz wx wy wz, SI units), one particle
//             per line; blank lines and '#' comments allowed;
//   run       a snapshot of an earlier Granulate run.h5 (`run.h5@TIME`, or the last snapshot);
//   liggghts  a LIGGGHTS/LAMMPS `write_dump custom` text dump with at least `type radius x y z`
//             (`DUMP@STEP`, or the last timestep), atom types mapped to materials by `types`.
// Everything read is checked (finite, radius > 0, known material) and reported with file and line.
#include <iosfwd>
#include <optional>
#include <string>
#include <vector>

#include "granulate/dem/config.hpp"

namespace granulate::dem {

/// The file of an entry (relative to the configuration's folder) and the selector after '@' if any
/// (`run.h5@0.5`: time 0.5 s; `dump.liggghts@2000`: timestep 2000). A path that exists as written is
/// never split, so a file name containing '@' still works.
struct ParticleFilePath {
  std::string path;
  std::optional<std::string> selector;
};
ParticleFilePath resolve_particle_file(const ParticleFileConfig& f, const std::string& base_dir);

/// The format of an entry: its `format`, or, when `auto`, from the extension of the file
/// resolve_particle_file finds.
std::string particle_file_format(const ParticleFileConfig& f, const std::string& base_dir);

/// What one entry gave: the particles (as explicit particles: material, position, velocity, angular
/// velocity, radius), a line for the run log, and warnings (state that was not carried over).
struct FileParticles {
  std::vector<ExplicitParticle> particles;
  std::string note;
  std::vector<std::string> warnings;
};

/// Reads entry `k` of c.particles.from_file. Problems in the file's content throw InputError naming the
/// file and line (exit 2); a file that cannot be read throws IoError (exit 4).
FileParticles read_particle_file(const SceneConfig& c, std::size_t k);

// ---- the readers, separately (tests) ------------------------------------------------------------------
/// `materials`: the names a particle may have (the scene's non-rigid materials).
std::vector<ExplicitParticle> parse_particle_csv(std::istream& in, const std::string& name, const std::string& default_material,
                                                 const std::vector<std::string>& materials);
/// Returns the particles of the timestep `step` (or of the last one) and sets `chosen` to that timestep.
std::vector<ExplicitParticle> parse_liggghts_dump(std::istream& in, const std::string& name, const std::vector<std::string>& types,
                                                  std::optional<long long> step, long long& chosen);
/// The snapshot at `time` (within half the run's time step) or the last one; sets `chosen` to its time.
/// Droplets are left out and liquid is not carried (both reported in `warnings`).
std::vector<ExplicitParticle> read_run_snapshot(const std::string& path, std::optional<double> time, const std::vector<std::string>& materials,
                                                double& chosen, std::vector<std::string>& warnings);

}  // namespace granulate::dem
