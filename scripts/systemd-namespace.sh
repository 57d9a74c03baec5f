#!/usr/bin/env bash
# Boots a real systemd as PID 1 of a private set of namespaces, drives it, and tears it
# down, without changing the host: the deployment test (services/cli/tests/it/systemd_deploy.rs)
# runs the skyloop units there.
#
#   scripts/systemd-namespace.sh boot STATE_DIR [--owner PID]   boot; prints systemd's host PID
#   scripts/systemd-namespace.sh run  STATE_DIR -- CMD [ARG…]   run CMD inside (systemctl, …)
#   scripts/systemd-namespace.sh shutdown STATE_DIR             `systemctl exit`, wait, clean up
#
# Why this is more than docs/design.md §6's one-line `unshare … systemd`: that recipe booted
# Debian's whole sysinit.target against the host's file systems, and
# systemd-tmpfiles-setup.service emptied the host's /tmp (tmp.conf's `D /tmp`), while
# journald, timers and utmp wrote into the host's /var. Here, before systemd starts:
#
# - namespaces: pid, mount (made rprivate first), uts, ipc, net, cgroup; systemd gets
#   `container=skyloop-ns`, so it runs in container mode: no clock setting, no kernel
#   modules, no SELinux/IMA, and on exit systemd-shutdown neither unmounts nor remounts
#   file systems (on a "host" it would remount / read-only, which is the superblock's,
#   i.e. the real host's, setting) and exits instead of calling reboot();
# - the namespace's / is a read-only bind of the host's, so an unexpected write fails
#   with EROFS instead of landing on the host; writable are only: /etc, /var, /usr/local
#   and /tmp (overlays whose upper layers are on a tmpfs of this namespace: the host's
#   files show through, writes stay inside; a checkout in /tmp works), /var/tmp, /run,
#   /etc/systemd/system (empty tmpfs: the host's enabled units are not seen), and a
#   private /dev (tmpfs with bind-mounted null, zero, full, random, urandom, tty, a new
#   devpts instance, its own /dev/shm tmpfs, and /dev/console and /dev/kmsg bound to
#   files in STATE_DIR, so what systemd logs before journald runs lands there);
# - /sys and /proc/sys are read-only (systemd as PID 1 raises fs.nr_open, a global
#   sysctl); cgroup2 is mounted fresh inside a cgroup namespace whose root is a child
#   cgroup created here (STATE_DIR/cgroup), removed again at shutdown;
# - unit search path: only /etc/systemd/system, /run/systemd/system and a directory of
#   copies of the few targets a service needs (sysinit, basic, sockets, timers, paths,
#   slices, shutdown, umount, final, exit, systemd-exit.service) and journald with its
#   sockets; no generators. Nothing of Debian's sysinit (tmpfiles, udev, sysctl,
#   timesyncd, remount-fs, getty, apt timers, …) exists there, so none of it can run.
# - journald keeps its journal in /run (Storage=volatile), reads no kmsg and forwards
#   nowhere; systemd (container mode) logs to it, so `journalctl -u UNIT` has the unit's
#   own lines and systemd's about it (watchdog timeouts, restarts); DefaultLimitCORE=0.
#
# Every process of the namespace dies with its PID 1; `shutdown` (or, with --owner, the
# owner's death) ends it: `systemctl exit`, and SIGKILL to the namespace's PID 1 if that
# does not finish. The host only sees STATE_DIR (logs, pid files) and, while it runs, the
# child cgroup.
set -euo pipefail

SELF="$(readlink -f "$0")"
SYSTEMD=/lib/systemd/systemd
SYSTEMD_UNITS=/lib/systemd/system
NS_PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin
# Units copied from the distribution into the namespace's unit directory.
COPIED_UNITS=(
    sysinit.target basic.target sockets.target timers.target paths.target slices.target
    shutdown.target umount.target final.target exit.target systemd-exit.service
    systemd-journald.service systemd-journald.socket systemd-journald-dev-log.socket
)
BOOT_TIMEOUT_S=90
EXIT_TIMEOUT_S=60

die() {
    echo "systemd-namespace: $*" >&2
    exit 1
}

usage() {
    sed -n '2,10p' "$SELF" | sed 's/^# \{0,1\}//' >&2
    exit 2
}

