#!/usr/bin/env bash
# The whole test suite: what the README calls "run all tests" and what CI runs.
# The loop tests start the real service binaries (skyloop-plant, -observer, -controller)
# from the target directory, so they are built first with the test profile.
# Installs nothing today: the suite needs only the Rust toolchain. Later suites that need
# system tools install them here, idempotently, and say so when a tool cannot be had.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --workspace --bins --profile test --locked
cargo test --workspace --locked "$@"
