"""LWPR online updates/s on 21-D inverse-dynamics inputs, one core (run on demand, not in CI).

    python benchmarks/lwpr_speed.py

Data: babbling on the simulated Panda (robomodel.collect), x = [q, dq, ddq]
(21-D), y = tau (7 outputs, or the first joint's only), shuffled. A model
first learns 4000 samples; then 2000 one-sample ``partial_fit`` updates are
timed, with BLAS on one thread (the update is compiled: the first call compiles it or
loads it from Numba's cache, before the timing). ``init_D`` sets how many receptive fields
grow; the table gives fields per output beside the rate. Writes
benchmarks/results/lwpr_speed.json.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
from rich.console import Console
from rich.table import Table
from threadpoolctl import threadpool_limits

from robomodel import collect
from robomodel.learners.lwpr import LWPR

WARM, TIMED = 4000, 2000


def main() -> None:
    data = collect.babbling("panda", n_trajectories=6, rate_hz=100, duration=20.0, span=0.5)
    X = np.vstack([np.hstack([t.q, t.dq, t.ddq]) for t in data])
    Y = np.vstack([t.tau for t in data])
    order = np.random.default_rng(0).permutation(len(X))
    X, Y = X[order], Y[order]
    rows = []
    with threadpool_limits(1):
        for outputs in (1, 7):
            for init_D in (0.3, 1.0, 3.0):
                model = LWPR(init_D=init_D).partial_fit(X[:WARM], Y[:WARM, :outputs])
                start = time.process_time()
                for i in range(WARM, WARM + TIMED):
                    model.partial_fit(X[i : i + 1], Y[i : i + 1, :outputs])
                rate = TIMED / (time.process_time() - start)
                fields = np.atleast_1d(model.n_receptive_fields_)
                rows.append((outputs, init_D, int(fields.min()), int(fields.max()), rate))
    table = Table(title="LWPR on 21-D inputs, one core (CPU time)")
    for col in ("outputs", "init_D", "fields per output", "updates/s"):
        table.add_column(col)
    for outputs, init_D, lo, hi, rate in rows:
        fields = f"{lo}" if lo == hi else f"{lo}-{hi}"
        table.add_row(str(outputs), f"{init_D:g}", fields, f"{rate:,.0f}")
    Console().print(table)
    out = Path(__file__).parent / "results" / "lwpr_speed.json"
    out.parent.mkdir(exist_ok=True)
    keys = ("outputs", "init_D", "fields_min", "fields_max", "updates_per_s")
    out.write_text(json.dumps([dict(zip(keys, r, strict=True)) for r in rows], indent=1))


if __name__ == "__main__":
    main()
