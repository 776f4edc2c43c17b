#!/usr/bin/env bash
# Peak memory of `mwd-calib survey` on a 1 000 000-row raw CSV: survey streams its
# rows (read a row, survey it, write it to the atomic temporary file), so the peak
# resident set does not grow with the file. Target: < 50 MB.
#
#   bash bench/survey_memory.sh [ROWS]
#
# Needs GNU time (`apt-get install time`) for `/usr/bin/time -v`.
set -euo pipefail
cd "$(dirname "$0")/.."
rows="${1:-1000000}"
if [ ! -x /usr/bin/time ]; then
    echo "needs /usr/bin/time (GNU time): apt-get install time" >&2
    exit 1
fi
cargo build --release -p mwd-calib-cli --bin mwd-calib >&2
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
python3 - "$rows" "$work/raw.csv" <<'PY'
import math, sys
rows, path = int(sys.argv[1]), sys.argv[2]
with open(path, "w") as f:
    f.write("id,t,gx,gy,gz,bx,by,bz\n")
    for i in range(rows):
        inc = math.radians(10 + (i % 160)); hs = math.radians(i % 360); az = math.radians((7 * i) % 360)
        dip = math.radians(57.16); B = 53650.0
        gx, gy, gz = -math.sin(inc) * math.sin(hs), -math.sin(inc) * math.cos(hs), math.cos(inc)
        bx = B * (math.cos(dip) * (math.cos(inc) * math.cos(az) * math.sin(hs) + math.sin(az) * math.cos(hs)) - math.sin(dip) * math.sin(inc) * math.sin(hs))
        by = B * (math.cos(dip) * (math.cos(inc) * math.cos(az) * math.cos(hs) - math.sin(az) * math.sin(hs)) - math.sin(dip) * math.sin(inc) * math.cos(hs))
        bz = B * (math.cos(dip) * math.sin(inc) * math.cos(az) + math.sin(dip) * math.cos(inc))
        f.write(f"S{i},{i * 0.05:.2f},{gx:.7f},{gy:.7f},{gz:.7f},{bx:.3f},{by:.3f},{bz:.3f}\n")
PY
echo "input: $rows rows, $(du -h "$work/raw.csv" | cut -f1)" >&2
/usr/bin/time -v ./target/release/mwd-calib survey "$work/raw.csv" \
    --field-total 53650 --dip 57.16 -o "$work/out.csv" 2> "$work/time.txt"
kb=$(awk -F': ' '/Maximum resident set size/ {print $2}' "$work/time.txt")
wall=$(awk -F': ' '/Elapsed \(wall clock\)/ {print $2}' "$work/time.txt")
out_rows=$(($(wc -l < "$work/out.csv") - 1))
echo "surveyed $out_rows rows in $wall; peak RSS $((kb / 1024)) MB ($kb kB); target < 50 MB"
[ "$out_rows" -eq "$rows" ] || { echo "FAIL: $out_rows output rows" >&2; exit 1; }
[ "$kb" -lt 51200 ] || { echo "FAIL: peak RSS above 50 MB" >&2; exit 1; }
