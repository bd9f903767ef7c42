//! Optimal reciprocal collision avoidance in 3-D: each vehicle's preferred
//! velocity becomes the velocity closest to it that keeps the vehicle clear
//! of its neighbours for a time horizon, each of a pair taking half of the
//! avoidance (van den Berg, Guy, Lin and Manocha, "Reciprocal n-body
//! collision avoidance").
//!
//! Every neighbour gives a half-space of allowed velocities (its ORCA
//! plane); the new velocity minimises |v − v_pref| over their intersection
//! within the speed ball — a small linear program, solved incrementally
//! (randomisation is not needed for a handful of planes: they are taken in
//! order). When the planes leave nothing, the velocity that least violates
//! the worst of them is taken instead (the 3-D fallback, a linear program
//! one dimension up, on the planes projected onto the violated one).

/// A 3-vector.
pub type V3 = [f64; 3];

fn add(a: V3, b: V3) -> V3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn scale(a: V3, s: f64) -> V3 {
    [a[0] * s, a[1] * s, a[2] * s]
}

fn dot(a: V3, b: V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn cross(a: V3, b: V3) -> V3 {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

fn norm2(a: V3) -> f64 {
    dot(a, a)
}

fn unit(a: V3) -> V3 {
    let n = norm2(a).sqrt();
    if n > 0.0 { scale(a, 1.0 / n) } else { a }
}

/// Below this, a squared quantity is zero.
const EPS: f64 = 1e-12;

/// Allowed velocities v: (v − point) · normal ≥ 0.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plane {
    /// A point of the plane.
    pub point: V3,
    /// Its unit normal, into the allowed side.
    pub normal: V3,
}

/// A vehicle as the avoidance sees it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Agent {
    /// Position, m.
    pub position: V3,
    /// Current velocity, m/s.
    pub velocity: V3,
    /// Radius of its sphere, m.
    pub radius: f64,
}

/// The ORCA plane `a` must keep to with respect to `b`, for the time horizon
/// `tau` (s) and the step `dt` (s) used when they already overlap.
#[must_use]
pub fn plane(a: &Agent, b: &Agent, tau: f64, dt: f64) -> Plane {
    let rel_pos = sub(b.position, a.position);
    let rel_vel = sub(a.velocity, b.velocity);
    let dist2 = norm2(rel_pos);
    let r = a.radius + b.radius;
    let r2 = r * r;
    let (normal, u) = if dist2 > r2 {
        // The velocity obstacle: a cone truncated by a sphere of radius
        // r / tau around rel_pos / tau.
        let w = sub(rel_vel, scale(rel_pos, 1.0 / tau));
        let w2 = norm2(w);
        let d = dot(w, rel_pos);
        if d < 0.0 && d * d > r2 * w2 {
            // Nearest the sphere cap.
            let wl = w2.sqrt();
            let n = scale(w, 1.0 / wl);
            (n, scale(n, r / tau - wl))
        } else {
            // Nearest the cone's side.
            let aa = dist2;
            let bb = dot(rel_pos, rel_vel);
            let cc = norm2(rel_vel) - norm2(cross(rel_pos, rel_vel)) / (dist2 - r2);
            let t = (bb + (bb * bb - aa * cc).max(0.0).sqrt()) / aa;
            let ww = sub(rel_vel, scale(rel_pos, t));
            let wl = norm2(ww).sqrt();
            let n = if wl > 0.0 { scale(ww, 1.0 / wl) } else { unit(scale(rel_pos, -1.0)) };
            (n, scale(n, r * t - wl))
        }
    } else {
        // Already overlapping: apart within one step.
        let w = sub(rel_vel, scale(rel_pos, 1.0 / dt));
        let wl = norm2(w).sqrt();
        let n = if wl > 0.0 { scale(w, 1.0 / wl) } else { unit(scale(rel_pos, -1.0)) };
        (n, scale(n, r / dt - wl))
    };
    Plane { point: add(a.velocity, scale(u, 0.5)), normal }
}

/// The best point on `line` (point, unit direction) inside the ball of
/// `radius` and the first `count` planes.
fn lp1(planes: &[Plane], count: usize, line: (V3, V3), radius: f64, opt: V3, direction: bool) -> Option<V3> {
    let (p, d) = line;
    let dp = dot(p, d);
    let disc = dp * dp + radius * radius - norm2(p);
    if disc < 0.0 {
        return None;
    }
    let s = disc.sqrt();
    let (mut left, mut right) = (-dp - s, -dp + s);
    for pl in &planes[..count] {
        let num = dot(sub(pl.point, p), pl.normal);
        let den = dot(d, pl.normal);
        if den * den <= EPS {
            if num > 0.0 {
                return None;
            }
            continue;
        }
        let t = num / den;
        if den >= 0.0 {
            left = left.max(t);
        } else {
            right = right.min(t);
        }
        if left > right {
            return None;
        }
    }
    let t =
        if direction { if dot(opt, d) > 0.0 { right } else { left } } else { dot(d, sub(opt, p)).clamp(left, right) };
    Some(add(p, scale(d, t)))
}

