//! The standard 3-D ORCA scenario (the reference implementation's own
//! example): agents on a sphere of radius 100 m — rings at z = 100·cos(i/10)
//! of radius ρ = 100·sin(i/10) for i < 5·2π, agents at angles j·2π/(ρ/2.5)
//! for j < ρ/2.5, 812 in all — each flying to its antipode. Radius 1.5 m,
//! max speed 2 m/s, step 0.125 s, neighbour distance 15 m, at most 10
//! neighbours, time horizon 10 s; preferred velocity towards the goal at
//! 1 m/s (shorter within 1 m). The run ends when every agent is within two
//! radii of its goal.
//!
//! `cargo bench --bench orca` prints the steps, the time per step, agent-
//! steps per second, the time until all arrive and the smallest separation
//! after the first 5 s (pairs that start closer than two radii — a ring's
//! last agent lands next to its first — left out).

use std::time::Instant;

use showc::sim::orca::{self, Agent, V3};

fn main() {
    let mut start: Vec<V3> = vec![];
    let two_pi = std::f64::consts::TAU;
    let mut i = 0.0f64;
    while i < 5.0 * two_pi {
        let z = 100.0 * (i / 10.0).cos();
        let rho = 100.0 * (i / 10.0).sin();
        let mut j = 0.0f64;
        while j < rho / 2.5 {
            let a = j * two_pi / (rho / 2.5);
            start.push([rho * a.cos(), rho * a.sin(), z]);
            j += 1.0;
        }
        i += 1.0;
    }
    let n = start.len();
    let goals: Vec<V3> = start.iter().map(|p| [-p[0], -p[1], -p[2]]).collect();
    let (radius, max_speed, dt, dist, max_n, tau) = (1.5, 2.0, 0.125, 15.0, 10, 10.0);
    // Pairs that start overlapping are left out of the separation figure.
    let d = |a: V3, b: V3| ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt();
    let mut overlapping = std::collections::BTreeSet::new();
    for a in 0..n {
        for b in a + 1..n {
            if d(start[a], start[b]) < 2.0 * radius {
                overlapping.insert((a, b));
            }
        }
    }
    let mut pos = start.clone();
    let mut vel = vec![[0.0; 3]; n];
    let mut steps = 0usize;
    let mut closest = f64::INFINITY;
    let t0 = Instant::now();
    use rayon::prelude::*;
    loop {
        if pos.iter().zip(&goals).all(|(p, g)| d(*p, *g) < 2.0 * radius) || steps > 100_000 {
            break;
        }
        let nb = orca::neighbours(&pos, dist, max_n);
        let agents: Vec<Agent> = (0..n).map(|k| Agent { position: pos[k], velocity: vel[k], radius }).collect();
        let next: Vec<V3> = (0..n)
            .into_par_iter()
            .map(|k| {
                let to = [goals[k][0] - pos[k][0], goals[k][1] - pos[k][1], goals[k][2] - pos[k][2]];
                let l = d(goals[k], pos[k]);
                let pref = if l > 1.0 { to.map(|x| x / l) } else { to };
                let others: Vec<Agent> = nb[k].iter().map(|&j| agents[j]).collect();
                orca::new_velocity(&agents[k], &others, pref, max_speed, tau, dt)
            })
            .collect();
        for k in 0..n {
            vel[k] = next[k];
            for c in 0..3 {
                pos[k][c] += vel[k][c] * dt;
            }
        }
        steps += 1;
        if steps as f64 * dt > 5.0 {
            for (k, list) in nb.iter().enumerate() {
                for &j in list {
                    let key = (k.min(j), k.max(j));
                    if !overlapping.contains(&key) {
                        closest = closest.min(d(pos[k], pos[j]));
                    }
                }
            }
        }
    }
    let secs = t0.elapsed().as_secs_f64();
    println!("standard 3-D ORCA scenario, {n} agents, {} threads", rayon::current_num_threads());
    println!(
        "steps {steps}, {:.3} s ({:.3} ms/step, {:.2} M agent-steps/s), all arrived at {:.1} s, min separation after 5 s {:.3} m",
        secs,
        secs * 1e3 / steps as f64,
        (n * steps) as f64 / secs / 1e6,
        steps as f64 * dt,
        closest
    );
}
