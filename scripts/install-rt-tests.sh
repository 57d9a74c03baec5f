#!/usr/bin/env bash
# Installs Debian's `rt-tests` package, which provides `cyclictest`, the baseline the
# skyloop latency harness (latency-tests/src/cyclictest.rs) measures against.
# Idempotent: does nothing when cyclictest is already on PATH.
set -euo pipefail

if existing="$(command -v cyclictest 2>/dev/null)"; then
    echo "install-rt-tests: cyclictest already installed at ${existing}; nothing to do"
    exit 0
fi

if ! command -v apt-get >/dev/null 2>&1; then
    echo "install-rt-tests: apt-get not found; install the 'rt-tests' package (cyclictest) with your distribution's package manager" >&2
    exit 1
fi

SUDO=()
if [[ "$(id -u)" -ne 0 ]]; then
    if command -v sudo >/dev/null 2>&1; then
        SUDO=(sudo)
    else
        echo "install-rt-tests: not running as root and sudo is not available; run this script as root (it installs the 'rt-tests' package with apt-get)" >&2
        exit 1
    fi
fi

export DEBIAN_FRONTEND=noninteractive
# Try without refreshing the package lists first; refresh only if that fails.
if ! "${SUDO[@]}" env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq rt-tests >/dev/null 2>&1; then
    "${SUDO[@]}" env DEBIAN_FRONTEND=noninteractive apt-get update -qq
    "${SUDO[@]}" env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq rt-tests
fi

# `cyclictest --help` exits non-zero on some versions, so verify by lookup instead.
if ! installed="$(command -v cyclictest 2>/dev/null)"; then
    echo "install-rt-tests: installed 'rt-tests' but cyclictest is still not on PATH" >&2
    exit 1
fi

echo "install-rt-tests: installed rt-tests; cyclictest is at ${installed}"
