#!/usr/bin/env bash
# The main job: builds the skyloop binaries (release) and runs `skyloop demo` — the bump at
# 12 m/s, passive then skyhook-nonlinear, each in the real three-process loop at 1 kHz —
# on the embedded default configuration. Extra arguments go to `skyloop demo`
# (e.g. --out DIR, --loop-config FILE); `--config FILE` before them replaces the vehicle.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --workspace --locked
exec target/release/skyloop demo "$@"
