// The DEM-PBM coupling lands here (see docs/architecture.md). Intentionally empty for now.
namespace granulate::coupling {}
