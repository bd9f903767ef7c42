//! Repair: where verification finds two vehicles too close, their
//! trajectory QPs get separation constraints and are solved again, as
//! sequential convex programming does.
//!
//! For a pair too close on a stretch of the flight, at sample instants over
//! the stretch (and a segment either side), the two positions of the
//! current solution define a separating plane: its normal n points from one
//! to the other (horizontally when the cylinders are apart sideways rather
//! than vertically), through the middle m. Vehicle i must then keep
//! n·p_i(t) ≥ n·m + D/2 and vehicle j n·p_j(t) ≤ n·m − D/2, D the distance
//! needed (with a small allowance for the curve between samples). The
//! constraints are linear (the half-spaces of [`HalfSpace`]) and each
//! vehicle's problem stays convex and its own: the vehicles concerned are
//! solved again in parallel, with every other limit as before. Each round
//! re-linearises every pair found so far about the new solution and
//! verifies the whole fleet again; pairs still too close after
//! [`MAX_REPAIR_ROUNDS`] are what the pass reports.

use std::collections::{BTreeMap, BTreeSet};

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::fleet::{self, Check, Limits, Model, Verification};
use crate::assign::{Plan, Role};
use crate::ir;
use crate::spline::qp::HalfSpace;
use crate::spline::{self, Spline, Splines, Status};

/// The most rounds of constraints and re-solves.
pub const MAX_REPAIR_ROUNDS: usize = 16;

/// The repair's work budget: half-space constraints summed over every
/// vehicle re-solved in every round. A round's time follows it (each
/// re-solve is a QP with those rows), so the budget bounds the repair's
/// time, deterministically: the same show stops at the same round on any
/// machine and any number of threads. Measured: a crowded 400-vehicle show
/// in a 20 m geofence repaired 91 pairs in 7 rounds with 1.6 million rows in
/// 34 s on 2 threads. The shipped shows use far less: figure 7's human
/// 4,726 rows (1 round), ring_to_torus 54,938 (2), figure 2's human 199,264
/// (14), about a tenth of the budget.
pub const MAX_REPAIR_WORK: usize = 2_000_000;

/// Why the repair stopped with pairs still too close (`rounds`, `work` in
/// the report).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Stop {
    /// After [`MAX_REPAIR_ROUNDS`] rounds.
    Rounds,
    /// Its work budget ([`MAX_REPAIR_WORK`]) would be spent by the next round.
    Work,
}

/// Sample instants per segment of a stretch.
const SAMPLES_PER_SEGMENT: usize = 8;

/// The allowance for the curve between samples: the distance needed is
/// raised by this fraction (5 %; 2 % left figure 2's human short of
/// converging in 16 rounds).
const ALLOWANCE: f64 = 0.05;

/// A pair the repair worked on (in `report.json`'s `verification.repair`,
/// fields in key order).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Pair {
    /// The closest they came after the repair, m (centre to centre).
    pub after_m: f64,
    /// The closest they came before the repair, m (centre to centre).
    pub before_m: f64,
    /// The stretch first found too close, s.
    pub from_s: f64,
    /// Whether they are now clear.
    pub repaired: bool,
    /// Its end, s.
    pub to_s: f64,
    /// The two vehicles.
    pub vehicles: [usize; 2],
}

/// What the repair did: `report.json`'s `verification.repair`, fields in
/// key order.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Report {
    /// Half-space constraints written in the last round.
    pub constraints: usize,
    /// Re-solves that failed (the constraints and the limits could not all
    /// hold); those vehicles kept their previous trajectory.
    pub failed_solves: usize,
    /// The largest distance from a goal at a drawing knot over the
    /// vehicles changed, after the repair, m.
    pub fidelity_after_m: f64,
    /// The same before the repair, m.
    pub fidelity_before_m: f64,
    /// The largest move of a control point of those, m: a bound of how far
    /// any of their trajectories moved, at any instant.
    pub max_shift_m: f64,
    /// The pairs found too close.
    pub pairs: Vec<Pair>,
    /// Rounds of re-solves.
    pub rounds: usize,
    /// Why it stopped while pairs were still too close (none: it cleared
    /// them, or found none).
    pub stopped: Option<Stop>,
    /// Vehicles whose trajectories changed.
    pub vehicles: Vec<usize>,
    /// Half-space constraints summed over the re-solves of every round
    /// (what [`MAX_REPAIR_WORK`] bounds).
    pub work: usize,
}

