#!/usr/bin/env bash
# Set up dolfinx_halo on Debian 12 (bookworm) or 13 (trixie), then optionally run something.
#
#   ./setup.sh          install Debian's FEniCSx packages (skipping those present),
#                       make .venv (from /usr/bin/python3, --system-site-packages)
#                       and install this package into it, editable
#   ./setup.sh demo     ... then run the main job under mpirun -n 2
#   ./setup.sh test     ... then run the test suite, serially and under mpirun -n 2
#   ./setup.sh deps     only the Debian packages (used by the Dockerfile)
set -euo pipefail
cd "$(dirname "$0")"

PACKAGES=(python3-dolfinx python3-petsc4py python3-mpi4py python3-ufl python3-basix
          python3-h5py python3-h5py-mpi openmpi-bin python3-matplotlib python3-pytest python3-venv
          python3-setuptools python3-pip python3-gmsh python3-scipy
          # the march along the characteristics (dolfinx_halo/start) compiled: 3-4x faster
          python3-numba
          # microscope images for fit --image (TIFF z-stacks, ImageJ/OME pixel sizes; PNG by Pillow)
          python3-tifffile python3-pil
          # optimised BLAS/LAPACK for numpy and PETSc (Debian's default is the reference
          # one): the dense eigenvalues of demo_phase 2-5x faster; serial, so MPI ranks
          # do not oversubscribe the cores with BLAS threads
          libopenblas0-serial)

# what the test suite adds: ParaView's pvbatch under a virtual X server, for the test that
# renders a run folder with paraview/render_run.py (skipped where they are missing), and xdist
TEST_PACKAGES=(paraview python3-paraview xvfb
               # the serial suite over the cores (pytest -n 2: one worker a core), the types check
               python3-pytest-xdist python3-mypy)

as_root() { if [ "$(id -u)" = 0 ]; then "$@"; else sudo "$@"; fi; }

install_deps() {
    local missing=() wanted=("${PACKAGES[@]}")
    [ "${1:-}" = test ] && wanted+=("${TEST_PACKAGES[@]}")
    for p in "${wanted[@]}"; do
        dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
    done
    if [ ${#missing[@]} -gt 0 ]; then
        echo "setup.sh: installing ${missing[*]}"
        as_root apt-get update -q
        as_root env DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends "${missing[@]}"
    fi
}

install_venv() {
    if [ ! -x .venv/bin/python ]; then
        /usr/bin/python3 -m venv --system-site-packages .venv
    fi
    .venv/bin/python -m pip install -q --no-build-isolation --no-deps -e .
}

# OpenMPI refuses to run as root unless told; containers and CI run as root.
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
export OMPI_MCA_rmaps_base_oversubscribe=1 PRTE_MCA_rmaps_default_mapping_policy=:oversubscribe  # OpenMPI 4, 5

case "${1:-}" in
    deps) install_deps; exit 0 ;;
    ""|demo|test) install_deps "${1:-}"; install_venv ;;
    *) echo "usage: ./setup.sh [demo|test|deps]" >&2; exit 2 ;;
esac

case "${1:-}" in
    demo)
        mpirun -n 2 .venv/bin/python -m dolfinx_halo demo_merge ;;
    test)
        .venv/bin/python -m pytest -q -rs --color=no -p no:cacheprovider -n 2 --dist loadfile tests
        mpirun -n 2 .venv/bin/python -m mpi4py -m pytest -q --color=no -p no:cacheprovider tests ;;
    *)
        echo "setup.sh: ready. Activate with:  . .venv/bin/activate" ;;
esac
