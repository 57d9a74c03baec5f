#!/usr/bin/env bash
# Installs Python's `mcap` reader and its ROS 2 decoder (`mcap-ros2-support`) — the
# independent judge of the recorder's CDR encoding and ros2msg schemas — into a Python
# virtual environment under target/mcap-venv, and prints the path of its python.
# Idempotent: an environment that already imports the pinned versions is reused as it is.
#
# Exit status: 0 with the python path on stdout; 1 when Python or PyPI is unavailable
# (the reason on stderr; the recording crate's python_reader test then says it skipped).
set -euo pipefail
cd "$(dirname "$0")/.."
MCAP_VERSION="1.6.0"
MCAP_ROS2_VERSION="0.6.0"
. scripts/lib-python-venv.sh
install_venv install-mcap-python.sh target/mcap-venv \
    "import importlib.metadata as m, sys; sys.exit(m.version('mcap') != '$MCAP_VERSION' or m.version('mcap-ros2-support') != '$MCAP_ROS2_VERSION')" \
    "mcap==$MCAP_VERSION" "mcap-ros2-support==$MCAP_ROS2_VERSION"