# The host PID of the namespace's PID 1 (the child of unshare), or nothing.
ns_pid1() {
    local state=$1 unshare_pid child
    [[ -f "$state/unshare.pid" ]] || return 0
    unshare_pid=$(<"$state/unshare.pid")
    [[ -r "/proc/$unshare_pid/task/$unshare_pid/children" ]] || return 0
    child=$(awk '{print $1}' "/proc/$unshare_pid/task/$unshare_pid/children")
    [[ -n "$child" ]] && echo "$child"
    return 0
}

# True while the unshare process recorded in STATE_DIR/unshare.pid lives (and is not a
# zombie).
unshare_alive() {
    local state=$1 pid status
    [[ -f "$state/unshare.pid" ]] || return 1
    pid=$(<"$state/unshare.pid")
    status=$(awk '/^State:/ {print $2}' "/proc/$pid/status" 2>/dev/null || true)
    [[ -n "$status" && "$status" != Z ]] || return 1
    [[ "$(cat "/proc/$pid/comm" 2>/dev/null)" == unshare ]]
}

# Runs a command inside the namespace (mount, pid, uts, ipc, net, cgroup), with a clean
# environment.
ns_run() {
    local state=$1
    shift
    local pid
    pid=$(ns_pid1 "$state")
    [[ -n "$pid" ]] || die "no namespace running for $state"
    nsenter --target "$pid" --mount --pid --uts --ipc --net --cgroup -- \
        env -i PATH="$NS_PATH" LANG=C.UTF-8 SYSTEMD_PAGER=cat SYSTEMD_COLORS=0 \
        SYSTEMD_LOG_COLOR=0 TERM=dumb "$@"
}

# The cgroup (v2) this shell is in, as a path in the file system.
current_cgroup_dir() {
    local mount rel
    mount=$(findmnt -n -t cgroup2 -o TARGET | head -n 1)
    [[ -n "$mount" ]] || die "no cgroup2 hierarchy is mounted"
    rel=$(sed -n 's/^0:://p' /proc/self/cgroup)
    echo "${mount}${rel%/}"
}

remove_cgroup() {
    local state=$1 cg
    [[ -f "$state/cgroup" ]] || return 0
    cg=$(<"$state/cgroup")
    [[ -d "$cg" ]] || return 0
    # Deepest first; a cgroup can only be removed once it holds no process.
    find "$cg" -depth -type d -exec rmdir {} \; 2>/dev/null || true
    if [[ -d "$cg" ]]; then
        echo "systemd-namespace: cgroup $cg could not be removed (processes left?)" >&2
        return 1
    fi
}

cmd_boot() {
    local state=$1 owner=${2:-}
    [[ "$(id -u)" -eq 0 ]] || die "must run as root"
    [[ -x "$SYSTEMD" ]] || die "$SYSTEMD is not installed"
    if ! command -v unshare >/dev/null || ! command -v nsenter >/dev/null; then
        die "unshare/nsenter (util-linux) missing"
    fi
    mkdir -p "$state"
    state=$(readlink -f "$state")
    if unshare_alive "$state"; then
        die "a namespace is already running for $state"
    fi
    rm -f "$state/unshare.pid" "$state/pid1"
    mkdir -p "$state/mnt"
    : >"$state/console.log"
    : >"$state/kmsg.log"

    local cg
    cg="$(current_cgroup_dir)/skyloop-ns-$$"
    mkdir "$cg"
    echo "$cg" >"$state/cgroup"

    # The subshell moves itself (only itself) into the child cgroup, then becomes unshare;
    # unshare forks the namespace's PID 1 (this script's `inner`, which execs systemd).
    # --kill-child: if unshare dies, its child (and with it the whole namespace) dies.
    (
        echo "$BASHPID" >"$cg/cgroup.procs"
        exec setsid unshare --pid --fork --kill-child --mount --propagation private \
            --uts --ipc --net --cgroup --mount-proc "$SELF" inner "$state"
    ) </dev/null >"$state/unshare.log" 2>&1 &
    local subshell=$!
    # Until the subshell has become unshare (it only writes one file first).
    while [[ -d "/proc/$subshell" && "$(cat "/proc/$subshell/comm" 2>/dev/null)" != unshare ]]; do
        sleep 0.01
    done
    echo "$subshell" >"$state/unshare.pid"

    local waited=0 pid="" exe="" sysstate=""
    while ((waited < BOOT_TIMEOUT_S * 10)); do
        if ! unshare_alive "$state"; then
            cat "$state/unshare.log" "$state/console.log" >&2 || true
            remove_cgroup "$state" || true
            die "the namespace ended during boot (logs above)"
        fi
        pid=$(ns_pid1 "$state")
        if [[ -n "$pid" ]]; then
            exe=$(readlink "/proc/$pid/exe" 2>/dev/null || true)
            if [[ "$exe" == */systemd/systemd ]]; then
                sysstate=$(ns_run "$state" systemctl is-system-running 2>/dev/null || true)
                case "$sysstate" in
                    running | degraded) break ;;
                esac
            fi
        fi
        sleep 0.1
        waited=$((waited + 1))
    done
    if [[ "$sysstate" != running && "$sysstate" != degraded ]]; then
        cat "$state/unshare.log" "$state/console.log" >&2 || true
        cmd_shutdown "$state" || true
        die "systemd did not come up within ${BOOT_TIMEOUT_S} s (state '${sysstate}')"
    fi
    echo "$pid" >"$state/pid1"

    if [[ -n "$owner" ]]; then
        # Tear the namespace down when its owner (the test) goes away without doing so.
        (
            while [[ -d "/proc/$owner" ]] && unshare_alive "$state"; do sleep 1; done
            if unshare_alive "$state"; then
                echo "systemd-namespace: owner $owner is gone; shutting down" >>"$state/unshare.log"
                cmd_shutdown "$state" >>"$state/unshare.log" 2>&1 || true
            fi
        ) </dev/null >/dev/null 2>&1 &
        disown
    fi
    echo "$pid"
}

