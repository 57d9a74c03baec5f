#!/usr/bin/env bash
# Installs (or removes) skyloop as systemd services. Idempotent; run as root.
#
#   scripts/install-systemd.sh [--prefix DIR] [--bin-dir DIR]
#   scripts/install-systemd.sh --uninstall [--prefix DIR]
#
# Installs:
#   PREFIX/bin/{skyloop,skyloop-plant,skyloop-observer,skyloop-controller}    0755
#   PREFIX/lib/skyloop/laws/libskyloop_law_{passive,skyhook_linear,skyhook_nonlinear,hybrid}.so
#                                                    0644 files, 0755 dirs, root-owned
#   PREFIX/share/doc/skyloop/README.md, PREFIX/share/doc/skyloop/docs/*.md
#   /etc/systemd/system/skyloop-{plant,observer,controller,recorder,bridge}@.service, skyloop@.target
#                                                    (@PREFIX@ replaced by PREFIX)
#   /etc/skyloop/{vehicle-2s1,loop,sensors,observer,controller}.ron, only where absent
#                                                    (else NAME.ron.new beside it, and says so)
#   the system user and group `skyloop`, if absent; then `systemctl daemon-reload` if
#   systemd is running.
# PREFIX defaults to /usr/local. Without --bin-dir the binaries and plugins are built here
# (`cargo build --release --workspace --locked`, taken from target/release); with it they
# are taken from DIR (e.g. target/debug, which `cargo build --workspace` filled).
# /etc/skyloop/loop.ron is configs/loop-fifo.ron (SCHED_FIFO 80 and mlockall, which the
# units grant); controller.ron is configs/controller.ron with plugin_dirs set to
# PREFIX/lib/skyloop/laws.
# --uninstall stops every skyloop unit and removes the binaries, plugins, documentation
# and units; it keeps /etc/skyloop (edited configuration) and the user, and says so.
#
# Then: systemctl enable --now skyloop@NAME.target   (NAME: the iceoryx2 instance)
# and, for live telemetry over zenoh (the one unit with a network; opt-in):
#       systemctl enable --now skyloop-bridge@NAME.service
set -euo pipefail

REPO="$(cd "$(dirname "$0")/.." && pwd)"
PREFIX=/usr/local
BIN_DIR=""
UNINSTALL=0
CONFIG_DIR=/etc/skyloop
UNIT_DIR=/etc/systemd/system
USER_NAME=skyloop
BINARIES=(skyloop skyloop-plant skyloop-observer skyloop-controller)
LAWS=(passive skyhook_linear skyhook_nonlinear hybrid)
UNITS=(skyloop-plant@.service skyloop-observer@.service skyloop-controller@.service skyloop-recorder@.service skyloop-bridge@.service skyloop@.target)

say() { echo "install-systemd: $*"; }
die() {
    echo "install-systemd: $*" >&2
    exit 1
}

usage() {
    sed -n '2,29p' "$0" | sed 's/^# \{0,1\}//'
    exit 2
}

