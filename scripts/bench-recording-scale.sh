#!/usr/bin/env bash
# Recordings at the length they are made: for each length (minutes), a lockstep run on
# the ISO 8608 road recorded into one MCAP file, then `skyloop replay` and `skyloop
# export --csv` of it, each pinned to one core (taskset) under `/usr/bin/time -v`.
# Prints, per length, the file's size, the replay's outcome and covered ticks, and for
# replay and export the wall time, the multiple of real time and the peak resident
# memory (maximum resident set size): streamed readers keep it flat as the recording
# grows. A benchmark: it prints numbers and judges nothing.
#
#   scripts/bench-recording-scale.sh [MINUTES ...]     (default 1 10 60)
#
# Environment: SKYLOOP (the skyloop binary; default target/release/skyloop), OUT
# (default skyloop-out/bench-recording-scale), CPU (the core replay and export run on;
# default 1), KEEP=1 keeps the recordings and CSVs (default: removed after each length).
set -euo pipefail
cd "$(dirname "$0")/.."
SKYLOOP=${SKYLOOP:-target/release/skyloop}
OUT=${OUT:-skyloop-out/bench-recording-scale}
CPU=${CPU:-1}
LENGTHS=("$@")
((${#LENGTHS[@]})) || LENGTHS=(1 10 60)
[[ -x $SKYLOOP ]] || { echo "bench-recording-scale: $SKYLOOP not built (cargo build --release --workspace)" >&2; exit 2; }
[[ -x /usr/bin/time ]] || { echo "bench-recording-scale: /usr/bin/time (GNU time) is needed for the peak RSS" >&2; exit 2; }
mkdir -p "$OUT"

timed() { # timed NAME CMD...: runs CMD under GNU time into $OUT/NAME.time; its exit status
    local name=$1
    shift
    local rc=0
    /usr/bin/time -v -o "$OUT/$name.time" "$@" >"$OUT/$name.out" 2>"$OUT/$name.err" || rc=$?
    echo "$rc" >"$OUT/$name.rc"
}

for m in "${LENGTHS[@]}"; do
    s=$((m * 60))
    file="$OUT/$m-min.mcap"
    rm -rf "$file" "$OUT/$m-min-run" "$OUT/$m-min-csv"
    echo "bench-recording-scale: $m min: lockstep run with --record …" >&2
    timed "$m-min-record" "$SKYLOOP" run --lockstep --scenario iso8608 --duration "$s" \
        --out "$OUT/$m-min-run" --record "$file"
    [[ $(cat "$OUT/$m-min-record.rc") == 0 ]] ||
        { echo "bench-recording-scale: the recorded run failed, see $OUT/$m-min-record.err" >&2; exit 1; }
    echo "bench-recording-scale: $m min: replay …" >&2
    timed "$m-min-replay" taskset -c "$CPU" "$SKYLOOP" replay "$file" --json
    echo "bench-recording-scale: $m min: export …" >&2
    timed "$m-min-export" taskset -c "$CPU" "$SKYLOOP" export "$file" --csv "$OUT/$m-min-csv"
    du -b "$file" | cut -f1 >"$OUT/$m-min.bytes"
    if [[ ${KEEP:-0} != 1 ]]; then
        rm -rf "$file" "$OUT/$m-min-csv"
    fi
done

python3 - "$OUT" "${LENGTHS[@]}" <<'PY'
import json, re, sys
out, lengths = sys.argv[1], sys.argv[2:]
def gnu_time(name):
    text = open(f"{out}/{name}.time").read()
    wall = re.search(r"Elapsed \(wall clock\) time \(h:mm:ss or m:ss\): (\S+)", text).group(1)
    parts = [float(p) for p in wall.split(":")]
    seconds = sum(p * 60 ** i for i, p in enumerate(reversed(parts)))
    rss_kb = int(re.search(r"Maximum resident set size \(kbytes\): (\d+)", text).group(1))
    return seconds, rss_kb / 1024
print(f"{'min':>4} {'file MB':>8} {'record s':>9} | {'replay':>9} {'covered ticks':>13} {'s':>7} {'× real':>7} {'peak MB':>8} "
      f"| {'export rc':>9} {'s':>7} {'× real':>7} {'peak MB':>8}")
rows = []
for m in lengths:
    real_s = float(m) * 60
    size_mb = int(open(f"{out}/{m}-min.bytes").read()) / 1e6
    rec_s, _ = gnu_time(f"{m}-min-record")
    rep_s, rep_mb = gnu_time(f"{m}-min-replay")
    exp_s, exp_mb = gnu_time(f"{m}-min-export")
    try:
        doc = json.load(open(f"{out}/{m}-min-replay.out"))
        outcome, covered = doc["outcome"], doc["covered_ticks"]
    except (ValueError, KeyError):
        outcome, covered = f"rc {open(f'{out}/{m}-min-replay.rc').read().strip()}", "-"
    exp_rc = open(f"{out}/{m}-min-export.rc").read().strip()
    rows.append(dict(minutes=float(m), file_mb=size_mb, record_s=rec_s, replay_outcome=outcome,
                     covered_ticks=covered, replay_s=rep_s, replay_peak_mb=rep_mb,
                     export_rc=int(exp_rc), export_s=exp_s, export_peak_mb=exp_mb))
    print(f"{m:>4} {size_mb:>8.1f} {rec_s:>9.1f} | {outcome:>9} {covered:>13} {rep_s:>7.1f} {real_s / rep_s:>7.1f} {rep_mb:>8.1f} "
          f"| {exp_rc:>9} {exp_s:>7.1f} {real_s / exp_s:>7.1f} {exp_mb:>8.1f}")
json.dump(rows, open(f"{out}/summary.json", "w"), indent=1)
PY
