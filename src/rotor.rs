//! The rotor power of a multicopter from momentum theory, and the
//! electrical power it draws.
//!
//! With ρ the air's density, A the rotors' total disc area, m the mass and
//! g gravity, for a vehicle at airspeed **v** (ground velocity minus wind)
//! accelerating at **a**:
//!
//! - thrust **T** = m(**a** + g **ẑ**) + **D**, the drag
//!   **D** = ½ρ C_D S |**v**| **v** (C_D S the drag area), T = |**T**|;
//! - hover induced velocity v_h = √(T / (2ρA)); the induced velocity v_i
//!   solves Glauert's momentum equation v_i = v_h² / √(V_∥² + (V_⊥ + v_i)²),
//!   V_⊥ the airspeed's part along the thrust (into the discs, climbing
//!   through them) and V_∥ its part across: v_i = v_h in hover, smaller at
//!   speed and in a climb;
//! - induced power P_i = κ T v_i (κ = [`INDUCED_FACTOR`], non-uniform
//!   inflow and tip losses); in hover T^{3/2}/√(2ρA) times κ;
//! - profile power P_0 = P_0h (1 + 4.65 μ²), μ = V_∥ / (ΩR) the advance
//!   ratio, P_0h = (σ C_d0 / 8) ρ A (ΩR)³ the blades' drag in hover, and
//!   the tip speed ΩR = √(T_h / (ρ A C_T)) from the hover thrust T_h = mg;
//! - the work on the vehicle P_w = **T** · **v**: climb (m g v_z), the
//!   kinetic energy gained (m **a** · **v**) and the parasitic drag
//!   (½ ρ C_D S |**v**|³), never below 0 (rotors do not give energy back:
//!   a descent or a deceleration draws at least the induced and profile
//!   power);
//! - shaft power P = P_i + P_0 + P_w; electrical power P / η + P_avionics.
//!
//! A descent (V_⊥ < 0) is taken as level flight in the momentum equation:
//! a rotor descending into its own wake (the vortex ring state) is where
//! momentum theory fails, and a level-flight figure does not promise the
//! saving a windmilling rotor would give.

use crate::ir;

/// Air density at sea level, ISA, kg/m³.
pub const RHO: f64 = 1.225;
/// Gravity, m/s².
pub const G: f64 = 9.806_65;
/// Induced power factor κ: a real rotor's induced power over the ideal.
pub const INDUCED_FACTOR: f64 = 1.15;
/// Rotor solidity σ (blade area over disc area) of a two-bladed
/// propeller.
pub const SOLIDITY: f64 = 0.1;
/// Mean profile drag coefficient C_d0 of small propellers (low Reynolds
/// number).
pub const PROFILE_DRAG: f64 = 0.02;
/// Hover thrust coefficient C_T = T / (ρ A (ΩR)²) of small propellers.
pub const THRUST_COEFFICIENT: f64 = 0.01;
/// The advance ratio's weight in the profile power, 1 + K μ².
pub const PROFILE_GROWTH: f64 = 4.65;
/// Iterations of the induced velocity's Newton solve (converged to the
/// last bits from the hover value long before).
const NEWTON_STEPS: usize = 12;

/// One vehicle type's model: its constants, once.
#[derive(Clone, Debug, PartialEq)]
pub struct Model {
    /// Mass, kg.
    pub mass: f64,
    /// Total disc area A, m².
    pub disc_area: f64,
    /// Drag area C_D S, m².
    pub drag_area: f64,
    /// Hover profile power P_0h, W.
    pub hover_profile: f64,
    /// Tip speed ΩR, m/s.
    pub tip_speed: f64,
    /// Drive efficiency η.
    pub efficiency: f64,
    /// Avionics and lights, W.
    pub avionics: f64,
}

/// The parts of one instant's power, W.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Power {
    /// Induced, κ T v_i.
    pub induced: f64,
    /// Profile, P_0h (1 + 4.65 μ²).
    pub profile: f64,
    /// Work on the vehicle, max(**T**·**v**, 0): climb, kinetic energy,
    /// parasitic drag.
    pub work: f64,
    /// The parasitic drag's share of `work` (½ ρ C_D S |v|³), for the
    /// breakdown.
    pub parasitic: f64,
    /// Electrical: (induced + profile + work) / η + avionics.
    pub electrical: f64,
}

