//! The avoidance's neighbour search and each vehicle's avoidance step,
//! as the simulation runs them: every vehicle's [`MAX_NEIGHBOURS`] nearest
//! within the neighbour distance (ties by index) from its [`Candidates`]
//! when they are certain of them, else from the k-d tree; then its new
//! velocity from their ORCA planes within its reach ([`avoid`]). The ORCA
//! benchmark times these same functions.

use std::sync::{Mutex, OnceLock};

use super::orca;
use crate::geom::kdtree::{KdTree, d2};
use crate::math::Vec3;

/// The most neighbours each vehicle's avoidance considers.
pub const MAX_NEIGHBOURS: usize = 10;

/// The candidates each vehicle keeps for its neighbour search between two
/// renewals (see [`Candidates`]).
const CANDIDATES: usize = 2 * MAX_NEIGHBOURS;

/// How far beyond the neighbour distance the candidates are searched at a
/// renewal, as a share of it: a vehicle with fewer neighbours than it may
/// have can then tell for a while that nobody has come within reach.
pub const CANDIDATE_REACH: f64 = 0.25;

/// The candidates are renewed, for every vehicle, after a step in which
/// more than this share of the fleet had to search the whole tree.
const RENEW_SHARE: f64 = 1.0 / 8.0;

/// Rounding allowance of the candidates' guarantee, m: a bound has to
/// hold by this much to be trusted.
const GUARD_SLACK: f64 = 1e-6;

/// The vehicles among which one's neighbours are looked for between two
/// renewals, so that most steps need no search of the k-d tree (a Verlet
/// list, as molecular dynamics keeps them).
///
/// At a renewal, each vehicle keeps its [`CANDIDATES`] nearest within
/// the neighbour distance and [`CANDIDATE_REACH`] beyond it, and `guard`:
/// how far the nearest of the others was (the next one, or the search's
/// reach). Since then, vehicle i has moved `d_i` and none has moved more
/// than `d_max`, so every other vehicle is still at least
/// `guard − d_i − d_max` away. When that is beyond the farthest neighbour
/// the candidates give (beyond the neighbour distance when they give
/// fewer than [`MAX_NEIGHBOURS`]), the candidates' nearest are exactly
/// the tree's; otherwise the vehicle searches the tree. Either way its
/// neighbours are the same, bit for bit.
///
/// What matters is how far two vehicles have moved apart, not how far
/// each has moved: with `δ` each vehicle's displacement since the renewal
/// and `c` any fixed vector, |δ_i − δ_j| ≤ |δ_i − c| + max_j |δ_j − c|.
/// A fleet that climbs, lands or travels together has moved far and apart
/// little, so the bound the step takes is the smaller of the two (see
/// [`Drift`]).
#[derive(Clone, Copy, Debug)]
pub struct Candidates {
    len: usize,
    /// Vehicle indices, the first `len`.
    ids: [u32; CANDIDATES],
    /// Where it was in the squashed space at the renewal.
    origin: Vec3,
    /// Every vehicle not a candidate was at least this far then, m.
    guard: f64,
    /// The nearest of those (its index), when the renewal found one: with
    /// the candidates, the next renewal's search starts from it.
    next: Option<u32>,
}

impl Candidates {
    /// The candidates of a vehicle at `me` from `found`: its nearest
    /// (squared distance, vehicle index) within `reach`, nearest first (ties
    /// by index), at most [`CANDIDATES`] + 1 of them.
    fn renewed(me: Vec3, found: &[(f64, usize)], reach: f64) -> Candidates {
        // Vehicle indices fit 32 bits: a fleet's states alone would take
        // hundreds of gigabytes long before they did not.
        #[allow(clippy::cast_possible_truncation)]
        let id = |j: usize| j as u32;
        let mut c =
            Candidates { len: found.len().min(CANDIDATES), ids: [0; CANDIDATES], origin: me, guard: reach, next: None };
        for (d, &(_, j)) in c.ids.iter_mut().zip(found) {
            *d = id(j);
        }
        if let Some(&(e, j)) = found.get(CANDIDATES) {
            c.guard = e.sqrt();
            c.next = Some(id(j));
        }
        c
    }

