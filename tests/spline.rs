//! The spline pass: the paper's Fig. 3 (instant turns smoothed within the
//! limits), the boundary conditions, the limits checked between samples,
//! statuses short of `Solved`, determinism, and splines.json.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::{root, showc};

use showc::driver;
use showc::ir;
use showc::spline::{self, Spline, Status};
use showc::verify::bezier::{MinDistance, close_pairs, min_distance};

fn vehicle(vmax: f64, amax: f64) -> ir::Vehicle {
    let mut c = driver::compile_file(&root().join("shows/paper/fig5_sphere_square.show"));
    let _ = driver::run_passes(&mut c, showc::stage::Stage::Lower);
    let mut v = c.ir.unwrap().fleet.vehicle;
    v.max_speed = vmax;
    v.max_horizontal_speed = vmax;
    v.max_climb = vmax;
    v.max_descent = vmax;
    v.max_accel = amax;
    v.max_vertical_accel = amax;
    v
}

/// Fig. 3's input: a square path given at regular intervals at constant
/// speed along each side, turning instantly at the corners, at rest (held)
/// at both ends.
fn square(speed: f64, period: f64) -> Vec<[f64; 3]> {
    let side = 10.0;
    let corners = [[0.0, 0.0, 5.0], [side, 0.0, 5.0], [side, side, 5.0], [0.0, side, 5.0], [0.0, 0.0, 5.0]];
    let mut out = vec![corners[0]; 4];
    for w in corners.windows(2) {
        let steps = (side / (speed * period)).round() as usize;
        for s in 1..=steps {
            let a = s as f64 / steps as f64;
            out.push(std::array::from_fn(|d| w[0][d] + (w[1][d] - w[0][d]) * a));
        }
    }
    out.extend(std::iter::repeat_n(corners[4], 4));
    out
}

fn solve(goals: &[[f64; 3]], period: f64, v: &ir::Vehicle, k: usize) -> spline::VehicleSpline {
    let n = goals.len();
    let base = spline::lazy_structure(n, v, period);
    let mut s = base.solver().unwrap();
    spline::fit(goals, period, v, &base, Some(&mut s), &vec![true; n], k, &[])
}

#[test]
fn figure_three_turns_are_smoothed_within_the_limits() {
    let period = 0.5;
    for speed in [1.0, 2.0, 3.0] {
        let v = vehicle(speed * 1.2, 2.0);
        let goals = square(speed, period);
        // The unconstrained spline (the goals as control points) breaks the
        // acceleration limit at the corners...
        let mut c = vec![goals[0]];
        c.extend_from_slice(&goals);
        c.push(*goals.last().unwrap());
        let (excess, _, amax) = spline::check(&Spline { period, control: c }, &v);
        assert!(amax > 2.0 && excess.iter().any(|e| e.check == "acceleration"), "speed {speed}: {amax}");
        // ...the constrained one keeps every limit, between samples too.
        let s = solve(&goals, period, &v, 4);
        assert_eq!(s.status, Status::Solved, "speed {speed}: {}", s.solver_status);
        let (excess, vmax, amax) = spline::check(&s.spline, &v);
        assert!(excess.is_empty(), "speed {speed}: {excess:?}");
        assert!(vmax <= v.max_speed * (1.0 + spline::LIMIT_TOLERANCE));
        assert!(amax <= 2.0 * (1.0 + spline::LIMIT_TOLERANCE) && amax > 1.9, "the limit binds: {amax}");
        assert!(s.objective > 0.0 && s.fidelity_max > 0.0);
    }
}

#[test]
fn starts_and_ends_at_rest_on_its_pads() {
    let period = 0.5;
    let v = vehicle(3.0, 2.0);
    let goals = square(2.0, period);
    let s = solve(&goals, period, &v, 4);
    let end = (goals.len() - 1) as f64 * period;
    let close = |a: [f64; 3], b: [f64; 3]| a.iter().zip(&b).all(|(x, y)| (x - y).abs() < 1e-9);
    assert!(close(s.spline.position(0.0), goals[0]));
    assert!(close(s.spline.position(end), *goals.last().unwrap()));
    assert!(close(s.spline.velocity(0.0), [0.0; 3]));
    assert!(close(s.spline.velocity(end), [0.0; 3]));
}

