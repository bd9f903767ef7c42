//! The IR: a show with every name resolved, every quantity in SI units
//! (metres, seconds, radians, kilograms), every default filled and the
//! timeline laid out into goal frames. Plain serde data: `--emit ir` writes
//! it as RON and tests replay it into the passes.
//!
//! Coordinates are metres in a right-handed frame, Z up, Z = 0 the ground
//! (X front, Y left, as Skybrush). Times are show time (0 at the first
//! keyframe) unless a field says otherwise.

use serde::{Deserialize, Serialize};

use crate::source::Span;

/// The version of this IR's layout, written into `ir.ron`.
pub const IR_VERSION: u32 = 2;

/// A lowered show.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Show {
    /// Layout version ([`IR_VERSION`]).
    pub ir_version: u32,
    /// The title.
    pub title: String,
    /// The fleet.
    pub fleet: Fleet,
    /// Where the vehicles take off from, one position per vehicle.
    pub launch: Layout,
    /// Where they land, one position per vehicle.
    pub landing: Layout,
    /// Where vehicles not used by a keyframe wait when they park.
    pub park: Layout,
    /// The site: altitudes, geofence, geographic origin.
    pub site: Site,
    /// The viewpoints; the first is the primary one.
    pub viewpoints: Vec<Viewpoint>,
    /// Keyframes and goal frames.
    pub timeline: Timeline,
    /// Goal sampling settings.
    pub sampling: Sampling,
    /// Trajectory optimisation settings.
    pub spline: SplineSettings,
    /// Simulation settings.
    pub simulation: Simulation,
    /// Output settings.
    pub output: OutputSettings,
    /// Source positions that later diagnostics refer to.
    pub spans: ShowSpans,
    /// The soundtrack and its beats, if the show declares them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub music: Option<Music>,
    /// The assignment's settings (the `assignment` block); left out of the
    /// IR's text when they are the default (least squared distance).
    #[serde(default, skip_serializing_if = "AssignSettings::is_default")]
    pub assignment: AssignSettings,
    /// The mesh and SVG files the show uses, read and prepared by
    /// lowering, by the SHA-256 their shapes name (not serialised: an IR
    /// read back has none, and the passes then read the files, checking
    /// the hash).
    #[serde(skip)]
    pub assets: crate::geom::assets::Assets,
}

/// The soundtrack and where its beats are (`music`, `tempo`, `beats`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Music {
    /// The audio file, if the show names one (a tempo alone counts bars
    /// and beats in show time).
    pub file: Option<MusicFile>,
    /// The show time at which the track's time 0 plays, s (may be
    /// negative: the track started before the show).
    pub offset_s: f64,
    /// The beats, if a `tempo` or `beats` statement gives them.
    pub grid: Option<BeatGrid>,
}

/// The audio file of a show's soundtrack, as lowering read it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MusicFile {
    /// The path as resolved (relative to the show's folder).
    pub path: String,
    /// The SHA-256 of its bytes (hex); the bytes are in the asset store.
    pub sha256: String,
    /// The format its bytes are.
    pub format: crate::music::AudioFormat,
    /// The track's length, s.
    pub duration_s: f64,
    /// The `music` statement.
    pub span: Span,
}

/// Where the beats are, in track time.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Beats {
    /// Evenly spaced: `tempo`.
    Tempo {
        /// Beats per second (the show writes beats per minute).
        rate_hz: f64,
        /// Beat 1 of bar 1, s of track time.
        downbeat_s: f64,
    },
    /// Each beat's track time, s, increasing: `beats [...]`.
    List(Vec<f64>),
}

/// The beats and the meter.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BeatGrid {
    /// The beats.
    pub beats: Beats,
    /// Beats per bar (the meter's upper number).
    pub beats_per_bar: u32,
    /// The note value of a beat (the meter's lower number).
    pub beat_unit: u32,
}

impl BeatGrid {
    /// The track time of beat `b` (counted from 1 at the first downbeat,
    /// fractional between beats); `Err(false)` before a list's first beat,
    /// `Err(true)` after its last.
    ///
    /// # Errors
    /// A beat outside a list.
    pub fn beat_time(&self, b: f64) -> Result<f64, bool> {
        match &self.beats {
            Beats::Tempo { rate_hz, downbeat_s } => Ok(downbeat_s + (b - 1.0) / rate_hz),
            Beats::List(list) => {
                #[allow(clippy::cast_precision_loss)]
                let last = list.len() as f64;
                if b < 1.0 - 1e-9 {
                    return Err(false);
                }
                if b > last + 1e-9 {
                    return Err(true);
                }
                let x = (b - 1.0).max(0.0);
                #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
                let i = (x.floor() as usize).min(list.len().saturating_sub(1));
                #[allow(clippy::cast_precision_loss)]
                let frac = x - i as f64;
                match (list.get(i), list.get(i + 1)) {
                    (Some(a), Some(c)) => Ok(a + frac * (c - a)),
                    (Some(a), None) => Ok(*a),
                    _ => Err(true),
                }
            }
        }
    }

    /// The beat that starts bar `n` (bar 1 starts at beat 1).
    #[must_use]
    pub fn bar_beat(&self, n: f64) -> f64 {
        (n - 1.0) * f64::from(self.beats_per_bar) + 1.0
    }
}

