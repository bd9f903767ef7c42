//! [`Session`], a fleet kept for verification: every check once, then only
//! what involves the vehicles that moved.

use rayon::prelude::*;

use super::own::{Own, Stretches, edges, less, own};
use super::pairs::{Aabb, BoxIndex, Clip, GAP, Grid, clip, padded, pair, span_box, window_of, within};
use super::{Check, Figure, Limits, REL_TOL, Trajectory, Verification, Violation, tolerance};
use crate::verify::bezier::close_boxes;
use crate::verify::figures::keep;

/// A fleet kept for verification: its trajectories (held at their first and
/// last positions over the whole flight), the windows of the pair checks,
/// and an index of where every vehicle is per block of windows. The first
/// [`Session::verify_all`] checks everything; after [`Session::update`]s
/// of a few vehicles, [`Session::verify_moved`] checks what involves them,
/// at a cost that follows them and their neighbours, not the fleet.
#[derive(Clone, Debug)]
pub struct Session<'l> {
    lim: &'l Limits,
    fences: Vec<Vec<([f64; 2], f64)>>,
    /// Padded trajectories, and how many hold pieces were put before and
    /// after each (the vehicle's own checks are of the rest).
    fleet: Vec<(Trajectory, usize, usize)>,
    grid: Option<Grid>,
    gap: [f64; 3],
    index: Option<BoxIndex>,
    /// Per vehicle: its boxes per block since it was last updated (the
    /// index holds the boxes it had when the session began).
    current: std::collections::BTreeMap<usize, Vec<Option<Aabb>>>,
    /// An update no longer fits the windows: everything is checked again.
    stale: bool,
    /// Ticked per vehicle's own checks and per window of pairs, and looked
    /// at for cancellation there ([`Session::observed`]).
    progress: Option<&'l crate::progress::Progress>,
}

