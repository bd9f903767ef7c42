#!/usr/bin/env python3
"""Trajectory QP side by side: showc's solve (the clarabel crate, from Rust)
against the Python clarabel package (the same solver, used as a careful user
would) and against CVXPY (solver CLARABEL), on the same instances, in the
same run.

    pip install -r benches/requirements.txt
    python3 benches/spline_vs_python.py

It runs `cargo bench --bench spline -- --dump DIR`, which times showc and
writes the goals of every vehicle (a random walk per vehicle) and showc's
objectives, then solves the same problem per vehicle in Python and prints
the time per vehicle, showc's speed-up and the largest relative difference
of the objectives.

The problem, per vehicle: goals g_0 .. g_{K-1} centred on their mean;
reference control points x = (g_0, g_0 .. g_{K-1}, g_{K-1}); unknowns all
K + 2 corrected control points y (the boundary conditions "at rest at g_0
and at g_{K-1}" kept as equalities, not eliminated); minimise
f = sum over segments and dimensions of (y - x)' G (y - x), G the cubic
B-spline Gram matrix; a second-order cone on the acceleration at every knot
and on the velocity at t = 0, 1/4, 1/2, 3/4 of every segment and t = 1 of the
last one, limits amax dt^2 (1 - 1e-6) and vmax dt (1 - 1e-6) in B-spline
units. f is reported as showc reports it. showc eliminates the boundary
conditions instead, and writes the speed cones of a segment only where its
solved spline would exceed the limit (lazy constraints; here none is
needed): the optimum is the same.

Python clarabel: P, A and the cones are built once per case (vectorised with
numpy and scipy.sparse); per vehicle only q and b change, through
`DefaultSolver.update(q=..., b=...)` (data updates need presolve off). Timed
per vehicle: from its goals to its solved control points and f (q and b,
the update, the solve, reading the result); the solver's setup is timed
apart. CVXPY: goal-dependent data are Parameters, so the problem is compiled
once per case (the first solve, shown apart) and later solves reuse it; at
most 5 vehicles per case, fewer once a case has taken a minute.

The unknowns are the corrections delta = y - x, as in the paper (eq. 5) and
in showc: clarabel's cost is then f itself, and its relative stopping test
holds f to the tolerance. (With y as unknowns the cost is f - x'Hx, and x'Hx
is hundreds to thousands of times f here, so the default tolerance leaves f
off by up to 4e-6; the ratio is printed.) CVXPY is given y and does its own
canonicalisation. The script fails on a difference above 1e-3, which only a
different problem would give, and on any status but Solved.

The 1000-vehicle case is solved by showc on all cores (its time is wall
time / 1000); Python solves only its first 50 vehicles, on one core, so
that row's speed-up includes showc's parallelism (marked *).
"""

import json
import os
import subprocess
import sys
import tempfile
import time

DT = 0.5
VMAX = 3.0
AMAX = 2.0
SAMPLES = 4
MARGIN = 1e-6
GRAM = [[20, 129, 60, 1], [129, 1188, 933, 60], [60, 933, 1188, 129], [1, 60, 129, 20]]
PY_VEHICLES = 50
CVXPY_VEHICLES = 5
CVXPY_BUDGET_S = 60.0


def d_weights(t):
    """Weights of the four control points in a segment's velocity at t."""
    return [-(1 - t) ** 2 / 2, (3 * t * t - 4 * t) / 2, (-3 * t * t + 2 * t + 1) / 2, t * t / 2]


