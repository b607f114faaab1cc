"""One hour of a 1 kHz 7-joint log through ``monitor_log``: time and peak memory (streamed in chunks).

The hour is the real iiwa 14 log (``--log``, default the test excerpt) tiled end to end, written as
Parquet chunk by chunk (shifted in time, each copy's own logging gaps kept), then monitored with a
calibration on the first copy. Prints wall time, samples per second and the peak resident memory.
"""

from __future__ import annotations

import argparse
import resource
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from elasticjoint import load_robot
from elasticjoint.logs.monitor import monitor_log
from elasticjoint.logs.reader import LogReader

HERE = Path(__file__).parent
DATA = HERE.parent / "tests" / "data"


def tile(source: Path, target: Path, duration: float) -> int:
    """Write ``source`` repeated to ``duration`` seconds as Parquet; return the rows."""
    df = pd.read_csv(source)
    t = df["t"].to_numpy()
    span = t[-1] - t[0] + np.median(np.diff(t))
    rows = 0
    writer = None
    k = 0
    while k * span < duration:
        part = df.copy()
        part["t"] = t - t[0] + k * span
        part = part[part["t"] < duration]
        table = pa.Table.from_pandas(part, preserve_index=False)
        writer = writer or pq.ParquetWriter(target, table.schema)
        writer.write_table(table)
        rows += len(part)
        k += 1
    assert writer is not None
    writer.close()
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--log", type=Path, default=DATA / "iiwa14_J2_chirp_excerpt.csv.gz")
    parser.add_argument("--urdf", type=Path, default=DATA / "iiwa14.urdf")
    parser.add_argument("--duration", type=float, default=3600.0, help="[s]")
    args = parser.parse_args()
    robot = load_robot(args.urdf, motor_inertia=1.0, joint_stiffness=1.0, tip_frame="iiwa_link_ee")
    with tempfile.TemporaryDirectory() as tmp:
        log = Path(tmp) / "hour.parquet"
        rows = tile(args.log, log, args.duration)
        rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
        reader = LogReader(log, 7, columns="tau_J=tau_measured_raw", torque_sign=-1, chunk_rows=20_000)
        t0 = time.perf_counter()
        summary = monitor_log(reader, robot, Path(tmp) / "out", calibrate_window=(0.0, 20.0), figure=True,
                              progress=True, compare_uncalibrated=False)
        wall = time.perf_counter() - t0
        rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"rows {rows}, segments {len(summary['segments'])}, wall {wall:.1f} s, {rows / wall / 1e3:.0f} k samples/s")
    print(f"real-time factor {args.duration / wall:.0f}x; peak RSS {rss:.0f} MB (before monitoring: {rss0:.0f} MB)")


if __name__ == "__main__":
    main()
