#!/usr/bin/env bash
# The main job: builds the skyloop binaries (the `demo` profile: release's optimisation
# without link-time optimisation, so that a cold build takes minutes, not a quarter of an
# hour; same results, see Cargo.toml) and runs `skyloop demo` — the bump at
# 12 m/s, passive then skyhook-nonlinear, each in the real three-process loop at 1 kHz —
# on the embedded default configuration. Extra arguments go to `skyloop demo`
# (e.g. --out DIR, --loop-config FILE); `--config FILE` before them replaces the vehicle.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --profile demo --workspace --locked
exec target/demo/skyloop demo "$@"