    /// The vehicles it kept (the candidates, then the next nearest).
    fn kept(&self) -> impl Iterator<Item = usize> + '_ {
        self.ids[..self.len].iter().chain(&self.next).map(|&j| j as usize)
    }
}

/// Keeps of `found` (nearest first) its neighbours: the first, at most
/// [`MAX_NEIGHBOURS`], strictly within `distance`.
fn keep_nearest(found: &mut Vec<(f64, usize)>, distance: f64) {
    let range = distance * distance;
    let within = found.iter().take(MAX_NEIGHBOURS).take_while(|&&(e, _)| e < range).count();
    found.truncate(within);
}

/// Keeps `k` among the `n` smallest keys so far, `top[..n]` in increasing
/// order (at most its length of them).
#[inline]
fn keep_nearer(top: &mut [u128], n: &mut usize, k: u128) {
    let mut b = if *n < top.len() {
        *n += 1;
        *n - 1
    } else if top.last().is_some_and(|&l| k < l) {
        top.len() - 1
    } else {
        return;
    };
    while b > 0 && top[b - 1] > k {
        top[b] = top[b - 1];
        b -= 1;
    }
    top[b] = k;
}

/// A step's k-d tree over the flying vehicles' squashed positions, built
/// when a search first needs it: most steps, every vehicle's candidates
/// are certain of its neighbours, and no tree is built at all. Whoever
/// builds it, it is the same tree, so the neighbours are the same.
#[derive(Debug, Default)]
pub struct LazyTree {
    built: OnceLock<KdTree<3>>,
    /// The buffers it builds into.
    spare: Mutex<KdTree<3>>,
}

impl LazyTree {
    /// A tree not built yet, which will build into `spare`'s buffers.
    #[must_use]
    pub fn new(spare: KdTree<3>) -> LazyTree {
        LazyTree { built: OnceLock::new(), spare: Mutex::new(spare) }
    }

    /// The tree over `points` built now, in `spare`'s buffers (in
    /// parallel where they are many): for a step that will search it for
    /// every vehicle.
    #[must_use]
    pub fn built(mut spare: KdTree<3>, points: &[[f64; 3]]) -> LazyTree {
        spare.build(points);
        LazyTree { built: OnceLock::from(spare), spare: Mutex::default() }
    }

    /// The tree over `points` (the same points at every call), built by
    /// the first caller; the others wait for it. Built sequentially: a
    /// parallel build run from within the fleet's parallel loop could
    /// steal another vehicle's search, which would wait for this very
    /// tree.
    pub fn get(&self, points: &[[f64; 3]]) -> &KdTree<3> {
        self.built.get_or_init(|| {
            let mut t = self.spare.lock().map(|mut s| std::mem::take(&mut *s)).unwrap_or_default();
            t.build_sequential(points);
            t
        })
    }

    /// Whether it was built.
    #[must_use]
    pub fn is_built(&self) -> bool {
        self.built.get().is_some()
    }

    /// Its buffers, for the next step's tree.
    #[must_use]
    pub fn into_inner(self) -> KdTree<3> {
        match self.built.into_inner() {
            Some(t) => t,
            None => self.spare.into_inner().unwrap_or_else(std::sync::PoisonError::into_inner),
        }
    }
}

