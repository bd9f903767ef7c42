#!/usr/bin/env python3
"""The record-scale issue's side-by-side: showc's goals, assignment and
trajectory QPs against the Python pipeline a researcher would assemble from
the peers (scikit-learn k-means, SciPy's assignment, the clarabel Python
package), on the same point sets and frames, in the same run.

    pip install -r benches/requirements.txt
    python3 benches/pipeline_vs_python.py                 # 2 threads each
    python3 benches/pipeline_vs_python.py --threads 1 --show shows/scale/shell_square.show

It runs `cargo bench --bench pipeline -- --show FILE --dump DIR`, which
times showc (see benches/pipeline.rs: the passes as `showc build` runs
them, and the Python pipeline's algorithm with showc's parts) and writes
every goal frame's points and goals, then runs in Python, on those points:

- k-means: KMeans(n_clusters=N, init="k-means++", n_init=1) on the first
  frame, then on each later frame KMeans(init=<the previous frame's
  centres>, n_init=1); scikit-learn's other defaults (Lloyd, max_iter=300,
  tol=1e-4);
- assignment: scipy.optimize.linear_sum_assignment on the squared distances
  (scipy.spatial.distance.cdist, timed with it) between consecutive frames'
  centres, each frame reordered so that centre i follows its match;
- QPs: one clarabel QP per vehicle through its goal frames, the formulation
  of benches/spline_vs_python.py (its Problem, reused: structure built once,
  only q and b change per vehicle), with showc's frame period and the
  vehicle's speed and acceleration limits for a level move (the same in
  every direction, as that formulation has them).

It prints the stage times side by side and the costs: the k-means energy
(Σ over points of the squared distance to the nearest goal, every frame,
computed here the same way for every side), the assignment's total squared
distance between consecutive frames, and the QP objectives. The same QPs
are also solved in Python on showc's own goals, to check that both solve
the same problem (per-vehicle objectives to 1e-3 or the script fails).

Python's k-means and assignment use the threads given (OpenMP, BLAS);
clarabel-python and linear_sum_assignment run on one core. showc uses
RAYON_NUM_THREADS = --threads.
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time


def energy(points, goals):
    """Σ over points of the squared distance to the nearest goal."""
    from scipy.spatial import cKDTree

    d, _ = cKDTree(goals).query(points, k=1)
    return float((d * d).sum())


def rel(a, b):
    return abs(a - b) / abs(b) if b else float("nan")


def signed(a, b):
    """(a − b) / |b|: the cost table's rel. diff, its sign kept."""
    return (a - b) / abs(b) if b else float("nan")


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--threads", type=int, default=2, help="threads for both sides (default 2)")
    ap.add_argument("--show", default="shows/scale/shell_square.show", help="the show, relative to the repository")
    ap.add_argument("--dump", default=None, help="keep showc's dump in this folder (default: a temporary one)")
    args = ap.parse_args()
    env = dict(os.environ)
    for k in ("RAYON_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        env[k] = str(args.threads)
        os.environ[k] = str(args.threads)
    import numpy as np  # after the thread counts are set
    import scipy
    import sklearn
    import clarabel
    from scipy.optimize import linear_sum_assignment
    from scipy.spatial.distance import cdist
    from sklearn.cluster import KMeans

    here = os.path.dirname(os.path.abspath(__file__))
    sys.path.insert(0, here)
    import spline_vs_python as svp

    root = os.path.dirname(here)
    load0 = os.getloadavg()
    with tempfile.TemporaryDirectory() as tmp:
        d = args.dump or tmp
        subprocess.run(
            ["cargo", "bench", "--quiet", "--bench", "pipeline", "--", "--show", args.show, "--dump", d],
            cwd=root, env=env, check=True, stdout=sys.stderr,
        )
        ours = json.load(open(os.path.join(d, "showc.json")))
        frames, n = ours["frames"], ours["vehicles"]
        read = lambda name: np.fromfile(os.path.join(d, name), dtype="<f8").reshape(-1, 3)
        points = [read(f"points_{f}.f64") for f in range(frames)]
        built = [read(f"goals_{f}.f64") for f in range(frames)]

    cpu = {}
    # k-means.
    t, c0 = time.perf_counter(), time.process_time()
    centres, iters = [], []
    for f, x in enumerate(points):
        if f == 0:
            km = KMeans(n_clusters=n, init="k-means++", n_init=1, random_state=0)
        else:
            km = KMeans(n_clusters=n, init=centres[-1], n_init=1)
        km.fit(x)
        centres.append(km.cluster_centers_)
        iters.append(int(km.n_iter_))
    t_kmeans = time.perf_counter() - t
    cpu["k-means"] = time.process_time() - c0

    # Assignment between consecutive frames.
    t, c0 = time.perf_counter(), time.process_time()
    chain = [centres[0]]
    lsap_cost = 0.0
    for c in centres[1:]:
        cost = cdist(chain[-1], c, "sqeuclidean")
        r, col = linear_sum_assignment(cost)
        lsap_cost += float(cost[r, col].sum())
        chain.append(c[col])
    t_lsap = time.perf_counter() - t
    cpu["assignment"] = time.process_time() - c0

    # One QP per vehicle.
    def problem():
        p = svp.Problem(frames)
        dt = ours["frame_period"]
        p.alim = ours["qp_amax"] * dt * dt * (1 - svp.MARGIN)
        p.vlim = ours["qp_vmax"] * dt * (1 - svp.MARGIN)
        return p

    if ours["speed_samples"] != svp.SAMPLES:
        raise RuntimeError("speed samples differ from benches/spline_vs_python.py's")
    walks = np.stack(chain, axis=1)  # vehicle, frame, xyz
    t, c0 = time.perf_counter(), time.process_time()
    f_py = svp.solve_clarabel(problem(), walks)[0]
    t_qp = time.perf_counter() - t
    cpu["QPs"] = time.process_time() - c0
    # The same assignment and QPs on showc's goals (goal i of every frame), untimed.
    built_cost, kept = 0.0, True
    prev = built[0]
    for c in built[1:]:
        cost = cdist(prev, c, "sqeuclidean")
        r, col = linear_sum_assignment(cost)
        built_cost += float(cost[r, col].sum())
        kept &= bool((col == np.arange(len(col))).all())
        prev = c[col]
    f_check = svp.solve_clarabel(problem(), np.stack(built, axis=1))[0]
    load1 = os.getloadavg()

    e_py = [energy(x, c) for x, c in zip(points, centres)]
    e_built = [energy(x, g) for x, g in zip(points, built)]
    e_lloyd = ours["lloyd"]["energies"]
    reported = ours["energies"]
    b, l = ours["built"], ours["lloyd"]
    t_built = {"k-means": b["goals"] + b["viewpoint"], "assignment": b["assign"], "QPs": b["spline"]}
    t_same = {"k-means": b["goals"] + b["viewpoint"], "assignment": ours["lsap"]["seconds"],
              "QPs": ours["qp"]["seconds"]}
    t_lloyd = {"k-means": l["seconds"], "assignment": l["lsap_seconds"], "QPs": l["qp_seconds"]}
    t_py = {"k-means": t_kmeans, "assignment": t_lsap, "QPs": t_qp}
    for tab in (t_built, t_same, t_lloyd, t_py):
        tab["total"] = sum(tab.values())

    print(f"{args.show}: {frames} frames, {n} vehicles, {sum(ours['points']) // frames} points per frame; "
          f"threads {args.threads} (showc's pool: {ours['threads']})")
    print(f"scikit-learn {sklearn.__version__}, scipy {scipy.__version__}, clarabel {clarabel.__version__}, "
          f"numpy {np.__version__}; load average {load0[0]:.2f} before, {load1[0]:.2f} after")
    print()
    print("| stage | Python s | showc as built s | speed-up | showc, same problems s | speed-up "
          "| showc, Lloyd every frame s | speed-up |")
    print("| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
    for k in ("k-means", "assignment", "QPs", "total"):
        py = t_py[k]
        print(f"| {k} | {py:.2f} | {t_built[k]:.2f} | {py / t_built[k]:.0f}× | {t_same[k]:.2f} | "
              f"{py / t_same[k]:.0f}× | {t_lloyd[k]:.2f} | {py / t_lloyd[k]:.0f}× |")
    print()
    qp_built, qp_lloyd = sum(ours["qp"]["objectives"]), sum(l["qp_objectives"])
    print("| cost | Python | showc as built | rel. diff | showc, Lloyd every frame | rel. diff |")
    print("| --- | ---: | ---: | ---: | ---: | ---: |")
    print(f"| k-means energy, Σ {frames} frames (m²) | {sum(e_py):.6e} | {sum(e_built):.6e} | "
          f"{signed(sum(e_built), sum(e_py)):+.2e} | {sum(e_lloyd):.6e} | {signed(sum(e_lloyd), sum(e_py)):+.2e} |")
    print(f"| assignment, Σ {frames - 1} frame pairs (m²) | {lsap_cost:.6e} | {ours['keep_cost']:.6e} | "
          f"{signed(ours['keep_cost'], lsap_cost):+.2e} | {l['lsap_cost']:.6e} | {signed(l['lsap_cost'], lsap_cost):+.2e} |")
    print(f"| QP objective f, Σ {n} vehicles | {sum(f_py):.6e} | {qp_built:.6e} | {signed(qp_built, sum(f_py)):+.2e} | "
          f"{qp_lloyd:.6e} | {signed(qp_lloyd, sum(f_py)):+.2e} |")
    print()
    print("rel. diff: (showc − Python) / Python. As built: the passes as showc build runs them (timings.json's goals +")
    print("viewpoint, assign, spline): goals carried with the rigidly moved shape after the first frame, goal i kept from")
    print("frame to frame (its assignment cost is that of keeping the indices), every vehicle's whole flight solved. Same")
    print("problems: the as-built goals, then showc's exact assignment between consecutive frames and showc's QPs through")
    print(f"the {frames} goal frames (the Python formulation). Lloyd every frame: showc's Lloyd on every frame warm-started")
    print("from the previous centres (the first from k-means++), then its assignment and QPs on those goals.")
    print()
    worst = max(rel(a, c) for a, c in zip(f_check, ours["qp"]["objectives"]))
    e_rep = max(rel(a, c) for a, c in zip(reported, e_built))
    print("Python's CPU seconds (all its threads): " + ", ".join(f"{k} {v:.1f}" for k, v in cpu.items())
          + f"; k-means {t_kmeans / sum(iters) * 1e3:.0f} ms per iteration, showc's Lloyd every frame "
          f"{l['seconds'] / sum(l['iterations']) * 1e3:.1f} ms")
    print(f"k-means: sklearn {sum(iters)} iterations ({iters[0]} on the first frame), showc Lloyd every frame "
          f"{sum(l['iterations'])} ({l['iterations'][0]}); showc's goals pass: frame starts "
          f"{', '.join(sorted(set(ours['starts'])))}; its own energies agree with these to {e_rep:.1e}")
    print(f"assignment: showc's exact assignment between its as-built frames costs {ours['lsap']['cost']:.6e} "
          f"({rel(ours['lsap']['cost'], ours['keep_cost']):+.1e} from keeping the indices); SciPy's on them "
          f"{built_cost:.6e} ({'the identity' if kept else 'not the identity'})")
    print(f"QPs: clarabel-python on showc's as-built goals: per-vehicle objectives within {worst:.1e} of showc's; "
          f"limits {ours['qp_vmax']} m/s, {ours['qp_amax']} m/s², dt {ours['frame_period']} s; the as-built spline pass "
          f"solved {ours['built_spline']['solved']} of {ours['built_spline']['vehicles']} vehicles over "
          f"{ours['built_spline']['knots']} knots (takeoff and landing included)")
    sys.stdout.flush()
    if worst > 1e-3:
        print("QP objectives on the same goals differ by more than 1e-3 relative: not the same problem", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
