#!/usr/bin/env bash
# Configure and build every C target and package the FMUs into build/fmus/.
#   scripts/build_fmus.sh            release build in build/cmake
#   scripts/build_fmus.sh --sanitize ASan + UBSan build in build/cmake-asan (for the C tests)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "${root}"
py="${PYTHON:-${root}/.venv/bin/python}"
builddir="build/cmake"
extra=()
if [[ "${1:-}" == "--sanitize" ]]; then
  builddir="build/cmake-asan"
  extra=(-DSANITIZE=ON -DCMAKE_BUILD_TYPE=RelWithDebInfo -DFMU_OUTPUT_DIR="${root}/build/fmus-asan")
fi
sundials_dir="$(bash scripts/provision_sundials.sh)"
fmi_headers="$("${py}" -c 'import fmpy, os; print(os.path.join(os.path.dirname(fmpy.__file__), "c-code"))')"
cmake -S . -B "${builddir}" -DSUNDIALS_DIR="${sundials_dir}" -DFMI_HEADERS_DIR="${fmi_headers}" \
  -DPython3_EXECUTABLE="${py}" "${extra[@]}" >/dev/null
cmake --build "${builddir}" -j "$(nproc)"