# PID 1 of the new namespaces, still a shell: builds the private file system, then execs
# systemd.
cmd_inner() {
    local state=$1
    local m=$state/mnt
    # libmount would lock and write /run/mount/utab on the host's /run: point it at
    # STATE_DIR, mount with -n (no utab/mtab), and cover /run before anything else.
    export LIBMOUNT_UTAB="$state/utab"
    mount() { command mount -n "$@"; }
    mount --make-rprivate /
    mount -t tmpfs -o mode=0755,nosuid,nodev skyloop-ns-run /run
    mount -t tmpfs -o mode=0755 skyloop-ns "$m"
    mkdir -p "$m"/{etc,var,usrlocal,tmp}/{upper,work} "$m/units" "$m/empty" "$m/dev"
    # STATE_DIR may lie under /tmp or /var/tmp (a checkout in /tmp), which are covered
    # below: from here on, reach it and the namespace's tmpfs through binds under this
    # namespace's own /run.
    mkdir -p /run/skyloop-ns/state /run/skyloop-ns/mnt
    mount --bind "$state" /run/skyloop-ns/state
    mount --bind "$m" /run/skyloop-ns/mnt
    state=/run/skyloop-ns/state
    m=/run/skyloop-ns/mnt

    # Writable overlays over the host's /etc, /var and /usr/local; uppers on the tmpfs.
    mount -t overlay overlay -o "lowerdir=/etc,upperdir=$m/etc/upper,workdir=$m/etc/work" /etc
    mount -t overlay overlay -o "lowerdir=/var,upperdir=$m/var/upper,workdir=$m/var/work" /var
    mount -t overlay overlay -o "lowerdir=/usr/local,upperdir=$m/usrlocal/upper,workdir=$m/usrlocal/work" /usr/local
    mount -t tmpfs -o mode=0755 skyloop-ns-units /etc/systemd/system
    # /tmp: the host's, read through an overlay (a checkout there stays visible to the
    # commands run inside), every write landing on this namespace's tmpfs.
    chmod 1777 "$m/tmp/upper"
    mount -t overlay overlay -o "lowerdir=/tmp,upperdir=$m/tmp/upper,workdir=$m/tmp/work" /tmp
    mount -t tmpfs -o mode=1777,nosuid,nodev skyloop-ns-vartmp /var/tmp

    # A private /dev.
    local d
    mount -t tmpfs -o mode=0755,nosuid skyloop-ns-dev "$m/dev"
    for d in null zero full random urandom tty; do
        touch "$m/dev/$d"
        mount --bind "/dev/$d" "$m/dev/$d"
    done
    mkdir -p "$m/dev/pts" "$m/dev/shm"
    mount -t devpts -o newinstance,ptmxmode=0666,mode=0620 devpts "$m/dev/pts"
    ln -s pts/ptmx "$m/dev/ptmx"
    mount -t tmpfs -o mode=1777,nosuid,nodev skyloop-ns-shm "$m/dev/shm"
    ln -s /proc/self/fd "$m/dev/fd"
    ln -s /proc/self/fd/0 "$m/dev/stdin"
    ln -s /proc/self/fd/1 "$m/dev/stdout"
    ln -s /proc/self/fd/2 "$m/dev/stderr"
    touch "$m/dev/console" "$m/dev/kmsg"
    mount --bind "$state/console.log" "$m/dev/console"
    mount --bind "$state/kmsg.log" "$m/dev/kmsg"
    mount --move "$m/dev" /dev

    # Kernel interfaces read-only (per-mount flags: MS_BIND|MS_REMOUNT, never the
    # superblock's); cgroup2 fresh, rooted at this cgroup namespace.
    mount --bind /proc/sys /proc/sys
    mount -o remount,bind,ro /proc/sys
    if [[ -e /proc/sysrq-trigger ]]; then
        mount --bind /proc/sysrq-trigger /proc/sysrq-trigger
        mount -o remount,bind,ro /proc/sysrq-trigger
    fi
    mount -o remount,bind,ro /sys
    mount -t cgroup2 -o nosuid,nodev,noexec cgroup2 /sys/fs/cgroup

    # The unit directory: copies of a few targets, journald, and our boot target.
    local u
    for u in "${COPIED_UNITS[@]}"; do
        cp "$SYSTEMD_UNITS/$u" "$m/units/$u"
    done
    mkdir -p "$m/units/sockets.target.wants" "$m/units/sysinit.target.wants"
    ln -s ../systemd-journald.socket "$m/units/sockets.target.wants/systemd-journald.socket"
    ln -s ../systemd-journald-dev-log.socket "$m/units/sockets.target.wants/systemd-journald-dev-log.socket"
    ln -s ../systemd-journald.service "$m/units/sysinit.target.wants/systemd-journald.service"

    mkdir -p /etc/systemd/journald.conf.d
    cat >/etc/systemd/journald.conf.d/skyloop-ns.conf <<'EOF'
[Journal]
Storage=volatile
ReadKMsg=no
ForwardToSyslog=no
ForwardToKMsg=no
ForwardToConsole=no
ForwardToWall=no
EOF

    # No core files from the units under test (a watchdog timeout sends SIGABRT).
    mkdir -p /etc/systemd/system.conf.d
    printf '[Manager]\nDefaultLimitCORE=0\n' >/etc/systemd/system.conf.d/skyloop-ns.conf

    # Last: the host's file system read-only from here on, for this namespace only.
    mount -o remount,bind,ro /

    exec env -i container=skyloop-ns PATH="$NS_PATH" LANG=C.UTF-8 \
        SYSTEMD_UNIT_PATH="/etc/systemd/system:/run/systemd/system:$m/units" \
        SYSTEMD_GENERATOR_PATH="$m/empty" SYSTEMD_ENVIRONMENT_GENERATOR_PATH="$m/empty" \
        "$SYSTEMD" --system --unit=basic.target --show-status=no
}