impl Model {
    /// The model of `v` (its battery's figures, written or derived).
    #[must_use]
    pub fn of(v: &ir::Vehicle) -> Model {
        let b = v.battery();
        let disc_area = f64::from(b.rotors.max(1)) * std::f64::consts::PI * b.rotor_radius * b.rotor_radius;
        let weight = v.mass * G;
        let tip_speed = (weight / (RHO * disc_area * THRUST_COEFFICIENT)).sqrt();
        let hover_profile = SOLIDITY * PROFILE_DRAG / 8.0 * RHO * disc_area * tip_speed.powi(3);
        Model {
            mass: v.mass,
            disc_area,
            drag_area: b.drag_area,
            hover_profile,
            tip_speed,
            efficiency: b.efficiency,
            avionics: b.avionics_power,
        }
    }

    /// The ideal hover induced power T^{3/2}/√(2ρA) at thrust m g, W
    /// (without κ).
    #[must_use]
    pub fn ideal_hover(&self) -> f64 {
        let t = self.mass * G;
        t * (t / (2.0 * RHO * self.disc_area)).sqrt()
    }

    /// The power at airspeed `air` (m/s, world frame, z up) and
    /// acceleration `accel` (m/s²).
    #[must_use]
    pub fn power(&self, air: [f64; 3], accel: [f64; 3]) -> Power {
        let speed2 = air[0] * air[0] + air[1] * air[1] + air[2] * air[2];
        let speed = speed2.sqrt();
        let q = 0.5 * RHO * self.drag_area * speed;
        let thrust: [f64; 3] = std::array::from_fn(|d| {
            let gravity = if d == 2 { G } else { 0.0 };
            self.mass * (accel[d] + gravity) + q * air[d]
        });
        let t = (thrust[0] * thrust[0] + thrust[1] * thrust[1] + thrust[2] * thrust[2]).sqrt();
        // The discs' axis: along the thrust (up when there is none).
        let axis = if t > 1e-12 { thrust.map(|x| x / t) } else { [0.0, 0.0, 1.0] };
        let along = air[0] * axis[0] + air[1] * axis[1] + air[2] * axis[2];
        let across = (speed2 - along * along).max(0.0).sqrt();
        let v_h2 = t / (2.0 * RHO * self.disc_area);
        let v_i = induced_velocity(v_h2, across, along.max(0.0));
        let induced = INDUCED_FACTOR * t * v_i;
        let mu = across / self.tip_speed;
        let profile = self.hover_profile * (1.0 + PROFILE_GROWTH * mu * mu);
        let work = (thrust[0] * air[0] + thrust[1] * air[1] + thrust[2] * air[2]).max(0.0);
        let parasitic = q * speed2;
        let electrical = (induced + profile + work) / self.efficiency + self.avionics;
        Power { induced, profile, work, parasitic, electrical }
    }
}

