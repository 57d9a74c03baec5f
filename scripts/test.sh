#!/usr/bin/env bash
# The whole test suite: what the README calls "run all tests" and what CI runs.
# The loop tests start the real service binaries (skyloop-plant, -observer, -controller)
# and the control-law plugins (cdylibs, which `cargo test` does not build) from the target
# directory, so the whole workspace is built first with the test profile.
# System tools: the latency harness's test uses cyclictest (rt-tests) as its baseline, and
# `skyloop top`'s screen test runs it in tmux; the FMU tests are judged by FMPy (an
# independent FMI importer, in a Python venv under target/; it also ships the FMI headers
# the hand-built test FMU is compiled against); the stock iox2 CLI judges that an
# instance's iceoryx2.toml lets iceoryx2's own tools see it. All are installed here,
# idempotently. If one cannot be installed, the suite still runs and that test says what
# is absent.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-rt-tests.sh || echo "test.sh: cyclictest could not be installed; the latency harness test will report its baseline as absent" >&2
scripts/install-debian-package.sh tmux tmux || echo "test.sh: tmux could not be installed; the screen test of skyloop top will say it skipped" >&2
scripts/install-fmpy.sh >/dev/null || echo "test.sh: FMPy could not be installed; the FMU tests will say they skipped" >&2
scripts/install-mcap-python.sh >/dev/null || echo "test.sh: Python's mcap reader could not be installed; the recording crate's python_reader test will say it skipped" >&2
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
