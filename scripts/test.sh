#!/usr/bin/env bash
# The whole test suite: what the README calls "run all tests" and what CI runs.
# The loop tests start the real service binaries (skyloop-plant, -observer, -controller)
# and the control-law plugins (cdylibs, which `cargo test` does not build) from the target
# directory, so the whole workspace is built first with the test profile.
# The system tools and independent judges the tests need (cyclictest, tmux, FMPy,
# Python's mcap reader and jsonschema) are installed by scripts/install-test-tools.sh,
# idempotently; the stock iox2 CLI judges that an instance's iceoryx2.toml lets
# iceoryx2's own tools see it. If one cannot be installed, the suite still runs and that
# test says what is absent.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-test-tools.sh
# The stock iox2 CLI (a cargo build of iceoryx2-cli, ≈ 1.5 min of CPU) builds in the
# background while the suite builds and runs; its test waits for it (a lock) and says
# that it skipped, and why, if it could not be installed.
mkdir -p target
scripts/install-iox2-cli.sh >/dev/null 2>target/install-iox2-cli.log &
# --lib --bins --tests: the same targets, hence the same features (dev-dependencies
# unified in), as `cargo test` builds, so that it links what is built here instead of
# building most of the tree a second time; --lib builds the plugins' cdylibs.
cargo build --workspace --profile test --lib --bins --tests --locked
cargo test --workspace --locked "$@"
