#!/usr/bin/env bash
# Regenerates docs/config.md from the configuration structs (the single source of truth for keys,
# defaults, units and ranges). Usage: scripts/gen_config_docs.sh [path/to/granulate]
set -euo pipefail
cd "$(dirname "$0")/.."
bin="${1:-build/app/granulate}"
{
  cat docs/config.header.md
  echo "### DEM scenes (\`granulate run\`, \`granulate check\`)"
  echo
  "$bin" config-docs dem
  echo
  echo "### Population balance runs (\`granulate pbm\`)"
  echo
  echo "Kernel file formats: [kernels.md](kernels.md)."
  echo
  "$bin" config-docs pbm
  echo
  echo "### Coupled runs (\`granulate couple\`)"
  echo
  echo "Documented in [coupling.md](coupling.md#coupled-runs-granulate-couple)."
  echo
  "$bin" config-docs couple
  echo
  echo "### Scale-down calculator (\`granulate scale\`)"
  echo
  "$bin" config-docs scale
} > docs/config.md
echo "wrote docs/config.md"
