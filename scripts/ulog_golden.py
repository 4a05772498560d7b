#!/usr/bin/env python3
"""Write the golden values of the PX4 test log as pyulog 1.3.0 reads them.

Made once, committed: crates/logio/tests/golden/sample_log_small_pyulog.csv.
Run (the log is in shared/realdata, BSD-3-Clause, PX4/pyulog):

    python3 -m venv /tmp/pyulog-venv && /tmp/pyulog-venv/bin/pip install pyulog==1.3.0
    /tmp/pyulog-venv/bin/python scripts/ulog_golden.py \
        ../shared/realdata/px4_ulog_pyulog/sample_log_small.ulg \
        crates/logio/tests/golden/sample_log_small_pyulog.csv

Columns: topic, instance, timestamp (us since boot), then a, b, c: the
magnetometer x, y, z in gauss (float32 values written exactly), or for
vehicle_gps_position lat, lon (degrees) and alt_ellipsoid (m).
"""
import sys

from importlib.metadata import version
from pyulog import ULog

assert version("pyulog") == "1.3.0", version("pyulog")

log = ULog(sys.argv[1])
out = open(sys.argv[2], "w")
out.write("topic,instance,timestamp,a,b,c\n")
for d in sorted(log.data_list, key=lambda d: (d.name, d.multi_id)):
    if d.name == "sensor_mag":
        cols = ["x", "y", "z"]
    elif d.name == "vehicle_magnetometer":
        cols = ["magnetometer_ga[%d]" % i for i in range(3)]
    elif d.name == "vehicle_gps_position":
        cols = None
    else:
        continue
    for i, t in enumerate(d.data["timestamp"]):
        if cols:
            vals = [repr(float(d.data[c][i])) for c in cols]
        else:
            vals = [
                repr(int(d.data["lat"][i]) / 1e7),
                repr(int(d.data["lon"][i]) / 1e7),
                repr(int(d.data["alt_ellipsoid"][i]) / 1e3),
            ]
        out.write(",".join([d.name, str(d.multi_id), str(int(t))] + vals) + "\n")