/// One control step's neighbour search over the flying vehicles: their
/// squashed positions `points` (the tree's, by index among the flying),
/// each vehicle's index there (`slot`, `usize::MAX` once it has dropped)
/// and back (`active`).
pub struct Neighbours<'a> {
    /// The k-d tree over `points`, built when a vehicle first searches it.
    pub tree: &'a LazyTree,
    /// The flying vehicles' squashed positions, by index among the flying.
    pub points: &'a [[f64; 3]],
    /// Each vehicle's index in `points` (`usize::MAX` once it has dropped).
    pub slot: &'a [usize],
    /// The vehicle at each index of `points`.
    pub active: &'a [usize],
    /// The neighbour distance, m.
    pub distance: f64,
    /// The candidates' search reach, m.
    pub reach: f64,
    /// Whether every vehicle renews its candidates this step.
    pub renew: bool,
    /// How the flying vehicles have moved since the last renewal.
    pub drift: Drift,
}

/// How the flying vehicles have moved since the candidates' renewal: the
/// most any has moved, and how far from the centre of their displacements'
/// bounding box the farthest displacement is (each infinite when some
/// vehicle's displacement is NaN: it may have gone anywhere).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Drift {
    /// The longest displacement, m.
    pub d_max: f64,
    /// The centre of the displacements' bounding box, m.
    pub centre: Vec3,
    /// The longest distance of a displacement from `centre`, m.
    pub spread: f64,
}

impl Drift {
    /// Of the flying vehicles' displacements `shifts` (each position less
    /// its position at the renewal, squashed space).
    #[must_use]
    pub fn of<I: Iterator<Item = Vec3> + Clone>(shifts: I) -> Drift {
        let mut lo = Vec3::repeat(f64::INFINITY);
        let mut hi = Vec3::repeat(f64::NEG_INFINITY);
        let mut d_max = 0.0f64;
        for d in shifts.clone() {
            let m = d.norm();
            if m.is_nan() {
                return Drift { d_max: f64::INFINITY, centre: Vec3::zeros(), spread: f64::INFINITY };
            }
            d_max = d_max.max(m);
            lo = lo.inf(&d);
            hi = hi.sup(&d);
        }
        if d_max == 0.0 {
            return Drift { d_max, centre: Vec3::zeros(), spread: 0.0 };
        }
        let centre = (lo + hi) * 0.5;
        let spread = shifts.fold(0.0f64, |m, d| m.max((d - centre).norm()));
        Drift { d_max, centre, spread }
    }

    /// The most a vehicle displaced by `shift` may have come nearer to any
    /// other since the renewal, m (infinite when `shift` is NaN).
    #[must_use]
    pub fn margin(&self, shift: Vec3) -> f64 {
        let moved = shift.norm();
        if moved.is_nan() {
            return f64::INFINITY;
        }
        (moved + self.d_max).min((shift - self.centre).norm() + self.spread)
    }
}

