#pragma once
// The built-in parametric high-shear granulator (SPEC §6): a cylindrical bowl with floor and lid, and a
// pitched-blade impeller with a hub, generated as triangle meshes from configuration.
#include "granulate/dem/config.hpp"
#include "granulate/dem/mesh.hpp"

namespace granulate::dem {

/// Bowl side wall, floor (z = 0) and, when configured, lid (z = bowl_height); axis = z through the origin.
TriMesh make_bowl_mesh(const GranulatorConfig& g);
/// Impeller in its rest pose (angle 0): hub cylinder from the floor to hub_height with a top cap, and
/// `blades` blades from the hub to tip_radius. Each blade is a closed prism whose cross-section is a
/// parallelogram: bottom edge at z = clearance, top edge blade_height higher and set back (against the
/// direction of rotation) by blade_height / tan(pitch), so that the leading face lifts particles.
TriMesh make_impeller_mesh(const ImpellerConfig& im);

}  // namespace granulate::dem
