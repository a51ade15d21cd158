#!/usr/bin/env bash
# Regenerates docs/config.md from the configuration structs (the single source of truth for keys,
# defaults, units and ranges). Usage: scripts/gen_config_docs.sh [path/to/granulate]
set -euo pipefail
cd "$(dirname "$0")/.."
bin="${1:-build/app/granulate}"
{
  cat docs/config.header.md
  "$bin" config-docs
} > docs/config.md
echo "wrote docs/config.md"
