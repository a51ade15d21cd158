#pragma once
// HDF5 run file (layout in docs/output.md) plus an XDMF index so ParaView opens the snapshots directly.
// The file is flushed after every output, so an interrupted run leaves a readable file.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "granulate/dem/system.hpp"
#include "granulate/h5.hpp"

namespace H5 {
class H5File;
}

namespace granulate::dem {

class RunWriter {
 public:
  /// Creates `dir/run.h5` (or, when resuming, opens it and drops every row and snapshot after resume_step).
  /// `contacts`: every snapshot also holds the contacts that System::capture_contacts kept for its step.
  RunWriter(const std::string& dir, const System& s, const std::string& resolved_config, bool resume, long long resume_step,
            bool contacts = false);
  ~RunWriter();
  RunWriter(const RunWriter&) = delete;
  RunWriter& operator=(const RunWriter&) = delete;

  /// Appends a time-series row (if `row`; its collision frequencies from `collisions`) and a particle
  /// snapshot (if `snapshot`); flushes the file.
  void write(const System& s, bool row, bool snapshot, const CollisionTally& collisions = {});
  const std::string& path() const { return h5_path_; }
  long long snapshots() const { return nsnap_; }

 private:
  void append_row(const System& s, const CollisionTally& collisions);
  void write_snapshot(const System& s);
  long long write_contacts(H5::Group& g, const System& s);  // returns the particle pairs written
  void write_xdmf();   // the whole index
  void append_xdmf();  // the newest snapshot only
  void truncate_after(long long step);

  std::string dir_, h5_path_, xmf_path_;
  std::unique_ptr<H5::H5File> file_;
  long long nrows_ = 0, nsnap_ = 0;
  bool wet_ = false, contacts_ = false;
  std::vector<h5::Series> profiles_;  // wet: viscosity vs height, vs radius, velocity field
  std::vector<std::string> columns_;  // time-series columns (the wet ones in wet scenes)
  std::vector<h5::Series> series_;    // their datasets, in the same order
  std::vector<std::string> mesh_names_;
  std::vector<long long> mesh_vertices_, mesh_triangles_;
  struct SnapInfo {
    std::string group;
    double time;
    long long n;
    long long contacts = -1;  // particle pairs in the snapshot's contacts group, -1: no group
  };
  std::vector<SnapInfo> snaps_;
  long long xmf_body_end_ = 0;
  std::uintmax_t last_growth_ = 0;  // bytes the previous output added to run.h5  // byte offset of the footer in run.xmf
  std::string xdmf_grid(const SnapInfo& sn) const;
};

}  // namespace granulate::dem