/// Spans of the statements later passes point their diagnostics at.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ShowSpans {
    /// The `show` item.
    pub show: Span,
    /// The `fleet` statement.
    pub fleet: Span,
    /// The `launch` statement, if written.
    pub launch: Option<Span>,
    /// The `land` statement, if written.
    pub land: Option<Span>,
    /// The `frames` statement, if written.
    pub frames: Option<Span>,
    /// The vehicle definition.
    pub vehicle: Span,
    /// Where a limit override goes (spans of the text, for suggested
    /// edits).
    #[serde(default)]
    pub vehicle_edit: VehicleEdit,
}

/// The spans a limit override needs: the fleet's vehicle, and the
/// definition's properties as written.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct VehicleEdit {
    /// The vehicle's name after the fleet's `×`.
    pub fleet_path: Span,
    /// That name as written (`show_drone`, `vehicles::show_drone`).
    pub path: String,
    /// The definition's property block, braces included.
    pub body: Span,
    /// Each property the definition writes: its key and the whole
    /// property's span (`max_climb 3 m/s`).
    pub props: Vec<(String, Span)>,
    /// Whether the definition is in the show's own file (else the
    /// standard library or an import, which an override never edits).
    pub local: bool,
}

/// The fleet: how many vehicles, of which type.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Fleet {
    /// How many vehicles.
    pub count: usize,
    /// Their type (every vehicle of a show is of one type).
    pub vehicle: Vehicle,
}

/// How the space a vehicle needs is modelled for separation checks.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum SeparationModel {
    /// The paper's vertical cylinder of radius r and height h: two vehicles
    /// are clear when the horizontal distance is at least 2r + margin or the
    /// vertical distance at least h + margin.
    Cylinder,
    /// An ellipsoid around each vehicle stretched below it for downwash:
    /// clear when (d_xy / (2·horizontal))² + (d_z / (2·vertical))² ≥ 1.
    Ellipsoid {
        /// Horizontal semi-axis, m.
        horizontal: f64,
        /// Vertical semi-axis, m.
        vertical: f64,
    },
}

/// A vehicle type with its limits. All SI.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Vehicle {
    /// Its name in the source.
    pub name: String,
    /// Radius r of its cylinder, m.
    pub radius: f64,
    /// Height h of its cylinder, m.
    pub height: f64,
    /// Maximum speed (norm of the velocity), m/s.
    pub max_speed: f64,
    /// Maximum horizontal speed, m/s (defaults to `max_speed`).
    pub max_horizontal_speed: f64,
    /// Maximum climb rate, m/s.
    pub max_climb: f64,
    /// Maximum descent rate, m/s.
    pub max_descent: f64,
    /// Maximum acceleration (norm), m/s².
    pub max_accel: f64,
    /// Maximum vertical acceleration, m/s² (defaults to `max_accel`).
    pub max_vertical_accel: f64,
    /// Maximum jerk (norm), m/s³; `None`: no limit (the default).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_jerk: Option<f64>,
    /// Minimum centre-to-centre distance, m.
    pub min_separation: f64,
    /// Margin added to the volumes in clearance checks, m.
    pub margin: f64,
    /// The separation model.
    pub separation: SeparationModel,
    /// Mass, kg (simulation).
    pub mass: f64,
    /// Maximum total thrust over weight (simulation).
    pub thrust_to_weight: f64,
    /// Maximum tilt angle, rad (simulation).
    pub max_tilt: f64,
    /// Attitude loop time constant, s (simulation).
    pub attitude_time_constant: f64,
    /// The battery and the rotors, for the energy check; `None`: none of
    /// their properties written, every figure derived from the mass
    /// ([`Battery::for_mass`], through [`Vehicle::battery`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub battery: Option<Battery>,
}

/// What the energy model needs of a vehicle: its battery, its rotors, its
/// drag. All SI.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Battery {
    /// Nominal capacity, J (`battery_capacity`, written in Wh).
    pub capacity: f64,
    /// The share of the nominal capacity a flight may draw
    /// (`battery_usable`).
    pub usable: f64,
    /// The share of the usable energy to be left at landing
    /// (`battery_reserve`).
    pub reserve: f64,
    /// Shaft power over electrical power: motors and their controllers
    /// (`efficiency`).
    pub efficiency: f64,
    /// How many rotors (`rotors`).
    pub rotors: u32,
    /// One rotor's radius, m (`rotor_radius`).
    pub rotor_radius: f64,
    /// The body's drag coefficient times its frontal area, m²
    /// (`drag_area`).
    pub drag_area: f64,
    /// Power drawn besides the rotors (flight controller, radio, lights),
    /// W (`avionics_power`).
    pub avionics_power: f64,
}

impl Battery {
    /// Specific energy of the pack over the vehicle's mass, J/kg: 55 Wh a
    /// kilogram of vehicle (a 1.2 kg quadrotor carries about 68 Wh, a
    /// 3.4 kg one about 195 Wh).
    pub const ENERGY_PER_KG: f64 = 55.0 * 3600.0;
    /// Disc loading, N/m²: weight over total rotor disc area.
    pub const DISC_LOADING: f64 = 70.0;
    /// Drag area of a vehicle of 1 kg, m² (scaled by mass^⅔).
    pub const DRAG_AREA_PER_KG: f64 = 0.02;
    /// Avionics and lights of a vehicle of 1 kg, W (scaled by mass^⅔).
    pub const AVIONICS_PER_KG: f64 = 4.0;

