#pragma once
// pbm.h5, written as the run goes: static content (configuration, grids) first, then one row per output
// time appended to every time series and flushed, so an interrupted or failed run leaves a valid file up to
// its last output. The root attribute `status` says "running" until the run ends. Layout: docs/output.md.
#include <optional>
#include <string>
#include <vector>

#include "granulate/h5.hpp"
#include "granulate/pbm/config.hpp"
#include "granulate/pbm/cvode.hpp"
#include "granulate/pbm/grid.hpp"

namespace granulate::pbm {

struct Solution;

class PbmWriter {
 public:
  /// Creates (truncates) path. lgrid is null for a 1-D model. N0: the initial state (for the balances).
  PbmWriter(const std::string& path, const PbmConfig& c, const Grid& grid, const LiquidGrid* lgrid, const std::vector<double>& N0);
  /// Reopens path to continue a run (a coupled run's resume): keeps its first `rows` outputs and `triggers`
  /// trigger times (what came before the restart point), status "running" again.
  PbmWriter(const std::string& path, const PbmConfig& c, const Grid& grid, const LiquidGrid* lgrid, const std::vector<double>& N0, std::size_t rows,
            std::size_t triggers);
  /// Writes every output of sol not written yet, the new trigger times and the statistics so far; flushes.
  void write(const Solution& sol, const CvodeStats& stats);
  /// Writes the remaining outputs and the final status ("complete", "interrupted ...", "failed: ..."); returns
  /// the last volume balance error.
  double finish(const Solution& sol, const std::string& status);
  /// Solid volume of the initial state (m^3), the reference of the volume balance.
  double initial_volume() const { return solid0_; }
  /// The open file, for a caller that adds its own groups (the coupled run's windows).
  H5::H5File& file() { return file_; }

 private:
  std::string path_;
  std::uintmax_t row_bytes_ = 0;  // bytes one output adds, roughly
  H5::H5File file_;
  Grid grid_;
  std::optional<LiquidGrid> lgrid_;  // absent for a 1-D model
  std::size_t nc_, written_ = 0, triggers_written_ = 0;
  double solid0_ = 0, liquid0_ = 0, last_error_ = 0;
  h5::Series times_, number_, moments_, mean_, d10_, d50_, d90_, solid_, lost_, error_, triggers_;
  h5::Series number2_, liquid_, porosity_, sprayed_, overflow_, liquid_error_;  // 2-D only
  void append(const std::vector<double>& N, const std::vector<double>& extras, double t);
  void references(const std::vector<double>& N0);
  template <class F>
  void each_series(F&& f);
  void stats(const CvodeStats& s);
};

}  // namespace granulate::pbm
