#!/usr/bin/env bash
# End-to-end speed of `magswarm field --input --output` against its Python
# peer `ppigrf_field.py` (pandas + ppigrf 2.1.0's building blocks vectorised
# in numpy, from shared/bench), as processes on the same CSV of points, CSV in
# and CSV out, alternating in one run; medians of each side and their ratio.
#
#   scripts/bench_field_vs_ppigrf.sh [N_POINTS] [ROUNDS]     (defaults 200000, 5)
#
# Environment:
#   PEER_DIR   the peer scripts (default: shared/bench beside the repository)
#   BENCH_DIR  work folder for the points, outputs and the Python venv
#              (default /tmp/magswarm-bench)
#   MAGSWARM   the binary to time (default: build target/release/magswarm)
#
# The points follow shared/bench/README.md: dates 1900-2030, latitude
# uniform on the sphere, heights mostly 0-10 km (one in ten up to 1000 km).
# Both sides compute the field and its secular variation and write the same
# 15 columns. The machine may be shared: only the ratio within one run means
# anything, and CPU seconds (user + sys) are printed beside the wall time.
set -euo pipefail
N=${1:-200000}
ROUNDS=${2:-5}
ROOT=$(cd "$(dirname "$0")/.." && pwd)
PEER_DIR=${PEER_DIR:-$ROOT/../shared/bench}
WORK=${BENCH_DIR:-/tmp/magswarm-bench}
mkdir -p "$WORK"
POINTS="$WORK/points_$N.csv"

if [ ! -f "$PEER_DIR/ppigrf_field.py" ]; then
  echo "no $PEER_DIR/ppigrf_field.py: set PEER_DIR to the shared/bench folder" >&2
  exit 2
fi

# The peer's venv and the binary to time.
# shellcheck source=scripts/bench_setup.sh
source "$ROOT/scripts/bench_setup.sh"

if [ ! -f "$POINTS" ]; then
  "$PY" - "$N" "$POINTS" <<'PY'
import sys
import numpy as np
n, path = int(sys.argv[1]), sys.argv[2]
rng = np.random.default_rng(20150525)
t = rng.uniform(1900.0, 2030.0, n)
lat = np.degrees(np.arcsin(rng.uniform(-1.0, 1.0, n)))
lon = rng.uniform(-180.0, 180.0, n)
h = np.where(rng.uniform(0.0, 1.0, n) < 0.9, rng.uniform(0.0, 10.0, n), rng.uniform(10.0, 1000.0, n))
with open(path, "w") as f:
    f.write("date_decimal_year,lat_deg,lon_deg,height_km\n")
    np.savetxt(f, np.column_stack([t, lat, lon, h]), fmt=["%.6f", "%.8f", "%.8f", "%.6f"], delimiter=",")
PY
fi

# Wall, user and sys seconds of each run, one line per run.
TIMEFORMAT='%R %U %S'
: > "$WORK/times_magswarm"
: > "$WORK/times_peer"
for _ in $(seq "$ROUNDS"); do
  { time "$MAGSWARM" field --input "$POINTS" --output "$WORK/out_magswarm.csv"; } 2>> "$WORK/times_magswarm"
  { time "$PY" "$PEER_DIR/ppigrf_field.py" "$POINTS" "$WORK/out_peer.csv"; } 2>> "$WORK/times_peer"
done

"$PY" - "$N" "$WORK" <<'PY'
import sys
import numpy as np
import pandas as pd
n, work = int(sys.argv[1]), sys.argv[2]
def medians(name):
    t = np.loadtxt(f"{work}/times_{name}", ndmin=2)
    return np.median(t[:, 0]), np.median(t[:, 1] + t[:, 2]), len(t)
(mw, mc, k), (pw, pc, _) = medians("magswarm"), medians("peer")
a = pd.read_csv(f"{work}/out_magswarm.csv")
b = pd.read_csv(f"{work}/out_peer.csv")
assert len(a) == len(b) == n, (len(a), len(b), n)
nt = ["X_nT", "Y_nT", "Z_nT", "F_nT", "H_nT", "dX_nT_per_yr", "dY_nT_per_yr", "dZ_nT_per_yr", "dF_nT_per_yr"]
worst_nt = max((a[c] - b[c]).abs().max() for c in nt)
worst_deg = max((a[c] - b[c]).abs().max() for c in ["D_deg", "I_deg"])
print(f"points: {n}, medians of {k} alternating runs")
print(f"magswarm field:      wall {mw:.3f} s, cpu {mc:.3f} s ({mw / n * 1e6:.2f} us/point wall)")
print(f"ppigrf_field.py:     wall {pw:.3f} s, cpu {pc:.3f} s ({pw / n * 1e6:.2f} us/point wall)")
print(f"ratio (peer/magswarm): wall {pw / mw:.1f}x, cpu {pc / mc:.1f}x")
print(f"max |difference|: {worst_nt:.2e} nT or nT/yr (X Y Z F H and their SV), {worst_deg:.2e} deg (D I)")
if worst_nt > 0.01:
    sys.exit("the outputs differ by more than 0.01 nT")
PY