    /// The figures of a vehicle of `mass` kg that writes none: a
    /// quadrotor whose pack holds [`Battery::ENERGY_PER_KG`], 90 % of it
    /// usable, 20 % of that kept in reserve, 70 % efficient drives, rotors
    /// at [`Battery::DISC_LOADING`], drag area and avionics growing as
    /// mass^⅔ (as a surface does).
    #[must_use]
    pub fn for_mass(mass: f64) -> Battery {
        let rotors = 4;
        let area = mass * 9.806_65 / Self::DISC_LOADING;
        let surface = mass.cbrt() * mass.cbrt();
        Battery {
            capacity: Self::ENERGY_PER_KG * mass,
            usable: 0.9,
            reserve: 0.2,
            efficiency: 0.7,
            rotors,
            rotor_radius: (area / (f64::from(rotors) * std::f64::consts::PI)).sqrt(),
            drag_area: Self::DRAG_AREA_PER_KG * surface,
            avionics_power: Self::AVIONICS_PER_KG * surface,
        }
    }
}

impl Vehicle {
    /// The value of a vehicle limit of the table
    /// ([`crate::limits::VEHICLE_LIMITS`]), by its row; `None` for an
    /// optional limit left unset, or a row that is not a vehicle's.
    #[must_use]
    pub fn limit(&self, row: &crate::limits::VehicleLimit) -> Option<f64> {
        match row.name() {
            "max_speed" => Some(self.max_speed),
            "max_horizontal_speed" => Some(self.max_horizontal_speed),
            "max_climb" => Some(self.max_climb),
            "max_descent" => Some(self.max_descent),
            "max_accel" => Some(self.max_accel),
            "max_vertical_accel" => Some(self.max_vertical_accel),
            "max_jerk" => self.max_jerk,
            "min_separation" => Some(self.min_separation),
            _ => None,
        }
    }

    /// Its battery and rotors: as written, or derived from the mass.
    #[must_use]
    pub fn battery(&self) -> Battery {
        self.battery.clone().unwrap_or_else(|| Battery::for_mass(self.mass))
    }
}

/// One position per vehicle.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Layout {
    /// How it was given.
    pub kind: LayoutKind,
    /// The positions, m, vehicle `i` at index `i` (before assignment).
    pub positions: Vec<[f64; 3]>,
}

/// How a layout was written.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum LayoutKind {
    /// `grid(...)`: rows × columns at a spacing.
    Grid {
        /// Rows (along Y).
        rows: usize,
        /// Columns (along X).
        cols: usize,
        /// Spacing along X and Y, m.
        spacing: [f64; 2],
    },
    /// An explicit list of positions.
    Explicit,
    /// The launch positions (landing default).
    Launch,
}

/// A geofence: a convex polygon prism that every vehicle must stay in.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Fence {
    /// The polygon's corners (x, y), m, counter-clockwise.
    pub points: Vec<[f64; 2]>,
    /// Where it is written.
    pub span: Span,
}

/// A geographic origin for outputs that fly on real ground control.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GeoOrigin {
    /// Latitude, degrees.
    pub latitude_deg: f64,
    /// Longitude, degrees.
    pub longitude_deg: f64,
    /// Altitude of Z = 0 above mean sea level, m.
    pub altitude_m: f64,
    /// Heading of the X axis, degrees clockwise from north.
    pub heading_deg: f64,
}

/// The site.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Site {
    /// Lowest altitude in flight (ground phases exempt), m.
    pub min_altitude: f64,
    /// Highest altitude, m.
    pub max_altitude: f64,
    /// Below this altitude, vehicles move only vertically, m.
    pub min_nav_altitude: f64,
    /// Geofences (a vehicle must be inside every one).
    pub geofence: Vec<Fence>,
    /// Geographic origin, if given.
    pub origin: Option<GeoOrigin>,
    /// Keep-out volumes (a vehicle must stay out of every one).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub keep_out: Vec<KeepOut>,
    /// The smallest horizontal distance every vehicle keeps from every
    /// audience (each viewpoint: an area, or the point it stands at), m;
    /// none: no such limit.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub audience_distance: Option<f64>,
    /// Where `audience_distance` is written.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub audience_distance_span: Option<Span>,
}

/// A keep-out volume: a simple polygon's prism, between a floor and a
/// ceiling, that every vehicle must stay out of at every instant.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct KeepOut {
    /// The footprint's corners (x, y), m, in the order written.
    pub points: Vec<[f64; 2]>,
    /// Its floor, m (none: from the ground).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub floor: Option<f64>,
    /// Its ceiling, m (none: without a top).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ceiling: Option<f64>,
    /// Where it is written.
    pub span: Span,
}

