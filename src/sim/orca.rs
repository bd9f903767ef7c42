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
//!
//! [`solve_reachable`] adds the vehicle's dynamics: the new velocity must
//! also be reachable within the step (a ball of radius a_max·dt around the
//! current one), the speed limit then kept by planes tangent to the speed
//! sphere. Neighbours come from the k-d tree
//! ([`crate::geom::kdtree::KdTree`]), built at each step that searches it (see
//! [`super::neighbours`], which runs a vehicle's step as the simulation
//! does).

pub use crate::math::Vec3;
use crate::math::unit_or;

/// Below this, a squared quantity is zero.
const EPS: f64 = 1e-12;

/// Allowed velocities v: (v − point) · normal ≥ 0.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plane {
    /// A point of the plane.
    pub point: Vec3,
    /// Its unit normal, into the allowed side.
    pub normal: Vec3,
}

/// A vehicle as the avoidance sees it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Agent {
    /// Position, m.
    pub position: Vec3,
    /// Current velocity, m/s.
    pub velocity: Vec3,
    /// Radius of its sphere, m.
    pub radius: f64,
}

/// The ORCA plane `a` must keep to with respect to `b`, for the time horizon
/// `tau` (s) and the step `dt` (s) used when they already overlap.
#[must_use]
pub fn plane(a: &Agent, b: &Agent, tau: f64, dt: f64) -> Plane {
    let rel_pos = b.position - a.position;
    let rel_vel = a.velocity - b.velocity;
    let dist2 = rel_pos.norm_squared();
    let r = a.radius + b.radius;
    let r2 = r * r;
    let (normal, u) = if dist2 > r2 {
        // The velocity obstacle: a cone truncated by a sphere of radius
        // r / tau around rel_pos / tau.
        let w = rel_vel - rel_pos * (1.0 / tau);
        let w2 = w.norm_squared();
        let d = w.dot(&rel_pos);
        if d < 0.0 && d * d > r2 * w2 {
            // Nearest the sphere cap.
            let wl = w2.sqrt();
            let n = w * (1.0 / wl);
            (n, n * (r / tau - wl))
        } else {
            // Nearest the cone's side.
            let aa = dist2;
            let bb = rel_pos.dot(&rel_vel);
            let cc = rel_vel.norm_squared() - rel_pos.cross(&rel_vel).norm_squared() / (dist2 - r2);
            let t = (bb + (bb * bb - aa * cc).max(0.0).sqrt()) / aa;
            let ww = rel_vel - rel_pos * t;
            let wl = ww.norm_squared().sqrt();
            let n = if wl > 0.0 { ww * (1.0 / wl) } else { unit_or(-rel_pos, -rel_pos) };
            (n, n * (r * t - wl))
        }
    } else {
        // Already overlapping: apart within one step.
        let w = rel_vel - rel_pos * (1.0 / dt);
        let wl = w.norm_squared().sqrt();
        let n = if wl > 0.0 { w * (1.0 / wl) } else { unit_or(-rel_pos, -rel_pos) };
        (n, n * (r / dt - wl))
    };
    Plane { point: a.velocity + u * 0.5, normal }
}

