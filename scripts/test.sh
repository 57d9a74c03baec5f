#!/usr/bin/env bash
# The whole test suite: what the README calls "run all tests" and what CI runs.
# The loop tests start the real service binaries (skyloop-plant, -observer, -controller)
# and the control-law plugins (cdylibs, which `cargo test` does not build) from the target
# directory, so the whole workspace is built first with the test profile.
# System tools: the latency harness's test uses cyclictest (rt-tests) as its baseline;
# it is installed here, idempotently. If it cannot be installed, the suite still runs and
# that test says the baseline is absent.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-rt-tests.sh || echo "test.sh: cyclictest could not be installed; the latency harness test will report its baseline as absent" >&2
cargo build --workspace --profile test --locked
cargo test --workspace --locked "$@"