impl Report {
    /// Says why the repair stopped, for a diagnostic: `None` when it did
    /// not stop short.
    #[must_use]
    pub fn stopped_because(&self) -> Option<String> {
        Some(match self.stopped? {
            Stop::Rounds => format!("the repair stopped after its {MAX_REPAIR_ROUNDS} rounds"),
            Stop::Work => format!(
                "the repair stopped after {} round{}, at its budget of {MAX_REPAIR_WORK} constraint rows ({} used)",
                self.rounds,
                if self.rounds == 1 { "" } else { "s" },
                self.work
            ),
        })
    }
}

/// The repair's result.
#[derive(Debug)]
pub struct Repaired {
    /// The verification of the final trajectories.
    pub verification: Verification,
    /// What was done.
    pub report: Report,
    /// The repaired trajectories (none if nothing changed).
    pub splines: Option<Splines>,
    /// Their ground phases (none if nothing changed).
    pub exemptions: Option<super::Exemptions>,
}

/// The separating constraints of one pair on the segments `segs` and at
/// the instants `times`, from the current splines: (vehicle, half-space)
/// for both.
fn constraints(
    a: &Spline,
    b: &Spline,
    ids: [usize; 2],
    segs: &[usize],
    times: &[f64],
    lim: &Limits,
    both: bool,
) -> Vec<(usize, HalfSpace)> {
    let (xy, z) = lim.model.sizes();
    let segments = a.segments();
    let mut at: Vec<(usize, f64)> = vec![];
    for &seg in segs {
        for s in 0..=SAMPLES_PER_SEGMENT {
            #[allow(clippy::cast_precision_loss)]
            at.push((seg, s as f64 / SAMPLES_PER_SEGMENT as f64));
        }
    }
    for &t in times {
        let (seg, u) = a.locate(t);
        if seg < segments {
            at.push((seg, u));
        }
    }
    let mut out = vec![];
    for (seg, u) in at {
        #[allow(clippy::cast_precision_loss)]
        let t = (seg as f64 + u) * a.period;
        let (pa, pb) = (a.position(t), b.position(t));
        let d: [f64; 3] = std::array::from_fn(|k| pa[k] - pb[k]);
        let dxy = d[0].hypot(d[1]);
        // Two planes: one along the clearance model's axis on which they
        // are further apart (sideways, or vertically), the distance its
        // volumes need; one along the line between their centres, the
        // separation. Each with the allowance for the curve between
        // samples (the slack gives way where it cannot be had).
        let sideways = dxy / xy >= d[2].abs() / z || matches!(lim.model, Model::Ellipsoid { .. });
        let model = if sideways {
            // Coincident: split them along x.
            let n = if dxy > 1e-9 { [d[0] / dxy, d[1] / dxy, 0.0] } else { [1.0, 0.0, 0.0] };
            (n, xy)
        } else {
            ([0.0, 0.0, d[2].signum()], z)
        };
        let norm = (dxy * dxy + d[2] * d[2]).sqrt();
        let centres = (if norm > 1e-9 { d.map(|x| x / norm) } else { model.0 }, lim.separation);
        for (n, need) in [model, centres] {
            let need = need * (1.0 + ALLOWANCE);
            if both {
                // Each moves its half: the plane through the middle.
                let mid: f64 = (0..3).map(|k| n[k] * 0.5 * (pa[k] + pb[k])).sum();
                out.push((ids[0], HalfSpace { seg, u, normal: n, offset: mid + need / 2.0, hard: false }));
                out.push((ids[1], HalfSpace { seg, u, normal: n.map(|x| -x), offset: -mid + need / 2.0, hard: false }));
            } else {
                // The other stays: the whole distance from where it is.
                let other: f64 = (0..3).map(|k| n[k] * pb[k]).sum();
                out.push((ids[0], HalfSpace { seg, u, normal: n, offset: other + need, hard: false }));
            }
        }
    }
    out
}