#[test]
fn loose_limits_leave_the_goals_alone() {
    // Nothing binds: the spline is the goals' own (objective 0).
    let period = 0.5;
    let v = vehicle(50.0, 50.0);
    let goals = square(1.0, period);
    let s = solve(&goals, period, &v, 4);
    assert_eq!(s.status, Status::Solved);
    assert!(s.objective < 1e-9, "{}", s.objective);
}

#[test]
fn speed_between_samples_is_tightened() {
    // One sample per segment (at its start) leaves the rest of each segment
    // free: a circle flown faster than the limit makes the first solve
    // exceed it between samples; the pass samples the peaks, then bounds
    // the segments at their limit for every t, and the result holds
    // everywhere.
    let period = 0.5;
    let v = vehicle(2.2, 8.0);
    let goals: Vec<[f64; 3]> = (0..40)
        .map(|i| {
            let a = f64::from(i) * 0.5;
            [5.0 * a.cos(), 5.0 * a.sin(), 5.0]
        })
        .collect();
    let s = solve(&goals, period, &v, 1);
    assert!(s.solves > 1, "expected a tightening round, got {} solve(s)", s.solves);
    assert!(s.solves <= spline::MAX_ROUNDS);
    assert_eq!(s.status, Status::Solved);
    assert!(spline::check(&s.spline, &v).0.is_empty());
}

#[test]
fn a_solver_stopped_early_is_kept_only_if_every_limit_holds() {
    // showc::spline::inexact: with loose limits an early stop is still
    // within them, and is accepted (with a warning from the pass); with
    // tight limits it is not, and fails.
    let period = 0.5;
    let goals = square(2.0, period);
    let n = goals.len();
    for (v, want) in [(vehicle(50.0, 50.0), Status::Accepted), (vehicle(2.1, 1.0), Status::Failed)] {
        let base = spline::lazy_structure(n, &v, period);
        let mut s = base.solver_limited(2).unwrap();
        let out = spline::fit(&goals, period, &v, &base, Some(&mut s), &vec![true; n], 4, &[]);
        assert_eq!(out.status, want, "{}", out.solver_status);
        assert_ne!(out.solver_status, "Solved");
    }
}

#[test]
fn same_splines_on_any_number_of_threads() {
    let file = root().join("shows/examples/ring_to_torus.show");
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let mut c = driver::compile_file(&file);
            let p = driver::run_passes(&mut c, showc::stage::Stage::Spline);
            spline::to_json(p.splines.as_ref().unwrap()).unwrap()
        })
    };
    let one = run(1);
    assert_eq!(one, run(2));
    assert_eq!(one, run(3));
}