/// A viewpoint: where an audience stands, and how much the goals are
/// optimised for it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Viewpoint {
    /// Its name (generated if not given).
    pub name: String,
    /// Where, m.
    pub position: [f64; 3],
    /// The weight ĉ; `None` is ĉ = ∞ (volumetric coverage only).
    pub weight: Option<f64>,
    /// The field of view, rad: the full angle of the view cone around the
    /// line from the viewpoint to the formation's centre, more than 0 and
    /// less than π ([`DEFAULT_FOV`] unless written; an IR of version 1 has
    /// none and reads as the default).
    #[serde(default = "default_fov")]
    pub fov: f64,
    /// Where it is written.
    pub span: Span,
    /// Where its `fov` value is written, if it is.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fov_span: Option<Span>,
    /// The audience area, for a viewpoint written `area …`: `position` is
    /// then its centre (the polygon's centroid at the eye height). `None`
    /// for a point viewpoint (`at …`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub area: Option<Area>,
    /// Its share of the audience (`share S`, more than 0), against the
    /// other viewpoints' that the goals are optimised for; `None` is 1
    /// ([`Viewpoint::share`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub share: Option<f64>,
}

/// An audience area: a polygon of seats on the ground (z = 0), every
/// seat's eye at `eye_height`, the seats on a regular grid of pitch
/// `spacing` clipped to the polygon ([`Area::seats`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Area {
    /// The polygon's corners, m, counter-clockwise, without a repeated
    /// first corner; a rectangle is its 4 corners. A simple polygon (no
    /// two edges cross) of positive area.
    pub corners: Vec<[f64; 2]>,
    /// The eyes' height above the ground, m (more than 0).
    pub eye_height: f64,
    /// The seats' spacing, m (more than 0): one seat per spacing².
    pub spacing: f64,
}

/// An area's eye height when the show gives none: a standing adult's, m.
pub const DEFAULT_EYE_HEIGHT: f64 = 1.7;

/// An area's seat spacing when the show gives neither a spacing nor a
/// density, m: one seat per 4 m², a seat every 2 m each way.
pub const DEFAULT_SEAT_SPACING: f64 = 2.0;

/// The most seats an area may have: the figures look at every seat in
/// every keyframe, each a projection of the frame's points.
pub const MAX_SEATS: usize = 10_000;

impl Area {
    /// The polygon's bounding box: (min x, min y), (max x, max y), m.
    #[must_use]
    pub fn bounds(&self) -> ([f64; 2], [f64; 2]) {
        let mut lo = [f64::INFINITY; 2];
        let mut hi = [f64::NEG_INFINITY; 2];
        for c in &self.corners {
            for k in 0..2 {
                lo[k] = lo[k].min(c[k]);
                hi[k] = hi[k].max(c[k]);
            }
        }
        (lo, hi)
    }

    /// The grid the seats are on: along each axis, as many cells of side
    /// `spacing` as fit across the bounding box (at least one), centred in
    /// it, a grid point at each cell's centre. Returns each axis's first
    /// point and count.
    fn grid(&self) -> [(f64, u64); 2] {
        let (lo, hi) = self.bounds();
        let mut out = [(0.0, 0u64); 2];
        for k in 0..2 {
            let extent = (hi[k] - lo[k]).max(0.0);
            // Cells of side `spacing`, as many as fit (at least one), a
            // seat at each cell's centre, the cells centred in the box.
            #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
            let n = ((extent / self.spacing + 1e-9).floor() as u64).max(1);
            #[allow(clippy::cast_precision_loss)]
            let first = lo[k] + (extent - (n - 1) as f64 * self.spacing) / 2.0;
            out[k] = (first, n);
        }
        out
    }

    /// How many grid points the bounding box holds (the seats are those
    /// of them inside the polygon): an upper bound of the seats, known
    /// before sampling them.
    #[must_use]
    pub fn grid_points(&self) -> u64 {
        let [(_, nx), (_, ny)] = self.grid();
        nx.saturating_mul(ny)
    }

    /// The seats' eyes, m: the grid of [`Area::grid`] (cells of side
    /// `spacing` as many as fit across the bounding box, centred in it, a
    /// seat at each cell's centre) clipped to the polygon (a seat on its
    /// edge counts by the even-odd rule), in rows of increasing y, each of
    /// increasing x, at `eye_height`. The same area gives the same seats
    /// on any machine.
    #[must_use]
    pub fn seats(&self) -> Vec<[f64; 3]> {
        let [(x0, nx), (y0, ny)] = self.grid();
        let mut out = vec![];
        for j in 0..ny {
            #[allow(clippy::cast_precision_loss)]
            let y = y0 + j as f64 * self.spacing;
            for i in 0..nx {
                #[allow(clippy::cast_precision_loss)]
                let x = x0 + i as f64 * self.spacing;
                if inside(&self.corners, [x, y]) {
                    out.push([x, y, self.eye_height]);
                }
            }
        }
        out
    }

    /// The polygon's area, m² (positive counter-clockwise).
    #[must_use]
    pub fn signed_area(&self) -> f64 {
        shoelace(&self.corners)
    }