/// The half-spaces of every vehicle re-solved this round: each pair found
/// too close (both vehicles move, at the pair's instants too), and every
/// neighbour near a re-solved vehicle on the segments it is kept apart on
/// (so that moving apart does not make new conflicts: a neighbour that is
/// not re-solved stays, and the whole distance is kept from it).
fn round_constraints(
    current: &Splines,
    active: &BTreeMap<[usize; 2], (BTreeSet<usize>, Vec<f64>)>,
    lim: &Limits,
    free: &(dyn Fn(usize, usize) -> bool + Sync),
    near: &Neighbours,
) -> BTreeMap<usize, Vec<HalfSpace>> {
    let mut segs_of: BTreeMap<usize, BTreeSet<usize>> = BTreeMap::new();
    for (ids, (segs, _)) in active {
        for &v in ids {
            segs_of.entry(v).or_default().extend(segs.iter().copied());
        }
    }
    let all: BTreeSet<usize> = segs_of.values().flatten().copied().collect();
    let mut per: BTreeMap<usize, Vec<HalfSpace>> = BTreeMap::new();
    let mut add = |list: Vec<(usize, HalfSpace)>| {
        for (veh, h) in list {
            per.entry(veh).or_default().push(h);
        }
    };
    let spline_of = |i: usize| &current.vehicles[i].spline;
    for (ids, (segs, times)) in active {
        let [i, j] = *ids;
        // Both move where both may; where one climbs or descends, the
        // other keeps the whole distance from it.
        let pick = |f: &dyn Fn(usize) -> bool| -> Vec<usize> { segs.iter().copied().filter(|&s| f(s)).collect() };
        let both = pick(&|s| free(i, s) && free(j, s));
        let only_i = pick(&|s| free(i, s) && !free(j, s));
        let only_j = pick(&|s| !free(i, s) && free(j, s));
        add(constraints(spline_of(i), spline_of(j), [i, j], &both, times, lim, true));
        add(constraints(spline_of(i), spline_of(j), [i, j], &only_i, &[], lim, false));
        add(constraints(spline_of(j), spline_of(i), [j, i], &only_j, &[], lim, false));
    }
    let (xy, z) = lim.model.sizes();
    let radius = NEIGHBOURHOOD * lim.separation.max(xy).max(z);
    let found: Vec<Vec<(usize, HalfSpace)>> = all
        .par_iter()
        .map(|&seg| {
            let mut out = vec![];
            for (i, j) in near.pairs(current, seg, radius, &segs_of) {
                if active.get(&[i, j]).is_some_and(|(s, _)| s.contains(&seg)) {
                    continue;
                }
                let on = |v: usize| segs_of.get(&v).is_some_and(|s| s.contains(&seg));
                if !(on(i) || on(j)) || !(free(i, seg) && free(j, seg)) {
                    continue;
                }
                let (ri, rj) = (segs_of.contains_key(&i), segs_of.contains_key(&j));
                out.extend(match (ri, rj) {
                    (true, true) => constraints(spline_of(i), spline_of(j), [i, j], &[seg], &[], lim, true),
                    (true, false) => constraints(spline_of(i), spline_of(j), [i, j], &[seg], &[], lim, false),
                    _ => constraints(spline_of(j), spline_of(i), [j, i], &[seg], &[], lim, false),
                });
            }
            out
        })
        .collect();
    for list in found {
        add(list);
    }
    per
}

/// Segments per block of the neighbour index.
const SEG_BLOCK: usize = 8;

/// Where every vehicle flies per block of segments, as first solved, and
/// which vehicles have been solved again since: the neighbours of a
/// re-solved vehicle on a segment are found without looking at the whole
/// fleet.
struct Neighbours {
    index: fleet::BoxIndex,
    /// Vehicles whose splines are no longer the indexed ones.
    changed: BTreeSet<usize>,
}

impl Neighbours {
    fn new(splines: &Splines) -> Neighbours {
        let segments = splines.vehicles.iter().map(|v| v.spline.segments()).min().unwrap_or(0);
        let blocks = segments.div_ceil(SEG_BLOCK);
        let index = fleet::BoxIndex::build(splines.vehicles.len(), blocks, &|i, b| {
            let mut out: Option<([f64; 3], [f64; 3])> = None;
            for seg in b * SEG_BLOCK..((b + 1) * SEG_BLOCK).min(segments) {
                let (l, h) = splines.vehicles[i].spline.piece(seg).bounds();
                let o = out.get_or_insert((l, h));
                for k in 0..3 {
                    o.0[k] = o.0[k].min(l[k]);
                    o.1[k] = o.1[k].max(h[k]);
                }
            }
            out
        });
        Neighbours { index, changed: BTreeSet::new() }
    }