cmd_shutdown() {
    local state
    state=$(readlink -f "$1")
    if unshare_alive "$state"; then
        ns_run "$state" systemctl --no-block exit >/dev/null 2>&1 || true
        local waited=0
        while unshare_alive "$state" && ((waited < EXIT_TIMEOUT_S * 10)); do
            sleep 0.1
            waited=$((waited + 1))
        done
        if unshare_alive "$state"; then
            echo "systemd-namespace: systemd did not exit within ${EXIT_TIMEOUT_S} s; killing the namespace" >&2
            local pid
            pid=$(ns_pid1 "$state")
            if [[ -n "$pid" ]]; then kill -KILL "$pid" 2>/dev/null || true; fi
            waited=0
            while unshare_alive "$state" && ((waited < 100)); do
                sleep 0.1
                waited=$((waited + 1))
            done
        fi
    fi
    remove_cgroup "$state"
    rm -f "$state/pid1"
}

[[ $# -ge 2 ]] || usage
command=$1
state=$2
shift 2
case "$command" in
    boot)
        owner=""
        if [[ $# -ge 2 && "$1" == --owner ]]; then owner=$2; fi
        cmd_boot "$state" "$owner"
        ;;
    inner) cmd_inner "$state" ;;
    run)
        [[ $# -ge 1 && "$1" == -- ]] && shift
        [[ $# -ge 1 ]] || usage
        ns_run "$(readlink -f "$state")" "$@"
        ;;
    shutdown) cmd_shutdown "$state" ;;
    *) usage ;;
esac