    /// The polygon's centroid at the eye height, m: the area's centre.
    #[must_use]
    pub fn centre(&self) -> [f64; 3] {
        let c = &self.corners;
        let a = shoelace(c);
        let (mut cx, mut cy) = (0.0, 0.0);
        for (i, p) in c.iter().enumerate() {
            let q = c[(i + 1) % c.len()];
            let cross = p[0] * q[1] - q[0] * p[1];
            cx += (p[0] + q[0]) * cross;
            cy += (p[1] + q[1]) * cross;
        }
        if a.abs() < 1e-12 {
            #[allow(clippy::cast_precision_loss)]
            let n = c.len().max(1) as f64;
            let s = c.iter().fold([0.0, 0.0], |s, p| [s[0] + p[0], s[1] + p[1]]);
            return [s[0] / n, s[1] / n, self.eye_height];
        }
        [cx / (6.0 * a), cy / (6.0 * a), self.eye_height]
    }
}

/// The polygon's signed area (the shoelace formula), m².
fn shoelace(c: &[[f64; 2]]) -> f64 {
    let mut s = 0.0;
    for (i, p) in c.iter().enumerate() {
        let q = c[(i + 1) % c.len()];
        s += p[0] * q[1] - q[0] * p[1];
    }
    s / 2.0
}

/// Whether `p` is inside the polygon `c` (even-odd rule: a ray to +x
/// crosses its edges an odd number of times).
#[must_use]
pub fn inside(c: &[[f64; 2]], p: [f64; 2]) -> bool {
    let mut odd = false;
    for (i, a) in c.iter().enumerate() {
        let b = c[(i + 1) % c.len()];
        if (a[1] > p[1]) != (b[1] > p[1]) {
            let x = a[0] + (p[1] - a[1]) / (b[1] - a[1]) * (b[0] - a[0]);
            if p[0] < x {
                odd = !odd;
            }
        }
    }
    odd
}

impl Viewpoint {
    /// Where its audience is on the ground, (x, y) corners: an area's
    /// polygon, or the point a point viewpoint stands at. The site's
    /// `audience_distance` is kept from it.
    #[must_use]
    pub fn footprint(&self) -> Vec<[f64; 2]> {
        match &self.area {
            Some(a) => a.corners.clone(),
            None => vec![[self.position[0], self.position[1]]],
        }
    }

    /// Its share of the audience: as written, 1 unless written.
    #[must_use]
    pub fn share(&self) -> f64 {
        self.share.unwrap_or(1.0)
    }

    /// Whether the goals are optimised for it: it has a finite weight ĉ
    /// below [`WEIGHT_AS_INF`].
    #[must_use]
    pub fn optimised(&self) -> bool {
        self.weight.is_some_and(|w| w < WEIGHT_AS_INF)
    }
}

/// The weight ĉ from which a viewpoint's goals are its volumetric goals,
/// as for `inf`: its anchor then holds every goal within 10⁻¹² of the way
/// to the optimum, and larger weights overflow the update's sums (a
/// weight of 1e308 gave goals that were not numbers).
pub const WEIGHT_AS_INF: f64 = 1e12;

/// A viewpoint's field of view when the show gives none: 60°, rad.
pub const DEFAULT_FOV: f64 = std::f64::consts::FRAC_PI_3;

fn default_fov() -> f64 {
    DEFAULT_FOV
}

/// An RGB colour, each channel 0-1: its own type ([`crate::math::Rgb`]),
/// written as a plain array.
pub use crate::math::Rgb;

