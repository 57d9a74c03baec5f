# Sourced by the installers of the Python tools the tests are judged by
# (install-mcap-python.sh, install-fmpy.sh): one way to make a pinned virtual environment.
#
#   install_venv NAME VENV CHECK PACKAGE...
#
# Prints the absolute path of VENV's python and returns 0 when VENV already passes CHECK
# (a Python snippet that exits 0 when the pinned versions import), else creates VENV,
# pip-installs PACKAGE... and prints it. Several test binaries may ask at once: one
# installs under target/<venv name>.lock, the others wait for it. Returns 1 with the
# reason on stderr (prefixed NAME) when Python, venv or PyPI is unavailable.
install_venv() {
    local name=$1 venv=$2 check=$3
    shift 3
    local python="$venv/bin/python"
    if [ -x "$python" ] && "$python" -c "$check" 2>/dev/null; then
        echo "$(pwd)/$python"
        return 0
    fi
    if ! command -v python3 >/dev/null; then
        echo "$name: python3 not found" >&2
        return 1
    fi
    mkdir -p target
    exec 9>"target/$(basename "$venv").lock"
    flock 9
    if [ -x "$python" ] && "$python" -c "$check" 2>/dev/null; then
        echo "$(pwd)/$python"
        return 0
    fi
    rm -rf "$venv"
    if ! python3 -m venv "$venv" >&2; then
        echo "$name: cannot create a virtual environment (python3 -m venv)" >&2
        return 1
    fi
    if ! "$python" -m pip install --quiet --disable-pip-version-check "$@" >&2; then
        echo "$name: pip could not install $* (is PyPI reachable?)" >&2
        return 1
    fi
    echo "$(pwd)/$python"
}
