#!/usr/bin/env bash
# The flight recorder's cost to the loop: back-to-back pairs of the latency harness
# (`skyloop bench latency`), one without and one with `--record`, the order alternating
# from pair to pair so that a drift of the machine does not favour one side. Prints, per
# run, the loop's misses, its end-to-end p99 and max, cyclictest's max in the same run
# (a machine stall shows there too), and for the recorded runs the recorder's CPU share
# and megabytes per minute; then the on/off ratios. A benchmark: it prints numbers and
# judges nothing.
#
#   scripts/bench-recorder.sh [PAIRS] [SECONDS]     (default 3 pairs of 20 s)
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

run() { # run DIR on|off
    local dir=$1 mode=$2 args=(bench latency --duration "$SECONDS_PER_RUN" --out "$1")
    rm -rf "$dir"
    [[ $mode == on ]] && args+=(--record "$dir.mcap")
    # Exit 1 is a failed budget: still a measurement.
    "$SKYLOOP" "${args[@]}" >"$dir.log" 2>&1 || [[ $? == 1 ]] ||
        { echo "bench-recorder: the $mode run failed, see $dir.log" >&2; exit 1; }
    rm -f "$dir.mcap"
}

for ((i = 1; i <= PAIRS; i++)); do
    if ((i % 2)); then order=(off on); else order=(on off); fi
    for mode in "${order[@]}"; do
        echo "bench-recorder: pair $i, recorder $mode …" >&2
        run "$OUT/pair$i-$mode" "$mode"
    done
done

python3 - "$OUT" "$PAIRS" "$SECONDS_PER_RUN" <<'PY'
import json, statistics, sys
out, pairs, seconds = sys.argv[1], int(sys.argv[2]), float(sys.argv[3])
rows = []
for i in range(1, pairs + 1):
    pair = {}
    for mode in ("off", "on"):
        j = json.load(open(f"{out}/pair{i}-{mode}/latency.json"))
        e2e = j["stages"]["end_to_end"]
        cyc = j["baseline"]["cyclictest"].get("stats") or {}
        rec = j.get("recorder") or {}
        wall = rec.get("wall_s") or 0
        pair[mode] = {
            "misses": j["misses"], "ticks": j["ticks"],
            "e2e_p99_us": e2e["p99_us"], "e2e_max_us": e2e["max_us"],
            "cyclictest_max_us": cyc.get("max_us"),
            "recorder_cpu_pct": 100 * rec["cpu_ratio"] if rec else None,
            "recorder_mb_per_min": rec["bytes"] / 1e6 / wall * 60 if rec and wall else None,
            "recorder_gaps": rec.get("gaps") if rec else None,
        }
    rows.append(pair)
fmt = lambda v, f="{:.1f}": "-" if v is None else f.format(v)
print(f"{'pair':>4} {'rec':>3} {'misses':>7} {'e2e p99 µs':>11} {'e2e max µs':>11} {'cyclictest max µs':>18} {'rec CPU %':>9} {'MB/min':>7} {'gaps':>5}")
for i, pair in enumerate(rows, 1):
    for mode in ("off", "on"):
        r = pair[mode]
        print(f"{i:>4} {mode:>3} {r['misses']:>7} {fmt(r['e2e_p99_us']):>11} {fmt(r['e2e_max_us']):>11} "
              f"{fmt(r['cyclictest_max_us']):>18} {fmt(r['recorder_cpu_pct']):>9} {fmt(r['recorder_mb_per_min']):>7} "
              f"{fmt(r['recorder_gaps'], '{}'):>5}")
ratios = [p["on"]["e2e_p99_us"] / p["off"]["e2e_p99_us"] for p in rows]
print(f"end-to-end p99 on/off per pair: {', '.join(f'{r:.2f}' for r in ratios)}; median {statistics.median(ratios):.2f}")
print(f"misses off {sum(p['off']['misses'] for p in rows)}, on {sum(p['on']['misses'] for p in rows)} "
      f"(of {sum(p['off']['ticks'] for p in rows)} ticks each side)")
json.dump(rows, open(f"{out}/summary.json", "w"), indent=1)
PY
