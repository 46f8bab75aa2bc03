#!/usr/bin/env bash
# Installs the three reference engines the cross-check needs, only where missing:
#   LAMMPS 22 Jul 2025 (pip wheel with MPI, DPD-BASIC, GRANULAR, OPENMP) into .venv/ of this repo,
#   LIGGGHTS 3.8.0 from Debian 12 (package 3.8.0+repack1-9+b2, without recommends:
#   the full set pulls in ParaView),
#   Yade 2023.02a from Debian 12 (package 2023.02a-1, without recommends; about 150 packages).
# Each is pinned: a present engine of another version fails here, naming both.
# Idempotent: when all answer, it only prints where they are.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
venv="$root/.venv"
lammps_pin="lammps[mpi]==2025.7.22.4.0"

lmp_is_pinned() { [ -x "$venv/bin/lmp" ] && case "$("$venv/bin/lmp" -h 2>/dev/null)" in *"22 Jul 2025"*) true ;; *) false ;; esac; }

if lmp_is_pinned; then
  echo "LAMMPS:   $venv/bin/lmp (present)"
else
  echo "LAMMPS:   installing $lammps_pin into $venv"
  python3 -m venv "$venv"
  "$venv/bin/python" -m pip install --quiet --disable-pip-version-check "$lammps_pin"
  lmp_is_pinned || { echo "LAMMPS install did not give lmp 22 Jul 2025" >&2; exit 1; }
  echo "LAMMPS:   $venv/bin/lmp (installed)"
fi

# A Debian package whose command is on the PATH once installed, at the pinned
# version: another version is an error, since the cross-check's figures and the
# decks' keywords were established against this one.
apt_engine() {
  local label=$1 command=$2 version=$3
  if ! command -v "$command" >/dev/null 2>&1; then
    echo "$label installing Debian package $command=$version"
    if [ "$(id -u)" -ne 0 ]; then
      echo "$command needs root for apt-get: run 'sudo apt-get install -y --no-install-recommends $command=$version'" >&2
      exit 1
    fi
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq
    apt-get install -y -qq --no-install-recommends "$command=$version" >/dev/null
    command -v "$command" >/dev/null || { echo "apt-get did not provide $command" >&2; exit 1; }
  fi
  local found
  found=$(dpkg-query -W -f='${Version}' "$command" 2>/dev/null || echo "not from a Debian package")
  if [ "$found" != "$version" ]; then
    echo "$label $(command -v "$command") is version $found; the cross-check is pinned to $version" >&2
    echo "  (apt-get install -y --no-install-recommends $command=$version)" >&2
    exit 1
  fi
  echo "$label $(command -v "$command") ($command $version)"
}

apt_engine "LIGGGHTS:" liggghts "3.8.0+repack1-9+b2"
apt_engine "Yade:    " yade "2023.02a-1"
