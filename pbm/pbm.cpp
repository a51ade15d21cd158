// The population balance solver lands here (see docs/architecture.md). Intentionally empty for now.
namespace granulate::pbm {}
