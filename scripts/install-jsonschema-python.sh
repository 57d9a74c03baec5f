#!/usr/bin/env bash
# Installs Python's `jsonschema` — the reference validator of JSON Schema, the independent
# judge of the schemas the recorder writes beside its JSON messages (Foxglove reads them) —
# into a Python virtual environment under target/jsonschema-venv, and prints the path of
# its python. Idempotent: an environment that already imports the pinned version is reused.
#
# Exit status: 0 with the python path on stdout; 1 when Python or PyPI is unavailable
# (the reason on stderr; the schema tests then say that they skipped).
set -euo pipefail
cd "$(dirname "$0")/.."
JSONSCHEMA_VERSION="4.26.0"
. scripts/lib-python-venv.sh
install_venv install-jsonschema-python.sh target/jsonschema-venv \
    "import importlib.metadata as m, sys; sys.exit(m.version('jsonschema') != '$JSONSCHEMA_VERSION')" \
    "jsonschema==$JSONSCHEMA_VERSION"