class Problem:
    """The QP's structure for K knots, shared by every vehicle of a case."""

    def __init__(self, knots):
        import numpy as np
        import scipy.sparse as sp

        self.knots = k = knots
        self.points = c = k + 2
        seg = np.arange(k - 1)
        g = np.array(GRAM, dtype=float) / 5040.0
        # H = sum over segments of E_i' G E_i (one dimension): f = sum_d (y-x)_d' H (y-x)_d.
        i, a, b = np.meshgrid(seg, np.arange(4), np.arange(4), indexing="ij")
        self.h = sp.csr_matrix((g[a, b].ravel(), ((i + a).ravel(), (i + b).ravel())), shape=(c, c))
        # Acceleration at knot j: y_j - 2 y_{j+1} + y_{j+2}.
        j = np.arange(k)
        self.dd = sp.csr_matrix((np.tile([1.0, -2.0, 1.0], k), (np.repeat(j, 3), (j[:, None] + np.arange(3)).ravel())),
                                shape=(k, c))
        # Velocity at t = 0, 1/4, 1/2, 3/4 of every segment, and t = 1 of the last.
        ts = [s / SAMPLES for s in range(SAMPLES)]
        first = np.concatenate([np.repeat(seg, SAMPLES), [k - 2]])
        w = np.array([d_weights(t) for t in ts] * (k - 1) + [d_weights(1.0)])
        rows = np.repeat(np.arange(len(first)), 4)
        cols = (first[:, None] + np.arange(4)).ravel()
        keep = w.ravel() != 0.0
        self.d = sp.csr_matrix((w.ravel()[keep], (rows[keep], cols[keep])), shape=(len(first), c))
        self.alim = AMAX * DT * DT * (1 - MARGIN)
        self.vlim = VMAX * DT * (1 - MARGIN)

    def reference(self, goals):
        """Centred goals and the padded reference control points."""
        import numpy as np

        centre = goals.mean(axis=0)
        g = goals - centre
        return centre, g, np.vstack([g[:1], g, g[-1:]])

    def objective(self, y, x):
        """f = sum_d (y - x)_d' H (y - x)_d, y and x centred, (K+2) x 3."""
        r = y - x
        return float((r * (self.h @ r)).sum())

    def clarabel_data(self):
        """P (upper triangle), A and the cones, the same for every vehicle.

        Unknowns z[3 j + d] = y_j[d]. Rows: 12 equalities (the boundary
        conditions), then one 4-row cone per knot (acceleration) and per speed
        sample: s = b - A z with s = (limit, value).
        """
        import numpy as np
        import scipy.sparse as sp
        import clarabel

        c, n = self.points, 3 * self.points
        self.p = sp.triu(2.0 * sp.kron(self.h, sp.identity(3)), format="csc")
        dims = np.arange(3)
        # Equalities, A z = b: rows d: y0 - y2; 3 + d: y0 + 4 y1 + y2 (= 6 g_0);
        # 6 + d: y_{K-1} - y_{K+1}; 9 + d: y_{K-1} + 4 y_K + y_{K+1} (= 6 g_{K-1}).
        eq_pts = [[0, 2], [0, 1, 2], [c - 3, c - 1], [c - 3, c - 2, c - 1]]
        eq_val = [[1.0, -1.0], [1.0, 4.0, 1.0], [1.0, -1.0], [1.0, 4.0, 1.0]]
        ri, ci, vi = [], [], []
        for blk, (pts, vals) in enumerate(zip(eq_pts, eq_val)):
            for p, v in zip(pts, vals):
                ri.append(3 * blk + dims)
                ci.append(3 * p + dims)
                vi.append(np.full(3, v))
        # Cones: row 4 m is the limit (no A entry), rows 4 m + 1 + d are the value.
        row0 = 12
        for lin in (self.dd, self.d):
            coo = lin.tocoo()
            ri.append((row0 + 4 * coo.row[:, None] + 1 + dims).ravel())
            ci.append((3 * coo.col[:, None] + dims).ravel())
            vi.append(np.repeat(-coo.data, 3))
            row0 += 4 * lin.shape[0]
        m = row0
        self.a = sp.csc_matrix((np.concatenate(vi), (np.concatenate(ri), np.concatenate(ci))), shape=(m, n))
        self.b0 = np.zeros(m)
        na, nv = self.dd.shape[0], self.d.shape[0]
        self.b0[12:12 + 4 * na:4] = self.alim
        self.b0[12 + 4 * na::4] = self.vlim
        self.cones = ([clarabel.ZeroConeT(12)] + [clarabel.SecondOrderConeT(4)] * (na + nv))
        return self.p, self.a, self.cones

    def q_b(self, x):
        """q and b of one vehicle (x centred, padded), for the unknowns
        delta = y - x (the paper's corrections, eq. 5): the cost is then
        delta' H delta = f itself (q = 0), and A delta + s = b - A x."""
        import numpy as np

        b = self.b0.copy()
        b[3:6] = 6.0 * x[0]
        b[9:12] = 6.0 * x[-1]
        return np.zeros(3 * self.points), b - self.a @ x.ravel()