/// The induced velocity v_i ≥ 0 solving v_i √(V_∥² + (V_⊥ + v_i)²) = v_h²
/// (V_⊥ ≥ 0): Newton's method from v_h, on a function increasing and
/// convex in v_i, so every step stays above the root and the iterates
/// fall to it.
#[must_use]
pub fn induced_velocity(v_h2: f64, across: f64, along: f64) -> f64 {
    if v_h2 <= 0.0 {
        return 0.0;
    }
    let mut v = v_h2.sqrt();
    for _ in 0..NEWTON_STEPS {
        let w = along + v;
        let r = (across * across + w * w).sqrt();
        let f = v * r - v_h2;
        let df = r + v * w / r.max(1e-300);
        if df <= 0.0 {
            break;
        }
        let next = (v - f / df).max(0.0);
        if next == v {
            break;
        }
        v = next;
    }
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    fn quad(mass: f64, radius: f64) -> Model {
        let disc_area = 4.0 * std::f64::consts::PI * radius * radius;
        let tip_speed = (mass * G / (RHO * disc_area * THRUST_COEFFICIENT)).sqrt();
        Model {
            mass,
            disc_area,
            drag_area: 0.02,
            hover_profile: SOLIDITY * PROFILE_DRAG / 8.0 * RHO * disc_area * tip_speed.powi(3),
            tip_speed,
            efficiency: 0.7,
            avionics: 5.0,
        }
    }

    #[test]
    fn hover_is_momentum_theory() {
        // 1 kg on four 0.1 m rotors: T = 9.80665 N, A = 0.04π m².
        let m = quad(1.0, 0.1);
        let t: f64 = 9.806_65;
        let a = 0.04 * std::f64::consts::PI;
        let ideal = t.powf(1.5) / (2.0 * 1.225 * a).sqrt();
        assert!((m.ideal_hover() - ideal).abs() < 1e-9, "{}", m.ideal_hover());
        let p = m.power([0.0; 3], [0.0; 3]);
        assert!((p.induced - 1.15 * ideal).abs() < 1e-9);
        assert_eq!(p.work, 0.0);
        assert!((p.electrical - ((p.induced + p.profile) / 0.7 + 5.0)).abs() < 1e-9);
    }

    #[test]
    fn the_induced_velocity_solves_its_equation() {
        for (vh2, across, along) in [(4.0, 0.0, 0.0), (4.0, 5.0, 0.0), (9.0, 3.0, 2.0), (1e-6, 10.0, 0.0)] {
            let v = induced_velocity(vh2, across, along);
            let r = (across * across + (along + v) * (along + v)).sqrt();
            assert!((v * r - vh2).abs() < 1e-9 * vh2.max(1.0), "{vh2} {across} {along}: {v}");
        }
        assert!((induced_velocity(4.0, 0.0, 0.0) - 2.0).abs() < 1e-12);
    }

    #[test]
    fn power_grows_with_the_climb_rate() {
        let m = quad(1.1, 0.12);
        let mut last = 0.0;
        for i in 0..=30 {
            let vz = f64::from(i) * 0.1;
            let p = m.power([0.0, 0.0, vz], [0.0; 3]).electrical;
            assert!(p > last, "{vz} m/s: {p} W after {last} W");
            last = p;
        }
    }

    #[test]
    fn power_grows_with_speed_past_the_bucket_and_parasitic_always() {
        let m = quad(1.1, 0.12);
        let p = |v: f64| m.power([v, 0.0, 0.0], [0.0; 3]);
        // The induced power falls with speed (until the drag's share of
        // the thrust grows it again, far beyond a show's speeds), the
        // profile and parasitic rise: the total has a minimum, beyond which
        // it only grows.
        let mut last = p(0.0);
        let mut rising = false;
        // Up to 20 m/s: beyond the drag matching the weight (29.7 m/s
        // here) the discs tilt so far that the airspeed across them falls.
        for i in 1..=200 {
            let v = f64::from(i) * 0.1;
            let x = p(v);
            assert!(v > 10.0 || x.induced < last.induced, "{v} m/s: induced {} after {}", x.induced, last.induced);
            assert!(x.profile > last.profile && x.parasitic > last.parasitic, "{v} m/s");
            if rising {
                assert!(x.electrical > last.electrical, "{i}");
            }
            rising |= x.electrical > last.electrical;
            last = x;
        }
        assert!(rising, "no minimum-power speed below 20 m/s");
        assert!(p(30.0).electrical > p(0.0).electrical);
    }

    #[test]
    fn a_descent_draws_no_less_than_hovering_minus_nothing() {
        let m = quad(1.1, 0.12);
        let hover = m.power([0.0; 3], [0.0; 3]);
        let down = m.power([0.0, 0.0, -2.0], [0.0; 3]);
        // Drag on the way down lowers the thrust a little; no work is
        // credited.
        assert_eq!(down.work, 0.0);
        assert!(down.electrical <= hover.electrical && down.electrical > 0.9 * hover.electrical);
    }
}
