#!/usr/bin/env bash
# Install everything demwf needs on Debian 12 and run the default experiment.
#   ./install.sh            install LIGGGHTS (apt-get, if missing), a virtual
#                           environment .venv with demwf, then run pair-tensile
#   ./install.sh --no-run   install only
set -euo pipefail
cd "$(dirname "$0")"
SUDO=""
[ "$(id -u)" -eq 0 ] || SUDO="sudo"
need=()
command -v liggghts >/dev/null 2>&1 || need+=(liggghts)
command -v mpirun >/dev/null 2>&1 || need+=(openmpi-bin)
python3 -c 'import venv, ensurepip' >/dev/null 2>&1 || need+=(python3-venv)
if [ ${#need[@]} -gt 0 ]; then
  echo "install.sh: apt-get install ${need[*]}"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${need[@]}" >/dev/null
fi
if [ ! -x .venv/bin/python ]; then
  # system site packages: reuse what the machine already has, install the rest
  python3 -m venv --system-site-packages .venv
fi
.venv/bin/python -m pip install -q --disable-pip-version-check -e '.[test]' 2>&1 | grep -v -i "warning" || true
.venv/bin/python -c "import demwf, numba, h5py" || { echo "install.sh: demwf did not install" >&2; exit 1; }
echo "install.sh: demwf installed in .venv ($(liggghts -log none -h 2>/dev/null | head -1 | cut -c1-60))"
if [ "${1:-}" != "--no-run" ]; then
  # E5 at the source's parameters; LIGGGHTS needs restitution > 0.05 (see README)
  .venv/bin/demwf run pair-tensile --substitute-restitution 0.06
fi