def clarabel_settings():
    import clarabel

    s = clarabel.DefaultSettings()
    s.verbose = False
    s.presolve_enable = False  # data updates need the problem as given
    return s


def solve_clarabel(prob, walks):
    """Solves every vehicle with one solver, updating q and b in place."""
    import numpy as np
    import clarabel

    t = time.perf_counter()
    p, a, cones = prob.clarabel_data()
    # Set up with neutral data (q = 0, ends at the origin), as showc does.
    q0, b0 = prob.q_b(np.zeros((prob.points, 3)))
    solver = clarabel.DefaultSolver(p, np.zeros_like(q0), a, b0, cones, clarabel_settings())
    setup = time.perf_counter() - t
    if not solver.is_data_update_allowed():
        raise RuntimeError("clarabel refuses data updates")
    out, times, iters, controls, ratio = [], [], [], [], []
    for goals in walks:
        t = time.perf_counter()
        centre, _, x = prob.reference(goals)
        q, b = prob.q_b(x)
        solver.update(q=q, b=b)
        sol = solver.solve()
        y = np.asarray(sol.x).reshape(prob.points, 3) + x
        f = prob.objective(y, x)
        controls.append(y + centre)
        times.append(time.perf_counter() - t)
        if sol.status != clarabel.SolverStatus.Solved:
            raise RuntimeError(f"clarabel: status {sol.status}")
        out.append(f)
        iters.append(sol.iterations)
        ratio.append(float((x * (prob.h @ x)).sum()) / f)
    info = solver.get_info()
    return out, times, setup, float(np.mean(iters)), info.linsolver.name, a.shape[0], p.shape[0], float(np.median(ratio))


def solve_cvxpy(prob, walks):
    """Solves up to CVXPY_VEHICLES vehicles, one compiled problem per case."""
    import numpy as np
    import scipy.linalg
    import scipy.sparse as sp
    import cvxpy as cp

    c = prob.points
    # H = R' R, R upper triangular and banded: f = ||R (y - x)||_F^2.
    r = sp.csr_matrix(scipy.linalg.cholesky(prob.h.toarray(), lower=False))
    y = cp.Variable((c, 3))
    xp = cp.Parameter((c, 3))
    cons = [
        y[0] == y[2],
        y[0] + 4 * y[1] + y[2] == 6 * xp[0],
        y[c - 3] == y[c - 1],
        y[c - 3] + 4 * y[c - 2] + y[c - 1] == 6 * xp[c - 1],
        cp.SOC(np.full(prob.dd.shape[0], prob.alim), prob.dd @ y, axis=1),
        cp.SOC(np.full(prob.d.shape[0], prob.vlim), prob.d @ y, axis=1),
    ]
    problem = cp.Problem(cp.Minimize(cp.sum_squares(r @ (y - xp))), cons)
    out, times, controls = [], [], []
    spent = 0.0
    for goals in walks[:CVXPY_VEHICLES]:
        t = time.perf_counter()
        centre, _, x = prob.reference(goals)
        xp.value = x
        problem.solve(solver=cp.CLARABEL)
        yv = y.value
        f = prob.objective(yv, x)
        controls.append(yv + centre)
        dt = time.perf_counter() - t
        # cvxpy reports OPTIMAL for clarabel's Solved only (AlmostSolved is OPTIMAL_INACCURATE).
        if problem.status != cp.OPTIMAL:
            raise RuntimeError(f"cvxpy: status {problem.status}")
        out.append(f)
        times.append(dt)
        spent += dt
        if spent > CVXPY_BUDGET_S:
            break
    return out, times, problem.is_dpp()


