//! Backend benchmark: clarabel's two sparse LDLᵀ factorisations, QDLDL (the
//! compiler's) and faer-sparse, on the same trajectory QPs of
//! `spline::qp::Structure`, built by the project's code:
//!
//! - `n200`, `n2000`, `n5000`: one vehicle's full problem (every segment's
//!   k = 4 speed samples, the acceleration at every knot) for N control
//!   points, the goals a random walk as in `benches/spline.rs` (fixed seed,
//!   steps in a ball of 0.8·vmax·dt, dt 0.5 s, vmax 3 m/s, amax 2 m/s²).
//!   N = 200 is the per-vehicle figure of the book; 2000–5000 are the
//!   longest flights of the record shows (a knot per half-second frame).
//! - `repair`: the repair's re-solve of one vehicle flying past three
//!   neighbours for its whole flight (N = 2000): the half-spaces are written
//!   as `verify::repair` writes them for a neighbour that stays (at 9
//!   instants of every segment, one plane on the model's axis, one along
//!   the line between the centres, the whole distance plus 5 %), soft, on
//!   the first solve's problem (no speed samples yet): 107,946 rows.
//!
//! Each case is solved with each backend (solver set up and solved, as a
//! fit does each round), alternating, `--reps` times (default 5); the
//! median wall time, the iterations, and how far the two solutions are
//! apart (objective, control points) are printed. faer runs on one thread,
//! as the passes run one solve per core.
//!
//! `cargo bench --features faer --bench qp_backend` prints the table.
//! `-- --case NAME --backend qdldl|faer --reps 1` runs one case and one
//! backend only, for an instruction counter (`valgrind --tool=callgrind
//! --toggle-collect='*solve_once*'` counts the set-up and solve alone).

use std::hint::black_box;
use std::time::Instant;

#[path = "common/walk.rs"]
mod walk;

use showc::rng::Rng;
use showc::spline::{self, qp};
use walk::{DT, SEPARATION, vehicle, walk};

const K: usize = 4;
/// The repair's instants per segment (0, 1/8, …, 1).
const REPAIR_SAMPLES: usize = 8;
/// Neighbours the repaired vehicle flies past.
const NEIGHBOURS: usize = 3;
/// The half-spaces ask for the whole distance plus this share (5 %).
const ALLOWANCE: f64 = 0.05;

/// A problem: its structure and one vehicle's data, centred as `fit` does.
struct Case {
    name: &'static str,
    structure: qp::Structure,
    x: Vec<[f64; 3]>,
    p: [f64; 3],
    q: [f64; 3],
    halfspaces: usize,
}

/// Goals centred, padded to control points (the references `x`).
fn centred(goals: &[[f64; 3]]) -> ([f64; 3], Vec<[f64; 3]>) {
    let k = goals.len() as f64;
    let centre: [f64; 3] = std::array::from_fn(|d| goals.iter().map(|g| g[d]).sum::<f64>() / k);
    let g: Vec<[f64; 3]> = goals.iter().map(|p| std::array::from_fn(|d| p[d] - centre[d])).collect();
    let mut x = vec![g[0]];
    x.extend_from_slice(&g);
    x.push(g[g.len() - 1]);
    (centre, x)
}

/// The full problem for N control points.
fn full(name: &'static str, n: usize) -> Case {
    let knots = n - 2;
    let mut rng = Rng::new(42, n as u64);
    let goals = walk(knots, &mut rng);
    let (_, x) = centred(&goals);
    let samples = vec![spline::sample_times(K); knots - 1];
    let structure = qp::Structure::new(knots, samples, vec![false; knots - 1], &spline::limits(&vehicle(), DT));
    let (p, q) = (x[0], x[x.len() - 1]);
    Case { name, structure, x, p, q, halfspaces: 0 }
}

/// The repair's re-solve: one vehicle past `NEIGHBOURS` neighbours, each
/// flying alongside at a little under the distance needed, in a direction
/// of its own (fixed seed), for the whole flight.
fn repair(name: &'static str, n: usize) -> Case {
    let knots = n - 2;
    let mut rng = Rng::new(7, n as u64);
    let goals = walk(knots, &mut rng);
    let (centre, x) = centred(&goals);
    let need_xy = 2.0 * vehicle().radius + SEPARATION;
    let sides: Vec<([f64; 3], f64)> = (0..NEIGHBOURS)
        .map(|_| {
            let a = rng.next_f64() * std::f64::consts::TAU;
            let dz = rng.next_f64() - 0.5;
            ([a.cos(), a.sin(), dz], 0.8 + 0.15 * rng.next_f64())
        })
        .collect();
    let mut extra = vec![];
    for seg in 0..knots - 1 {
        for s in 0..=REPAIR_SAMPLES {
            let u = s as f64 / REPAIR_SAMPLES as f64;
            // Where the vehicle is meant to be: between its goals.
            let pa: [f64; 3] = std::array::from_fn(|d| goals[seg][d] + u * (goals[seg + 1][d] - goals[seg][d]));
            for (dir, frac) in &sides {
                let pb: [f64; 3] = std::array::from_fn(|d| pa[d] - frac * need_xy * dir[d]);
                let d: [f64; 3] = std::array::from_fn(|k| pa[k] - pb[k]);
                let dxy = d[0].hypot(d[1]);
                let norm = (dxy * dxy + d[2] * d[2]).sqrt();
                let model = ([d[0] / dxy, d[1] / dxy, 0.0], need_xy);
                let centres = (d.map(|v| v / norm), SEPARATION);
                for (nrm, need) in [model, centres] {
                    let other: f64 = (0..3).map(|k| nrm[k] * pb[k]).sum();
                    extra.push(qp::HalfSpace {
                        seg,
                        u,
                        normal: nrm,
                        offset: other + need * (1.0 + ALLOWANCE),
                        hard: false,
                    });
                }
            }
        }
    }
    // In the centred frame, as `fit` writes them.
    let extra: Vec<qp::HalfSpace> = extra
        .iter()
        .map(|h| qp::HalfSpace { offset: h.offset - (0..3).map(|d| h.normal[d] * centre[d]).sum::<f64>(), ..*h })
        .collect();
    let base = spline::lazy_structure(knots, &vehicle(), DT);
    let structure = qp::Structure::with_halfspaces(
        knots,
        base.samples.clone(),
        base.hull.clone(),
        &spline::limits(&vehicle(), DT),
        &extra,
    );
    let (p, q) = (x[0], x[x.len() - 1]);
    Case { name, structure, x, p, q, halfspaces: extra.len() }
}

