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
. scripts/lib-python-venv.sh
install_venv install-fmpy.sh target/fmpy-venv \
    "import fmpy, sys; sys.exit(fmpy.__version__ != '$FMPY_VERSION')" \
    "fmpy==$FMPY_VERSION"