while [[ $# -gt 0 ]]; do
    case "$1" in
        --prefix)
            [[ $# -ge 2 ]] || usage
            PREFIX=$2
            shift 2
            ;;
        --bin-dir)
            [[ $# -ge 2 ]] || usage
            BIN_DIR=$2
            shift 2
            ;;
        --uninstall)
            UNINSTALL=1
            shift
            ;;
        -h | --help) usage ;;
        *)
            echo "install-systemd: unknown argument '$1'" >&2
            usage
            ;;
    esac
done

[[ "$(id -u)" -eq 0 ]] || die "must run as root (it writes $PREFIX, /etc and creates a system user)"
[[ "$PREFIX" == /* ]] || die "--prefix must be an absolute path, got '$PREFIX'"
PREFIX=${PREFIX%/}
[[ -n "$PREFIX" ]] || die "--prefix / is not supported"
LAW_DIR=$PREFIX/lib/skyloop/laws
DOC_DIR=$PREFIX/share/doc/skyloop

systemd_running() { [[ -d /run/systemd/system ]]; }

daemon_reload() {
    if systemd_running; then
        systemctl daemon-reload
        say "systemctl daemon-reload done"
    else
        say "systemd is not running here; no daemon-reload"
    fi
}

if ((UNINSTALL)); then
    if systemd_running; then
        # Every loaded instance of the four templates.
        mapfile -t loaded < <(systemctl list-units --all --plain --no-legend \
            'skyloop@*.target' 'skyloop-plant@*.service' 'skyloop-observer@*.service' \
            'skyloop-controller@*.service' 'skyloop-recorder@*.service' \
            'skyloop-bridge@*.service' | awk '{print $1}')
        if ((${#loaded[@]})); then
            systemctl disable --now "${loaded[@]}" >/dev/null 2>&1 || systemctl stop "${loaded[@]}" || true
            say "stopped ${loaded[*]}"
        fi
    fi
    for u in "${UNITS[@]}"; do rm -f "$UNIT_DIR/$u"; done
    # Links left by `systemctl enable skyloop@NAME.target`.
    find "$UNIT_DIR" -path "$UNIT_DIR/*.wants/skyloop*@*" -type l -delete 2>/dev/null || true
    for b in "${BINARIES[@]}"; do rm -f "$PREFIX/bin/$b"; done
    for l in "${LAWS[@]}"; do rm -f "$LAW_DIR/libskyloop_law_$l.so"; done
    rmdir "$LAW_DIR" "$PREFIX/lib/skyloop" 2>/dev/null || true
    rm -f "$DOC_DIR/README.md"
    rm -rf "$DOC_DIR/docs"
    rmdir "$DOC_DIR" 2>/dev/null || true
    daemon_reload
    say "removed the binaries, plugins, documentation and units from $PREFIX and $UNIT_DIR"
    if [[ -d "$CONFIG_DIR" ]]; then
        say "kept $CONFIG_DIR (configuration); remove it yourself if no longer wanted"
    fi
    if getent passwd "$USER_NAME" >/dev/null; then
        say "kept the system user '$USER_NAME' (userdel $USER_NAME to remove it)"
    fi
    exit 0
fi

# 1. The binaries and plugins.
if [[ -z "$BIN_DIR" ]]; then
    command -v cargo >/dev/null || die "cargo not found; build elsewhere and pass --bin-dir DIR"
    say "building: cargo build --release --workspace --locked"
    (cd "$REPO" && cargo build --release --workspace --locked)
    BIN_DIR=$REPO/target/release
fi
[[ -d "$BIN_DIR" ]] || die "--bin-dir $BIN_DIR is not a directory"
for b in "${BINARIES[@]}"; do
    [[ -x "$BIN_DIR/$b" ]] || die "$BIN_DIR/$b is missing (build the whole workspace: cargo build --workspace)"
done
for l in "${LAWS[@]}"; do
    [[ -f "$BIN_DIR/libskyloop_law_$l.so" ]] || die "$BIN_DIR/libskyloop_law_$l.so is missing (build the whole workspace: cargo build --workspace)"
done

# Directories: created where missing (existing ones such as PREFIX/bin keep their
# owner and mode); the plugin directory is ours and must be root's and 0755 (the
# controller refuses a plugin in a directory writable by group or others).
for d in "$PREFIX/bin" "$PREFIX/lib" "$PREFIX/share" "$PREFIX/share/doc" "$DOC_DIR"; do
    [[ -d "$d" ]] || install -d -m 0755 -o root -g root "$d"
done
install -d -m 0755 -o root -g root "$PREFIX/lib/skyloop" "$LAW_DIR"
for b in "${BINARIES[@]}"; do
    install -m 0755 -o root -g root "$BIN_DIR/$b" "$PREFIX/bin/$b"
done
for l in "${LAWS[@]}"; do
    install -m 0644 -o root -g root "$BIN_DIR/libskyloop_law_$l.so" "$LAW_DIR/libskyloop_law_$l.so"
done
install -m 0644 -o root -g root "$REPO/README.md" "$DOC_DIR/README.md"
# docs/ as it is in this checkout: a file removed from docs/ does not linger.
rm -rf "$DOC_DIR/docs"
install -d -m 0755 -o root -g root "$DOC_DIR/docs"
install -m 0644 -o root -g root "$REPO"/docs/*.md "$DOC_DIR/docs/"
say "installed ${BINARIES[*]} to $PREFIX/bin and ${#LAWS[@]} law plugins to $LAW_DIR (from $BIN_DIR)"

# 2. The system user and group.
if ! getent group "$USER_NAME" >/dev/null; then
    groupadd --system "$USER_NAME"
    say "created the system group '$USER_NAME'"
fi
if ! getent passwd "$USER_NAME" >/dev/null; then
    nologin=$(command -v nologin || echo /usr/sbin/nologin)
    useradd --system --gid "$USER_NAME" --no-create-home --home-dir /nonexistent \
        --shell "$nologin" --comment "skyloop control loop" "$USER_NAME"
    say "created the system user '$USER_NAME'"
fi

# 3. The configuration: never overwrite what is there.
install -d -m 0755 -o root -g root "$CONFIG_DIR"
put_config() { # NAME, then the content on stdin
    local name=$1 tmp
    tmp=$(mktemp)
    cat >"$tmp"
    if [[ ! -e "$CONFIG_DIR/$name" ]]; then
        install -m 0644 -o root -g root "$tmp" "$CONFIG_DIR/$name"
        say "wrote $CONFIG_DIR/$name"
    elif cmp -s "$tmp" "$CONFIG_DIR/$name"; then
        rm -f "$CONFIG_DIR/$name.new"
    else
        install -m 0644 -o root -g root "$tmp" "$CONFIG_DIR/$name.new"
        say "kept your $CONFIG_DIR/$name; the default is in $CONFIG_DIR/$name.new"
    fi
    rm -f "$tmp"
}
put_config vehicle-2s1.ron <"$REPO/configs/vehicle-2s1.ron"
put_config loop.ron <"$REPO/configs/loop-fifo.ron"
put_config sensors.ron <"$REPO/configs/sensors.ron"
put_config observer.ron <"$REPO/configs/observer.ron"
grep -q '^ *plugin_dirs: \["@exe"\],' "$REPO/configs/controller.ron" ||
    die "configs/controller.ron has no 'plugin_dirs: [\"@exe\"],' line to rewrite"
sed "s|^\\( *\\)plugin_dirs: \\[\"@exe\"\\],|\\1plugin_dirs: [\"$LAW_DIR\"],|" \
    "$REPO/configs/controller.ron" | put_config controller.ron

# 4. The units.
for u in "${UNITS[@]}"; do
    tmp=$(mktemp)
    sed "s|@PREFIX@|$PREFIX|g" "$REPO/configs/systemd/$u" >"$tmp"
    install -m 0644 -o root -g root "$tmp" "$UNIT_DIR/$u"
    rm -f "$tmp"
done
say "installed ${UNITS[*]} to $UNIT_DIR"
daemon_reload
say "done; start a loop with: systemctl start skyloop@NAME.target (enable it to start at boot)"