/// A shape, fully evaluated: primitives in their local frame under
/// transforms. Flat shapes lie in the local X-Z plane (upright, facing the
/// Y axis), which is how a logo is shown in the sky.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Shape {
    /// A ball centred at the origin.
    Sphere {
        /// Radius, m.
        radius: f64,
    },
    /// A thick spherical shell centred at the origin: solid between the
    /// two radii, hollow inside the inner one.
    Shell {
        /// Outer radius, m.
        outer: f64,
        /// Inner radius (of the hollow), m; 0 is a ball, less than `outer`.
        inner: f64,
    },
    /// A box centred at the origin.
    Box {
        /// Sizes along X, Y, Z, m.
        size: [f64; 3],
    },
    /// A cylinder along Z, centred at the origin.
    Cylinder {
        /// Radius, m.
        radius: f64,
        /// Height, m.
        height: f64,
    },
    /// A segment with a radius.
    Capsule {
        /// One end, m.
        from: [f64; 3],
        /// The other end, m.
        to: [f64; 3],
        /// Radius, m.
        radius: f64,
    },
    /// A torus around Z, centred at the origin.
    Torus {
        /// Distance from the centre to the tube's centre, m.
        major: f64,
        /// Tube radius, m.
        minor: f64,
    },
    /// A cone along Z, base at z = -height/2, apex at +height/2.
    Cone {
        /// Base radius, m.
        radius: f64,
        /// Height, m.
        height: f64,
    },
    /// A point (zero volume).
    Point,
    /// A line segment (zero volume).
    Line {
        /// One end, m.
        from: [f64; 3],
        /// The other end, m.
        to: [f64; 3],
    },
    /// A flat rectangle in the X-Z plane, centred.
    Rect {
        /// Width (X) and height (Z), m.
        size: [f64; 2],
    },
    /// A flat disc in the X-Z plane, centred.
    Disc {
        /// Radius, m.
        radius: f64,
    },
    /// A flat polygon in the X-Z plane (points are (x, z)).
    Polygon {
        /// Corners, m.
        points: Vec<[f64; 2]>,
    },
    /// Text in the built-in font, in the X-Z plane, centred.
    Text {
        /// The text.
        text: String,
        /// Height of a capital letter, m.
        size: f64,
    },
    /// Filled paths of an SVG file, in the X-Z plane, centred, scaled so
    /// that the drawing is `height` tall.
    Svg {
        /// The file, as resolved.
        path: String,
        /// SHA-256 of its bytes.
        sha256: String,
        /// Height of the drawing, m.
        height: f64,
    },
    /// A closed triangle mesh from a file, sampled as a solid, scaled so
    /// that its largest extent is `size` (or as is, if `None`).
    Mesh {
        /// The file, as resolved.
        path: String,
        /// Its format.
        format: MeshFormat,
        /// SHA-256 of its bytes.
        sha256: String,
        /// Largest extent, m, or the file's own units (metres) if `None`.
        size: Option<f64>,
        /// Whether to centre the mesh's bounding box at the origin.
        centre: bool,
    },
    /// The union of shapes.
    Union(Vec<Shape>),
    /// A shape moved by `offset`.
    Translate {
        /// Offset, m.
        offset: [f64; 3],
        /// The shape.
        shape: Box<Shape>,
    },
    /// A shape rotated about the origin: first about X, then Y, then Z.
    Rotate {
        /// Angles about X, Y, Z, rad.
        angles: [f64; 3],
        /// The shape.
        shape: Box<Shape>,
    },
    /// A shape scaled about the origin.
    Scale {
        /// Factors along X, Y, Z.
        factors: [f64; 3],
        /// The shape.
        shape: Box<Shape>,
    },
    /// A shape lit in a colour (inner colours win).
    Colour {
        /// The colour.
        rgb: Rgb,
        /// The shape.
        shape: Box<Shape>,
    },
    /// A shape drawn with lights off.
    Dark(Box<Shape>),
}

impl Shape {
    /// Whether `self` and `other` are the same shape but for their colour
    /// values: the same tree of primitives, transforms, colour nodes and
    /// darkness with the same numbers, each colour node against a colour
    /// node whatever its RGB. The passes decide by this where they compare
    /// shapes, so that recolouring a show never moves a drone.
    #[must_use]
    pub fn same_but_colours(&self, other: &Shape) -> bool {
        match (self, other) {
            (Shape::Colour { shape: a, .. }, Shape::Colour { shape: b, .. }) | (Shape::Dark(a), Shape::Dark(b)) => {
                a.same_but_colours(b)
            }
            (Shape::Union(a), Shape::Union(b)) => {
                a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.same_but_colours(y))
            }
            (Shape::Translate { offset: p, shape: a }, Shape::Translate { offset: q, shape: b })
            | (Shape::Rotate { angles: p, shape: a }, Shape::Rotate { angles: q, shape: b })
            | (Shape::Scale { factors: p, shape: a }, Shape::Scale { factors: q, shape: b }) => {
                p == q && a.same_but_colours(b)
            }
            // Primitives and files carry no colour; a wrapper against
            // anything else differs.
            _ => self == other,
        }
    }

    /// An upper bound of the distance from the origin of any point of the
    /// shape, m (NaN when a number in it is not finite). Flat shapes and
    /// files are bounded by their size (text by its length in capitals, a
    /// mesh that keeps its own coordinates is taken at its size).
    #[must_use]
    pub fn reach(&self) -> f64 {
        let n3 = |v: &[f64; 3]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        match self {
            Shape::Sphere { radius } | Shape::Disc { radius } => *radius,
            Shape::Shell { outer, .. } => *outer,
            Shape::Box { size } => n3(size) / 2.0,
            Shape::Cylinder { radius, height } | Shape::Cone { radius, height } => radius.hypot(height / 2.0),
            Shape::Capsule { from, to, radius } => n3(from).max(n3(to)) + radius,
            Shape::Torus { major, minor } => major + minor,
            Shape::Point => 0.0,
            Shape::Line { from, to } => n3(from).max(n3(to)),
            Shape::Rect { size } => size[0].hypot(size[1]) / 2.0,
            Shape::Polygon { points } => points.iter().map(|p| p[0].hypot(p[1])).fold(0.0, f64::max),
            #[allow(clippy::cast_precision_loss)]
            Shape::Text { text, size } => size * (text.chars().count() as f64 + 1.0),
            Shape::Svg { height, .. } => height * 10.0,
            Shape::Mesh { size, .. } => size.unwrap_or(0.0),
            Shape::Union(parts) => {
                parts.iter().map(Shape::reach).fold(0.0, |a, b| if b.is_nan() { b } else { a.max(b) })
            }
            Shape::Translate { offset, shape } => n3(offset) + shape.reach(),
            Shape::Rotate { shape, .. } | Shape::Colour { shape, .. } => shape.reach(),
            Shape::Scale { factors, shape } => factors.iter().fold(0.0_f64, |a, f| a.max(f.abs())) * shape.reach(),
            Shape::Dark(shape) => shape.reach(),
        }
    }
}

