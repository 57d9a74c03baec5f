#!/usr/bin/env bash
# Installs FMPy — the independent FMI importer the FMU tests are judged by — into a Python
# virtual environment under target/fmpy-venv, and prints the path of its python.
# Idempotent: an environment that already imports the pinned FMPy is reused as it is.
# FMPy also ships the FMI 2.0 and 3.0 C headers (fmpy/c-code), from which the tests build
# an FMU law by hand: an FMU that no skyloop code produced.
#
# Exit status: 0 with the python path on stdout; 1 when Python or PyPI is unavailable
# (the reason on stderr; the FMU tests then say that FMPy is absent).
set -euo pipefail
cd "$(dirname "$0")/.."
FMPY_VERSION="0.3.32"
venv="target/fmpy-venv"
python="$venv/bin/python"
if [ -x "$python" ] && "$python" -c "import fmpy, sys; sys.exit(fmpy.__version__ != '$FMPY_VERSION')" 2>/dev/null; then
    echo "$(pwd)/$python"
    exit 0
fi
if ! command -v python3 >/dev/null; then
    echo "install-fmpy.sh: python3 not found" >&2
    exit 1
fi
# Several test binaries may ask at once: one installs, the others wait for it.
mkdir -p target
exec 9>target/fmpy-venv.lock
flock 9
if [ -x "$python" ] && "$python" -c "import fmpy, sys; sys.exit(fmpy.__version__ != '$FMPY_VERSION')" 2>/dev/null; then
    echo "$(pwd)/$python"
    exit 0
fi
rm -rf "$venv"
if ! python3 -m venv "$venv" >&2; then
    echo "install-fmpy.sh: cannot create a virtual environment (python3 -m venv)" >&2
    exit 1
fi
if ! "$python" -m pip install --quiet --disable-pip-version-check "fmpy==$FMPY_VERSION" >&2; then
    echo "install-fmpy.sh: pip could not install fmpy==$FMPY_VERSION (is PyPI reachable?)" >&2
    exit 1
fi
echo "$(pwd)/$python"
