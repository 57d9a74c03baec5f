#!/usr/bin/env bash
# Installs the system tools and the independent judges the test suite needs, idempotently
# (each installer does nothing when its tool is already there):
#   cyclictest (rt-tests)      the latency harness's baseline
#   tmux                       the screen test of `skyloop top`
#   FMPy                       the FMU tests' independent FMI importer (and the FMI headers
#                              the hand-built test FMU is compiled against)
#   Python's mcap reader       the judge of the recorder's CDR encoding
#   Python's jsonschema        the judge of the recorder's JSON Schemas
# Each Python tool lives in its own venv under target/. A tool that cannot be installed is
# reported here and its tests say that they skipped; this script still exits 0. Network
# bound and light on CPU, so .ci/run starts it beside the build. (The stock iox2 CLI, a
# cargo build, is started by scripts/test.sh instead: it would compete with the build.)
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-rt-tests.sh >/dev/null || echo "install-test-tools: cyclictest could not be installed; the latency harness test will report its baseline as absent" >&2
scripts/install-debian-package.sh tmux tmux >/dev/null || echo "install-test-tools: tmux could not be installed; the screen test of skyloop top will say it skipped" >&2
scripts/install-fmpy.sh >/dev/null || echo "install-test-tools: FMPy could not be installed; the FMU tests will say they skipped" >&2
scripts/install-mcap-python.sh >/dev/null || echo "install-test-tools: Python's mcap reader could not be installed; the recording crate's python_reader test will say it skipped" >&2
scripts/install-jsonschema-python.sh >/dev/null || echo "install-test-tools: Python's jsonschema could not be installed; the JSON Schema checks of the recording tests will say they skipped" >&2