#[test]
fn build_emits_splines_json_within_the_limits() {
    let dir = tempfile::tempdir().unwrap();
    let fig5 = root().join("shows/paper/fig5_sphere_square.show");
    let out = showc(&["build", "--emit", "splines", "-o", "ok", fig5.to_str().unwrap()], dir.path());
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("ok/splines.json")).unwrap()).unwrap();
    assert_eq!(v["schema_version"], 1);
    let knots = v["knots"].as_u64().unwrap() as usize;
    for veh in v["vehicles"].as_array().unwrap() {
        assert_eq!(veh["status"], "solved");
        assert_eq!(veh["control_points"].as_array().unwrap().len(), knots + 2);
        assert!(veh["max_speed_mps"].as_f64().unwrap() <= 3.5 * (1.0 + 1e-6));
        assert!(veh["max_accel_mps2"].as_f64().unwrap() <= 2.0 * (1.0 + 1e-6));
        assert!(veh["fidelity_m"]["max"].as_f64().unwrap() >= veh["fidelity_m"]["mean"].as_f64().unwrap());
    }
    // The report's summary agrees with splines.json.
    let out = showc(&["check", fig5.to_str().unwrap(), "--report", "r.json"], dir.path());
    assert_eq!(out.status.code(), Some(0));
    let r: serde_json::Value = serde_json::from_slice(&std::fs::read(dir.path().join("r.json")).unwrap()).unwrap();
    let t = &r["trajectories"];
    assert_eq!(t["vehicles_solved"], 15);
    let most =
        v["vehicles"].as_array().unwrap().iter().map(|x| x["max_speed_mps"].as_f64().unwrap()).fold(0.0, f64::max);
    assert_eq!(t["max_speed_mps"]["value"].as_f64().unwrap(), most);
    assert_eq!(t["max_speed_mps"]["limit"].as_f64().unwrap(), 3.5);
    // An impossible move: exit 1, and the splines are still written.
    let out = showc(
        &["build", "--emit", "splines", "-o", "bad", root().join("tests/ui/spline/too_fast.show").to_str().unwrap()],
        dir.path(),
    );
    assert_eq!(out.status.code(), Some(1), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(dir.path().join("bad/splines.json").exists());
}

#[test]
fn the_books_figure_three_is_what_the_example_draws() {
    let dir = tempfile::tempdir().unwrap();
    let out = std::process::Command::new(env!("CARGO"))
        .args(["run", "--release", "--quiet", "--example", "paper_fig3", "--"])
        .arg(dir.path())
        .current_dir(root())
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let drawn = std::fs::read_to_string(dir.path().join("fig3_splines.svg")).unwrap();
    let shipped = std::fs::read_to_string(root().join("book/src/figures/fig3_splines.svg")).unwrap();
    assert!(drawn == shipped, "book/src/figures/fig3_splines.svg is stale: run the example to redraw it");
}

#[test]
fn an_infeasible_problem_is_localised_by_its_relaxation() {
    // 50 m from rest to rest in 2.5 s: no spline keeps the limits. The
    // relaxed problem says which limits had to give, and where.
    let period = 0.5;
    let v = vehicle(3.0, 2.0);
    let goals: Vec<[f64; 3]> = (0..6).map(|i| [10.0 * f64::from(i), 0.0, 10.0]).collect();
    let s = solve(&goals, period, &v, 4);
    assert_eq!(s.status, Status::Failed);
    assert!(s.solver_status.contains("Infeasible"), "{}", s.solver_status);
    assert!(!s.excess.is_empty());
    for e in &s.excess {
        assert!(e.value > e.limit, "{e:?}");
        assert!(e.segment < goals.len() - 1);
    }
    // Both kinds of limit give somewhere on such a move.
    assert!(s.excess.iter().any(|e| e.check == "acceleration"), "{:?}", s.excess);
}

/// The closest two vehicles come, certified.
#[derive(Debug)]
struct Closest {
    distance: MinDistance,
}

/// The certified smallest centre-to-centre distance of splines on the same
/// knots over the whole flight, ground phases included (the verify pass
/// leaves those out): segment by segment, the pairs whose boxes come within
/// `radius`, each bracketed by `min_distance`; the lower bound is the
/// smallest of every pair's.
fn certified_min_separation(splines: &[Spline], radius: f64, tol: f64) -> Option<Closest> {
    let segments = splines.iter().map(Spline::segments).min().unwrap_or(0);
    let mut best: Option<Closest> = None;
    for seg in 0..segments {
        let pieces: Vec<_> = splines.iter().map(|s| s.piece(seg)).collect();
        for (i, j) in close_pairs(&pieces, radius) {
            let d = min_distance(&pieces[i], &pieces[j], tol);
            let lower = best.as_ref().map_or(d.lower, |b| b.distance.lower.min(d.lower));
            if best.as_ref().is_none_or(|b| d.upper < b.distance.upper) {
                best = Some(Closest { distance: d });
            }
            if let Some(b) = best.as_mut() {
                b.distance.lower = lower;
            }
        }
    }
    best
}