impl Neighbours<'_> {
    /// Vehicle `i`'s neighbours into `found` as (squared distance, vehicle
    /// index), nearest first, ties by index: at most [`MAX_NEIGHBOURS`]
    /// strictly within the distance, bit for bit the tree's. From its
    /// candidates `c` when they are certain of them (it having been
    /// displaced by `shift` since the renewal), else from the tree, the search started
    /// from the candidates; renewing them first when the step does. `true`
    /// when it searched the tree for want of certainty.
    pub fn find(
        &self,
        i: usize,
        c: &mut Candidates,
        shift: Vec3,
        seeds: &mut Vec<(f64, usize)>,
        found: &mut Vec<(f64, usize)>,
    ) -> bool {
        let me = &self.points[self.slot[i]];
        let unsure = !self.renew && !self.among_candidates(c, me, self.drift.margin(shift), found);
        if self.renew || unsure {
            let (range, max) = if self.renew { (self.reach, CANDIDATES + 1) } else { (self.distance, MAX_NEIGHBOURS) };
            let last = c.kept().map(|j| self.slot[j]);
            self.tree.get(self.points).nearest_warm(self.points, self.slot[i], range, max, last, seeds, found);
            for x in found.iter_mut() {
                x.1 = self.active[x.1];
            }
        }
        if self.renew {
            *c = Candidates::renewed(Vec3::from(*me), found, self.reach);
            keep_nearest(found, self.distance);
        }
        unsure
    }

    /// The neighbours among the candidates into `found`: `true` when they
    /// are certainly the fleet's (see [`Candidates`]), no other vehicle having
    /// come nearer to it than by `margin` since the renewal.
    fn among_candidates(&self, c: &Candidates, me: &[f64; 3], margin: f64, found: &mut Vec<(f64, usize)>) -> bool {
        found.clear();
        let range = self.distance * self.distance;
        // Each candidate within the distance as one integer key, its squared
        // distance's bits above its index: a distance that passed `e <
        // range` is neither NaN nor negative (a sum of squares, +0 at
        // least), and such floats order by their bits as `total_cmp` orders
        // them, so the keys order as (distance, index) did. The nearest ten
        // are kept in order as they come: the candidates come nearest first
        // as at the renewal, and a few steps later mostly still are, so most
        // of the farther ten are turned away by one comparison.
        let mut top = [0u128; MAX_NEIGHBOURS];
        let mut n = 0;
        for &j in &c.ids[..c.len] {
            // A dropped vehicle is not among the flying.
            let Some(p) = self.points.get(self.slot[j as usize]) else { continue };
            // As the tree computes it: the same bits.
            let e = d2(p, me);
            if e < range {
                keep_nearer(&mut top, &mut n, (u128::from(e.to_bits()) << 32) | u128::from(j));
            }
        }
        #[allow(clippy::cast_possible_truncation)]
        found.extend(top[..n].iter().map(|&k| (f64::from_bits((k >> 32) as u64), (k & 0xFFFF_FFFF) as usize)));
        let farthest = if found.len() == MAX_NEIGHBOURS { found[MAX_NEIGHBOURS - 1].0.sqrt() } else { self.distance };
        c.guard - margin > farthest + GUARD_SLACK
    }
}

impl Default for Candidates {
    /// None yet: the first step renews them.
    fn default() -> Candidates {
        Candidates { len: 0, ids: [0; CANDIDATES], origin: Vec3::zeros(), guard: 0.0, next: None }
    }
}

impl Candidates {
    /// Where the vehicle was in the squashed space at the last renewal.
    #[must_use]
    pub fn origin(&self) -> Vec3 {
        self.origin
    }
}

/// Whether every vehicle renews its candidates at the next step, after one
/// in which `searched` of the `flying` vehicles had to search the tree.
#[must_use]
pub fn renew_after(searched: usize, flying: usize) -> bool {
    #[allow(clippy::cast_precision_loss)]
    let share = searched as f64 / flying.max(1) as f64;
    share > RENEW_SHARE
}

