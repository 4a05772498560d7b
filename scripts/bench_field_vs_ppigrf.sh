#!/usr/bin/env bash
# End-to-end speed of `magswarm field` against Python ppigrf + pandas on the
# same CSV of points (CSV in, CSV out).
#
#   scripts/bench_field_vs_ppigrf.sh [N_POINTS]      (default 1000000)
#
# Needs: cargo, python3 with `pip install ppigrf pandas`.
# The points: random positions (uniform on the sphere, heights -1..1000 km)
# on 10 distinct dates in 2015-2024. ppigrf evaluates one date per call (its
# dates are kept out of broadcasting), so the Python side groups by date and
# evaluates each group in vectorized chunks. magswarm writes more: it also
# computes the secular variation (dX, dY, dZ, dF), which ppigrf does not.
set -euo pipefail
N=${1:-1000000}
ROOT=$(cd "$(dirname "$0")/.." && pwd)
WORK=${BENCH_DIR:-/tmp/magswarm-bench}
mkdir -p "$WORK"
POINTS="$WORK/points_$N.csv"

cargo build --release -q -p magswarm --manifest-path "$ROOT/Cargo.toml"
TARGET=${CARGO_TARGET_DIR:-$ROOT/target}
BIN="$TARGET/release/magswarm"

if [ ! -f "$POINTS" ]; then
  python3 - "$N" "$POINTS" <<'PY'
import sys
import numpy as np
n, path = int(sys.argv[1]), sys.argv[2]
rng = np.random.default_rng(20150525)
dates = np.round(2015.0 + rng.uniform(0, 10, 10), 6)
t = dates[rng.integers(0, 10, n)]
lat = np.degrees(np.arcsin(rng.uniform(-1, 1, n)))
lon = rng.uniform(-180, 180, n)
h = rng.uniform(-1, 1000, n)
with open(path, "w") as f:
    f.write("date_decimal_year,lat_deg,lon_deg,height_km\n")
    np.savetxt(f, np.column_stack([t, lat, lon, h]), fmt=["%.6f", "%.8f", "%.8f", "%.6f"], delimiter=",")
PY
fi

cat > "$WORK/ppigrf_batch.py" <<'PY'
import sys, datetime
import numpy as np, pandas as pd, ppigrf
src, dst = sys.argv[1], sys.argv[2]
df = pd.read_csv(src)
out = {k: np.empty(len(df)) for k in ["X_nT", "Y_nT", "Z_nT", "F_nT", "H_nT", "D_deg", "I_deg"]}
CHUNK = 100_000  # ppigrf builds (points x coefficients) arrays: bound memory
for t, idx in df.groupby("date_decimal_year").indices.items():
    year = int(t)
    start = datetime.datetime(year, 1, 1)
    days = (datetime.datetime(year + 1, 1, 1) - start).days
    date = start + datetime.timedelta(days=(t - year) * days)
    for lo in range(0, len(idx), CHUNK):
        i = idx[lo:lo + CHUNK]
        be, bn, bu = ppigrf.igrf(df.lon_deg.values[i], df.lat_deg.values[i], df.height_km.values[i], date)
        x, y, z = bn[0], be[0], -bu[0]
        hh = np.hypot(x, y)
        out["X_nT"][i], out["Y_nT"][i], out["Z_nT"][i] = x, y, z
        out["H_nT"][i], out["F_nT"][i] = hh, np.hypot(hh, z)
        out["D_deg"][i], out["I_deg"][i] = np.degrees(np.arctan2(y, x)), np.degrees(np.arctan2(z, hh))
for k, v in out.items():
    df[k] = v
df.to_csv(dst, index=False, float_format="%.6f")
PY

# Wall and CPU (user+sys) seconds of each side; CPU time is the fairer
# figure on a loaded machine.
TIMEFORMAT='%R %U %S'
{ time "$BIN" field --input "$POINTS" --output "$WORK/out_magswarm.csv"; } 2> "$WORK/time_magswarm"
{ time python3 "$WORK/ppigrf_batch.py" "$POINTS" "$WORK/out_ppigrf.csv"; } 2> "$WORK/time_ppigrf"

python3 - "$N" "$WORK" <<'PY'
import sys
import pandas as pd
n, work = int(sys.argv[1]), sys.argv[2]
def times(name):
    wall, user, sys_ = map(float, open(f"{work}/time_{name}").read().split()[-3:])
    return wall, user + sys_
(rw, rc), (pw, pc) = times("magswarm"), times("ppigrf")
a = pd.read_csv(f"{work}/out_magswarm.csv"); b = pd.read_csv(f"{work}/out_ppigrf.csv")
worst = max((a[c] - b[c]).abs().max() for c in ["X_nT", "Y_nT", "Z_nT", "F_nT"])
print(f"points: {n}")
print(f"magswarm field: wall {rw:.2f} s, cpu {rc:.2f} s ({rc / n * 1e6:.2f} us/point)")
print(f"ppigrf+pandas:  wall {pw:.2f} s, cpu {pc:.2f} s ({pc / n * 1e6:.2f} us/point)")
print(f"ratio: wall {pw / rw:.1f}x, cpu {pc / rc:.1f}x   max |X,Y,Z,F difference| {worst:.2e} nT")
PY
