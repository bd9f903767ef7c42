#!/usr/bin/env python3
"""3-D ORCA side by side: showc's avoidance step against the reference
implementation, RVO2-3D (through its Python wrapper, jt-pyrvo23d), on the
reference's own standard scenario (812 agents on a sphere flying to their
antipodes, see benches/orca.rs), in the same run.

    pip install -r benches/requirements.txt
    python3 benches/orca_vs_rvo.py                # showc on all cores
    python3 benches/orca_vs_rvo.py --threads 1

It runs `cargo bench --bench orca -- --json`, which flies showc's step and
prints its figures and the start positions, then flies RVO2-3D from the
same start positions with the same parameters: each step it sets the
preferred velocities (towards the goal at 1 m/s, shorter within 1 m, as the
reference's example does), calls doStep and reads the positions back, until
every agent is within two radii of its goal. doStep is timed apart from the
Python loop around it (both are printed). RVO2-3D runs on one thread: the
wheel is built without OpenMP (and, it seems, without optimisation: its
inline functions are out-of-line calls), so its times are those of that
build, not of an optimised one.

The smallest separation after the first 5 s is measured as benches/orca.rs
measures it: each step, over the pairs of each agent with its 10 nearest
neighbours within 15 m at the step's start (those the step avoids, found
here with SciPy's cKDTree), at the positions the step ends at; pairs that
start closer than two radii (a ring's last agent lands next to its first)
are left out. It prints both runs' figures and their ratios.
"""

import argparse
import json
import os
import subprocess
import sys
import time


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--threads", type=int, default=None, help="threads for showc (default: all cores)")
    args = ap.parse_args()
    import numpy as np
    import rvo23d
    from scipy.spatial import cKDTree

    env = dict(os.environ)
    if args.threads:
        env["RAYON_NUM_THREADS"] = str(args.threads)
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    run = subprocess.run(["cargo", "bench", "--quiet", "--bench", "orca", "--", "--json"],
                         cwd=root, env=env, check=True, capture_output=True, text=True)
    lines = run.stdout.splitlines()
    for line in lines:
        if not line.startswith("{"):
            print(line, file=sys.stderr)
    ours = json.loads(next(line for line in reversed(lines) if line.startswith("{")))

    start = np.array(ours["start"], dtype=np.float64)
    goals = -start
    n, dt, radius = len(start), ours["dt"], ours["radius"]
    dist, max_n = ours["neighbour_distance"], ours["max_neighbours"]
    sim = rvo23d.PyRVOSimulator(dt, dist, max_n, ours["tau"], radius, ours["max_speed"])
    for p in start:
        sim.addAgent(tuple(float(x) for x in p))
    # Pairs that start overlapping are left out, as codes a·n + b for a < b.
    excluded = np.array(sorted(a * n + b for a, b in cKDTree(start).query_pairs(2.0 * radius, output_type="set")
                               if np.linalg.norm(start[a] - start[b]) < 2.0 * radius))
    me = np.arange(n)[:, None]

    pos = np.array([sim.getAgentPosition(k) for k in range(n)])
    steps, stepping, looping, closest = 0, 0.0, 0.0, np.inf
    while not (np.linalg.norm(pos - goals, axis=1) < 2.0 * radius).all() and steps <= 100_000:
        measure = (steps + 1) * dt > 5.0
        if measure:
            # The neighbours this step avoids: the nearest within range, itself left out.
            _, nb = cKDTree(pos).query(pos, k=max_n + 1, distance_upper_bound=dist)
            valid = (nb < n) & (nb != me)
            valid &= np.cumsum(valid, axis=1) <= max_n
        t0 = time.perf_counter()
        to = goals - pos
        length = np.linalg.norm(to, axis=1, keepdims=True)
        pref = np.where(length > 1.0, to / np.maximum(length, 1e-300), to)
        for k, v in enumerate(pref.tolist()):
            sim.setAgentPrefVelocity(k, tuple(v))
        t1 = time.perf_counter()
        sim.doStep()
        t2 = time.perf_counter()
        pos = np.array([sim.getAgentPosition(k) for k in range(n)])
        looping += time.perf_counter() - t0
        stepping += t2 - t1
        steps += 1
        if measure:
            a = np.broadcast_to(me, nb.shape)[valid]
            b = nb[valid]
            keep = ~np.isin(np.minimum(a, b) * n + np.maximum(a, b), excluded)
            if keep.any():
                closest = min(closest, float(np.linalg.norm(pos[a[keep]] - pos[b[keep]], axis=1).min()))

    # (figure, showc's, RVO2-3D's, format, whether a ratio means anything)
    rows = [
        ("threads", ours["threads"], 1, "{:.0f}", False),
        ("steps", ours["steps"], steps, "{:.0f}", True),
        ("total s (RVO2-3D: doStep)", ours["seconds"], stepping, "{:.3f}", True),
        ("ms/step (RVO2-3D: doStep)", ours["seconds"] * 1e3 / ours["steps"], stepping * 1e3 / steps, "{:.3f}", True),
        ("M agent-steps/s", n * ours["steps"] / ours["seconds"] / 1e6, n * steps / stepping / 1e6, "{:.3f}", True),
        ("RVO2-3D with its Python loop, s", None, looping, "{:.3f}", False),
        ("RVO2-3D with its Python loop, ms/step", None, looping * 1e3 / steps, "{:.3f}", False),
        ("all arrived at, s", ours["steps"] * dt, steps * dt, "{:.3f}", True),
        ("min separation after 5 s, m", ours["min_separation"], closest, "{:.4f}", True),
    ]
    print(f"standard 3-D ORCA scenario, {n} agents")
    print(f"{'':>38} {'showc':>10} {'RVO2-3D':>10} {'showc/RVO2-3D':>14}")
    for name, mine, theirs, fmt, ratio in rows:
        m = fmt.format(mine) if mine is not None else "-"
        r = f"{mine / theirs:.3f}" if ratio else "-"
        print(f"{name:>38} {m:>10} {fmt.format(theirs):>10} {r:>14}")
    print(f"showc's step is {stepping / ours['seconds']:.1f}x as fast as RVO2-3D's doStep "
          f"({looping / ours['seconds']:.1f}x with the Python loop)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
