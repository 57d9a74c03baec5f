#!/usr/bin/env bash
# Installs the stock iceoryx2 command line tools (crate iceoryx2-cli: `iox2` and its
# `iox2-service`, `iox2-node`, …) of the iceoryx2 version skyloop is built with, under
# target/iox2-cli, and prints the directory of the binaries. They are the independent
# judge that an instance's iceoryx2.toml (`skyloop show-config iceoryx2 --instance I`)
# lets the ecosystem's own tools see that instance (services/cli/tests/it/iox2_cli.rs).
# The version is iceoryx2's in Cargo.lock; a debug build (≈ 1.5 min of CPU), as speed does
# not matter for listing, describing and subscribing.
# Idempotent: binaries that already report that version are reused as they are; several
# callers at once install once (a lock under target/).
#
# Exit status: 0 with the binaries' directory on stdout; 1 when cargo or crates.io is
# unavailable (the reason on stderr; the test then says it skipped).
set -euo pipefail
cd "$(dirname "$0")/.."
version=$(awk -F'"' '/^name = "iceoryx2"$/ { getline; print $2; exit }' Cargo.lock)
[[ -n $version ]] || { echo "install-iox2-cli.sh: no iceoryx2 version in Cargo.lock" >&2; exit 1; }
root="$(pwd)/target/iox2-cli"
installed() {
    [[ -x $root/bin/iox2 && -x $root/bin/iox2-service ]] &&
        [[ $("$root/bin/iox2-service" --version 2>/dev/null) == "iox2 service $version" ]]
}
if installed; then
    echo "$root/bin"
    exit 0
fi
command -v cargo >/dev/null || { echo "install-iox2-cli.sh: cargo not found" >&2; exit 1; }
mkdir -p target
exec 9>target/iox2-cli.lock
flock 9
if ! installed; then
    echo "install-iox2-cli.sh: building iceoryx2-cli $version into $root …" >&2
    if ! cargo install iceoryx2-cli --version "$version" --locked --debug --force \
        --root "$root" --target-dir target/iox2-cli-build >&2; then
        echo "install-iox2-cli.sh: cargo install iceoryx2-cli $version failed" >&2
        exit 1
    fi
    # The build directory is only a cache of this one install.
    rm -rf target/iox2-cli-build
fi
installed || { echo "install-iox2-cli.sh: $root/bin/iox2-service does not report $version" >&2; exit 1; }
echo "$root/bin"