impl<'l> Session<'l> {
    /// A session on `fleet` against `lim`.
    #[must_use]
    pub fn new(fleet: Vec<Trajectory>, lim: &'l Limits) -> Session<'l> {
        let fences = lim.fences.iter().map(|f| edges(f)).collect();
        let (xy, z) = lim.model.sizes();
        let gap = [GAP * lim.separation.max(xy), GAP * lim.separation.max(xy), GAP * lim.separation.max(z)];
        let start = fleet.iter().map(Trajectory::start).fold(f64::INFINITY, f64::min);
        let end = fleet.iter().map(Trajectory::end).fold(f64::NEG_INFINITY, f64::max);
        let timed = fleet.len() >= 2 && end > start && end.is_finite() && start.is_finite();
        let fleet: Vec<(Trajectory, usize, usize)> =
            fleet.into_par_iter().map(|t| if timed { padded(t, start, end) } else { (t, 0, 0) }).collect();
        let grid = timed.then(|| {
            let refs: Vec<&Trajectory> = fleet.iter().map(|t| &t.0).collect();
            let width = window_of(&refs);
            #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
            let windows = (((end - start) / width).ceil() as usize).max(1);
            Grid { start, end, width, windows }
        });
        Session {
            lim,
            fences,
            fleet,
            grid,
            gap,
            index: None,
            current: std::collections::BTreeMap::new(),
            stale: false,
            progress: None,
        }
    }

    /// The session, ticking `progress` at each vehicle's own checks and
    /// each window of pairs, and checking nothing further once it is
    /// cancelled (a check's result is then of a run cut short).
    #[must_use]
    pub fn observed(mut self, progress: &'l crate::progress::Progress) -> Session<'l> {
        self.progress = Some(progress);
        self
    }

    /// Whether the session's progress was cancelled; else one unit ticked.
    fn stopped(&self) -> bool {
        let Some(p) = self.progress else { return false };
        if p.is_cancelled() {
            return true;
        }
        p.tick();
        false
    }

    /// The limits checked.
    #[must_use]
    pub fn limits(&self) -> &'l Limits {
        self.lim
    }

    /// The trajectories (held over the whole flight).
    #[must_use]
    pub fn trajectory(&self, i: usize) -> Option<&Trajectory> {
        self.fleet.get(i).map(|t| &t.0)
    }

    /// Vehicle `i` now flies `t`.
    pub fn update(&mut self, i: usize, t: Trajectory) {
        let Some(slot) = self.fleet.get_mut(i) else { return };
        let Some(grid) = self.grid else {
            *slot = (t, 0, 0);
            return;
        };
        if t.start() < grid.start || t.end() > grid.end {
            self.stale = true;
        }
        *slot = padded(t, grid.start, grid.end);
        let tr = &slot.0;
        let boxes = (0..grid.blocks())
            .map(|b| {
                let (a, z) = grid.span(b);
                span_box(tr, a, z)
            })
            .collect();
        self.current.insert(i, boxes);
    }

    /// Checks the whole fleet (and indexes it for later partial checks).
    pub fn verify_all(&mut self) -> Verification {
        if let Some(grid) = self.grid.filter(|_| self.index.is_none() || self.stale) {
            let fleet = &self.fleet;
            self.index = Some(BoxIndex::build(fleet.len(), grid.blocks(), &|i, b| {
                let (a, z) = grid.span(b);
                span_box(&fleet[i].0, a, z)
            }));
            self.current.clear();
            self.stale = false;
        }
        self.check(None)
    }

    /// The checks of the vehicles marked in `moved` (their own limits, and
    /// every pair with one of them), against the whole fleet as it flies
    /// now: exactly the violations a whole check finds that involve them.
    /// The figures are over those checks alone.
    #[must_use]
    pub fn verify_moved(&self, moved: &[bool]) -> Verification {
        self.check(Some(moved))
    }

    #[allow(clippy::too_many_lines)]
    fn check(&self, only: Option<&[bool]>) -> Verification {
        let marked = |i: usize| only.is_none_or(|m| m.get(i).copied().unwrap_or(false));
        let lim = self.lim;
        let owns: Vec<Own> = self
            .fleet
            .par_iter()
            .enumerate()
            .map(|(i, (t, lead, trail))| {
                if marked(i) && !self.stopped() {
                    let n = t.pieces.len() - trail;
                    let ground = t.ground.get(*lead..n.min(t.ground.len())).unwrap_or(&[]);
                    own(i, &t.pieces[*lead..n], ground, lim, &self.fences)
                } else {
                    Own::default()
                }
            })
            .collect();
        let mut out = Verification::default();
        let mut violations = vec![];
        for o in owns {
            out.figures.merge(o.figs);
            violations.extend(o.violations);
            out.jumps.extend(o.jumps);
        }
        // Pairs, window by window. The gap prunes pairs that cannot come
        // within the separation or touch; a pair beyond it is clear by at
        // least the gap, so the figures are exact below it (above it, they
        // are the closest of the pairs within the gap, or none).
        if let Some(grid) = self.grid {
            let partial = match (only, &self.index) {
                (Some(m), Some(index)) if !self.stale => Some((m, index)),
                _ => None,
            };
            let per: Vec<Found> = match partial {
                // Block by block: the pairs of a moved vehicle are among the
                // vehicles whose boxes come near its box over the block;
                // each window then pairs those whose clips come within the
                // gap, as the whole check would.
                Some((moved, index)) => (0..grid.blocks())
                    .into_par_iter()
                    .flat_map_iter(|b| {
                        let pairs = self.candidates(index, b, moved);
                        let mut involved: Vec<usize> = pairs.iter().flat_map(|&(i, j)| [i, j]).collect();
                        involved.sort_unstable();
                        involved.dedup();
                        grid.block(b)
                            .map(|k| {
                                if self.stopped() {
                                    return Found::default();
                                }
                                let (a, z) = grid.window(k);
                                let clips: Vec<Option<Clip>> =
                                    involved.iter().map(|&i| clip(&self.fleet[i].0, a, z)).collect();
                                let at = |i: usize| involved.binary_search(&i).ok().and_then(|n| clips[n].as_ref());
                                let close = pairs.iter().copied().filter(|&(i, j)| match (at(i), at(j)) {
                                    (Some(ci), Some(cj)) => within(&(ci.lo, ci.hi), &(cj.lo, cj.hi), self.gap),
                                    _ => false,
                                });
                                window_pairs(close, &at, lim)
                            })
                            .collect::<Vec<Found>>()
                    })
                    .collect(),
                None => (0..grid.windows)
                    .into_par_iter()
                    .map(|k| {
                        if self.stopped() {
                            return Found::default();
                        }
                        let (a, b) = grid.window(k);
                        let clips: Vec<Option<Clip>> = self.fleet.iter().map(|t| clip(&t.0, a, b)).collect();
                        let boxes: Vec<Option<Aabb>> = clips.iter().map(|c| c.as_ref().map(|c| (c.lo, c.hi))).collect();
                        let close = close_boxes(&boxes, self.gap).into_iter().filter(|&(i, j)| marked(i) || marked(j));
                        window_pairs(close, &|i: usize| clips[i].as_ref(), lim)
                    })
                    .collect(),
            };
            let mut sep = vec![];
            let mut clr = vec![];
            let (mut sep_f, mut clr_f) = (None, None);
            let (mut exempt, mut checked) = (0, 0);
            for (sv, cv, sf, cf, e, c) in per {
                sep.extend(sv);
                clr.extend(cv);
                if let Some(f) = sf {
                    keep(&mut sep_f, f, false);
                }
                if let Some(f) = cf {
                    keep(&mut clr_f, f, false);
                }
                exempt += e;
                checked += c;
            }
            out.figures.set(Check::Separation, sep_f);
            out.figures.set(Check::Clearance, clr_f);
            out.pairs_checked = checked;
            out.pairs_exempt = exempt;
            // Window by window, merged per pair over contiguous windows.
            for mut list in [sep, clr] {
                list.sort_by(|a, b| a.vehicles.cmp(&b.vehicles).then(a.from_s.total_cmp(&b.from_s)));
                let mut st = Stretches::new();
                for v in list {
                    st.add(v, less);
                }
                violations.extend(st.finish());
            }
        }
        violations
            .sort_by(|a, b| a.t_s.total_cmp(&b.t_s).then(a.check.cmp(&b.check)).then(a.vehicles.cmp(&b.vehicles)));
        out.violations = violations;
        out
    }

    /// The box of vehicle `i` in block `b` as it flies now.
    fn box_of(&self, index: &BoxIndex, i: usize, b: usize) -> Option<Aabb> {
        match self.current.get(&i) {
            Some(boxes) => boxes.get(b).copied().flatten(),
            None => index.get(i, b),
        }
    }

    /// The pairs with a moved vehicle whose boxes come within the gap over
    /// block `b` (lower index first, sorted): a superset of those whose
    /// clips do in any of its windows, since a box holds every clip of it.
    fn candidates(&self, index: &BoxIndex, b: usize, moved: &[bool]) -> Vec<(usize, usize)> {
        let mut out = vec![];
        let mut near = vec![];
        for (m, _) in moved.iter().enumerate().filter(|(_, m)| **m) {
            let Some(q) = self.box_of(index, m, b) else { continue };
            near.clear();
            index.near(b, &q, self.gap, &mut near);
            // The index's boxes of updated vehicles are old: theirs are
            // looked at one by one.
            near.retain(|j| !self.current.contains_key(j));
            let gap = self.gap.map(|g| g + 1e-9 * (1.0 + g));
            near.extend(
                self.current
                    .keys()
                    .copied()
                    .filter(|&j| self.box_of(index, j, b).is_some_and(|bx| within(&bx, &q, gap))),
            );
            out.extend(near.iter().filter(|&&j| j != m).map(|&j| (m.min(j), m.max(j))));
        }
        out.sort_unstable();
        out.dedup();
        out
    }
}

/// A window's pair results: separation and clearance violations, their
/// figures, piece pairs exempt and checked.
type Found = (Vec<Violation>, Vec<Violation>, Option<Figure>, Option<Figure>, usize, usize);

/// The pairs `close` of one window (sorted), their clips by `clip_of`.
fn window_pairs<'c>(
    close: impl Iterator<Item = (usize, usize)>,
    clip_of: &dyn Fn(usize) -> Option<&'c Clip>,
    lim: &Limits,
) -> Found {
    let (mut sep_v, mut clr_v) = (vec![], vec![]);
    let (mut sep_f, mut clr_f) = (None, None);
    let (mut exempt, mut checked) = (0, 0);
    for (i, j) in close {
        let (Some(ci), Some(cj)) = (clip_of(i), clip_of(j)) else { continue };
        let floor = (
            sep_f.as_ref().map_or(f64::INFINITY, |f: &Figure| f.value),
            clr_f.as_ref().map_or(f64::INFINITY, |f: &Figure| f.value),
        );
        let r = pair(ci, cj, lim, floor, &mut exempt, &mut checked);
        let mk = |check, (_, upper, t, s0, s1): (f64, f64, f64, f64, f64), limit| Violation {
            check,
            vehicles: vec![i, j],
            t_s: t,
            from_s: s0,
            to_s: s1,
            value: upper,
            limit,
            fence: None,
        };
        if let Some(s) = r.sep {
            keep(&mut sep_f, Figure { value: s.1, limit: Some(lim.separation), vehicles: vec![i, j], t_s: s.2 }, false);
            if s.0 < lim.separation - tolerance(lim.separation) {
                sep_v.push(mk(Check::Separation, s, lim.separation));
            }
        }
        if let Some(s) = r.ratio {
            keep(&mut clr_f, Figure { value: s.1, limit: Some(1.0), vehicles: vec![i, j], t_s: s.2 }, false);
            if s.0 < 1.0 - REL_TOL {
                clr_v.push(mk(Check::Clearance, s, 1.0));
            }
        }
    }
    (sep_v, clr_v, sep_f, clr_f, exempt, checked)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;
    use crate::verify::bezier::Piece;
    use crate::verify::fleet::fixtures::limits;

    /// A vehicle through `points`, one every 0.5 s from `t0`, each a line
    /// (so that speed jumps at the joins are caught too).
    fn through(points: &[[f64; 3]], t0: f64) -> Trajectory {
        #[allow(clippy::cast_precision_loss)]
        let pieces = points
            .windows(2)
            .enumerate()
            .map(|(k, w)| Piece::line(w[0], w[1], t0 + 0.5 * k as f64, t0 + 0.5 * (k + 1) as f64))
            .collect();
        Trajectory::new(pieces)
    }

    /// A grid of 12 × 12 vehicles 2 m apart at 10 m, wandering a little, over
    /// 60 s.
    fn grid(r: &mut Rng) -> Vec<Vec<[f64; 3]>> {
        (0..144)
            .map(|i| {
                #[allow(clippy::cast_precision_loss)]
                let (x, y) = ((i % 12) as f64 * 2.0, (i / 12) as f64 * 2.0);
                (0..=120).map(|_| [x + 0.3 * (r.next_f64() - 0.5), y + 0.3 * (r.next_f64() - 0.5), 10.0]).collect()
            })
            .collect()
    }

    fn involving(v: &Verification, moved: &[bool]) -> Vec<Violation> {
        v.violations.iter().filter(|x| x.vehicles.iter().any(|&i| moved[i])).cloned().collect()
    }

    #[test]
    fn partial_checks_after_updates_find_what_a_whole_check_finds() {
        let lim = limits();
        let mut r = Rng::new(7, 0);
        let mut paths = grid(&mut r);
        let fleet: Vec<Trajectory> = paths.iter().map(|p| through(p, 0.0)).collect();
        let mut session = Session::new(fleet, &lim);
        let first = session.verify_all();
        assert!(first.violations.iter().all(|x| !matches!(x.check, Check::Separation | Check::Clearance)));
        let mut found = 0;
        for round in 0..6 {
            let mut moved = vec![false; paths.len()];
            // A few vehicles fly somewhere else for a while: onto a far
            // vehicle late in the flight (a neighbour they never had), onto
            // each other, or back.
            for _ in 0..4 {
                #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
                let (a, b) = ((r.next_f64() * 144.0) as usize % 144, (r.next_f64() * 144.0) as usize % 144);
                #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
                let at = 10 + (r.next_f64() * 100.0) as usize;
                let target = paths[b][at];
                let near = [target[0] + 0.2, target[1], target[2] + 0.1 * f64::from(round)];
                paths[a][at.saturating_sub(3)..(at + 3).min(120)].fill(near);
                moved[a] = true;
                session.update(a, through(&paths[a], 0.0));
            }
            let part = session.verify_moved(&moved);
            let whole = Session::new(paths.iter().map(|p| through(p, 0.0)).collect(), &lim).verify_all();
            assert_eq!(part.violations, involving(&whole, &moved), "round {round}");
            found += part.violations.iter().filter(|x| x.check == Check::Separation).count();
            // The session's whole check is the fresh one's.
            assert_eq!(session.verify_all(), whole, "round {round}");
        }
        assert!(found > 0);
    }

    #[test]
    fn a_vehicle_moved_next_to_a_far_one_late_in_the_flight_is_caught() {
        let lim = limits();
        let a: Vec<[f64; 3]> = (0..=120).map(|_| [0.0, 0.0, 10.0]).collect();
        let b: Vec<[f64; 3]> = (0..=120).map(|_| [50.0, 0.0, 10.0]).collect();
        let mut session = Session::new(vec![through(&a, 0.0), through(&b, 0.0)], &lim);
        assert!(session.verify_all().passed());
        // Vehicle 0 flies to within 0.5 m of vehicle 1 at the very end.
        #[allow(clippy::cast_precision_loss)]
        let moved_a: Vec<[f64; 3]> = (0..=120).map(|k| [(k as f64 / 120.0) * 49.5, 0.0, 10.0]).collect();
        session.update(0, through(&moved_a, 0.0));
        let part = session.verify_moved(&[true, false]);
        assert!(part.violations.iter().any(|x| x.check == Check::Separation && x.vehicles == vec![0, 1]));
        // And only vehicle 1 moved is the same pair seen from the other side.
        let other = session.verify_moved(&[false, true]);
        assert_eq!(
            other.violations.iter().filter(|x| x.check == Check::Separation).collect::<Vec<_>>(),
            part.violations.iter().filter(|x| x.check == Check::Separation).collect::<Vec<_>>()
        );
    }
}
