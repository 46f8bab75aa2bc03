#!/usr/bin/env bash
# The whole test suite: installs the reference engines where missing, then runs
# every test in release mode (the physics tests integrate real beds).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-engines.sh
cargo test --release --locked
