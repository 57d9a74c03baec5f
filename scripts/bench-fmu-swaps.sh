#!/usr/bin/env bash
# Hot swap of an FMU law against hot swap of the native plugin, in the real-time loop:
# back-to-back pairs of the latency harness (`skyloop bench latency --swap-every-ms`),
# one swapping skyhook-nonlinear ↔ skyhook-nonlinear (its plugin), one swapping the
# plugin ↔ the same law exported as an FMU (`skyloop fmu export --law`), the order
# alternating from pair to pair so that a drift of the machine favours neither. Prints,
# per run, the swaps accepted, the loop's misses, its end-to-end p99 and max, cyclictest's
# max in the same run (a machine stall shows there too) and the swap reply times; then the
# FMU/native ratios. A benchmark: it prints numbers and judges nothing.
#
#   scripts/bench-fmu-swaps.sh [PAIRS] [SECONDS] [FMI]   (default 3 pairs of 20 s, FMI 3)
#
# Environment: SKYLOOP (default target/release/skyloop), OUT (default
# skyloop-out/bench-fmu-swaps), SWAP_EVERY_MS (default 1000).
set -euo pipefail
cd "$(dirname "$0")/.."
PAIRS=${1:-3}
SECONDS_PER_RUN=${2:-20}
FMI=${3:-3}
SKYLOOP=${SKYLOOP:-target/release/skyloop}
OUT=${OUT:-skyloop-out/bench-fmu-swaps}
EVERY=${SWAP_EVERY_MS:-1000}
[[ -x $SKYLOOP ]] || { echo "bench-fmu-swaps: $SKYLOOP not built (cargo build --release --workspace)" >&2; exit 2; }
mkdir -p "$OUT/laws"
chmod 0755 "$OUT/laws"
FMU="$(cd "$OUT/laws" && pwd)/skyhook-nonlinear-fmi$FMI.fmu"
"$SKYLOOP" fmu export --law skyhook-nonlinear --fmi "$FMI" --out "$FMU" >&2

run() { # run DIR native|fmu
    local dir=$1 mode=$2 laws
    rm -rf "$dir"
    if [[ $mode == fmu ]]; then laws="skyhook-nonlinear,$FMU"; else laws="skyhook-nonlinear,skyhook-nonlinear"; fi
    # Exit 1 is a failed budget: still a measurement.
    "$SKYLOOP" bench latency --duration "$SECONDS_PER_RUN" --out "$dir" \
        --swap-every-ms "$EVERY" --swap-laws "$laws" >"$dir.log" 2>&1 || [[ $? == 1 ]] ||
        { echo "bench-fmu-swaps: the $mode run failed, see $dir.log" >&2; exit 1; }
}

for ((i = 1; i <= PAIRS; i++)); do
    if ((i % 2)); then order=(native fmu); else order=(fmu native); fi
    for mode in "${order[@]}"; do
        echo "bench-fmu-swaps: pair $i, swaps $mode …" >&2
        run "$OUT/pair$i-$mode" "$mode"
    done
done

python3 - "$OUT" "$PAIRS" <<'PY'
import json, statistics, sys
out, pairs = sys.argv[1], int(sys.argv[2])
rows = []
for i in range(1, pairs + 1):
    pair = {}
    for mode in ("native", "fmu"):
        j = json.load(open(f"{out}/pair{i}-{mode}/latency.json"))
        e2e = j["stages"]["end_to_end"]
        cyc = j["baseline"]["cyclictest"].get("stats") or {}
        sw = j.get("swaps") or {}
        pair[mode] = {
            "misses": j["misses"], "ticks": j["ticks"],
            "e2e_p99_us": e2e["p99_us"], "e2e_max_us": e2e["max_us"],
            "cyclictest_max_us": cyc.get("max_us"),
            "swaps": sw.get("accepted"), "refused": sw.get("rejected"),
            "reply_p50_ms": (sw.get("reply_ms") or {}).get("p50_ms"),
            "reply_max_ms": (sw.get("reply_ms") or {}).get("max_ms"),
        }
    rows.append(pair)
fmt = lambda v, f="{:.1f}": "-" if v is None else f.format(v)
print(f"{'pair':>4} {'swaps':>6} {'accepted':>8} {'refused':>7} {'misses':>7} {'e2e p99 µs':>11} {'e2e max µs':>11} "
      f"{'cyclictest max µs':>18} {'reply p50 ms':>12} {'reply max ms':>12}")
for i, pair in enumerate(rows, 1):
    for mode in ("native", "fmu"):
        r = pair[mode]
        print(f"{i:>4} {mode:>6} {fmt(r['swaps'], '{}'):>8} {fmt(r['refused'], '{}'):>7} {r['misses']:>7} "
              f"{fmt(r['e2e_p99_us']):>11} {fmt(r['e2e_max_us']):>11} {fmt(r['cyclictest_max_us']):>18} "
              f"{fmt(r['reply_p50_ms'], '{:.2f}'):>12} {fmt(r['reply_max_ms'], '{:.2f}'):>12}")
ratios = [p["fmu"]["e2e_p99_us"] / p["native"]["e2e_p99_us"] for p in rows]
print(f"end-to-end p99 fmu/native per pair: {', '.join(f'{r:.2f}' for r in ratios)}; median {statistics.median(ratios):.2f}")
print(f"misses native {sum(p['native']['misses'] for p in rows)}, fmu {sum(p['fmu']['misses'] for p in rows)} "
      f"(of {sum(p['native']['ticks'] for p in rows)} ticks each side)")
json.dump(rows, open(f"{out}/summary.json", "w"), indent=1)
PY
