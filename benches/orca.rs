//! The standard 3-D ORCA scenario (the reference implementation's own
//! example): agents on a sphere of radius 100 m — rings at z = 100·cos(i/10)
//! of radius ρ = 100·sin(i/10) for i < 5·2π, agents at angles j·2π/(ρ/2.5)
//! for j < ρ/2.5, 812 in all — each flying to its antipode. Radius 1.5 m,
//! max speed 2 m/s, step 0.125 s, neighbour distance 15 m, at most 10
//! neighbours, time horizon 10 s; preferred velocity towards the goal at
//! 1 m/s (shorter within 1 m). The run ends when every agent is within two
//! radii of its goal.
//!
//! Each step is the simulation's own (`showc::sim::neighbours`): the k-d
//! tree over the positions (built only when a search needs it), every agent's neighbours from its Verlet
//! candidates or the tree (`Neighbours::find`), its velocity from their
//! ORCA planes (`avoid`, the reach unbounded, as the reference's agents
//! have no acceleration limit), the candidates renewed when too many
//! searched the tree; agents in parallel.
//!
//! `cargo bench --bench orca` prints the steps, the time per step, agent-
//! steps per second, the time until all arrive and the smallest separation
//! after the first 5 s: each step, over the pairs of each agent with the
//! neighbours it avoided in that step, at the positions the step ends at
//! (pairs that start closer than two radii — a ring's last agent lands next
//! to its first — left out). Only the steps are timed (preferred
//! velocities, avoidance, moves), not the separation figure.
//!
//! `-- --json` prints those figures and the start positions as one JSON
//! line as well, for `benches/orca_vs_rvo.py`.

use std::time::{Duration, Instant};

use rayon::prelude::*;
use showc::geom::kdtree::KdTree;
use showc::math::Vec3;
use showc::sim::neighbours::{
    CANDIDATE_REACH, Candidates, Drift, LazyTree, MAX_NEIGHBOURS, Neighbours, avoid, renew_after,
};
use showc::sim::orca::{Agent, Plane, Solver};

fn distance(a: Vec3, b: Vec3) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// One thread's buffers, as the simulation keeps them.
#[derive(Default)]
struct Scratch {
    seeds: Vec<(f64, usize)>,
    found: Vec<(f64, usize)>,
    planes: Vec<Plane>,
    solver: Solver,
}