    /// The pairs, one of them a vehicle of `of` on segment `seg`, whose
    /// pieces' boxes come within `radius` there (what
    /// [`super::bezier::close_pairs`] finds of those pairs, in its order).
    fn pairs(
        &self,
        current: &Splines,
        seg: usize,
        radius: f64,
        of: &BTreeMap<usize, BTreeSet<usize>>,
    ) -> Vec<(usize, usize)> {
        let b = seg / SEG_BLOCK;
        let bounds = |v: usize| current.vehicles[v].spline.piece(seg).bounds();
        let mut out = vec![];
        let mut near = vec![];
        for (&r, _) in of.iter().filter(|(_, segs)| segs.contains(&seg)) {
            let q = bounds(r);
            near.clear();
            self.index.near(b, &q, [radius; 3], &mut near);
            near.retain(|j| !self.changed.contains(j));
            near.extend(self.changed.iter().copied());
            for &j in &near {
                if j != r && fleet::within(&bounds(j), &q, [radius; 3]) {
                    out.push((r.min(j), r.max(j)));
                }
            }
        }
        out.sort_unstable();
        out.dedup();
        out
    }
}

/// The stretch of segments `found` grown on both sides over every segment on
/// which `a` and `b` come nearer than `reach`.
fn near_run(a: &Spline, b: &Spline, found: std::ops::Range<usize>, reach: f64) -> (usize, usize) {
    let segments = a.segments().min(b.segments());
    let near_at = |seg: usize| super::bezier::min_distance(&a.piece(seg), &b.piece(seg), 1e-4).lower < reach;
    let (mut s0, mut s1) = (found.start.min(segments), found.end.min(segments));
    while s0 > 0 && near_at(s0 - 1) {
        s0 -= 1;
    }
    while s1 < segments && near_at(s1) {
        s1 += 1;
    }
    (s0, s1)
}

/// How far a pinned vertical flight may stray sideways, m.
const PIN: f64 = 1e-3;

/// Neighbours within this many times the distance needed are kept apart
/// too.
const NEIGHBOURHOOD: f64 = 1.5;

/// The marked vehicles fly their splines of `current` in the session (and
/// their ground phases are marked again).
fn refly(
    session: &mut fleet::Session<'_>,
    grounds: &mut [Option<fleet::Ground>],
    current: &Splines,
    marked: &[bool],
    height: f64,
) {
    let list: Vec<usize> = marked.iter().enumerate().filter(|(_, m)| **m).map(|(v, _)| v).collect();
    let flown: Vec<(usize, fleet::Trajectory, Option<fleet::Ground>)> = list
        .par_iter()
        .map(|&v| {
            let mut t = super::trajectory(&current.vehicles[v].spline);
            let g = t.mark_ground(height);
            (v, t, g)
        })
        .collect();
    for (v, t, g) in flown {
        if let Some(slot) = grounds.get_mut(v) {
            *slot = g;
        }
        session.update(v, t);
    }
}

/// A round's score: the pairs too close, then all violations, then how
/// far short the pairs are in all (m); lower is better.
type Score = (usize, usize, f64);

/// The score of a verification.
fn score_of(v: &Verification) -> Score {
    let close: Vec<_> =
        v.violations.iter().filter(|x| matches!(x.check, Check::Separation | Check::Clearance)).collect();
    let short: f64 = close.iter().map(|x| (x.limit - x.value).max(0.0)).sum();
    (close.len(), v.violations.len(), short)
}

/// Whether score `a` is better (lower) than `b`.
fn better(a: &Score, b: &Score) -> bool {
    a.0.cmp(&b.0).then(a.1.cmp(&b.1)).then(a.2.total_cmp(&b.2)) == std::cmp::Ordering::Less
}

/// The pairs a verification finds too close: (vehicle, vehicle, from,
/// to, the worst instant), s.
fn too_close(v: &Verification) -> Vec<(usize, usize, f64, f64, f64)> {
    v.violations
        .iter()
        .filter(|x| matches!(x.check, Check::Separation | Check::Clearance))
        .filter_map(|x| match x.vehicles.as_slice() {
            [i, j] => Some((*i, *j, x.from_s, x.to_s, x.t_s)),
            _ => None,
        })
        .collect()
}

