#!/usr/bin/env bash
# Installs Debian's `rt-tests` package, which provides `cyclictest`, the baseline the
# skyloop latency harness (latency-tests/src/cyclictest.rs) measures against.
# Idempotent: does nothing when cyclictest is already on PATH.
set -euo pipefail
exec "$(dirname "$0")/install-debian-package.sh" cyclictest rt-tests
