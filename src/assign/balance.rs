//! The energy-balanced assignment (`assignment { balance energy }`).
//!
//! The default matchings minimise the total squared distance, the paper's
//! objective; nothing in it looks at who has flown the most, so one vehicle
//! may be given the long moves again and again and land with the emptiest
//! battery. With the balance on, each matching minimises instead
//!
//! Σ_j w_j ΔE_j,  w_j = exp(λ (e_j − ē) / σ_e),
//!
//! ΔE_j the energy vehicle j spends above hovering on the move it is given
//! (the rotor model of [`crate::rotor`], in the steady wind the energy
//! pass flies the show in, along the move as the plan flies it: straight,
//! on the keyframe's easing), e_j what it has spent
//! above hovering so far along the plan, ē and σ_e the fleet's mean and
//! standard deviation of those, and λ the weight (`balance_weight`). This
//! is the first-order step of minimising the soft maximum
//! τ log Σ_j exp(E_j / τ) of the vehicles' energies at the move's end,
//! E_j = e_j + ΔE_j, at temperature τ = σ_e / λ: its gradient in ΔE_j is
//! proportional to exp(e_j / τ). λ = 0 minimises the total energy; a large
//! λ gives every move's cost to the vehicles that have spent the most,
//! which tends to the least worst vehicle; σ_e makes λ independent of how
//! far apart the vehicles already are (all weights are 1 while they have
//! spent the same, at the takeoff). Every vehicle flies the same time, so
//! the energy above hovering is what sets their batteries apart.
//!
//! Each matching is exact for its costs: [`crate::lsap::general`], shortest
//! augmenting paths on the cost of every vehicle-goal pair, certified by its
//! duals.

use crate::ir;
use crate::lsap;
use crate::math::dist2;
use crate::rotor::Model;

/// The largest |λ (e_j − ē) / σ_e| a weight is made from: beyond it the
/// weights' ratio (e^60) already gives every choice to the highest.
const MAX_EXPONENT: f64 = 30.0;

/// The steady wind of the simulation's default disturbed run, m/s from +X
/// (`sim::DEFAULT_WIND`, which the energy pass flies a show in that sets no
/// disturbances; a test holds the two equal: the simulation reads the plan,
/// so the plan cannot read it).
const DEFAULT_WIND_MPS: f64 = 3.0;

/// The steady wind the energy pass flies `show` in, m/s, world frame: the
/// show's own, or the default disturbed run's when it sets none.
fn steady_wind(show: &ir::Show) -> [f64; 3] {
    let d = &show.simulation.disturbances;
    let none =
        d.wind_speed == 0.0 && d.turbulence == ir::Turbulence::None && d.position_noise == 0.0 && d.failures.is_empty();
    let (speed, from) = if none { (DEFAULT_WIND_MPS, 0.0) } else { (d.wind_speed, d.wind_from) };
    [-speed * f64::cos(from), -speed * f64::sin(from), 0.0]
}

/// The balance's state along the plan as it is built.
pub(super) struct Balance {
    model: Model,
    /// Electrical power hovering in the steady wind, W.
    hover: f64,
    /// The steady wind, m/s.
    wind: [f64; 3],
    /// The frame period, s.
    period: f64,
    /// λ.
    weight: f64,
    /// Energy spent above hovering so far, J, per vehicle.
    spent: Vec<f64>,
    /// Each vehicle's velocity over the last frame step, m/s.
    velocity: Vec<[f64; 3]>,
    /// Where each vehicle was at the last frame.
    at: Vec<[f64; 3]>,
}

impl Balance {
    /// A vehicle's step from `from` to `to` in a frame, having flown at
    /// `v0`: its new velocity and the energy above hovering, J.
    fn step(&self, from: &[f64; 3], to: &[f64; 3], v0: &[f64; 3]) -> ([f64; 3], f64) {
        let period = self.period;
        let v: [f64; 3] = std::array::from_fn(|d| (to[d] - from[d]) / period);
        let a: [f64; 3] = std::array::from_fn(|d| (v[d] - v0[d]) / period);
        let air: [f64; 3] = std::array::from_fn(|d| v[d] - self.wind[d]);
        (v, (self.model.power(air, a).electrical - self.hover) * period)
    }
}