#[test]
fn the_certified_separation_of_a_show_brackets_dense_sampling() {
    // fig5's splines: the closest two vehicles come, certified over every
    // instant, against sampling every millisecond.
    let mut c = driver::compile_file(&root().join("shows/paper/fig5_sphere_square.show"));
    let p = driver::run_passes(&mut c, showc::stage::Stage::Spline);
    let splines: Vec<Spline> = p.splines.unwrap().vehicles.into_iter().map(|v| v.spline).collect();
    let tol = 1e-4;
    let got = certified_min_separation(&splines, 4.0, tol).unwrap();
    let end = splines[0].segments() as f64 * splines[0].period;
    let mut sampled = f64::INFINITY;
    let steps = (end * 1000.0) as usize;
    for k in 0..=steps {
        let t = k as f64 / 1000.0;
        let ps: Vec<[f64; 3]> = splines.iter().map(|s| s.position(t)).collect();
        for i in 0..ps.len() {
            for j in i + 1..ps.len() {
                let d = ((ps[i][0] - ps[j][0]).powi(2) + (ps[i][1] - ps[j][1]).powi(2) + (ps[i][2] - ps[j][2]).powi(2))
                    .sqrt();
                sampled = sampled.min(d);
            }
        }
    }
    assert!(got.distance.lower <= sampled + 1e-12, "{got:?} vs sampled {sampled}");
    assert!(got.distance.upper <= sampled + tol, "{got:?} vs sampled {sampled}");
    assert!(got.distance.lower >= sampled - 2.0 * tol, "{got:?} vs sampled {sampled}");
}

/// The padded reference control points and the end points of `goals`.
fn padded(goals: &[[f64; 3]]) -> (Vec<[f64; 3]>, [f64; 3], [f64; 3]) {
    let mut x = vec![goals[0]];
    x.extend_from_slice(goals);
    x.push(goals[goals.len() - 1]);
    (x, goals[0], goals[goals.len() - 1])
}

fn max_diff(a: &[[f64; 3]], b: &[[f64; 3]]) -> f64 {
    a.iter().zip(b).flat_map(|(u, v)| (0..3).map(move |d| (u[d] - v[d]).abs())).fold(0.0, f64::max)
}

/// Fig. 3's square with sides of 60 m at 2 m/s (Δt̃ = 0.5 s), held at rest
/// at both ends: 248 knots.
fn long_square() -> Vec<[f64; 3]> {
    let mut out = vec![[0.0, 0.0, 5.0]; 4];
    let corners = [[0.0, 0.0, 5.0], [60.0, 0.0, 5.0], [60.0, 60.0, 5.0], [0.0, 60.0, 5.0], [0.0, 0.0, 5.0]];
    for w in corners.windows(2) {
        for s in 1..=60 {
            let a = f64::from(s) / 60.0;
            out.push(std::array::from_fn(|d| w[0][d] + (w[1][d] - w[0][d]) * a));
        }
    }
    out.extend(std::iter::repeat_n(corners[4], 4));
    out
}