/// A solve's outcome.
#[derive(Clone)]
struct Solved {
    iterations: u32,
    status: String,
    control: Vec<[f64; 3]>,
    objective: f64,
}

/// Builds a case, given its name.
type Builder = fn(&'static str) -> Case;

/// One solve as a fit's round does it: a solver set up, then solved.
#[inline(never)]
fn solve_once(case: &Case, backend: qp::Backend) -> Option<Solved> {
    let mut solver = case.structure.solver_with(backend)?;
    let (status, iterations, z) = case.structure.solve(&mut solver, &case.x, &case.p, &case.q)?;
    let control = case.structure.control(&z, &case.p, &case.q);
    let objective = case.structure.objective(&control, &case.x);
    Some(Solved { iterations, status: format!("{status:?}"), control, objective })
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn arg(args: &[String], name: &str) -> Option<String> {
    args.iter().position(|a| a == name).and_then(|i| args.get(i + 1)).cloned()
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let reps: usize = arg(&args, "--reps").and_then(|r| r.parse().ok()).unwrap_or(5);
    let only_case = arg(&args, "--case");
    let only_backend = arg(&args, "--backend");
    let builders: [(&'static str, Builder); 4] = [
        ("n200", |s| full(s, 200)),
        ("n2000", |s| full(s, 2000)),
        ("n5000", |s| full(s, 5000)),
        ("repair", |s| repair(s, 2000)),
    ];
    let backends = [qp::Backend::Qdldl, qp::Backend::Faer];
    println!(
        "{:>7} {:>6} {:>7} {:>7} {:>9} {:>9} {:>6} {:>9} {:>6} {:>6} {:>9} {:>9}",
        "case", "vars", "rows", "halfsp", "qdldl ms", "faer ms", "ratio", "its q/f", "status", "", "d obj", "d ctrl m"
    );
    for (name, build) in builders {
        if only_case.as_deref().is_some_and(|c| c != name) {
            continue;
        }
        let case = build(name);
        let mut times = vec![vec![]; backends.len()];
        let mut last: Vec<Option<Solved>> = vec![None; backends.len()];
        for _ in 0..reps {
            for (b, backend) in backends.iter().enumerate() {
                if only_backend.as_deref().is_some_and(|o| o != backend.method()) {
                    continue;
                }
                let t = Instant::now();
                let out = black_box(solve_once(&case, *backend));
                times[b].push(t.elapsed().as_secs_f64() * 1e3);
                last[b] = out;
            }
        }
        let ms: Vec<f64> = times.iter().map(|t| if t.is_empty() { f64::NAN } else { median(t.clone()) }).collect();
        let its: Vec<String> =
            last.iter().map(|o| o.as_ref().map_or("-".into(), |o| o.iterations.to_string())).collect();
        let status: Vec<String> = last.iter().map(|o| o.as_ref().map_or("-".into(), |o| o.status.clone())).collect();
        let (dobj, dctrl) = match (&last[0], &last[1]) {
            (Some(a), Some(b)) => (
                (a.objective - b.objective).abs() / a.objective.abs().max(1e-12),
                a.control
                    .iter()
                    .zip(&b.control)
                    .flat_map(|(p, q)| (0..3).map(move |d| (p[d] - q[d]).abs()))
                    .fold(0.0, f64::max),
            ),
            _ => (f64::NAN, f64::NAN),
        };
        println!(
            "{:>7} {:>6} {:>7} {:>7} {:>9.2} {:>9.2} {:>6.3} {:>9} {:>6} {:>6} {:>9.1e} {:>9.1e}",
            case.name,
            case.structure.variables(),
            case.structure.constraints(),
            case.halfspaces,
            ms[0],
            ms[1],
            ms[1] / ms[0],
            format!("{}/{}", its[0], its[1]),
            status[0],
            status[1],
            dobj,
            dctrl
        );
    }
}