/// How near vehicles `i` and `j` of `s` come from `from` to `to` (a frame
/// `period` either side), m: the least upper bound of their pieces'.
fn pair_distance(s: &Splines, [i, j]: [usize; 2], from: f64, to: f64, period: f64) -> f64 {
    let (a, b) = (super::trajectory(&s.vehicles[i].spline), super::trajectory(&s.vehicles[j].spline));
    let mut best = f64::INFINITY;
    for (pa, pb) in a.pieces.iter().zip(&b.pieces) {
        if pa.t1 < from - period || pa.t0 > to + period {
            continue;
        }
        best = best.min(super::bezier::min_distance(pa, pb, 1e-6).upper);
    }
    best
}

/// Whether the repair may move segment `seg` of vehicle `veh`: a segment
/// moves the control points of frames seg − 1 to seg + 2; none may be of
/// a climb or descent, nor the frame before a descent (the first of the
/// three equal points above the landing spot).
fn free_segment(plan: &Plan, veh: usize, seg: usize) -> bool {
    let roles = &plan.tracks[veh].roles;
    let vertical = |k: usize| matches!(roles.get(k), Some(Role::Climb | Role::Descend));
    (seg.saturating_sub(1)..seg + 3).all(|k| !vertical(k) && roles.get(k + 1) != Some(&Role::Descend))
}

/// The vertical parts of the flights of `per`'s vehicles stay vertical:
/// the position of each segment whose planned goals share one (x, y) is
/// pinned there, to a millimetre ([`PIN`]), at its ends and middle.
fn pin_verticals(plan: &Plan, segments: usize, per: &mut BTreeMap<usize, Vec<HalfSpace>>) {
    for (veh, hs) in per {
        let g = &plan.tracks[*veh].positions;
        for seg in 0..segments {
            let goals: Vec<&[f64; 3]> = (seg.saturating_sub(1)..(seg + 3).min(g.len())).map(|k| &g[k]).collect();
            let (x, y) = (goals[0][0], goals[0][1]);
            if free_segment(plan, *veh, seg) || goals.iter().any(|p| (p[0] - x).abs() > 1e-9 || (p[1] - y).abs() > 1e-9)
            {
                continue;
            }
            for u in [0.0, 0.5, 1.0] {
                for (n, c) in [([1.0, 0.0, 0.0], x), ([0.0, 1.0, 0.0], y)] {
                    hs.push(HalfSpace { seg, u, normal: n, offset: c - PIN, hard: true });
                    hs.push(HalfSpace { seg, u, normal: n.map(|v: f64| -v), offset: -c - PIN, hard: true });
                }
            }
        }
    }
}

/// The best round so far: its score, the splines of the vehicles it
/// changed, its verification and the vehicles it changed.
struct Best {
    /// Its score.
    score: Score,
    /// The splines of the vehicles it changed.
    kept: BTreeMap<usize, spline::VehicleSpline>,
    /// Its verification.
    verification: Verification,
    /// The vehicles it changed.
    changed: BTreeSet<usize>,
}

/// A repair in progress: what it reads, and what its rounds have done.
struct Repairing<'a> {
    /// The show.
    show: &'a ir::Show,
    /// The plan the splines fly.
    plan: &'a Plan,
    /// The splines as first solved.
    splines: &'a Splines,
    /// The checks' limits.
    lim: &'a Limits,
    /// The frame period, s.
    period: f64,
    /// Segments of each spline.
    segments: usize,
    /// The QP's structure without the repair's rows.
    base: spline::qp::Structure,
    /// Nearer than this, a pair's segments next to a stretch found too
    /// close are kept apart with it, m.
    reach: f64,
    /// What was done.
    report: Report,
    /// The splines as repaired so far.
    current: Splines,
    /// Their verification.
    verification: Verification,
    /// Pairs and the segments (and instants) where they are kept apart,
    /// growing.
    active: BTreeMap<[usize; 2], (BTreeSet<usize>, Vec<f64>)>,
    /// Each pair found, with its distance before.
    pairs: BTreeMap<[usize; 2], Pair>,
    /// The vehicles changed.
    changed: BTreeSet<usize>,
    /// The best round so far.
    best: Best,
    /// The vehicles' neighbours, made in the first round.
    near: Option<Neighbours>,
    /// Looked at for cancellation in each vehicle's solve.
    progress: Option<&'a crate::progress::Progress>,
}

