#!/usr/bin/env bash
# End-to-end speed of `magswarm calibrate` (the defaults) and `magswarm apply`
# against their Python peer `calpeer.py` (pandas, IGRF-14 at each fix, a numpy
# least-squares ellipsoid, the log written back; from shared/bench), as
# processes on the same log, alternating in one run; medians, their ratio,
# peak memory, the heading quality, and whether one thread writes the same
# bytes as many.
#
#   scripts/bench_calibrate_vs_calpeer.sh [N_ROWS] [ROUNDS]   (defaults 1000000, 3)
#
# Environment:
#   PEER_DIR   the peer scripts (default: shared/bench beside the repository)
#   BENCH_DIR  work folder for the logs, outputs and the Python venv
#              (default /tmp/magswarm-bench)
#   MAGSWARM   the binary to time (default: build target/release/magswarm)
#
# The log is `magswarm simulate route` (the paper's 22 km drive, 50 Hz, GPS
# at about 4 Hz, an accelerometer, two distorted sections) driven again and
# again, its times continued, to N_ROWS rows. Above 2,000,000 rows the peer
# is left out (pandas holds about 0.7 GB per million rows) and magswarm is
# timed alone, for its peak memory. The machine may be shared: only the
# ratios within one run mean anything, and CPU seconds (user + sys) are
# printed beside the wall time.
set -euo pipefail
N=${1:-1000000}
ROUNDS=${2:-3}
ROOT=$(cd "$(dirname "$0")/.." && pwd)
PEER_DIR=${PEER_DIR:-$ROOT/../shared/bench}
WORK=${BENCH_DIR:-/tmp/magswarm-bench}
START=2015-05-25T14:00:00Z
mkdir -p "$WORK"
LOG="$WORK/route_$N.csv"
WITH_PEER=$((N <= 2000000))

if [ "$WITH_PEER" = 1 ] && [ ! -f "$PEER_DIR/calpeer.py" ]; then
  echo "no $PEER_DIR/calpeer.py: set PEER_DIR to the shared/bench folder" >&2
  exit 2
fi
if [ ! -x /usr/bin/time ]; then
  echo "needs /usr/bin/time (GNU time) for CPU seconds and peak memory" >&2
  exit 2
fi

# The peer's venv and the binary to time.
# shellcheck source=scripts/bench_setup.sh
source "$ROOT/scripts/bench_setup.sh"

if [ ! -f "$LOG" ]; then
  "$MAGSWARM" simulate route --output "$WORK/route.csv" 2>/dev/null
  # The sensor-log columns (no utc, so both sides take START; no truth),
  # the drive repeated with its times continued.
  awk -F, -v n="$N" '
    NR == 1 { for (i = 1; i <= NF; i++) col[$i] = i; next }
    { line[NR - 1] = $0; m = NR - 1 }
    END {
      print "t_s,mx,my,mz,lat_deg,lon_deg,height_m,ax,ay,az,speed_mps,course_deg,section"
      split("t_s mx my mz lat_deg lon_deg height_m ax ay az speed_mps course_deg section", name, " ")
      split(line[m], last, ",")
      lap = last[col["t_s"]] + 0.02
      for (k = 0; k < n; k++) {
        split(line[k % m + 1], f, ",")
        printf "%.2f", f[col["t_s"]] + int(k / m) * lap
        for (j = 2; j <= 13; j++) printf ",%s", f[col[name[j]]]
        printf "\n"
      }
    }' "$WORK/route.csv" > "$LOG"
fi

# One line per run: wall, user, sys seconds and peak RSS in KB.
run() {
  local name=$1
  shift
  /usr/bin/time -f '%e %U %S %M' -a -o "$WORK/times_$name" "$@" 2> "$WORK/stderr_$name" || {
    cat "$WORK/stderr_$name" >&2
    exit 1
  }
}
for name in calibrate apply peer; do : > "$WORK/times_$name"; done
for _ in $(seq "$ROUNDS"); do
  run calibrate "$MAGSWARM" calibrate --input "$LOG" --output "$WORK/out_calibrate.csv" --start "$START" \
    --save-params "$WORK/params.json" --summary "$WORK/summary.json"
  run apply "$MAGSWARM" apply --params "$WORK/params.json" --input "$LOG" --output "$WORK/out_apply.csv" --start "$START"
  if [ "$WITH_PEER" = 1 ]; then
    run peer "$PY" "$PEER_DIR/calpeer.py" "$LOG" "$WORK/out_peer.csv" "$START"
  fi
done
RAYON_NUM_THREADS=1 "$MAGSWARM" calibrate --input "$LOG" --output "$WORK/out_calibrate_1thread.csv" \
  --start "$START" 2> /dev/null
if cmp -s "$WORK/out_calibrate.csv" "$WORK/out_calibrate_1thread.csv"; then
  threads="identical"
else
  threads="DIFFERENT"
fi
rm -f "$WORK/out_calibrate_1thread.csv"

python3 - "$N" "$WORK" "$threads" <<'PY'
import json, statistics, sys
n, work, threads = int(sys.argv[1]), sys.argv[2], sys.argv[3]
def medians(name):
    rows = [list(map(float, l.split())) for l in open(f"{work}/times_{name}") if l.strip()]
    if not rows:
        return None
    med = lambda k: statistics.median(r[k] for r in rows)
    return med(0), statistics.median(r[1] + r[2] for r in rows), med(3) / 1024, len(rows)
cal, app, peer = medians("calibrate"), medians("apply"), medians("peer")
h = json.load(open(f"{work}/summary.json")).get("heading") or {}
print(f"rows: {n}, medians of {cal[3]} alternating runs")
for label, m in [("magswarm calibrate", cal), ("magswarm apply", app), ("calpeer.py", peer)]:
    if m:
        print(f"{label + ':':<20} wall {m[0]:7.3f} s, cpu {m[1]:7.3f} s, peak {m[2]:6.0f} MB")
if peer:
    print(f"ratio calpeer/calibrate: wall {peer[0] / cal[0]:.1f}x, cpu {peer[1] / cal[1]:.1f}x")
print(f"heading vs GPS course: {h.get('rms_vs_course_deg', float('nan')):.2f} deg RMS over {h.get('samples', 0)} rows")
print(f"calibrated log with RAYON_NUM_THREADS=1 against the default: {threads}")
if threads != "identical":
    sys.exit("one thread and many wrote different bytes")
PY
