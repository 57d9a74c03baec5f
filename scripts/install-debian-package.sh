#!/usr/bin/env bash
# install-debian-package.sh COMMAND PACKAGE: installs Debian's PACKAGE, which provides
# COMMAND, for the tests that need a system tool (cyclictest from rt-tests for the latency
# harness, tmux for `skyloop top`'s screen test). Idempotent: does nothing when COMMAND
# is already on PATH. Needs root or sudo, and apt-get.
set -euo pipefail

if [[ $# -ne 2 ]]; then
    echo "usage: $0 COMMAND PACKAGE" >&2
    exit 2
fi
tool="$1"
package="$2"
me="install-${package}"

if existing="$(command -v "${tool}" 2>/dev/null)"; then
    echo "${me}: ${tool} already installed at ${existing}; nothing to do"
    exit 0
fi

if ! command -v apt-get >/dev/null 2>&1; then
    echo "${me}: apt-get not found; install the '${package}' package (${tool}) with your distribution's package manager" >&2
    exit 1
fi

SUDO=()
if [[ "$(id -u)" -ne 0 ]]; then
    if command -v sudo >/dev/null 2>&1; then
        SUDO=(sudo)
    else
        echo "${me}: not running as root and sudo is not available; run this script as root (it installs the '${package}' package with apt-get)" >&2
        exit 1
    fi
fi

# Try without refreshing the package lists first; refresh only if that fails.
if ! "${SUDO[@]}" env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${package}" >/dev/null 2>&1; then
    "${SUDO[@]}" env DEBIAN_FRONTEND=noninteractive apt-get update -qq
    "${SUDO[@]}" env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${package}"
fi

# Some tools exit non-zero on --help or --version, so verify by lookup instead.
if ! installed="$(command -v "${tool}" 2>/dev/null)"; then
    echo "${me}: installed '${package}' but ${tool} is still not on PATH" >&2
    exit 1
fi

echo "${me}: installed ${package}; ${tool} is at ${installed}"
