#!/usr/bin/env bash
# What watching the loop costs it: back-to-back pairs of the latency harness
# (`skyloop bench latency`), one run alone and one with a watcher beside it, the order
# alternating from pair to pair so that a drift of the machine favours neither side. Two
# watchers, each paired with runs alone:
#   bridge  `skyloop bridge` on the harness's instance, listening on loopback, with a local
#           zenoh subscriber (`skyloop bridge-listen --key 'skyloop/**'`) taking everything
#   top     `skyloop top` in a tmux pane (skipped, saying so, when this build has no `top`
#           command or tmux is missing)
# Prints, per run, the loop's misses, its end-to-end p99 and max, cyclictest's max in the
# same run (a machine stall shows there too), the load average at the start, and for the
# watched runs the watcher's CPU share (utime + stime from /proc/PID/stat over its wall
# time) and, for the bridge, the JSON payload bytes per second the subscriber received;
# then the watched/alone ratios. A benchmark: it prints numbers and judges nothing.
#
#   scripts/bench-telemetry.sh [PAIRS] [SECONDS] [WATCHERS]   (default 3 pairs of 20 s, "bridge top")
#
# Environment: SKYLOOP (the skyloop binary; default target/release/skyloop), OUT
# (default skyloop-out/bench-telemetry), PORT (the bridge's loopback port; default 7461).
set -euo pipefail
cd "$(dirname "$0")/.."
PAIRS=${1:-3}
SECONDS_PER_RUN=${2:-20}
WATCHERS=${3:-bridge top}
SKYLOOP=${SKYLOOP:-target/release/skyloop}
OUT=${OUT:-skyloop-out/bench-telemetry}
PORT=${PORT:-7461}
INSTANCE=skyloop-latency # `bench latency`'s default instance
[[ -x $SKYLOOP ]] || { echo "bench-telemetry: $SKYLOOP not built (cargo build --release --workspace)" >&2; exit 2; }
SKYLOOP=$(realpath "$SKYLOOP")
mkdir -p "$OUT"
TICKS=$(getconf CLK_TCK)

say() { echo "bench-telemetry: $*" >&2; }

# CPU seconds (utime + stime) of PID so far.
cpu_s() { awk -v hz="$TICKS" '{ sub(/^.*\) /, ""); print ($12 + $13) / hz }' "/proc/$1/stat"; }

available=()
for w in $WATCHERS; do
    case $w in
        bridge) available+=(bridge) ;;
        top)
            if ! "$SKYLOOP" top --help >/dev/null 2>&1; then
                say "skipping top: this skyloop has no \`top\` command"
            elif ! command -v tmux >/dev/null; then
                say "skipping top: tmux is not installed (apt-get install tmux)"
            else
                available+=(top)
            fi
            ;;
        *) say "unknown watcher '$w' (bridge, top)"; exit 2 ;;
    esac
done
((${#available[@]})) || { say "no watcher to measure"; exit 2; }

WATCH_PID=""
SUB_PID=""
TMUX_SESSION=bench-telemetry-$$
cleanup() {
    if [[ -n $SUB_PID ]]; then kill -INT "$SUB_PID" 2>/dev/null || true; fi
    if [[ -n $WATCH_PID ]]; then kill -INT "$WATCH_PID" 2>/dev/null || true; fi
    tmux kill-session -t "$TMUX_SESSION" 2>/dev/null || true
}
trap cleanup EXIT

start_watcher() { # WATCHER DIR
    local w=$1 dir=$2
    case $w in
        bridge)
            "$SKYLOOP" bridge --instance "$INSTANCE" --listen "tcp/127.0.0.1:$PORT" --host bench \
                2>"$dir.bridge.log" &
            WATCH_PID=$!
            "$SKYLOOP" bridge-listen --connect "tcp/127.0.0.1:$PORT" --key 'skyloop/**' \
                >/dev/null 2>"$dir.subscriber.log" &
            SUB_PID=$!
            ;;
        top)
            tmux new-session -d -s "$TMUX_SESSION" -x 160 -y 50 \
                "$SKYLOOP top --instance $INSTANCE 2>$dir.top.log"
            sleep 1
            WATCH_PID=$(tmux list-panes -t "$TMUX_SESSION" -F '#{pane_pid}' | head -1)
            # The pane runs a shell that execs skyloop, or skyloop itself.
            WATCH_PID=$(pgrep -P "$WATCH_PID" -f 'skyloop top' || echo "$WATCH_PID")
            ;;
    esac
    WATCH_CPU0=$(cpu_s "$WATCH_PID")
    WATCH_T0=$(date +%s.%N)
}

stop_watcher() { # WATCHER DIR: writes DIR.watch.json
    local w=$1 dir=$2 cpu1 t1
    cpu1=$(cpu_s "$WATCH_PID")
    t1=$(date +%s.%N)
    case $w in
        bridge)
            kill -INT "$SUB_PID"
            wait "$SUB_PID" || true
            kill -INT "$WATCH_PID"
            wait "$WATCH_PID" || true
            ;;
        top) tmux kill-session -t "$TMUX_SESSION" 2>/dev/null || true ;;
    esac
    python3 - "$dir" "$w" "$WATCH_CPU0" "$cpu1" "$WATCH_T0" "$t1" <<'PY'