impl Balance {
    /// The balance of `show`, starting at `at` (the climb tops, where every
    /// vehicle has spent the same); `None` when it is off.
    pub(super) fn of(show: &ir::Show, at: &[[f64; 3]]) -> Option<Balance> {
        let weight = show.assignment.balance_energy?;
        let model = Model::of(&show.fleet.vehicle);
        let wind = steady_wind(show);
        let hover = model.power(wind.map(|x| -x), [0.0; 3]).electrical;
        let n = at.len();
        Some(Balance {
            model,
            hover,
            wind,
            period: show.timeline.frame_period,
            weight,
            spent: vec![0.0; n],
            velocity: vec![[0.0; 3]; n],
            at: at.to_vec(),
        })
    }

    /// Energy above hovering spent so far, J, per vehicle.
    #[cfg(test)]
    pub(super) fn spent(&self) -> &[f64] {
        &self.spent
    }

    /// The fleet moves on to `pos` at the next frame.
    pub(super) fn advance(&mut self, pos: &[[f64; 3]]) {
        for (j, p) in pos.iter().enumerate() {
            let (v, e) = self.step(&self.at[j], p, &self.velocity[j]);
            self.spent[j] += e;
            self.velocity[j] = v;
            self.at[j] = *p;
        }
    }

    /// The weights w_j (see the module's text).
    pub(super) fn weights(&self) -> Vec<f64> {
        #[allow(clippy::cast_precision_loss)]
        let n = self.spent.len().max(1) as f64;
        let mean = self.spent.iter().sum::<f64>() / n;
        let sd = (self.spent.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / n).sqrt();
        // Spent alike (to a microjoule): no vehicle to favour.
        if sd.is_nan() || sd <= 1e-6 {
            return vec![1.0; self.spent.len()];
        }
        self.spent.iter().map(|e| (self.weight * (e - mean) / sd).clamp(-MAX_EXPONENT, MAX_EXPONENT).exp()).collect()
    }

    /// A hand-over: `goals` (rows) to the vehicles at `from` (columns),
    /// each vehicle also able to be spare at the cost of its way to
    /// `spare_at` (when there are fewer goals than vehicles): least
    /// Σ w_j (|g_i − p_j|² − |s_j − p_j|²). Like `hand_over`, each vehicle's
    /// goal.
    pub(super) fn hand_over(
        &self,
        goals: &[[f64; 3]],
        from: &[[f64; 3]],
        spare_at: &[[f64; 3]],
    ) -> Option<Vec<Option<u32>>> {
        let n = from.len();
        let m = goals.len().min(n);
        let w = self.weights();
        let offsets: Vec<f64> =
            if m < n { (0..n).map(|j| -w[j] * dist2(from[j], spare_at[j])).collect() } else { vec![] };
        let matched = lsap::general::solve_weighted(&goals[..m], from, &w, &offsets)?;
        debug_assert!(lsap::general::is_certified_weighted(&goals[..m], from, &w, &offsets, &matched, 1e-9));
        let mut goal_of = vec![None; n];
        for (g, &v) in matched.goal.iter().enumerate() {
            #[allow(clippy::cast_possible_truncation)]
            {
                goal_of[v] = Some(g as u32);
            }
        }
        Some(goal_of)
    }

