#!/usr/bin/env bash
# The flight recorder's cost to the loop: back-to-back sets of the latency harness
# (`skyloop bench latency`), one without the recorder and one with `--record` in each
# message encoding (`json`, the encoding before CDR, and `cdr`, the default), the order
# rotating from set to set so that a drift of the machine does not favour one side.
# Prints, per run, the loop's misses, its end-to-end p99 and max, cyclictest's max in the
# same run (a machine stall shows there too), and for the recorded runs the recorder's
# CPU share, megabytes per minute and bytes per tick; then the ratios to the run without
# the recorder and CDR's to JSON's. A benchmark: it prints numbers and judges nothing.
#
#   scripts/bench-recorder.sh [SETS] [SECONDS]     (default 3 sets of 20 s)
#
# Environment: SKYLOOP (the skyloop binary; default target/release/skyloop), OUT
# (default skyloop-out/bench-recorder).
set -euo pipefail
cd "$(dirname "$0")/.."
PAIRS=${1:-3}
SECONDS_PER_RUN=${2:-20}
SKYLOOP=${SKYLOOP:-target/release/skyloop}
OUT=${OUT:-skyloop-out/bench-recorder}
[[ -x $SKYLOOP ]] || { echo "bench-recorder: $SKYLOOP not built (cargo build --release --workspace)" >&2; exit 2; }
mkdir -p "$OUT"

MODES=(off json cdr)
run() { # run DIR off|json|cdr
    local dir=$1 mode=$2 args=(bench latency --duration "$SECONDS_PER_RUN" --out "$1")
    rm -rf "$dir"
    [[ $mode != off ]] && args+=(--record "$dir.mcap" --encoding "$mode")
    # Exit 1 is a failed budget: still a measurement.
    "$SKYLOOP" "${args[@]}" >"$dir.log" 2>&1 || [[ $? == 1 ]] ||
        { echo "bench-recorder: the $mode run failed, see $dir.log" >&2; exit 1; }
    rm -f "$dir.mcap"
}

for ((i = 1; i <= PAIRS; i++)); do
    for ((j = 0; j < ${#MODES[@]}; j++)); do
        mode=${MODES[(i + j) % ${#MODES[@]}]}
        echo "bench-recorder: set $i, recorder $mode …" >&2
        run "$OUT/set$i-$mode" "$mode"
    done
done

python3 - "$OUT" "$PAIRS" "$SECONDS_PER_RUN" <<'PY'
import json, statistics, sys
out, sets, seconds = sys.argv[1], int(sys.argv[2]), float(sys.argv[3])
modes = ("off", "json", "cdr")
rows = []
for i in range(1, sets + 1):
    row = {}
    for mode in modes:
        j = json.load(open(f"{out}/set{i}-{mode}/latency.json"))
        e2e = j["stages"]["end_to_end"]
        cyc = j["baseline"]["cyclictest"].get("stats") or {}
        rec = j.get("recorder") or {}
        wall = rec.get("wall_s") or 0
        row[mode] = {
            "misses": j["misses"], "ticks": j["ticks"],
            "e2e_p99_us": e2e["p99_us"], "e2e_max_us": e2e["max_us"],
            "cyclictest_max_us": cyc.get("max_us"),
            "recorder_cpu_pct": 100 * rec["cpu_ratio"] if rec else None,
            "recorder_mb_per_min": rec["bytes"] / 1e6 / wall * 60 if rec and wall else None,
            "recorder_bytes_per_tick": rec["bytes"] / j["ticks"] if rec else None,
            "recorder_gaps": rec.get("gaps") if rec else None,
        }
    rows.append(row)
fmt = lambda v, f="{:.1f}": "-" if v is None else f.format(v)
print(f"{'set':>3} {'rec':>4} {'misses':>7} {'e2e p99 µs':>11} {'e2e max µs':>11} {'cyclictest max µs':>18} "
      f"{'rec CPU %':>9} {'MB/min':>7} {'B/tick':>7} {'gaps':>5}")
for i, row in enumerate(rows, 1):
    for mode in modes:
        r = row[mode]
        print(f"{i:>3} {mode:>4} {r['misses']:>7} {fmt(r['e2e_p99_us']):>11} {fmt(r['e2e_max_us']):>11} "
              f"{fmt(r['cyclictest_max_us']):>18} {fmt(r['recorder_cpu_pct']):>9} {fmt(r['recorder_mb_per_min']):>7} "
              f"{fmt(r['recorder_bytes_per_tick'], '{:.0f}'):>7} {fmt(r['recorder_gaps'], '{}'):>5}")
def ratios(key, a, b):
    rs = [r[a][key] / r[b][key] for r in rows if r[a][key] and r[b][key]]
    return f"{', '.join(f'{x:.2f}' for x in rs)}; median {statistics.median(rs):.2f}" if rs else "-"
for mode in ("json", "cdr"):
    print(f"end-to-end p99 {mode}/off per set: {ratios('e2e_p99_us', mode, 'off')}")
print(f"recorder CPU cdr/json per set: {ratios('recorder_cpu_pct', 'cdr', 'json')}")
print(f"bytes per tick cdr/json per set: {ratios('recorder_bytes_per_tick', 'cdr', 'json')}")
ticks = sum(r['off']['ticks'] for r in rows)
print("misses " + ", ".join(f"{m} {sum(r[m]['misses'] for r in rows)}" for m in modes) + f" (of {ticks} ticks each)")
json.dump(rows, open(f"{out}/summary.json", "w"), indent=1)
PY
