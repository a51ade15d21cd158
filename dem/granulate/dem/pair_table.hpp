#pragma once
// Contact coefficients of every material pair. Up to kDenseLimit materials they are a dense table (one row
// per material, read by the force loop without a branch per contact); above it, memory would grow with
// the square of the material count (6,000 materials: 2.3 GB), so the coefficients are derived per
// contact from the two materials' moduli and the default coefficients, with the explicit pair overrides
// kept in a hash map: memory linear in materials + overrides.
#include <algorithm>
#include <cstdint>
#include <unordered_map>
#include <vector>

#include "granulate/dem/contact_law.hpp"

namespace granulate::dem {

/// The engine's copy of a pair's coefficients (the engine does not depend on the config framework; setup
/// fills it from `interactions`, where the defaults of table 2.4 live).
struct PairCoeffs {
  double restitution = 0, sliding_friction = 0, rolling_friction = 0;
};

class PairTable {
 public:
  static constexpr std::size_t kDenseLimit = 256;  // 256^2 x 64 B = 4 MiB
  struct Override {
    int a, b;
    PairCoeffs c;
  };
  /// G and nu per material; defaults for every pair; overrides for some (later ones win).
  void build(std::vector<double> G, std::vector<double> nu, const PairCoeffs& defaults, const std::vector<Override>& overrides,
             double kn_lin, double kt_ratio) {
    G_ = std::move(G);
    nu_ = std::move(nu);
    def_ = defaults;
    kn_ = kn_lin;
    kt_ = kt_ratio;
    nm_ = G_.size();
    over_.clear();
    for (const auto& o : overrides) over_[key(o.a, o.b)] = o.c;
    table_.clear();
    if (nm_ <= kDenseLimit) {
      table_.resize(nm_ * nm_);
      for (std::size_t a = 0; a < nm_; ++a)
        for (std::size_t b = 0; b < nm_; ++b) table_[a * nm_ + b] = derive(int(a), int(b));
    }
  }
  /// The dense row of material a, or nullptr above kDenseLimit materials.
  const PairParams* row(int a) const { return table_.empty() ? nullptr : &table_[std::size_t(a) * nm_]; }
  PairParams get(int a, int b) const { return table_.empty() ? derive(a, b) : table_[std::size_t(a) * nm_ + std::size_t(b)]; }
  /// The coefficients (restitution, friction) that apply to a pair: an override or the defaults.
  PairCoeffs coeffs(int a, int b) const {
    auto it = over_.find(key(a, b));
    return it == over_.end() ? def_ : it->second;
  }
  bool overridden(int a, int b) const { return over_.count(key(a, b)) != 0; }
  std::size_t materials() const { return nm_; }
  /// One key per unordered pair {a, b}.
  static std::uint64_t key(int a, int b) {
    const auto lo = std::uint64_t(std::min(a, b)), hi = std::uint64_t(std::max(a, b));
    return (hi << 32) | lo;
  }

 private:
  PairParams derive(int a, int b) const {
    const PairCoeffs c = coeffs(a, b);
    return make_pair_params(G_[std::size_t(a)], nu_[std::size_t(a)], G_[std::size_t(b)], nu_[std::size_t(b)], c.restitution,
                            c.sliding_friction, c.rolling_friction, kn_, kt_);
  }
  std::size_t nm_ = 0;
  std::vector<double> G_, nu_;
  PairCoeffs def_;
  double kn_ = 0, kt_ = 2.0 / 7.0;
  std::unordered_map<std::uint64_t, PairCoeffs> over_;
  std::vector<PairParams> table_;
};

}  // namespace granulate::dem
