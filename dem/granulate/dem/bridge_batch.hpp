#pragma once
// A batch of particle-particle liquid bridges in structure-of-arrays form: the geometry and capillary force
// of WetModel::bridge_forces' first pass (per bridge, independent of every other bridge), written so that
// the compiler vectorises it: the same operations in the same order per lane as the scalar code
// (vec3.hpp's operators, bridge::reduced_radius, bridge::capillary_pp_cos), hence the same bits;
// tests/test_wet_physics.cpp compares them in every branch. Wall bridges (a footing query per bridge) and the
// viscous dampers (a logarithm) stay scalar.

namespace granulate::dem {

struct BridgeBatch {
  static constexpr int kB = 32;
  // Inputs: centre difference d = x_i - x_j, radii, masses, velocities, angular velocities, the bridge's
  // liquid volume (m^3) and surface tension (N/m).
  double dx[kB], dy[kB], dz[kB], ri[kB], rj[kB], mi[kB], mj[kB];
  double vix[kB], viy[kB], viz[kB], wix[kB], wiy[kB], wiz[kB], vjx[kB], vjy[kB], vjz[kB], wjx[kB], wjy[kB], wjz[kB];
  double V[kB], gamma[kB];
  // Outputs: unit normal from j to i, gap S (m, < 0 in overlap), reduced radius and mass, relative
  // velocity of the surface points at the middle of the gap, capillary force (N; computed for every lane,
  // used where S is within the rupture distance).
  double nx[kB], ny[kB], nz[kB], S[kB], Rs[kB], ms[kB], vrx[kB], vry[kB], vrz[kB], fcap[kB];
};

/// Lanes [0, n) of b: the geometry and capillary force (contact angle given as its cosine).
void bridge_batch(BridgeBatch& b, int n, double cos_theta);

}  // namespace granulate::dem