/// A mesh file's format.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum MeshFormat {
    /// Wavefront OBJ.
    Obj,
    /// STL, ASCII or binary.
    Stl,
    /// PLY, ASCII or binary.
    Ply,
}

/// A shape placed in a keyframe under a name, so that it can be followed
/// from one keyframe to the next.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Actor {
    /// Its label, its `let` name, or `#k` for the k-th unnamed placement.
    pub name: String,
    /// The shape, in world coordinates.
    pub shape: Shape,
    /// Where it is placed.
    pub span: Span,
}

impl Actor {
    /// Whether `self` and `other` are the same actor (name, placement and
    /// shape) but for their colour values ([`Shape::same_but_colours`]).
    #[must_use]
    pub fn same_but_colours(&self, other: &Actor) -> bool {
        self.name == other.name && self.span == other.span && self.shape.same_but_colours(&other.shape)
    }
}

/// Whether two lists of actors are the same but for their colour values
/// ([`Actor::same_but_colours`]).
#[must_use]
pub fn same_actors_but_colours(a: &[Actor], b: &[Actor]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.same_but_colours(y))
}

/// What a goal frame shows.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Scene {
    /// These actors, each evaluated at this frame's time.
    Actors(Vec<Actor>),
    /// A morph between two keyframes whose shapes do not correspond: the
    /// goals of `from` move toward those of `to` by `alpha` (0 to 1).
    Morph {
        /// The earlier keyframe's actors.
        from: Vec<Actor>,
        /// The later keyframe's actors.
        to: Vec<Actor>,
        /// Progress, 0 to 1, eased.
        alpha: f64,
    },
}

/// How the move into a keyframe is timed.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Ease {
    /// Constant rate.
    #[default]
    Linear,
    /// Slow start.
    In,
    /// Slow end.
    Out,
    /// Slow start and end (smoothstep).
    InOut,
}

impl Ease {
    /// Progress at fraction `t` of the move.
    #[must_use]
    pub fn apply(self, t: f64) -> f64 {
        let t = t.clamp(0.0, 1.0);
        match self {
            Ease::Linear => t,
            Ease::In => t * t,
            Ease::Out => t * (2.0 - t),
            Ease::InOut => t * t * (3.0 - 2.0 * t),
        }
    }
}

/// What vehicles not drawing a keyframe do.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Spare {
    /// Fly to the park layout and wait there, lights off.
    #[default]
    Park,
    /// Stay with the formation, lights off.
    Dark,
}

/// A keyframe, as written (times snapped to the frame grid).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Keyframe {
    /// Its index among the show's keyframes.
    pub index: usize,
    /// Show time, s.
    pub time: f64,
    /// Its name (a cue in the outputs), if any.
    pub name: Option<String>,
    /// How long the formation holds still after `time`, s.
    pub hold: f64,
    /// How the move into it is timed.
    pub ease: Ease,
    /// Whether the move into it is flown with lights off.
    pub dark_transition: bool,
    /// How many vehicles draw it.
    pub vehicles: usize,
    /// The span of its `using` value, if written (where a suggested count
    /// goes).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub using_span: Option<Span>,
    /// What the others do.
    pub spare: Spare,
    /// What it shows.
    pub actors: Vec<Actor>,
    /// The keyframe's head (`at 5 s`): what diagnostics point at.
    pub span: Span,
    /// 1-based source line of the head.
    pub line: usize,
}

impl Keyframe {
    /// Progress (0 to 1, eased) at show time `t` of the move from this
    /// keyframe (after its hold) to `next`: how far a blended or morphed
    /// frame of the move is.
    #[must_use]
    pub fn move_alpha(&self, next: &Keyframe, t: f64) -> f64 {
        let hold_end = self.time + self.hold;
        next.ease.apply((t - hold_end) / (next.time - hold_end))
    }

    /// How diagnostics name it: `` `name` (line 14) ``, or `the keyframe at
    /// line 14` when unnamed.
    #[must_use]
    pub fn label(&self) -> String {
        self.name
            .as_ref()
            .map_or_else(|| format!("the keyframe at line {}", self.line), |n| format!("`{n}` (line {})", self.line))
    }
}

/// A goal frame: one instant of the show on the regular frame grid.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Frame {
    /// Its index.
    pub index: usize,
    /// Show time, s.
    pub time: f64,
    /// The keyframe at or before this frame.
    pub keyframe: usize,
    /// The keyframe this frame moves toward, if it is in a move.
    pub toward: Option<usize>,
    /// Whether the formation is holding still (vehicles at rest).
    pub hold: bool,
    /// Whether lights are off (a dark move).
    pub dark: bool,
    /// How many vehicles draw the frame.
    pub vehicles: usize,
    /// What the others do.
    pub spare: Spare,
    /// What it shows.
    pub scene: Scene,
}

/// The timeline: keyframes and goal frames.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Timeline {
    /// Time between goal frames Δt̃, s.
    pub frame_period: f64,
    /// Keyframes, in time order.
    pub keyframes: Vec<Keyframe>,
    /// Goal frames, every `frame_period` from the first keyframe to the end
    /// of the last one's hold.
    pub frames: Vec<Frame>,
}

