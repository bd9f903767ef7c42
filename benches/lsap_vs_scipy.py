#!/usr/bin/env python3
"""Assignment side by side: showc's exact solver against SciPy's
linear_sum_assignment on the same instances, in the same run.

    pip install -r benches/requirements.txt
    python3 benches/lsap_vs_scipy.py

It runs `cargo bench --bench lsap -- --dump DIR`, which times showc and
writes the instances, then builds SciPy's dense cost matrix and times
linear_sum_assignment on it (the matrix build is timed apart), and prints
both times, the speed-up and the relative difference of the optimal costs.
"""

import json
import os
import subprocess
import sys
import tempfile
import time


def main() -> int:
    import numpy as np
    from scipy.optimize import linear_sum_assignment
    from scipy.spatial.distance import cdist

    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    with tempfile.TemporaryDirectory() as d:
        subprocess.run(["cargo", "bench", "--quiet", "--bench", "lsap", "--", "--dump", d],
                       cwd=root, check=True, stdout=sys.stderr)
        ours = json.load(open(os.path.join(d, "showc.json")))
        print(f"{'case':>12} {'N':>6} {'showc s':>9} {'scipy s':>9} {'(+matrix s)':>12} {'speed-up':>9} {'cost rel. diff':>15}")
        for r in ours:
            kind, n = r["case"], r["n"]
            a = np.fromfile(os.path.join(d, f"{kind}_{n}_a.f64"), dtype="<f8").reshape(-1, 3)
            b = np.fromfile(os.path.join(d, f"{kind}_{n}_b.f64"), dtype="<f8").reshape(-1, 3)
            t = time.perf_counter()
            c = cdist(a, b, "sqeuclidean")
            build = time.perf_counter() - t
            t = time.perf_counter()
            rows, cols = linear_sum_assignment(c)
            solve = time.perf_counter() - t
            cost = c[rows, cols].sum()
            rel = abs(cost - r["cost"]) / cost
            print(f"{kind:>12} {n:>6} {r['seconds']:>9.4f} {solve:>9.4f} {build:>12.4f} {solve / r['seconds']:>8.1f}x {rel:>15.2e}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
