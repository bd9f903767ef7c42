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
    /// The most any vehicle has moved since the last renewal, m.
    pub d_max: f64,
}

impl Neighbours<'_> {
    /// Vehicle `i`'s neighbours into `found` as (squared distance, vehicle
    /// index), nearest first, ties by index: at most [`MAX_NEIGHBOURS`]
    /// strictly within the distance, bit for bit the tree's. From its
    /// candidates `c` when they are certain of them (it having moved
    /// `moved` since the renewal), else from the tree, the search started
    /// from the candidates; renewing them first when the step does. `true`
    /// when it searched the tree for want of certainty.
    pub fn find(
        &self,
        i: usize,
        c: &mut Candidates,
        moved: f64,
        seeds: &mut Vec<(f64, usize)>,
        found: &mut Vec<(f64, usize)>,
    ) -> bool {
        let me = &self.points[self.slot[i]];
        let unsure = !self.renew && !self.among_candidates(c, me, moved, found);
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
    /// are certainly the fleet's (see [`Candidates`]).
    fn among_candidates(&self, c: &Candidates, me: &[f64; 3], moved: f64, found: &mut Vec<(f64, usize)>) -> bool {
        found.clear();
        let range = self.distance * self.distance;
        for &j in &c.ids[..c.len] {
            let j = j as usize;
            // A dropped vehicle is not among the flying.
            let Some(p) = self.points.get(self.slot[j]) else { continue };
            // As the tree computes it: the same bits.
            let e = d2(p, me);
            if e < range {
                found.push((e, j));
            }
        }
        found.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        found.truncate(MAX_NEIGHBOURS);
        let farthest = if found.len() == MAX_NEIGHBOURS { found[MAX_NEIGHBOURS - 1].0.sqrt() } else { self.distance };
        c.guard - moved - self.d_max > farthest + GUARD_SLACK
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
            let moved: Vec<f64> = (0..n).map(|i| (p[i] - cands[i].origin).norm()).collect();
            let d_max = active.iter().fold(0.0f64, |m, &i| m.max(moved[i]));
            let search = Neighbours {
                tree: &lazy,
                points: &points,
                slot: &slot,
                active: &active,
                distance,
                reach,
                renew,
                d_max,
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
                let unsure = search.find(i, &mut cands[i], moved[i], &mut seeds, &mut found);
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
                *x += *d;
            }
        }
        assert!(sure_count > 4 * unsure_count && unsure_count > 0, "{sure_count} sure, {unsure_count} searched");
        assert!(stale > 0, "no vehicle ever had a neighbour outside its candidates");
        assert!(renewals > 1, "renewed only at the start");
        assert!(quiet > 0, "the tree was built at every step");
    }
}
