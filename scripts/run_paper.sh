#!/usr/bin/env bash
# The main job: set-up, then the paper scenario end to end; results in results/.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "${root}"
bash scripts/setup.sh
.venv/bin/cosim run "$@"