/// One vehicle's avoidance: `me` among its neighbours (each with whether
/// it avoids too; one that does not leaves all the avoidance to `me`), its
/// preferred velocity `preferred` and last command `last` (all in the
/// squashed space), the speed limit and the reach `max_dv` (a_max·dt) of
/// one step `dt`, time horizon `tau`. Gives (the velocity without
/// neighbours, the avoidance's velocity); `planes` is scratch.
#[allow(clippy::too_many_arguments)]
pub fn avoid<'a>(
    me: &orca::Agent,
    near: impl Iterator<Item = (&'a orca::Agent, bool)>,
    preferred: Vec3,
    last: Vec3,
    max_speed: f64,
    max_dv: f64,
    tau: f64,
    dt: f64,
    planes: &mut Vec<orca::Plane>,
    solver: &mut orca::Solver,
) -> (Vec3, Vec3) {
    planes.clear();
    planes.extend(near.map(|(b, responsive)| {
        let pl = orca::plane(me, b, tau, dt);
        if responsive {
            pl
        } else {
            // It will not avoid: all the avoidance is ours.
            orca::Plane { point: me.velocity + (pl.point - me.velocity) * 2.0, ..pl }
        }
    }));
    // The second solve only where some plane changes the first's answer.
    solver.solve_pair(planes, preferred, max_speed, last, max_dv)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    /// Points that drift, some in groups, some alone, some not at all, half
    /// of them from a grid (ties of distance), some dropping out on the
    /// way: each step, every vehicle's neighbours are the tree's, bit for
    /// bit, whether the candidates were sure of them, the tree was searched
    /// or the candidates renewed; most steps they are sure; and often
    /// enough a vehicle's neighbours include one that was not among its
    /// candidates, so the guarantee is what keeps it right.
    #[test]
    fn candidates_give_the_trees_neighbours_when_they_are_sure() {
        let (sure, unsure) = fly_candidates(Vec3::zeros(), true);
        assert!(sure > 4 * unsure && unsure > 0, "{sure} sure, {unsure} searched");
    }

    /// The same points carried along together, about half a metre a step
    /// (a fleet that climbs or travels as one): the neighbours are still
    /// the tree's, and the candidates as often sure of them as when the
    /// fleet stood (within a tenth), since the bound counts how far the
    /// vehicles moved apart. Counting how far each moved instead, as a
    /// vehicle's own displacement plus the fleet's largest (the bound
    /// alone, as it was), leaves them unsure within a few steps of every
    /// renewal: then not even four in five steps are sure (two in three).
    #[test]
    fn a_fleet_moving_together_keeps_its_candidates() {
        let wind = Vec3::new(0.4, -0.2, 0.2);
        let (still_sure, _) = fly_candidates(Vec3::zeros(), true);
        let (sure, unsure) = fly_candidates(wind, true);
        assert!(sure > 4 * unsure, "{sure} sure, {unsure} searched");
        assert!(10 * sure > 9 * still_sure, "{sure} sure, against {still_sure} when not carried");
        let (own_sure, own_unsure) = fly_candidates(wind, false);
        assert!(own_sure < 4 * own_unsure, "{own_sure} sure, {own_unsure} searched by the own displacements");
    }

    /// The bound on how much nearer two vehicles came: the smaller of the
    /// two sums, infinite for a NaN displacement.
    #[test]
    fn the_drift_bounds_how_far_two_vehicles_moved_apart() {
        let shifts = [Vec3::new(1.0, 0.0, 0.0), Vec3::new(3.0, 0.0, 0.0), Vec3::new(2.0, 0.5, 0.0)];
        let d = Drift::of(shifts.iter().copied());
        assert_eq!(d.d_max, 3.0);
        assert_eq!(d.centre, Vec3::new(2.0, 0.25, 0.0));
        for a in shifts {
            for b in shifts {
                assert!((a - b).norm() <= d.margin(a) + 1e-12, "{a} {b}");
            }
        }
        // Far from the centre, the fleet's largest displacement is the
        // smaller bound.
        assert_eq!(d.margin(Vec3::new(-10.0, 0.0, 0.0)), 10.0 + 3.0);
        let nan = Drift::of([Vec3::zeros(), Vec3::new(f64::NAN, 0.0, 0.0)].into_iter());
        assert_eq!(nan.margin(Vec3::zeros()), f64::INFINITY);
        assert_eq!(d.margin(Vec3::new(0.0, f64::NAN, 0.0)), f64::INFINITY);
        let still = Drift::of([Vec3::zeros(); 3].into_iter());
        assert_eq!(still.margin(Vec3::zeros()), 0.0);
    }

    /// Flies the points of the tests above, each also carried by `common`
    /// a step, the candidates' bound counting how far the vehicles moved
    /// apart when `apart` (else each one's displacement plus the fleet's
    /// largest only): (steps whose candidates were sure, steps that
    /// searched).
    fn fly_candidates(common: Vec3, apart: bool) -> (usize, usize) {
        let n = 400;
        let mut rng = Rng::new(7, 1);
        let mut u = || rng.next_f64();
        #[allow(clippy::cast_precision_loss)]
        let mut p: Vec<Vec3> = (0..n)
            .map(|i| {
                if i < n / 2 {
                    Vec3::new(2.0 * (i % 10) as f64, 2.0 * (i / 10 % 10) as f64, 2.0 * (i / 100) as f64)
                } else {
                    Vec3::new(40.0 * u(), 40.0 * u(), 12.0 * u())
                }
            })
            .collect();
        let v: Vec<Vec3> = (0..n)
            .map(|i| match i % 4 {
                0 => Vec3::zeros(),
                1 => Vec3::new(0.25, 0.0, 0.05),
                _ if i < n / 2 => Vec3::zeros(),
                _ => Vec3::new(0.3 * (u() - 0.5), 0.3 * (u() - 0.5), 0.1 * (u() - 0.5)),
            })
            .collect();
        let (distance, reach) = (6.0, 6.0 * (1.0 + CANDIDATE_REACH));
        let mut flying = vec![true; n];
        let mut cands = vec![Candidates::default(); n];
        let (mut renew, mut renewals, mut sure_count, mut unsure_count, mut stale, mut quiet) = (true, 0, 0, 0, 0, 0);
        let (mut found, mut exact, mut seeds) = (vec![], vec![], vec![]);
        for step in 0..60 {
            // Some drop out between two renewals (their candidates' lists
            // still hold them).
            if step >= 10 && !renew && flying[0] {
                for i in (0..n).step_by(7) {
                    flying[i] = false;
                }
            }
            // The tree over the flying vehicles, as the simulation has it.
            let active: Vec<usize> = (0..n).filter(|&i| flying[i]).collect();
            let mut slot = vec![usize::MAX; n];
            for (a, &i) in active.iter().enumerate() {
                slot[i] = a;
            }
            let points: Vec<[f64; 3]> = active.iter().map(|&i| p[i].into()).collect();
            let tree = KdTree::new(&points);
            // Built when first searched (the same tree).
            let lazy = LazyTree::new(KdTree::default());
            let shift: Vec<Vec3> = (0..n).map(|i| p[i] - cands[i].origin).collect();
            let mut drift = Drift::of(active.iter().map(|&i| shift[i]));
            if !apart {
                drift.spread = f64::INFINITY;
            }
            let search = Neighbours {
                tree: &lazy,
                points: &points,
                slot: &slot,
                active: &active,
                distance,
                reach,
                renew,
                drift,
            };
            let mut searched = 0;
            for (a, &i) in active.iter().enumerate() {
                tree.nearest(&points[a], a, distance, MAX_NEIGHBOURS, &mut exact);
                for x in &mut exact {
                    x.1 = active[x.1];
                }
                if !renew && exact.iter().any(|&(_, j)| !cands[i].kept().any(|k| k == j)) {
                    stale += 1;
                }
                let unsure = search.find(i, &mut cands[i], shift[i], &mut seeds, &mut found);
                assert_eq!(found, exact, "vehicle {i} at step {step} (renewal: {renew})");
                if renew {
                    continue;
                }
                if unsure {
                    unsure_count += 1;
                    searched += 1;
                } else {
                    sure_count += 1;
                }
            }
            // Built only when some vehicle searched it.
            assert_eq!(lazy.is_built(), renew || searched > 0, "step {step}");
            quiet += usize::from(!lazy.is_built());
            renewals += usize::from(renew);
            #[allow(clippy::cast_precision_loss)]
            let share = f64::from(searched) / active.len() as f64;
            renew = share > RENEW_SHARE;
            for (x, d) in p.iter_mut().zip(&v) {
                *x += *d + common;
            }
        }
        if apart {
            assert!(stale > 0, "no vehicle ever had a neighbour outside its candidates");
            assert!(renewals > 1, "renewed only at the start");
            assert!(quiet > 0, "the tree was built at every step");
        }
        (sure_count, unsure_count)
    }
}