import json, re, sys
dir, w, c0, c1, t0, t1 = sys.argv[1], sys.argv[2], *map(float, sys.argv[3:])
doc = {"watcher": w, "cpu_s": c1 - c0, "wall_s": t1 - t0, "cpu_pct": 100 * (c1 - c0) / (t1 - t0)}
if w == "bridge":
    text = open(f"{dir}.subscriber.log").read()
    m = re.search(r"received (\d+) samples, (\d+) payload bytes in ([\d.]+) s", text)
    if m:
        doc.update(samples=int(m[1]), payload_bytes=int(m[2]), bytes_per_s=int(m[2]) / float(m[3]))
json.dump(doc, open(f"{dir}.watch.json", "w"))
PY
    WATCH_PID=""
    SUB_PID=""
}

run() { # DIR WATCHER|off
    local dir=$1 mode=$2
    rm -rf "$dir" "$dir".*
    cut -d' ' -f1-3 /proc/loadavg >"$dir.load"
    [[ $mode != off ]] && start_watcher "$mode" "$dir"
    # Exit 1 is a failed budget: still a measurement.
    "$SKYLOOP" bench latency --duration "$SECONDS_PER_RUN" --out "$dir" >"$dir.log" 2>&1 || [[ $? == 1 ]] ||
        { say "the $mode run failed, see $dir.log"; exit 1; }
    [[ $mode != off ]] && stop_watcher "$mode" "$dir"
    return 0
}

for w in "${available[@]}"; do
    for ((i = 1; i <= PAIRS; i++)); do
        if ((i % 2)); then order=(off "$w"); else order=("$w" off); fi
        for mode in "${order[@]}"; do
            say "$w pair $i, $mode …"
            run "$OUT/$w-pair$i-$mode" "$mode"
        done
    done
done

python3 - "$OUT" "$PAIRS" "${available[@]}" <<'PY'
import json, os, statistics, sys
out, pairs, watchers = sys.argv[1], int(sys.argv[2]), sys.argv[3:]
fmt = lambda v, f="{:.1f}": "-" if v is None else f.format(v)
summary = {}
print(f"{'watcher':>7} {'pair':>4} {'run':>6} {'load':>5} {'misses':>7} {'e2e p99 µs':>11} {'e2e max µs':>11} "
      f"{'cyclictest max µs':>18} {'CPU %':>6} {'B/s':>8}")
for w in watchers:
    rows = []
    for i in range(1, pairs + 1):
        pair = {}
        for mode in ("off", w):
            base = f"{out}/{w}-pair{i}-{mode}"
            j = json.load(open(f"{base}/latency.json"))
            e2e = j["stages"]["end_to_end"]
            cyc = j["baseline"]["cyclictest"].get("stats") or {}
            watch = json.load(open(f"{base}.watch.json")) if os.path.exists(f"{base}.watch.json") else {}
            pair[mode] = {
                "load": float(open(f"{base}.load").read().split()[0]),
                "misses": j["misses"], "ticks": j["ticks"],
                "e2e_p99_us": e2e["p99_us"], "e2e_max_us": e2e["max_us"],
                "cyclictest_max_us": cyc.get("max_us"),
                "cpu_pct": watch.get("cpu_pct"), "bytes_per_s": watch.get("bytes_per_s"),
            }
            r = pair[mode]
            print(f"{w:>7} {i:>4} {mode:>6} {r['load']:>5.1f} {r['misses']:>7} {fmt(r['e2e_p99_us']):>11} "
                  f"{fmt(r['e2e_max_us']):>11} {fmt(r['cyclictest_max_us']):>18} {fmt(r['cpu_pct']):>6} "
                  f"{fmt(r['bytes_per_s'], '{:.0f}'):>8}")
        rows.append(pair)
    ratios = [p[w]["e2e_p99_us"] / p["off"]["e2e_p99_us"] for p in rows]
    print(f"{w}: end-to-end p99 {w}/off per pair: {', '.join(f'{r:.2f}' for r in ratios)}; "
          f"median {statistics.median(ratios):.2f}; misses off {sum(p['off']['misses'] for p in rows)}, "
          f"{w} {sum(p[w]['misses'] for p in rows)} (of {sum(p['off']['ticks'] for p in rows)} ticks each side)")
    summary[w] = rows
json.dump(summary, open(f"{out}/summary.json", "w"), indent=1)
PY