impl<'a> Repairing<'a> {
    /// A repair of `splines` (of at least three knots), first verified as
    /// `first`.
    fn new(show: &'a ir::Show, plan: &'a Plan, splines: &'a Splines, lim: &'a Limits, first: Verification) -> Self {
        let period = splines.period;
        let k = splines.knots;
        let changed = BTreeSet::new();
        let best = Best {
            score: score_of(&first),
            kept: BTreeMap::new(),
            verification: first.clone(),
            changed: changed.clone(),
        };
        Repairing {
            show,
            plan,
            splines,
            lim,
            period,
            segments: k - 1,
            base: spline::lazy_structure(k, &show.fleet.vehicle, period),
            reach: lim.separation * (1.0 + 2.0 * ALLOWANCE),
            report: Report::default(),
            current: splines.clone(),
            verification: first,
            active: BTreeMap::new(),
            pairs: BTreeMap::new(),
            changed,
            best,
            near: None,
            progress: None,
        }
    }

    /// Marks the segments where each pair `found` too close is kept apart
    /// (and its worst instant), and records the pair.
    fn mark(&mut self, found: &[(usize, usize, f64, f64, f64)]) {
        let (plan, splines, period, segments) = (self.plan, self.splines, self.period, self.segments);
        let free = |veh: usize, seg: usize| free_segment(plan, veh, seg);
        for &(i, j, from, to, worst) in found {
            #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
            let (mut s0, mut s1) = (
                ((from / period).floor() as usize).saturating_sub(1),
                ((to / period).ceil() as usize + 1).min(segments),
            );
            // The whole run of segments on which the two fly near the
            // distance needed: two vehicles side by side for long are kept
            // apart over all of it at once. Kept apart only where found,
            // the curve gives way just outside, and the pair is found again
            // a segment or two further each round.
            (s0, s1) = near_run(&self.current.vehicles[i].spline, &self.current.vehicles[j].spline, s0..s1, self.reach);
            let (set, times) = self.active.entry([i, j]).or_default();
            // Not where either climbs or descends: below the navigation
            // altitude a vehicle moves only vertically, and the pads are
            // the launch layout's.
            set.extend((s0..s1.max(s0 + 1).min(segments)).filter(|&seg| free(i, seg) || free(j, seg)));
            let (seg, _) = splines.vehicles[i].spline.locate(worst);
            if free(i, seg) && free(j, seg) {
                times.push(worst);
            }
            self.pairs.entry([i, j]).or_insert_with(|| Pair {
                vehicles: [i, j],
                from_s: from,
                to_s: to,
                before_m: pair_distance(splines, [i, j], from, to, period),
                after_m: f64::NAN,
                repaired: false,
            });
        }
    }

    /// Every active pair's constraints about the current solution, with
    /// the vertical parts pinned: each vehicle's half-spaces.
    fn constraints(&mut self) -> Vec<(usize, Vec<HalfSpace>)> {
        let plan = self.plan;
        let free = |veh: usize, seg: usize| free_segment(plan, veh, seg);
        let splines = self.splines;
        let near = self.near.get_or_insert_with(|| Neighbours::new(splines));
        let mut per = round_constraints(&self.current, &self.active, self.lim, &free, near);
        self.report.constraints = per.values().map(Vec::len).sum();
        pin_verticals(plan, self.segments, &mut per);
        per.into_iter().collect()
    }

    /// Solves each vehicle's QP with its half-spaces `jobs` (in parallel)
    /// and takes what did not fail: which vehicles moved.
    fn solve(&mut self, jobs: &[(usize, Vec<HalfSpace>)]) -> Vec<bool> {
        let (plan, period, base) = (self.plan, self.period, &self.base);
        let v = &self.show.fleet.vehicle;
        let samples = self.show.spline.speed_samples.max(1);
        let solved: Vec<(usize, spline::VehicleSpline)> = jobs
            .par_iter()
            .filter_map(|(veh, hs)| {
                // Cancelled: no further vehicle solved.
                if self.progress.is_some_and(crate::progress::Progress::is_cancelled) {
                    return None;
                }
                let t = &plan.tracks[*veh];
                let draws: Vec<bool> = t.roles.iter().map(|r| *r == Role::Draw).collect();
                Some((*veh, spline::fit_until(&t.positions, period, v, base, None, &draws, samples, hs, self.progress)))
            })
            .collect();
        let mut moved = vec![false; self.current.vehicles.len()];
        for (veh, s) in solved {
            if s.status == Status::Failed {
                self.report.failed_solves += 1;
                continue;
            }
            self.current.vehicles[veh] = s;
            self.changed.insert(veh);
            moved[veh] = true;
        }
        moved
    }

