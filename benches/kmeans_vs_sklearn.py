#!/usr/bin/env python3
"""k-means side by side: showc's Lloyd against scikit-learn's, on the same
points and initial centres, in the same run.

    pip install -r benches/requirements.txt
    python3 benches/kmeans_vs_sklearn.py          # both use all cores
    python3 benches/kmeans_vs_sklearn.py --threads 2

It runs `cargo bench --bench kmeans -- --dump DIR`, which times showc and
writes the data, then times KMeans(algorithm="lloyd", n_init=1,
max_iter=30, tol=0) from the same centres, and prints both times per
iteration, the speed-up, and the relative difference of the inertias.
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--threads", type=int, default=None, help="threads for both (default: all cores)")
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    env = dict(os.environ)
    if args.threads:
        env["RAYON_NUM_THREADS"] = str(args.threads)
        env["OMP_NUM_THREADS"] = str(args.threads)
        os.environ["OMP_NUM_THREADS"] = str(args.threads)
    import numpy as np  # after OMP_NUM_THREADS is set
    from sklearn.cluster import KMeans

    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    with tempfile.TemporaryDirectory() as d:
        subprocess.run(
            ["cargo", "bench", "--quiet", "--bench", "kmeans", "--", "--dump", d],
            cwd=root, env=env, check=True, stdout=sys.stderr,
        )
        ours = json.load(open(os.path.join(d, "showc.json")))
        print(f"{'points':>8} {'goals':>6} {'showc ms/it':>12} {'sklearn ms/it':>14} {'speed-up':>9} {'inertia rel. diff':>18}")
        for r in ours:
            n, k = r["points"], r["goals"]
            x = np.fromfile(os.path.join(d, f"points_{n}.f64"), dtype="<f8").reshape(-1, 3)
            c0 = np.fromfile(os.path.join(d, f"init_{n}.f64"), dtype="<f8").reshape(-1, 3)
            best = float("inf")
            for _ in range(args.repeats):
                km = KMeans(n_clusters=k, init=c0, n_init=1, max_iter=30, tol=0, algorithm="lloyd")
                t = time.perf_counter()
                km.fit(x)
                best = min(best, time.perf_counter() - t)
            theirs = best / max(km.n_iter_, 1)
            mine = r["seconds"] / max(r["iterations"], 1)
            rel = abs(r["inertia"] - km.inertia_) / km.inertia_
            print(f"{n:>8} {k:>6} {mine * 1e3:>12.2f} {theirs * 1e3:>14.2f} {theirs / mine:>8.1f}x {rel:>18.2e}"
                  f"   (iterations: showc {r['iterations']}, sklearn {km.n_iter_})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
