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
venv="target/mcap-venv"
python="$venv/bin/python"
check="import importlib.metadata as m, sys; sys.exit(m.version('mcap') != '$MCAP_VERSION' or m.version('mcap-ros2-support') != '$MCAP_ROS2_VERSION')"
if [ -x "$python" ] && "$python" -c "$check" 2>/dev/null; then
    echo "$(pwd)/$python"
    exit 0
fi
if ! command -v python3 >/dev/null; then
    echo "install-mcap-python.sh: python3 not found" >&2
    exit 1
fi
# Several test binaries may ask at once: one installs, the others wait for it.
mkdir -p target
exec 9>target/mcap-venv.lock
flock 9
if [ -x "$python" ] && "$python" -c "$check" 2>/dev/null; then
    echo "$(pwd)/$python"
    exit 0
fi
rm -rf "$venv"
if ! python3 -m venv "$venv" >&2; then
    echo "install-mcap-python.sh: cannot create a virtual environment (python3 -m venv)" >&2
    exit 1
fi
if ! "$python" -m pip install --quiet --disable-pip-version-check \
    "mcap==$MCAP_VERSION" "mcap-ros2-support==$MCAP_ROS2_VERSION" >&2; then
    echo "install-mcap-python.sh: pip could not install mcap==$MCAP_VERSION and mcap-ros2-support==$MCAP_ROS2_VERSION (is PyPI reachable?)" >&2
    exit 1
fi
echo "$(pwd)/$python"
