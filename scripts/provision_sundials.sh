#!/usr/bin/env bash
# Give CMake a working SUNDIALS 6.x prefix and print its CMake config directory on stdout.
#
# 1. If the system already has SUNDIALS' CMake package (libsundials-dev installed), use it.
# 2. Otherwise unpack Debian's libsundials-dev and its runtime library packages into a
#    project-local prefix (build/deps/sundials). Debian's libsundials-dev depends on MPI, PETSc
#    and hypre (about 1 GB); we only need the serial CVODE, the dense routines and the static
#    archives, so we extract the packages with dpkg -x instead of installing them. The CMake
#    package in that prefix is relocatable (it computes its prefix from its own location).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
multiarch="$(gcc -print-multiarch 2>/dev/null || echo x86_64-linux-gnu)"

sys_cfg="/usr/lib/${multiarch}/cmake/sundials"
if [[ -f "${sys_cfg}/SUNDIALSConfig.cmake" && -f "/usr/lib/${multiarch}/libsundials_cvode.a" ]]; then
  echo "${sys_cfg}"
  exit 0
fi

prefix="${root}/build/deps/sundials"
cfg="${prefix}/usr/lib/${multiarch}/cmake/sundials"
if [[ -f "${cfg}/SUNDIALSConfig.cmake" && -f "${prefix}/usr/lib/${multiarch}/libsundials_cvode.a" ]]; then
  echo "${cfg}"
  exit 0
fi

# The CMake targets file checks that every library it names exists, so the runtime packages
# of every component are unpacked too (they are small: about 3 MB in all).
pkgs=(libsundials-dev libsundials-arkode5 libsundials-cvode6 libsundials-cvodes6 libsundials-ida6
      libsundials-idas5 libsundials-kinsol6 libsundials-nvecserial6 libsundials-nvecparallel-mpi6
      libsundials-nvecparallel-pthread6 libsundials-nvecparallel-openmp6
      libsundials-nvecparallel-hypre6 libsundials-nvecparallel-petsc6 libsundials-sunlinsol3
      libsundials-sunmatrix4)
debs="${root}/build/deps/debs"
mkdir -p "${debs}" "${prefix}"
(
  cd "${debs}"
  if ! apt-get download "${pkgs[@]}" >&2 2>/dev/null; then
    echo "provision_sundials: refreshing the apt package lists" >&2
    apt-get update -qq >&2
    apt-get download "${pkgs[@]}" >&2
  fi
)
for deb in "${debs}"/*.deb; do
  dpkg -x "${deb}" "${prefix}"
done
if [[ ! -f "${cfg}/SUNDIALSConfig.cmake" ]]; then
  echo "provision_sundials: SUNDIALSConfig.cmake not found after unpacking into ${prefix}" >&2
  exit 1
fi
echo "${cfg}"