/// The best point on plane `k` inside the ball and the planes before it.
fn lp2(planes: &[Plane], k: usize, radius: f64, opt: V3, direction: bool) -> Option<V3> {
    let pl = planes[k];
    let dist = dot(pl.point, pl.normal);
    let r2 = radius * radius;
    if dist * dist > r2 {
        return None;
    }
    let disc_r2 = r2 - dist * dist;
    let centre = scale(pl.normal, dist);
    let mut result = if direction {
        let po = sub(opt, scale(pl.normal, dot(opt, pl.normal)));
        let l2 = norm2(po);
        if l2 <= EPS { centre } else { add(centre, scale(po, (disc_r2 / l2).sqrt())) }
    } else {
        let r = add(opt, scale(pl.normal, dot(sub(pl.point, opt), pl.normal)));
        if norm2(r) > r2 {
            let pr = sub(r, centre);
            add(centre, scale(pr, (disc_r2 / norm2(pr).max(EPS)).sqrt()))
        } else {
            r
        }
    };
    for i in 0..k {
        if dot(planes[i].normal, sub(planes[i].point, result)) > 0.0 {
            let c = cross(planes[i].normal, pl.normal);
            if norm2(c) <= EPS {
                return None;
            }
            let d = unit(c);
            let ln = cross(d, pl.normal);
            let p = add(
                pl.point,
                scale(ln, dot(sub(planes[i].point, pl.point), planes[i].normal) / dot(ln, planes[i].normal)),
            );
            result = lp1(planes, i, (p, d), radius, opt, direction)?;
        }
    }
    Some(result)
}

/// The best velocity inside the ball and every plane: (velocity, the first
/// plane that could not be kept, or `planes.len()`).
fn lp3(planes: &[Plane], radius: f64, opt: V3, direction: bool) -> (V3, usize) {
    let mut result = if direction {
        scale(opt, radius)
    } else if norm2(opt) > radius * radius {
        scale(unit(opt), radius)
    } else {
        opt
    };
    for i in 0..planes.len() {
        if dot(planes[i].normal, sub(planes[i].point, result)) > 0.0 {
            match lp2(planes, i, radius, opt, direction) {
                Some(r) => result = r,
                None => return (result, i),
            }
        }
    }
    (result, planes.len())
}

/// When the planes from `begin` on cannot all be kept: the velocity whose
/// largest violation is smallest.
fn lp4(planes: &[Plane], begin: usize, radius: f64, mut result: V3) -> V3 {
    let mut distance = 0.0;
    for i in begin..planes.len() {
        let pi = planes[i];
        if dot(pi.normal, sub(pi.point, result)) <= distance {
            continue;
        }
        let mut projected = Vec::with_capacity(i);
        for pj in &planes[..i] {
            let c = cross(pj.normal, pi.normal);
            let point = if norm2(c) <= EPS {
                if dot(pi.normal, pj.normal) > 0.0 {
                    continue;
                }
                scale(add(pi.point, pj.point), 0.5)
            } else {
                let ln = cross(c, pi.normal);
                add(pi.point, scale(ln, dot(sub(pj.point, pi.point), pj.normal) / dot(ln, pj.normal)))
            };
            projected.push(Plane { point, normal: unit(sub(pj.normal, pi.normal)) });
        }
        let (r, failed) = lp3(&projected, radius, pi.normal, true);
        // A failure here is numerical: keep what we had.
        if failed == projected.len() {
            result = r;
        }
        distance = dot(pi.normal, sub(pi.point, result));
    }
    result
}

/// The velocity nearest `preferred` within `max_speed` that keeps to every
/// plane, or, when none does, the one that least violates them.
#[must_use]
pub fn solve(planes: &[Plane], preferred: V3, max_speed: f64) -> V3 {
    let (result, failed) = lp3(planes, max_speed, preferred, false);
    if failed < planes.len() { lp4(planes, failed, max_speed, result) } else { result }
}

