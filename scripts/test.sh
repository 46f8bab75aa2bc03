#!/usr/bin/env bash
# The whole test suite: installs the reference engines where missing, runs every
# test in release mode (the physics tests integrate real beds) with the engine
# tests on, then the quick cross-check against LAMMPS, LIGGGHTS and Yade, which
# prints its agreement table and fails on any disagreement.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-engines.sh
cargo test --release --locked --features engines
cargo run --release --locked --quiet -- xcheck --suite quick --out runs/xcheck-quick --force \
    --junit runs/xcheck-quick/junit.xml --summary runs/xcheck-quick/SUMMARY.md
