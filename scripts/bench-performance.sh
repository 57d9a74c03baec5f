#!/usr/bin/env bash
# The performance table of docs/results.md ("Performance, one sitting"), measured in one
# sitting with one build: every figure with its aim and its ratio to the aim.
#
#   EKF step                 skyloop bench observer --cpu 1                 p99 ≤ 40 µs
#   lockstep, EKF, one core  skyloop run --lockstep --scenario iso8608 --duration 20
#                            --loop-config configs/loop-one-core.ron       ≥ 20,000 ticks/s
#   end to end vs IPC floor  skyloop bench latency --duration 20, the default layout and
#                            configs/loop-low-latency.ron when it exists  e2e p99 ≤ 3 × three-hop
#                                                                          floor p99, each hop
#                                                                          ≤ 1.5 × one-hop floor
#   misses explained         the same runs' stall witness                  every miss in a stall
#   simulator, one core      skyloop bench sim --cpu 1                      bump ≥ 1000 ×,
#                                                                          iso8608 ≥ 400 ×
#   the paper, all cores     skyloop paper --quiet                          ≤ 25 s
#
# A benchmark: it prints numbers and ratios and judges nothing (exit 0 unless a command
# fails). The machine is shared and noisy: read the latency rows with the stall witness's
# line beside them.
#
#   scripts/bench-performance.sh [SECONDS]   (default 20: the latency and lockstep runs)
#
# Environment: SKYLOOP (the skyloop binary; default target/release/skyloop), OUT (default
# skyloop-out/bench-performance).
set -euo pipefail
cd "$(dirname "$0")/.."
SECONDS_PER_RUN=${1:-20}
SKYLOOP=${SKYLOOP:-target/release/skyloop}
OUT=${OUT:-skyloop-out/bench-performance}
[[ -x $SKYLOOP ]] || { echo "bench-performance: $SKYLOOP not built (cargo build --release --workspace)" >&2; exit 2; }
command -v python3 >/dev/null || { echo "bench-performance: needs python3 to read the JSON reports" >&2; exit 2; }
SKYLOOP=$(realpath "$SKYLOOP")
mkdir -p "$OUT"
say() { echo "bench-performance: $*" >&2; }
json() { python3 -c "import json,sys; d=json.load(open(sys.argv[1])); print(eval(sys.argv[2], {'d': d}))" "$@"; }
rows=()
row() { rows+=("$(printf '| %s | %s | %s | %s |' "$1" "$2" "$3" "$4")"); }

say "revision $(git rev-parse --short HEAD 2>/dev/null || echo '?'), $(uname -r), $(nproc) CPUs, load $(cut -d' ' -f1-3 /proc/loadavg)"

say "EKF step (bench observer --cpu 1) …"
"$SKYLOOP" bench observer --cpu 1 >"$OUT/observer.txt"
for s in iso8608 bump; do
    read -r p50 p99 <<<"$(awk -v s="$s" '$1 == s && $2 == "ekf" { print $4, $5 }' "$OUT/observer.txt")"
    row "EKF step, $s" "p50 $p50 µs, p99 $p99 µs" "p99 ≤ 40 µs" "$(python3 -c "print(f'{$p99 / 40:.2f}')")"
done

for observer in ekf truth; do
    say "lockstep, one core, observer $observer …"
    "$SKYLOOP" run --lockstep --scenario iso8608 --duration "$SECONDS_PER_RUN" \
        --loop-config configs/loop-one-core.ron --observer "$observer" \
        --out "$OUT/lockstep-$observer" --json >"$OUT/lockstep-$observer.json" 2>"$OUT/lockstep-$observer.log"
    tps=$(json "$OUT/lockstep-$observer.json" "round(d['ticks_per_s'])")
    row "lockstep, $observer, one core" "$tps ticks/s" "≥ 20,000 ticks/s" "$(python3 -c "print(f'{$tps / 20000:.2f}')")"
done

layouts=(configs/loop.ron)
[[ -f configs/loop-low-latency.ron ]] && layouts+=(configs/loop-low-latency.ron)
for layout in "${layouts[@]}"; do
    name=$(basename "$layout" .ron)
    say "latency harness, $name …"
    # A failed budget (exit 1) is a result here, not an error.
    "$SKYLOOP" bench latency --duration "$SECONDS_PER_RUN" --loop-config "$layout" \
        --out "$OUT/latency-$name" >"$OUT/latency-$name.txt" 2>&1 || [[ $? -eq 1 ]]
    r="$OUT/latency-$name/latency.json"
    row "e2e p99 / three-hop floor p99, $name" \
        "$(json "$r" "f\"{d['stages']['end_to_end']['p99_us']:.0f} µs / {3 * d['baseline']['ipc_floor']['one_way']['p99_us']:.0f} µs\"")" \
        "≤ 3" "$(json "$r" "f\"{d['ratios']['end_to_end_p99_to_three_hop_floor_p99_ratio']:.2f}\"")"
    for hop in measurement_to_observer estimate_to_controller command_to_plant; do
        row "$hop p99 / one-hop floor p99, $name" \
            "$(json "$r" "f\"{d['stages']['$hop']['p99_us']:.0f} µs\"")" "≤ 1.5" \
            "$(json "$r" "f\"{d['ratios']['${hop}_p99_to_floor_ratio']:.2f}\"")"
    done
    row "misses in a witnessed stall, $name" \
        "$(json "$r" "(lambda a: f\"{a['explained']} of {a['misses']} (cyclictest max {d['baseline']['cyclictest'].get('stats', {}).get('max_us', 0):.0f} µs)\" if a else 'no witness')(d['stall_witness'].get('attribution'))")" \
        "all" "$(json "$r" "(lambda a: f\"{a['explained_ratio']:.2f}\" if a else '-')(d['stall_witness'].get('attribution'))")"
done

say "simulator (bench sim --cpu 1) …"
"$SKYLOOP" bench sim --cpu 1 >"$OUT/sim.txt"
for s in bump:1000 iso8608:400; do
    name=${s%%:*} aim=${s##*:}
    x=$(awk -v s="$name" '$1 == s { print $2 }' "$OUT/sim.txt")
    row "simulator, $name, one core" "$x × real time" "≥ $aim ×" "$(python3 -c "print(f'{$x / $aim:.2f}')")"
done

say "the paper (skyloop paper --quiet) …"
start=$(date +%s.%N)
"$SKYLOOP" paper --quiet --out "$OUT/paper" >"$OUT/paper.txt" 2>&1
wall=$(python3 -c "print(f'{$(date +%s.%N) - $start:.1f}')")
row "skyloop paper, $(nproc) cores" "$wall s" "≤ 25 s" "$(python3 -c "print(f'{$wall / 25:.2f}')")"

echo "| figure | measured | aim | measured / aim |"
echo "|---|---|---|---|"
printf '%s\n' "${rows[@]}"
say "logs and reports in $OUT"