/// One vehicle's new velocity among its neighbours.
#[must_use]
pub fn new_velocity(a: &Agent, neighbours: &[Agent], preferred: V3, max_speed: f64, tau: f64, dt: f64) -> V3 {
    let planes: Vec<Plane> = neighbours.iter().map(|b| plane(a, b, tau, dt)).collect();
    solve(&planes, preferred, max_speed)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    #[test]
    fn the_result_keeps_every_plane_it_can_and_is_nearest() {
        // Random feasible sets (each plane passes near the origin, which is
        // allowed): the result keeps every plane and the ball, and no
        // sampled allowed velocity is nearer the preferred one.
        let mut r = Rng::new(90, 0);
        for _ in 0..500 {
            let n = 1 + (r.next_f64() * 8.0) as usize;
            let planes: Vec<Plane> = (0..n)
                .map(|_| {
                    let normal = unit([r.next_f64() - 0.5, r.next_f64() - 0.5, r.next_f64() - 0.5]);
                    Plane { point: scale(normal, -r.next_f64()), normal }
                })
                .collect();
            let pref = [(r.next_f64() - 0.5) * 6.0, (r.next_f64() - 0.5) * 6.0, (r.next_f64() - 0.5) * 6.0];
            let v = solve(&planes, pref, 2.0);
            assert!(norm2(v) <= 4.0 + 1e-9);
            for p in &planes {
                assert!(dot(sub(v, p.point), p.normal) >= -1e-9, "plane broken");
            }
            let best = norm2(sub(v, pref));
            for _ in 0..200 {
                let c = [(r.next_f64() - 0.5) * 4.0, (r.next_f64() - 0.5) * 4.0, (r.next_f64() - 0.5) * 4.0];
                if norm2(c) <= 4.0 && planes.iter().all(|p| dot(sub(c, p.point), p.normal) >= 0.0) {
                    assert!(norm2(sub(c, pref)) >= best - 1e-9, "a nearer allowed velocity exists");
                }
            }
        }
    }

    #[test]
    fn two_vehicles_head_on_pass_each_other_clear() {
        let radius = 0.5;
        let mut p = [[-10.0, 0.0, 0.0], [10.0, 0.0, 0.01]];
        let mut v = [[0.0; 3]; 2];
        let goal = [[10.0, 0.0, 0.0], [-10.0, 0.0, 0.0]];
        let dt = 0.1;
        let mut closest = f64::INFINITY;
        for _ in 0..400 {
            let agents: Vec<Agent> = (0..2).map(|i| Agent { position: p[i], velocity: v[i], radius }).collect();
            let mut next = [[0.0; 3]; 2];
            for i in 0..2 {
                let to = sub(goal[i], p[i]);
                let pref = if norm2(to) > 1.0 { unit(to) } else { to };
                next[i] = new_velocity(&agents[i], &agents[1 - i..2 - i], pref, 1.5, 5.0, dt);
            }
            for i in 0..2 {
                v[i] = next[i];
                p[i] = add(p[i], scale(v[i], dt));
            }
            closest = closest.min(norm2(sub(p[0], p[1])).sqrt());
        }
        assert!(closest >= 2.0 * radius - 1e-6, "they touched: {closest}");
        assert!(norm2(sub(p[0], goal[0])).sqrt() < 0.5 && norm2(sub(p[1], goal[1])).sqrt() < 0.5, "{p:?}");
    }

    #[test]
    fn infeasible_planes_give_the_least_violation() {
        // Two opposite planes that leave nothing: the velocity half way.
        let planes = [
            Plane { point: [1.0, 0.0, 0.0], normal: [1.0, 0.0, 0.0] },
            Plane { point: [-1.0, 0.0, 0.0], normal: [-1.0, 0.0, 0.0] },
        ];
        let v = solve(&planes, [0.3, 0.0, 0.0], 5.0);
        assert!(v[0].abs() < 1e-9, "{v:?}");
    }
}

/// Neighbours by a uniform grid of cells the size of the neighbour
/// distance: each vehicle's closest `max` within `distance`, nearest first
/// (ties by index), itself excluded.
#[must_use]
pub fn neighbours(positions: &[V3], distance: f64, max: usize) -> Vec<Vec<usize>> {
    use rayon::prelude::*;
    use std::collections::HashMap;
    let cell = distance.max(1e-9);
    #[allow(clippy::cast_possible_truncation)]
    let key = |p: &V3| -> [i64; 3] { std::array::from_fn(|k| (p[k] / cell).floor() as i64) };
    let mut grid: HashMap<[i64; 3], Vec<usize>> = HashMap::new();
    for (i, p) in positions.iter().enumerate() {
        grid.entry(key(p)).or_default().push(i);
    }
    let d2 = distance * distance;
    positions
        .par_iter()
        .enumerate()
        .map(|(i, p)| {
            let c = key(p);
            let mut found: Vec<(f64, usize)> = vec![];
            for dx in -1..=1 {
                for dy in -1..=1 {
                    for dz in -1..=1 {
                        if let Some(list) = grid.get(&[c[0] + dx, c[1] + dy, c[2] + dz]) {
                            for &j in list {
                                let e = norm2(sub(positions[j], *p));
                                if j != i && e < d2 {
                                    found.push((e, j));
                                }
                            }
                        }
                    }
                }
            }
            found.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            found.truncate(max);
            found.into_iter().map(|(_, j)| j).collect()
        })
        .collect()
}

#[cfg(test)]
mod neighbour_tests {
    use super::*;
    use crate::rng::Rng;

    #[test]
    fn the_grid_finds_the_closest_neighbours_as_brute_force_does() {
        let mut r = Rng::new(91, 0);
        let pts: Vec<V3> = (0..400).map(|_| [r.next_f64() * 50.0, r.next_f64() * 50.0, r.next_f64() * 10.0]).collect();
        let got = neighbours(&pts, 6.0, 10);
        for (i, p) in pts.iter().enumerate() {
            let mut all: Vec<(f64, usize)> = (0..pts.len())
                .filter(|&j| j != i)
                .map(|j| (norm2(sub(pts[j], *p)), j))
                .filter(|e| e.0 < 36.0)
                .collect();
            all.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            all.truncate(10);
            assert_eq!(got[i], all.into_iter().map(|e| e.1).collect::<Vec<_>>());
        }
    }
}