fn main() {
    let json = std::env::args().any(|a| a == "--json");
    let mut start: Vec<Vec3> = vec![];
    let two_pi = std::f64::consts::TAU;
    let mut i = 0.0f64;
    while i < 5.0 * two_pi {
        let z = 100.0 * (i / 10.0).cos();
        let rho = 100.0 * (i / 10.0).sin();
        let mut j = 0.0f64;
        while j < rho / 2.5 {
            let a = j * two_pi / (rho / 2.5);
            start.push(Vec3::new(rho * a.cos(), rho * a.sin(), z));
            j += 1.0;
        }
        i += 1.0;
    }
    let n = start.len();
    let goals: Vec<Vec3> = start.iter().map(|p| -p).collect();
    let radius = 1.5;
    let (neighbour_distance, tau, dt, max_speed) = (15.0, 10.0, 0.125, 2.0);
    // Pairs that start overlapping are left out of the separation figure.
    let mut overlapping = std::collections::BTreeSet::new();
    for a in 0..n {
        for b in a + 1..n {
            if distance(start[a], start[b]) < 2.0 * radius {
                overlapping.insert((a, b));
            }
        }
    }
    let mut agents: Vec<Agent> =
        start.iter().map(|&position| Agent { position, velocity: Vec3::zeros(), radius }).collect();
    let mut preferred = vec![Vec3::zeros(); n];
    let mut points: Vec<[f64; 3]> = vec![];
    let mut tree = KdTree::default();
    let mut candidates = vec![Candidates::default(); n];
    let mut lists: Vec<Vec<usize>> = vec![vec![]; n];
    let mut next: Vec<(Vec3, bool)> = vec![];
    let all: Vec<usize> = (0..n).collect();
    let mut renew = true;
    let mut steps = 0usize;
    // Steps that built the k-d tree (the others' candidates were sure).
    let mut built = 0usize;
    // Agent-steps that searched the tree for want of sure candidates (a
    // renewal's searches not counted).
    let mut searched = 0usize;
    let mut closest = f64::INFINITY;
    let mut timed = Duration::ZERO;
    while !agents.iter().zip(&goals).all(|(a, g)| distance(a.position, *g) < 2.0 * radius) && steps <= 100_000 {
        let t0 = Instant::now();
        for ((pref, a), g) in preferred.iter_mut().zip(&agents).zip(&goals) {
            let to = g - a.position;
            let l = distance(*g, a.position);
            *pref = if l > 1.0 { to.map(|x| x / l) } else { to };
        }
        points.clear();
        points.extend(agents.iter().map(|a| <[f64; 3]>::from(a.position)));
        let lazy = if renew {
            LazyTree::built(std::mem::take(&mut tree), &points)
        } else {
            LazyTree::new(std::mem::take(&mut tree))
        };
        let shift: Vec<Vec3> = agents.iter().zip(&candidates).map(|(a, c)| a.position - c.origin()).collect();
        let drift = Drift::of(shift.iter().copied());
        let search = Neighbours {
            tree: &lazy,
            points: &points,
            slot: &all,
            active: &all,
            distance: neighbour_distance,
            reach: neighbour_distance * (1.0 + CANDIDATE_REACH),
            renew,
            drift,
        };
        let (agents_ref, preferred_ref) = (&agents, &preferred);
        candidates
            .par_iter_mut()
            .zip(&mut lists)
            .enumerate()
            .map_init(
                || Scratch { planes: Vec::with_capacity(MAX_NEIGHBOURS), ..Scratch::default() },
                |s, (i, (c, list))| {
                    let searched = search.find(i, c, shift[i], &mut s.seeds, &mut s.found);
                    list.clear();
                    list.extend(s.found.iter().map(|e| e.1));
                    let a = &agents_ref[i];
                    let others = list.iter().map(|&j| (&agents_ref[j], true));
                    let (_, v) = avoid(
                        a,
                        others,
                        preferred_ref[i],
                        a.velocity,
                        max_speed,
                        f64::INFINITY,
                        tau,
                        dt,
                        &mut s.planes,
                        &mut s.solver,
                    );
                    (v, searched)
                },
            )
            .collect_into_vec(&mut next);
        built += usize::from(lazy.is_built());
        tree = lazy.into_inner();
        let unsure = next.iter().filter(|o| o.1).count();
        searched += unsure;
        renew = renew_after(unsure, n);
        for (a, (v, _)) in agents.iter_mut().zip(&next) {
            a.velocity = *v;
            for (x, dx) in a.position.iter_mut().zip(v) {
                *x += dx * dt;
            }
        }
        timed += t0.elapsed();
        steps += 1;
        if steps as f64 * dt > 5.0 {
            for (k, list) in lists.iter().enumerate() {
                for &j in list {
                    if !overlapping.contains(&(k.min(j), k.max(j))) {
                        closest = closest.min(distance(agents[k].position, agents[j].position));
                    }
                }
            }
        }
    }
    let secs = timed.as_secs_f64();
    let threads = rayon::current_num_threads();
    println!("standard 3-D ORCA scenario, {n} agents, {threads} threads");
    println!(
        "steps {steps}, {:.3} s ({:.3} ms/step, {:.2} M agent-steps/s), all arrived at {:.1} s, min separation after 5 s {:.3} m",
        secs,
        secs * 1e3 / steps as f64,
        (n * steps) as f64 / secs / 1e6,
        steps as f64 * dt,
        closest
    );
    println!("the k-d tree built at {built} of the {steps} steps (at the others, every agent's candidates were sure)");
    println!("{searched} of the {} agent-steps searched it, their candidates unsure (renewals aside)", n * steps);
    if json {
        let line = serde_json::json!({
            "agents": n,
            "threads": threads,
            "steps": steps,
            "seconds": secs,
            "dt": dt,
            "radius": radius,
            "neighbour_distance": neighbour_distance,
            "max_neighbours": MAX_NEIGHBOURS,
            "tau": tau,
            "max_speed": max_speed,
            "min_separation": closest,
            "start": start.iter().map(|p| <[f64; 3]>::from(*p)).collect::<Vec<_>>(),
        });
        println!("{line}");
    }
}
