#!/usr/bin/env bash
# One-time (idempotent) set-up on a fresh Debian 12 machine: Python venv with the package and its
# test tools, SUNDIALS for CMake, and the FMUs in build/fmus/. Called by run_paper.sh and test.sh.
#   scripts/setup.sh [--sanitize]   (--sanitize also builds the ASan/UBSan tree for the C tests)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "${root}"

need_apt=()
command -v cmake >/dev/null || need_apt+=(cmake)
command -v gcc >/dev/null || need_apt+=(gcc)
command -v dpkg >/dev/null || { echo "setup: this set-up needs a Debian-based system" >&2; exit 1; }
if ((${#need_apt[@]})); then
  apt-get update -qq && apt-get install -y -qq "${need_apt[@]}"
fi

if [[ ! -x .venv/bin/python ]]; then
  if ! python3 -m venv .venv 2>/dev/null; then
    echo "setup: installing python3-venv" >&2
    apt-get update -qq && apt-get install -y -qq python3-venv
    rm -rf .venv && python3 -m venv .venv
  fi
fi
stamp=".venv/.installed-$(sha1sum pyproject.toml | cut -c1-12)"
if [[ ! -f "${stamp}" ]]; then
  .venv/bin/python -m pip install -q --upgrade pip
  .venv/bin/python -m pip install -q -e ".[test]"
  touch "${stamp}"
fi

bash scripts/build_fmus.sh
if [[ "${1:-}" == "--sanitize" ]]; then
  bash scripts/build_fmus.sh --sanitize
fi