impl Timeline {
    /// Show time of the end of the last keyframe (its hold included), s.
    #[must_use]
    pub fn end(&self) -> f64 {
        self.keyframes.last().map_or(0.0, |k| k.time + k.hold)
    }
}

/// Goal sampling settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sampling {
    /// Points sampled per vehicle in each frame.
    pub points_per_vehicle: usize,
    /// Seed of every random choice (sampling, k-means++ seeding).
    pub seed: u64,
    /// Lloyd iterations at most.
    pub max_iterations: usize,
    /// Relative tolerance on the k-means cost.
    pub tolerance: f64,
}

/// The assignment pass's settings.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct AssignSettings {
    /// `balance energy`: match vehicles to goals by the energy each move
    /// costs, weighted toward the vehicles that have spent the most, with
    /// this weight λ (`balance_weight`, dimensionless, 0 to 10). `None`:
    /// least total squared distance, the paper's objective.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub balance_energy: Option<f64>,
}

impl AssignSettings {
    /// The default weight λ of `balance energy`.
    pub const DEFAULT_WEIGHT: f64 = 1.0;
    /// The largest fleet `balance energy` takes: its matchings hold a
    /// cost per pair (N² numbers, 32 MB at this size).
    pub const MAX_FLEET: usize = 2000;

    /// Whether these are the defaults (nothing written in the IR).
    #[must_use]
    pub fn is_default(&self) -> bool {
        *self == AssignSettings::default()
    }
}

/// Trajectory optimisation settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SplineSettings {
    /// Speed samples per segment (the paper's k).
    pub speed_samples: usize,
}

/// The controller gains of the paper's eq. (13)-(14).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Gains {
    /// K_atp, 1/s.
    pub along_p: f64,
    /// K_atd.
    pub along_d: f64,
    /// K_ctp, 1/s.
    pub cross_p: f64,
    /// K_ctd.
    pub cross_d: f64,
    /// K_ff, s.
    pub feed_forward: f64,
    /// How far ahead x_j is taken, s.
    pub lookahead: f64,
}

impl Default for Gains {
    /// The defaults (the book's simulation chapter says how they were
    /// chosen).
    fn default() -> Gains {
        Gains { along_p: 3.0, along_d: 0.5, cross_p: 3.0, cross_d: 0.2, feed_forward: 0.1, lookahead: 0.0 }
    }
}

/// How strong the turbulence is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Turbulence {
    /// None.
    None,
    /// Light (MIL-F-8785C).
    Light,
    /// Moderate.
    Moderate,
    /// Severe.
    Severe,
}

/// What a failing vehicle does.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum FailureMode {
    /// It stops following its trajectory and hovers in place.
    Hover,
    /// It drops out of the show (falls, lands, or is switched off).
    Drop,
}

/// A vehicle failure in the disturbed simulation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Failure {
    /// Which vehicle.
    pub vehicle: usize,
    /// Flight time, s.
    pub at: f64,
    /// What it does.
    pub mode: FailureMode,
}

/// Disturbances of the disturbed simulation run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Disturbances {
    /// Steady wind speed, m/s.
    pub wind_speed: f64,
    /// Direction the wind blows from, rad, counter-clockwise from +X.
    pub wind_from: f64,
    /// Turbulence (Dryden).
    pub turbulence: Turbulence,
    /// Standard deviation of position sensing noise, m.
    pub position_noise: f64,
    /// Failures.
    pub failures: Vec<Failure>,
}

impl Disturbances {
    /// No disturbance at all (the nominal run).
    #[must_use]
    pub fn none() -> Disturbances {
        Disturbances {
            wind_speed: 0.0,
            wind_from: 0.0,
            turbulence: Turbulence::None,
            position_noise: 0.0,
            failures: vec![],
        }
    }
}

/// Pass/fail thresholds of the simulation; `None` leaves the default to
/// the simulation pass (which derives it from the fleet's margins).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SimThresholds {
    /// Largest p99 tracking error allowed, m.
    pub max_tracking_p99: Option<f64>,
    /// Largest p99 synchrony error allowed, m.
    pub max_synchrony_p99: Option<f64>,
}

/// Simulation settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Simulation {
    /// Integration step of the vehicles' dynamics and own loops, s.
    pub step: f64,
    /// Rate of the trajectory-following controller and the avoidance, Hz.
    pub control_rate: f64,
    /// Time horizon of the avoidance, s.
    pub horizon: f64,
    /// Controller gains.
    pub gains: Gains,
    /// Seed of the disturbances.
    pub seed: u64,
    /// Disturbances of the disturbed run.
    pub disturbances: Disturbances,
    /// Thresholds.
    pub thresholds: SimThresholds,
}

impl Default for Simulation {
    /// The defaults of a show that sets none.
    fn default() -> Simulation {
        Simulation {
            step: 0.01,
            control_rate: 20.0,
            horizon: 2.0,
            gains: Gains::default(),
            seed: 1,
            disturbances: Disturbances::none(),
            thresholds: SimThresholds { max_tracking_p99: None, max_synchrony_p99: None },
        }
    }
}

/// Output settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct OutputSettings {
    /// Rate of the sampled trajectory tables, Hz.
    pub table_rate: f64,
}