    /// The landing: each vehicle at `last` to a spot above the landing pads
    /// `spots`, least Σ w_i |l_i − s|²; each vehicle's spot.
    pub(super) fn landing(&self, last: &[[f64; 3]], spots: &[[f64; 3]]) -> Option<Vec<usize>> {
        let n = last.len();
        if spots.len() != n {
            return None;
        }
        // Spots as rows, vehicles (weighted) as columns; then inverted.
        let matched = lsap::general::solve_weighted(spots, last, &self.weights(), &[])?;
        let mut spot_of = vec![0; n];
        for (s, &v) in matched.goal.iter().enumerate() {
            spot_of[v] = s;
        }
        Some(spot_of)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn show_with(weight: Option<f64>) -> ir::Show {
        let mut ir = crate::sim::tests::show("");
        ir.assignment.balance_energy = weight;
        ir
    }

    #[test]
    fn the_steady_wind_is_the_energy_passes() {
        let mut show = show_with(Some(1.0));
        for (speed, from) in [(0.0, 0.0), (5.0, 1.0)] {
            show.simulation.disturbances.wind_speed = speed;
            show.simulation.disturbances.wind_from = from;
            let (d, _) = crate::sim::disturbed_conditions(&show.simulation.disturbances);
            let want = crate::sim::wind::Wind::new(d.wind_speed, d.wind_from, ir::Turbulence::None, 1, 0).steady();
            let got = steady_wind(&show);
            assert!((0..3).all(|k| (got[k] - want[k]).abs() < 1e-12), "{got:?} {want:?}");
        }
        assert!((DEFAULT_WIND_MPS - crate::sim::DEFAULT_WIND).abs() < 1e-12);
    }

    #[test]
    fn off_means_none_and_weights_follow_what_was_spent() {
        assert!(Balance::of(&show_with(None), &[[0.0; 3]; 4]).is_none());
        let show = show_with(Some(2.0));
        let mut b = Balance::of(&show, &[[0.0; 3]; 4]).unwrap();
        assert_eq!(b.weights(), vec![1.0; 4], "nothing spent: all alike");
        // Vehicle 2 climbs 10 m, the others hover.
        b.advance(&[[0.0; 3], [0.0; 3], [0.0, 0.0, 10.0], [0.0; 3]]);
        assert!(b.spent()[2] > 0.0 && b.spent()[0] == 0.0, "{:?}", b.spent());
        let w = b.weights();
        assert!(w[2] > 1.0 && w[0] < 1.0 && w[0] == w[1], "{w:?}");
    }

    #[test]
    fn a_tired_vehicle_gets_the_short_move() {
        // Two vehicles, two goals: the least squared distance gives vehicle
        // 0 the goal above it; the balance (vehicle 0 has climbed) sends the
        // rested vehicle 1 up instead.
        let show = show_with(Some(1.0));
        let mut b = Balance::of(&show, &[[0.0, 0.0, 0.0], [4.0, 0.0, 0.0]]).unwrap();
        b.advance(&[[0.0, 0.0, 10.0], [4.0, 0.0, 0.0]]);
        b.advance(&[[0.0, 0.0, 10.0], [4.0, 0.0, 0.0]]);
        let from = [[0.0, 0.0, 10.0], [4.0, 0.0, 0.0]];
        let goals = [[4.0, 0.0, 3.0], [0.0, 0.0, 14.0]];
        let d = lsap::solve(&goals, &from).unwrap();
        assert_eq!(d.goal, vec![1, 0], "distance: vehicle 0 takes the goal above it");
        let got = b.hand_over(&goals, &from, &from).unwrap();
        assert_eq!(got, vec![Some(1), Some(0)], "the rested vehicle 1 flies up");
    }

    #[test]
    fn weight_zero_is_the_least_squared_distance() {
        let show = show_with(Some(0.0));
        let a = lsap::tests::points(30, 1, 20.0);
        let g = lsap::tests::points(30, 2, 20.0);
        let mut b = Balance::of(&show, &a).unwrap();
        let moved: Vec<[f64; 3]> = a.iter().enumerate().map(|(i, p)| [p[0], p[1], p[2] + f64::from(i as u8)]).collect();
        b.advance(&moved);
        assert!(b.weights().iter().all(|&w| w == 1.0));
        let got = b.hand_over(&g, &moved, &moved).unwrap();
        let d = lsap::solve(&g, &moved).unwrap();
        let cost = |goal_of: &[Option<u32>]| -> f64 {
            goal_of.iter().enumerate().map(|(j, gi)| dist2(moved[j], g[gi.unwrap() as usize])).sum()
        };
        assert!((cost(&got) - d.cost).abs() <= 1e-9 * d.cost);
    }
}