    /// Verifies again what the `moved` vehicles take part in (only that
    /// can have changed: their own checks and their pairs, the rest kept),
    /// and keeps the round if it is the best so far.
    fn reverify(
        &mut self,
        session: &mut fleet::Session<'_>,
        grounds: &mut [Option<fleet::Ground>],
        moved: &[bool],
        height: f64,
    ) {
        if let Some(near) = &mut self.near {
            near.changed.extend(moved.iter().enumerate().filter(|(_, m)| **m).map(|(v, _)| v));
        }
        refly(session, grounds, &self.current, moved, height);
        let fresh = session.verify_moved(moved);
        let verification = &mut self.verification;
        verification.violations.retain(|x| !x.vehicles.iter().any(|&v| moved.get(v).copied().unwrap_or(false)));
        verification.violations.extend(fresh.violations);
        verification
            .violations
            .sort_by(|a, b| a.t_s.total_cmp(&b.t_s).then(a.check.cmp(&b.check)).then(a.vehicles.cmp(&b.vehicles)));
        // The best round so far is kept: fewest violations of any kind
        // (a re-solve keeps speed and acceleration, not necessarily the
        // altitudes or the geofence), pairs too close first.
        let score = score_of(&self.verification);
        if better(&score, &self.best.score) {
            let kept = self.changed.iter().map(|&v| (v, self.current.vehicles[v].clone())).collect();
            self.best = Best { score, kept, verification: self.verification.clone(), changed: self.changed.clone() };
        }
    }

    /// Back to the best round (the vehicles changed since fly as they did
    /// then, or as first solved), and the figures of the whole fleet, once,
    /// on what is kept.
    fn finish(
        mut self,
        session: &mut fleet::Session<'_>,
        grounds: &mut [Option<fleet::Ground>],
        height: f64,
    ) -> Repaired {
        let splines = self.splines;
        let Best { kept, verification: kept_verification, changed: kept_changed, .. } = self.best;
        let mut current = self.current;
        let mut report = self.report;
        let mut back = vec![false; current.vehicles.len()];
        for &veh in &self.changed {
            let then = kept.get(&veh).unwrap_or(&splines.vehicles[veh]);
            if *then != current.vehicles[veh] {
                current.vehicles[veh] = then.clone();
                back[veh] = true;
            }
        }
        refly(session, grounds, &current, &back, height);
        let mut verification = kept_verification;
        let changed = kept_changed;
        if changed.is_empty() {
            report.pairs = self.pairs.into_values().collect();
            return Repaired { verification, report, splines: None, exemptions: None };
        }
        verification = session.verify_all();
        let exemptions = super::exemptions(grounds, height);
        let still: BTreeSet<[usize; 2]> = too_close(&verification).into_iter().map(|(i, j, ..)| [i, j]).collect();
        for p in self.pairs.values_mut() {
            p.after_m = pair_distance(&current, p.vehicles, p.from_s, p.to_s, self.period);
            p.repaired = !still.contains(&p.vehicles);
        }
        report.pairs = self.pairs.into_values().collect();
        report.vehicles = changed.iter().copied().collect();
        for &veh in &changed {
            let (old, new) = (&splines.vehicles[veh], &current.vehicles[veh]);
            for (a, b) in old.spline.control.iter().zip(&new.spline.control) {
                report.max_shift_m = report.max_shift_m.max(crate::math::dist2(*a, *b).sqrt());
            }
            report.fidelity_before_m = report.fidelity_before_m.max(old.fidelity_max);
            report.fidelity_after_m = report.fidelity_after_m.max(new.fidelity_max);
        }
        Repaired { verification, report, splines: Some(current), exemptions: Some(exemptions) }
    }
}