/// The best point on `line` (point, unit direction) inside the ball of
/// `radius` and the first `count` planes.
fn lp1(planes: &[Plane], count: usize, line: (Vec3, Vec3), radius: f64, opt: Vec3, direction: bool) -> Option<Vec3> {
    let (p, d) = line;
    let dp = p.dot(&d);
    let disc = dp * dp + radius * radius - p.norm_squared();
    if disc < 0.0 {
        return None;
    }
    let s = disc.sqrt();
    let (mut left, mut right) = (-dp - s, -dp + s);
    for pl in &planes[..count] {
        let num = (pl.point - p).dot(&pl.normal);
        let den = d.dot(&pl.normal);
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
    let t = if direction { if opt.dot(&d) > 0.0 { right } else { left } } else { d.dot(&(opt - p)).clamp(left, right) };
    Some(p + d * t)
}

/// The best point on plane `k` inside the ball and the planes before it.
fn lp2(planes: &[Plane], k: usize, radius: f64, opt: Vec3, direction: bool) -> Option<Vec3> {
    let pl = planes[k];
    let dist = pl.point.dot(&pl.normal);
    let r2 = radius * radius;
    if dist * dist > r2 {
        return None;
    }
    let disc_r2 = r2 - dist * dist;
    let centre = pl.normal * dist;
    let mut result = if direction {
        let po = opt - pl.normal * opt.dot(&pl.normal);
        let l2 = po.norm_squared();
        if l2 <= EPS { centre } else { centre + po * (disc_r2 / l2).sqrt() }
    } else {
        let r = opt + pl.normal * (pl.point - opt).dot(&pl.normal);
        if r.norm_squared() > r2 {
            let pr = r - centre;
            centre + pr * (disc_r2 / pr.norm_squared().max(EPS)).sqrt()
        } else {
            r
        }
    };
    for i in 0..k {
        if planes[i].normal.dot(&(planes[i].point - result)) > 0.0 {
            let c = planes[i].normal.cross(&pl.normal);
            if c.norm_squared() <= EPS {
                return None;
            }
            let d = unit_or(c, c);
            let ln = d.cross(&pl.normal);
            let p = pl.point + ln * ((planes[i].point - pl.point).dot(&planes[i].normal) / ln.dot(&planes[i].normal));
            result = lp1(planes, i, (p, d), radius, opt, direction)?;
        }
    }
    Some(result)
}

/// The best velocity inside the ball and every plane: (velocity, the first
/// plane that could not be kept, or `planes.len()`).
fn lp3(planes: &[Plane], radius: f64, opt: Vec3, direction: bool) -> (Vec3, usize) {
    let mut result = if direction {
        opt * radius
    } else if opt.norm_squared() > radius * radius {
        unit_or(opt, opt) * radius
    } else {
        opt
    };
    for i in 0..planes.len() {
        if planes[i].normal.dot(&(planes[i].point - result)) > 0.0 {
            match lp2(planes, i, radius, opt, direction) {
                Some(r) => result = r,
                None => return (result, i),
            }
        }
    }
    (result, planes.len())
}

/// When the planes from `begin` on cannot all be kept: the velocity whose
/// largest violation of the planes from `hard` on is smallest, keeping to
/// the first `hard` planes (`begin >= hard`: those can be kept). `projected`
/// is scratch.
fn lp4(planes: &[Plane], hard: usize, begin: usize, radius: f64, mut result: Vec3, projected: &mut Vec<Plane>) -> Vec3 {
    let mut distance = 0.0;
    for i in begin..planes.len() {
        let pi = planes[i];
        if pi.normal.dot(&(pi.point - result)) <= distance {
            continue;
        }
        // The first planes as they are; each later one replaced by where
        // its violation equals plane i's.
        projected.clear();
        projected.extend_from_slice(&planes[..hard]);
        for pj in &planes[hard..i] {
            let c = pj.normal.cross(&pi.normal);
            let point = if c.norm_squared() <= EPS {
                if pi.normal.dot(&pj.normal) > 0.0 {
                    continue;
                }
                (pi.point + pj.point) * 0.5
            } else {
                let ln = c.cross(&pi.normal);
                pi.point + ln * ((pj.point - pi.point).dot(&pj.normal) / ln.dot(&pj.normal))
            };
            projected.push(Plane { point, normal: unit_or(pj.normal - pi.normal, Vec3::zeros()) });
        }
        let (r, failed) = lp3(projected, radius, pi.normal, true);
        // A failure here is numerical: keep what we had.
        if failed == projected.len() {
            result = r;
        }
        distance = pi.normal.dot(&(pi.point - result));
    }
    result
}

/// [`solve`] within the ball of `radius` around the origin, the first `hard`
/// planes kept whenever they can be (when they cannot, every plane is
/// weighed alike).
fn solve_in(planes: &[Plane], hard: usize, preferred: Vec3, radius: f64, projected: &mut Vec<Plane>) -> Vec3 {
    let (result, failed) = lp3(planes, radius, preferred, false);
    if failed == planes.len() {
        result
    } else {
        lp4(planes, if failed < hard { 0 } else { hard }, failed, radius, result, projected)
    }
}

/// The velocity nearest `preferred` within `max_speed` that keeps to every
/// plane, or, when none does, the one that least violates them.
#[must_use]
pub fn solve(planes: &[Plane], preferred: Vec3, max_speed: f64) -> Vec3 {
    solve_in(planes, 0, preferred, max_speed, &mut vec![])
}

/// How far above `max_speed` (relatively) [`solve_reachable`] may leave the
/// speed before it stops adding tangent planes.
const SPEED_TOLERANCE: f64 = 1e-4;

/// At most this many tangent planes approximate the speed sphere.
const MAX_CUTS: usize = 16;

/// [`solve`] for a vehicle whose velocity can change by at most `max_dv`
/// (a_max·dt) within the step: the velocity nearest `preferred` within the
/// ball of radius `max_dv` around `current` and within `max_speed` that
/// keeps to every plane, or, when none does, the one of that set that least
/// violates them.
///
/// The reachable ball is the linear program's own (shifted to be centred at
/// the origin); the speed ball, where it matters (|current| + max_dv >
/// max_speed), is approximated by planes tangent to it: first at the
/// direction of the reachable ball's fastest point, then, while the result
/// is faster than `max_speed` by more than a relative 1e-4, at the
/// direction of the result (at most 16). Those planes are kept whenever the
/// reachable ball leaves room within `max_speed`: only the neighbours'
/// planes are weighed in the fallback. A current velocity so far above
/// `max_speed` that the whole ball is beyond it gives the slowest reachable
/// velocity.
#[must_use]
pub fn solve_reachable(planes: &[Plane], preferred: Vec3, max_speed: f64, current: Vec3, max_dv: f64) -> Vec3 {
    solve_reachable_in(planes, preferred, max_speed, current, max_dv, &mut vec![], &mut vec![])
}

/// [`solve_reachable`] with its scratch: `shifted` for the shifted planes,
/// `projected` for the fallback.
fn solve_reachable_in(
    planes: &[Plane],
    preferred: Vec3,
    max_speed: f64,
    current: Vec3,
    max_dv: f64,
    shifted: &mut Vec<Plane>,
    projected: &mut Vec<Plane>,
) -> Vec3 {
    let speed = current.norm_squared().sqrt();
    if max_dv >= speed + max_speed {
        // The speed ball lies within the reachable one.
        return solve_in(planes, 0, preferred, max_speed, projected);
    }
    if speed - max_dv >= max_speed {
        return current * ((speed - max_dv) / speed);
    }
    // Relative to `current`, the reachable ball is centred at the origin.
    shifted.clear();
    shifted.extend(planes.iter().map(|p| Plane { point: p.point - current, normal: p.normal }));
    let preferred = preferred - current;
    if speed + max_dv <= max_speed {
        // The reachable ball lies within the speed ball.
        return solve_in(shifted, 0, preferred, max_dv, projected) + current;
    }
    // The speed sphere's tangent plane at the unit u, v·u <= max_speed; these
    // come first, the hard planes.
    let tangent = |u: Vec3| Plane { point: u * max_speed - current, normal: u * -1.0 };
    shifted.insert(0, tangent(current * (1.0 / speed)));
    let mut hard = 1;
    loop {
        let v = solve_in(shifted, hard, preferred, max_dv, projected) + current;
        let s = v.norm_squared().sqrt();
        if hard == MAX_CUTS || s <= max_speed * (1.0 + SPEED_TOLERANCE) {
            return v;
        }
        shifted.insert(hard, tangent(v * (1.0 / s)));
        hard += 1;
    }
}

/// Whether `result` keeps to every plane, each shifted by −`shift` first,
/// by the very test the linear program makes ([`lp3`]'s, on the shifted
/// planes [`solve_reachable_in`] builds): when it does, adding the planes
/// after those already solved for changes nothing.
fn keeps(planes: &[Plane], shift: Option<Vec3>, result: Vec3) -> bool {
    planes.iter().all(|p| {
        let point = match shift {
            Some(c) => p.point - c,
            None => p.point,
        };
        p.normal.dot(&(point - result)) <= 0.0
    })
}

/// ([`solve_reachable`] without planes, [`solve_reachable`] with
/// `planes`), bit for bit, the second usually without solving again: the
/// linear program takes the speed's planes first and then each of
/// `planes` in turn, changing its result only at a plane the result
/// breaks; so when every result of the program without them (the
/// tangent planes' rounds included) keeps to all of `planes`, by the same
/// test, the program with them follows the same steps to the same
/// velocity. Otherwise it is solved with them.
fn solve_pair_in(
    planes: &[Plane],
    preferred: Vec3,
    max_speed: f64,
    current: Vec3,
    max_dv: f64,
    shifted: &mut Vec<Plane>,
    projected: &mut Vec<Plane>,
) -> (Vec3, Vec3) {
    let speed = current.norm_squared().sqrt();
    let with = |shifted: &mut Vec<Plane>, projected: &mut Vec<Plane>| {
        solve_reachable_in(planes, preferred, max_speed, current, max_dv, shifted, projected)
    };
    if max_dv >= speed + max_speed {
        let free = solve_in(&[], 0, preferred, max_speed, projected);
        let v = if keeps(planes, None, free) { free } else { with(shifted, projected) };
        return (free, v);
    }
    if speed - max_dv >= max_speed {
        // Planes or none, the slowest reachable velocity.
        let v = current * ((speed - max_dv) / speed);
        return (v, v);
    }
    let preferred_rel = preferred - current;
    if speed + max_dv <= max_speed {
        let r = solve_in(&[], 0, preferred_rel, max_dv, projected);
        let free = r + current;
        let v = if keeps(planes, Some(current), r) { free } else { with(shifted, projected) };
        return (free, v);
    }
    // The tangent planes' rounds of [`solve_reachable_in`] without planes,
    // each result tested against `planes`.
    let tangent = |u: Vec3| Plane { point: u * max_speed - current, normal: u * -1.0 };
    shifted.clear();
    shifted.push(tangent(current * (1.0 / speed)));
    let mut hard = 1;
    let mut same = true;
    let free = loop {
        let (r, failed) = lp3(shifted, max_dv, preferred_rel, false);
        let r = if failed == shifted.len() {
            same = same && keeps(planes, Some(current), r);
            r
        } else {
            // The fallback weighs every later plane: not the same steps.
            same = false;
            lp4(shifted, if failed < hard { 0 } else { hard }, failed, max_dv, r, projected)
        };
        let v = r + current;
        let s = v.norm_squared().sqrt();
        if hard == MAX_CUTS || s <= max_speed * (1.0 + SPEED_TOLERANCE) {
            break v;
        }
        shifted.insert(hard, tangent(v * (1.0 / s)));
        hard += 1;
    };
    let v = if same { free } else { with(shifted, projected) };
    (free, v)
}

/// The linear programs' scratch, kept from one call to the next so that a
/// fleet's step allocates nothing per vehicle.
#[derive(Clone, Debug, Default)]
pub struct Solver {
    shifted: Vec<Plane>,
    projected: Vec<Plane>,
}

impl Solver {
    /// [`solve_reachable`], with this scratch: the same result.
    pub fn solve_reachable(
        &mut self,
        planes: &[Plane],
        preferred: Vec3,
        max_speed: f64,
        current: Vec3,
        max_dv: f64,
    ) -> Vec3 {
        solve_reachable_in(planes, preferred, max_speed, current, max_dv, &mut self.shifted, &mut self.projected)
    }

    /// ([`solve_reachable`] without planes, [`solve_reachable`] with
    /// `planes`): the velocity without neighbours and the avoidance's, bit
    /// for bit those two solves, the second skipped when no plane would
    /// change the first (see [`solve_pair_in`]).
    pub fn solve_pair(
        &mut self,
        planes: &[Plane],
        preferred: Vec3,
        max_speed: f64,
        current: Vec3,
        max_dv: f64,
    ) -> (Vec3, Vec3) {
        solve_pair_in(planes, preferred, max_speed, current, max_dv, &mut self.shifted, &mut self.projected)
    }
}

/// One vehicle's new velocity among its neighbours.
#[must_use]
pub fn new_velocity(a: &Agent, neighbours: &[Agent], preferred: Vec3, max_speed: f64, tau: f64, dt: f64) -> Vec3 {
    let planes: Vec<Plane> = neighbours.iter().map(|b| plane(a, b, tau, dt)).collect();
    solve(&planes, preferred, max_speed)
}

/// [`new_velocity`] for a vehicle whose velocity can change by at most
/// `max_dv` (a_max·dt) within the step (see [`solve_reachable`]).
#[must_use]
pub fn new_velocity_reachable(
    a: &Agent,
    neighbours: &[Agent],
    preferred: Vec3,
    max_speed: f64,
    tau: f64,
    dt: f64,
    max_dv: f64,
) -> Vec3 {
    let planes: Vec<Plane> = neighbours.iter().map(|b| plane(a, b, tau, dt)).collect();
    solve_reachable(&planes, preferred, max_speed, a.velocity, max_dv)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    fn random_in_cube(r: &mut Rng, half: f64) -> Vec3 {
        Vec3::new(
            (r.next_f64() - 0.5) * 2.0 * half,
            (r.next_f64() - 0.5) * 2.0 * half,
            (r.next_f64() - 0.5) * 2.0 * half,
        )
    }

    /// Up to eight random planes, each allowing `inside` with a margin in
    /// [0, 1) (so that the planes leave room) when `feasible`, or passing
    /// anywhere near it otherwise.
    fn random_planes(r: &mut Rng, inside: Vec3, feasible: bool) -> Vec<Plane> {
        let n = 1 + (r.next_f64() * 8.0) as usize;
        (0..n)
            .map(|_| {
                let normal = unit_or(random_in_cube(r, 0.5), Vec3::zeros());
                let margin = if feasible { r.next_f64() } else { (r.next_f64() - 0.5) * 2.0 };
                Plane { point: inside - normal * margin, normal }
            })
            .collect()
    }

    fn worst_violation(planes: &[Plane], v: Vec3) -> f64 {
        planes.iter().map(|p| (p.point - v).dot(&p.normal)).fold(f64::NEG_INFINITY, f64::max)
    }

    #[test]
    fn the_result_keeps_every_plane_it_can_and_is_nearest() {
        // Random feasible sets (the origin is allowed): the result keeps
        // every plane and the ball, and no sampled allowed velocity is
        // nearer the preferred one.
        let mut r = Rng::new(90, 0);
        for _ in 0..500 {
            let planes = random_planes(&mut r, Vec3::zeros(), true);
            let pref = random_in_cube(&mut r, 3.0);
            let v = solve(&planes, pref, 2.0);
            assert!(v.norm_squared() <= 4.0 + 1e-9);
            assert!(worst_violation(&planes, v) <= 1e-9, "plane broken");
            let best = (v - pref).norm_squared();
            for _ in 0..200 {
                let c = random_in_cube(&mut r, 2.0);
                if c.norm_squared() <= 4.0 && worst_violation(&planes, c) <= 0.0 {
                    assert!((c - pref).norm_squared() >= best - 1e-9, "a nearer allowed velocity exists");
                }
            }
        }
    }

    #[test]
    fn when_nothing_keeps_every_plane_the_violation_is_least() {
        let mut r = Rng::new(92, 0);
        let mut infeasible = 0;
        for _ in 0..500 {
            let planes = random_planes(&mut r, Vec3::zeros(), false);
            let v = solve(&planes, random_in_cube(&mut r, 3.0), 2.0);
            assert!(v.norm_squared() <= 4.0 + 1e-9);
            let worst = worst_violation(&planes, v);
            if worst <= 1e-9 {
                continue;
            }
            infeasible += 1;
            for _ in 0..200 {
                let c = random_in_cube(&mut r, 2.0);
                if c.norm_squared() <= 4.0 {
                    assert!(worst_violation(&planes, c) >= worst - 1e-9, "a less violating velocity exists");
                }
            }
        }
        assert!(infeasible > 50, "{infeasible}");
    }

    #[test]
    fn infeasible_planes_give_the_least_violation() {
        // Two opposite planes that leave nothing: the velocity half way.
        let planes = [
            Plane { point: Vec3::new(1.0, 0.0, 0.0), normal: Vec3::new(1.0, 0.0, 0.0) },
            Plane { point: Vec3::new(-1.0, 0.0, 0.0), normal: Vec3::new(-1.0, 0.0, 0.0) },
        ];
        let v = solve(&planes, Vec3::new(0.3, 0.0, 0.0), 5.0);
        assert!(v[0].abs() < 1e-9, "{v:?}");
        // And within reach of a current velocity that allows it.
        let v = solve_reachable(&planes, Vec3::new(0.3, 0.0, 0.0), 5.0, Vec3::new(0.5, 0.2, 0.0), 1.0);
        assert!(v[0].abs() < 1e-9 && (v - Vec3::new(0.5, 0.2, 0.0)).norm_squared() <= 1.0 + 1e-9, "{v:?}");
    }

    /// A random case for [`solve_reachable`]: (current, max_dv, max_speed).
    fn random_dynamics(r: &mut Rng) -> (Vec3, f64, f64) {
        let max_speed = 1.0 + 2.0 * r.next_f64();
        let current = unit_or(random_in_cube(r, 0.5), Vec3::zeros()) * (max_speed * r.next_f64().sqrt());
        (current, 0.05 + r.next_f64() * max_speed, max_speed)
    }

    #[test]
    fn the_reachable_result_keeps_the_planes_the_ball_and_the_speed_and_is_nearest() {
        let mut r = Rng::new(93, 0);
        for _ in 0..500 {
            let (current, max_dv, max_speed) = random_dynamics(&mut r);
            // The planes allow the current velocity, so the set is not empty.
            let planes = random_planes(&mut r, current, true);
            let pref = random_in_cube(&mut r, 2.0 * max_speed);
            let v = solve_reachable(&planes, pref, max_speed, current, max_dv);
            assert!((v - current).norm_squared() <= max_dv * max_dv * (1.0 + 1e-9) + 1e-12, "out of reach");
            assert!(
                v.norm_squared().sqrt() <= max_speed * (1.0 + 1e-3),
                "too fast: {} > {max_speed}",
                v.norm_squared().sqrt()
            );
            assert!(worst_violation(&planes, v) <= 1e-9, "plane broken");
            let best = (v - pref).norm_squared();
            for _ in 0..300 {
                let c = current + random_in_cube(&mut r, max_dv);
                if (c - current).norm_squared() <= max_dv * max_dv
                    && c.norm_squared() <= max_speed * max_speed
                    && worst_violation(&planes, c) <= 0.0
                {
                    assert!((c - pref).norm_squared() >= best - 1e-9, "a nearer allowed velocity exists");
                }
            }
        }
    }

    #[test]
    fn the_reachable_fallback_keeps_the_ball_and_the_speed_and_violates_least() {
        let mut r = Rng::new(94, 0);
        let mut infeasible = 0;
        for _ in 0..500 {
            let (current, max_dv, max_speed) = random_dynamics(&mut r);
            let planes = random_planes(&mut r, current, false);
            let v = solve_reachable(&planes, random_in_cube(&mut r, 2.0 * max_speed), max_speed, current, max_dv);
            assert!((v - current).norm_squared() <= max_dv * max_dv * (1.0 + 1e-9) + 1e-12, "out of reach");
            assert!(
                v.norm_squared().sqrt() <= max_speed * (1.0 + 1e-3),
                "too fast: {} > {max_speed}",
                v.norm_squared().sqrt()
            );
            let worst = worst_violation(&planes, v);
            if worst <= 1e-9 {
                continue;
            }
            infeasible += 1;
            for _ in 0..300 {
                let c = current + random_in_cube(&mut r, max_dv);
                if (c - current).norm_squared() <= max_dv * max_dv && c.norm_squared() <= max_speed * max_speed {
                    assert!(worst_violation(&planes, c) >= worst - 1e-9, "a less violating velocity exists");
                }
            }
        }
        assert!(infeasible > 50, "{infeasible}");
    }

    #[test]
    fn the_pair_is_the_two_solves_bit_for_bit() {
        // Planes near and far (most far enough to leave the free velocity
        // alone), feasible or not, in each of the reachable set's cases (the
        // speed ball inside the reachable one, beyond it, the reachable ball
        // inside the speed ball, and the tangent planes' rounds): the pair
        // is the two plain solves to the bit; both the skip and the second
        // solve happen in each case.
        let mut r = Rng::new(96, 0);
        let mut seen = [[0usize; 2]; 4];
        for k in 0..4000 {
            let (mut current, _, max_speed) = random_dynamics(&mut r);
            let case = k % 4;
            let max_dv = match case {
                0 => current.norm() + max_speed + r.next_f64(),
                1 => {
                    current = unit_or(random_in_cube(&mut r, 0.5), Vec3::x()) * (max_speed + 0.5);
                    0.4 * r.next_f64()
                }
                2 => (max_speed - current.norm()) * r.next_f64(),
                _ => (max_speed - current.norm()) + 0.05 + r.next_f64(),
            };
            let inside = random_in_cube(&mut r, 2.0);
            let feasible = r.next_f64() < 0.7;
            let mut planes = random_planes(&mut r, inside, feasible);
            let far = 1.0 + 6.0 * r.next_f64();
            for p in &mut planes {
                p.point -= p.normal * far;
            }
            let pref = random_in_cube(&mut r, 3.0);
            let mut solver = Solver::default();
            let (free, v) = solver.solve_pair(&planes, pref, max_speed, current, max_dv);
            let want_free = solve_reachable(&[], pref, max_speed, current, max_dv);
            let want = solve_reachable(&planes, pref, max_speed, current, max_dv);
            let bits = |x: Vec3| x.map(f64::to_bits);
            assert_eq!(bits(free), bits(want_free), "case {case}, step {k}");
            assert_eq!(bits(v), bits(want), "case {case}, step {k}");
            seen[case][usize::from(bits(v) != bits(free))] += 1;
        }
        // Beyond the speed limit, planes or none, the slowest reachable.
        assert_eq!(seen[1][1], 0, "{seen:?}");
        for (case, [same, other]) in seen.iter().enumerate() {
            assert!(*same > 100 && (case == 1 || *other > 50), "case {case}: {seen:?}");
        }
    }

    #[test]
    fn the_reachable_set_is_the_reference_one_when_it_does_not_bind() {
        let mut r = Rng::new(95, 0);
        for _ in 0..200 {
            let planes = random_planes(&mut r, Vec3::zeros(), true);
            let pref = random_in_cube(&mut r, 3.0);
            let current = random_in_cube(&mut r, 1.0);
            // A ball around the current velocity that holds the speed ball.
            let v = solve_reachable(&planes, pref, 2.0, current, 2.0 + current.norm_squared().sqrt());
            assert_eq!(v, solve(&planes, pref, 2.0));
        }
        // Beyond the speed limit by more than the reach: the slowest reachable.
        let v = solve_reachable(&[], Vec3::new(3.0, 0.0, 0.0), 1.0, Vec3::new(2.0, 0.0, 0.0), 0.5);
        assert!((v[0] - 1.5).abs() < 1e-12 && v[1] == 0.0 && v[2] == 0.0, "{v:?}");
    }

    /// Two vehicles fly head on to each other's start; the closest they come
    /// and where they end.
    fn head_on(max_dv: Option<f64>) -> (f64, [Vec3; 2], f64) {
        let radius = 0.5;
        let mut p = [Vec3::new(-10.0, 0.0, 0.0), Vec3::new(10.0, 0.0, 0.01)];
        let mut v = [Vec3::zeros(); 2];
        let goal = [Vec3::new(10.0, 0.0, 0.0), Vec3::new(-10.0, 0.0, 0.0)];
        let dt = 0.1;
        let (mut closest, mut largest_dv) = (f64::INFINITY, 0.0f64);
        for _ in 0..400 {
            let agents: Vec<Agent> = (0..2).map(|i| Agent { position: p[i], velocity: v[i], radius }).collect();
            let mut next = [Vec3::zeros(); 2];
            for i in 0..2 {
                let to = goal[i] - p[i];
                let pref = if to.norm_squared() > 1.0 { unit_or(to, to) } else { to };
                let other = &agents[1 - i..2 - i];
                next[i] = match max_dv {
                    None => new_velocity(&agents[i], other, pref, 1.5, 5.0, dt),
                    Some(dv) => new_velocity_reachable(&agents[i], other, pref, 1.5, 5.0, dt, dv),
                };
            }
            for i in 0..2 {
                largest_dv = largest_dv.max((next[i] - v[i]).norm_squared().sqrt());
                v[i] = next[i];
                p[i] += v[i] * dt;
            }
            closest = closest.min((p[0] - p[1]).norm_squared().sqrt());
        }
        let off = [(p[0] - goal[0]).norm_squared().sqrt(), (p[1] - goal[1]).norm_squared().sqrt()];
        assert!(off[0] < 0.5 && off[1] < 0.5, "{p:?}");
        assert!(closest >= 2.0 * radius - 1e-6, "they touched: {closest}");
        (closest, p, largest_dv)
    }

    #[test]
    fn two_vehicles_head_on_pass_each_other_clear() {
        head_on(None);
    }

    #[test]
    fn two_vehicles_head_on_pass_each_other_clear_with_an_acceleration_limit() {
        // 1 m/s² at 0.1 s steps.
        let (_, _, largest_dv) = head_on(Some(0.1));
        assert!(largest_dv <= 0.1 + 1e-9, "{largest_dv}");
    }
}
