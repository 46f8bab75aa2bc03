#!/usr/bin/env bash
# The whole test suite: installs the reference engines and a single-node Slurm
# where missing, runs every test in release mode (the physics tests integrate
# real beds) with the engine and scheduler tests on, then the quick cross-check against LAMMPS, LIGGGHTS and Yade, which
# prints its agreement table and fails on any disagreement.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-engines.sh
# A single-node Slurm on localhost, for the test that submits a sweep's job array.
scripts/install-slurm.sh
# The vector widths this machine has, named so that the lane tests fail rather
# than pass untested should a width go missing from under them.
if [ -z "${VIBROBED_TEST_LANES:-}" ] && [ -r /proc/cpuinfo ]; then
  flags=$(grep -m1 '^flags' /proc/cpuinfo)
  lanes=""
  case " $flags " in *" avx2 "*) case " $flags " in *" fma "*) lanes="avx2" ;; esac ;; esac
  case " $flags " in *" avx512f "*) case " $flags " in *" avx512vl "*) case " $flags " in *" avx512dq "*)
    [ -n "$lanes" ] && lanes="$lanes avx512" ;; esac ;; esac ;; esac
  export VIBROBED_TEST_LANES="$lanes"
fi
echo "vector lanes tested: scalar ${VIBROBED_TEST_LANES:-}"
cargo test --release --locked --features engines
cargo run --release --locked --quiet -- xcheck --suite quick --out runs/xcheck-quick --force \
    --junit runs/xcheck-quick/junit.xml --summary runs/xcheck-quick/SUMMARY.md