/// Repairs the pairs `first` found too close: `session` holds the fleet
/// `splines` flies (with its ground phases, `grounds`), and flies the
/// repaired one after. Each round keeps apart the pairs found too close
/// (over the run of segments where they fly near), re-solves the vehicles
/// concerned and verifies them again; the best round stands.
#[must_use]
#[allow(clippy::too_many_arguments)]
pub fn repair(
    show: &ir::Show,
    plan: &Plan,
    splines: &Splines,
    first: Verification,
    session: &mut fleet::Session<'_>,
    grounds: &mut [Option<fleet::Ground>],
    height: f64,
    progress: &crate::progress::Progress,
) -> Repaired {
    let lim = session.limits();
    if splines.knots < 3 {
        return Repaired { verification: first, report: Report::default(), splines: None, exemptions: None };
    }
    let mut r = Repairing::new(show, plan, splines, lim, first);
    r.progress = Some(progress);
    for round in 0..MAX_REPAIR_ROUNDS {
        let found = too_close(&r.verification);
        // Cancelled: no further round (the pass then gives nothing).
        if found.is_empty() || progress.is_cancelled() {
            break;
        }
        r.report.rounds = round + 1;
        progress.phase(&format!("verify: repair round {} ({} pairs too close)", round + 1, found.len()));
        r.mark(&found);
        let jobs = r.constraints();
        let work: usize = jobs.iter().map(|(_, hs)| hs.len()).sum();
        if r.report.work + work > MAX_REPAIR_WORK && round > 0 {
            // The best round so far stands; the pairs it leaves are what
            // the pass reports, and the diagnostics say why.
            r.report.stopped = Some(Stop::Work);
            break;
        }
        r.report.work += work;
        progress.phase(&format!(
            "verify: repair round {} ({} pairs too close, {} constraint rows)",
            round + 1,
            found.len(),
            work
        ));
        let moved = r.solve(&jobs);
        r.reverify(session, grounds, &moved, height);
    }
    if r.report.stopped.is_none() && r.report.rounds == MAX_REPAIR_ROUNDS && !too_close(&r.verification).is_empty() {
        r.report.stopped = Some(Stop::Rounds);
    }
    r.finish(session, grounds, height)
}

#[cfg(test)]
mod budget_tests {
    use super::{MAX_REPAIR_ROUNDS, MAX_REPAIR_WORK, Report, Stop};

    #[test]
    fn a_repair_that_stops_short_says_why() {
        let mut r = Report { rounds: 3, work: 1_900_000, ..Report::default() };
        assert_eq!(r.stopped_because(), None);
        r.stopped = Some(Stop::Work);
        let why = r.stopped_because().unwrap();
        assert!(why.contains("after 3 rounds") && why.contains(&MAX_REPAIR_WORK.to_string()), "{why}");
        r.stopped = Some(Stop::Rounds);
        assert!(r.stopped_because().unwrap().contains(&MAX_REPAIR_ROUNDS.to_string()));
        assert_eq!(serde_json::to_value(&r).unwrap()["stopped"], "rounds");
    }
}

#[cfg(test)]
mod tests {
    use super::near_run;
    use crate::spline::Spline;

    #[test]
    fn a_stretch_grows_over_every_segment_the_pair_flies_near() {
        // Side by side 1.45 m apart from 10 s to 30 s (segments 20 to 60 at
        // 2 Hz), far apart before and after.
        let path = |y: f64| -> Spline {
            let control = (0..83)
                .map(|k| {
                    let x = f64::from(k) * 0.5;
                    let gap = if (20..=62).contains(&k) { 0.0 } else { 20.0 };
                    [x, y + gap * y.signum(), 30.0]
                })
                .collect();
            Spline { period: 0.5, control }
        };
        let (a, b) = (path(0.725), path(-0.725));
        // Found too close on a few segments only: grown over the whole run.
        let (s0, s1) = near_run(&a, &b, 30..33, 1.5 * 1.1);
        assert!((17..=21).contains(&s0), "{s0}");
        assert!((60..=64).contains(&s1), "{s1}");
        // Nothing near beyond the run: nothing added.
        assert_eq!(near_run(&a, &b, 5..7, 1.5 * 1.1), (5, 7));
        // Clamped to the splines' segments.
        assert_eq!(near_run(&a, &b, 90..95, 1.5 * 1.1), (80, 80));
    }
}