def main() -> int:
    import numpy as np
    import clarabel
    import cvxpy as cp

    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    with tempfile.TemporaryDirectory() as d:
        subprocess.run(["cargo", "bench", "--quiet", "--bench", "spline", "--", "--dump", d],
                       cwd=root, check=True, stdout=sys.stderr)
        ours = json.load(open(os.path.join(d, "showc.json")))
        walks = {}
        for r in ours:
            n, v = r["n"], r["vehicles"]
            w = np.fromfile(os.path.join(d, f"walk_{n}_{v}.f64"), dtype="<f8").reshape(v, n - 2, 3)
            walks[(n, v)] = w[:PY_VEHICLES]

    s = clarabel_settings()
    names = ["max_iter", "tol_gap_abs", "tol_gap_rel", "tol_feas", "tol_ktratio", "equilibrate_enable",
             "direct_solve_method", "iterative_refinement_enable", "static_regularization_constant"]
    print(f"clarabel {clarabel.__version__} (Python), cvxpy {cp.__version__}, numpy {np.__version__}")
    print("clarabel-python settings: defaults except verbose=False, presolve_enable=False; "
          + ", ".join(f"{k}={getattr(s, k)}" for k in names))
    print(f"cvxpy: solver=CLARABEL with cvxpy's defaults; at most {CVXPY_VEHICLES} vehicles per case, "
          f"fewer once a case has taken {CVXPY_BUDGET_S:.0f} s")
    print()
    head = (f"{'N':>5} {'vehicles':>9} {'py veh':>7} {'showc s/veh':>12} {'clarabel-py':>12} {'cvxpy':>10} "
            f"{'cvxpy 1st':>10} {'x clarabel':>11} {'x cvxpy':>8} {'rel.diff clarabel':>18} {'rel.diff cvxpy':>15}")
    print(head)
    notes = {}
    failed = False
    for r in ours:
        n, v = r["n"], r["vehicles"]
        w = walks[(n, v)]
        prob = Problem(n - 2)
        f_cl, t_cl, setup, iters, linsolver, rows, cols, ratio = solve_clarabel(prob, w)
        f_cv, t_cv, dpp = solve_cvxpy(prob, w)
        ref = np.array(r["objectives"][:len(w)])
        rel_cl = float(np.max(np.abs(np.array(f_cl) - ref) / ref))
        rel_cv = float(np.max(np.abs(np.array(f_cv) - ref[:len(f_cv)]) / ref[:len(f_cv)]))
        failed |= max(rel_cl, rel_cv) > 1e-3
        ours_s = r["per_vehicle_s"]
        cl_s = float(np.mean(t_cl))
        # CVXPY: the first solve compiles the problem; later ones reuse it.
        cv_s = float(np.mean(t_cv[1:])) if len(t_cv) > 1 else t_cv[0]
        star = "*" if len(w) < v else " "
        print(f"{n:>5} {v:>9} {len(w):>4}/{len(f_cv):<2} {ours_s:>12.5f} {cl_s:>12.5f} {cv_s:>10.4f} {t_cv[0]:>10.3f} "
              f"{cl_s / ours_s:>10.1f}x{star}{cv_s / ours_s:>7.1f}x{star}{rel_cl:>17.2e} {rel_cv:>15.2e}")
        notes[(n, v)] = (rows, cols, iters, linsolver, setup, dpp, ratio)
    print()
    print("py veh: vehicles solved with clarabel-python / with cvxpy. Times are seconds per vehicle: showc and")
    print("clarabel-py from the goals to the solved control points (q, b, solve, result); cvxpy: parameters, solve")
    print("and result of the solves after the first, which compiles the problem (cvxpy 1st). Speed-ups: showc over")
    print("each. rel.diff: max |f_py - f_showc| / f_showc over the vehicles solved in Python.")
    print("* showc solved all 1000 vehicles on all cores (wall time / 1000), Python the first 50 on one core.")
    for (n, v), (rows, cols, iters, linsolver, setup, dpp, ratio) in notes.items():
        print(f"N = {n}, {v} vehicles: {cols} unknowns, {rows} rows; clarabel-py setup {setup:.4f} s, {iters:.1f} iterations "
              f"per vehicle, linear solver {linsolver}; x'Hx / f median {ratio:.0f}; cvxpy problem DPP: {dpp}")
    print("every Python solve: status Solved")
    sys.stdout.flush()
    if failed:
        print("objectives differ by more than 1e-3 relative: not the same problem", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