#[test]
fn the_active_set_solve_is_clarabels_optimum() {
    // Fig. 3's square, a side 60 m long: the corners break the
    // acceleration limit, so the unconstrained optimum is refused, and the
    // optimum found from the constraints it breaks (a few knots of 248, so
    // the small problem stays under its cap) is the one clarabel finds on
    // the whole problem (with no speed cone, and with every segment's four
    // samples).
    let period = 0.5;
    let v = vehicle(2.4, 2.0);
    let goals = long_square();
    let n = goals.len();
    let (x, p, q) = padded(&goals);
    let lim = spline::limits(&v, period);
    for samples in [vec![vec![]; n - 1], vec![spline::sample_times(4); n - 1]] {
        let st = spline::qp::Structure::new(n, samples, vec![false; n - 1], &lim);
        let free = st.unconstrained(&x, &p, &q).unwrap();
        assert!(!st.admits(&free, &p, &q), "the corners break a limit");
        let (status, _, z, kept) = st.solve_active(&p, &q, &free, spline::qp::MAX_ITER).unwrap();
        assert_eq!(status, clarabel::solver::SolverStatus::Solved);
        assert!(kept > 0 && kept < st.constraints() / 4, "{kept} cones kept");
        let mut s = st.solver().unwrap();
        let (cs, _, zc) = st.solve(&mut s, &x, &p, &q).unwrap();
        assert_eq!(cs, clarabel::solver::SolverStatus::Solved);
        let (a, c) = (st.control(&z, &p, &q), st.control(&zc, &p, &q));
        let (oa, oc) = (st.objective(&a, &x), st.objective(&c, &x));
        assert!(oa > 1e-3, "the limits bind: {oa}");
        assert!((oa - oc).abs() <= 1e-5 * oc, "objective {oa} against clarabel's {oc}");
        assert!(max_diff(&a, &c) < 1e-4, "control points {} apart", max_diff(&a, &c));
        assert!(spline::check(&Spline { period, control: a }, &v).0.is_empty());
    }
}

#[test]
fn the_unconstrained_optimum_is_taken_only_where_it_keeps_every_limit() {
    let period = 0.5;
    let goals = long_square();
    let n = goals.len();
    assert!(n >= spline::ACTIVE_MIN_KNOTS);
    // A solver limited below the standard iterations gets every round:
    // clarabel on the whole problem, as before the fast paths.
    let clarabel_only = |v: &ir::Vehicle| {
        let base = spline::lazy_structure(n, v, period);
        let mut s = base.solver_limited(spline::qp::MAX_ITER - 1).unwrap();
        spline::fit(&goals, period, v, &base, Some(&mut s), &vec![true; n], 4, &[])
    };
    // Loose limits: the unconstrained optimum keeps them all, is taken
    // without an interior-point iteration, and is clarabel's optimum.
    let loose = vehicle(50.0, 50.0);
    let fast = solve(&goals, period, &loose, 4);
    let slow = clarabel_only(&loose);
    assert_eq!(
        (fast.status.clone(), fast.solver_status.as_str(), fast.iterations),
        (Status::Solved, spline::UNCONSTRAINED, 0)
    );
    assert_eq!(slow.solver_status, "Solved");
    assert!(slow.iterations > 0);
    assert!(max_diff(&fast.spline.control, &slow.spline.control) < 1e-5);
    assert!(fast.objective <= slow.objective * (1.0 + 1e-9), "{} against {}", fast.objective, slow.objective);
    // Tight limits: not taken; the active-set optimum is clarabel's.
    let tight = vehicle(2.4, 2.0);
    let fast = solve(&goals, period, &tight, 4);
    let slow = clarabel_only(&tight);
    assert_eq!(fast.status, Status::Solved);
    assert_ne!(fast.solver_status, spline::UNCONSTRAINED);
    assert!(fast.iterations > 0);
    assert!(max_diff(&fast.spline.control, &slow.spline.control) < 1e-4);
    assert!(
        (fast.objective - slow.objective).abs() <= 1e-5 * slow.objective,
        "{} against {}",
        fast.objective,
        slow.objective
    );
    // A structure with a slack unknown (a soft half-space) is clarabel's.
    let (x, p, q) = padded(&goals);
    let h = spline::qp::HalfSpace { seg: 3, u: 0.5, normal: [1.0, 0.0, 0.0], offset: -100.0, hard: false };
    let lim = spline::limits(&loose, period);
    let st = spline::qp::Structure::with_halfspaces(n, vec![vec![]; n - 1], vec![false; n - 1], &lim, &[h]);
    let free = st.unconstrained(&x, &p, &q).unwrap();
    assert!(st.admits(&free, &p, &q));
    assert!(st.solve_active(&p, &q, &free, spline::qp::MAX_ITER).is_none());
}
