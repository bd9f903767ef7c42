//! `preview.html`: the show played in 3-D in any browser, offline. The page
//! is one file: the player (`player.html`, `player.css`, `player.js`, our
//! own small WebGL2 renderer, included whole) and the show's data, a
//! small JSON block ([`Scene`]'s names, keyframes, viewpoints, site and
//! findings) and every vehicle's exact trajectory and lights in a compact
//! binary block, base64 in a `<script type="application/octet-stream">`.
//!
//! The binary layout (version 1; every integer a LEB128 varint, a signed
//! one zigzagged first): the magic `SHPV`, the version, the vehicle
//! count; then per vehicle its piece count, its start time (signed, in
//! [`TIME_UNIT`]s) and start point (three signed, in [`LENGTH_UNIT`]s,
//! world coordinates), then each piece: `dt << 1 | still` (its duration in
//! time units; a still piece holds the previous point and has nothing
//! more), else its three further Bézier control points, each axis as the
//! difference from the point before it (so c1 − start, c2 − c1, end − c2);
//! then its light keys: their count, and per key `dframes << 1 | fade` (in
//! 1/50 s from the previous key, Skybrush's light clock) and the colour's
//! three bytes. Points and times are rounded to their units before the
//! differences are taken, so the error never accumulates: a decoded
//! control point is within half a millimetre of the exact one, a time
//! within 50 µs. [`decode`] reads it back (for the tests and tools).

use base64::Engine as _;
use serde::Serialize;

use crate::assign::Plan;
use crate::ir;
use crate::skyc::lights::varint;
use crate::spline::Splines;
use crate::spline::bezier::Piece;
use crate::verify::fleet::{Check, Violation};

/// The page's markup, with `/*@CSS@*/`, `/*@JS@*/`, `@META@` and `@DATA@`
/// where the style, the script and the data go.
const PAGE: &str = include_str!("player.html");
/// The player's style.
const CSS: &str = include_str!("player.css");
/// The player: decoding, the WebGL2 renderer, the controls, the API.
const JS: &str = include_str!("player.js");
/// The soundtrack's script, in a page with music only (so that a page
/// without is the same bytes as before there was music).
const AUDIO_JS: &str = include_str!("audio.js");

/// The quantum of every coordinate in the data, m (1 mm).
pub const LENGTH_UNIT: f64 = 1e-3;
/// The quantum of every time in the data, s (0.1 ms).
pub const TIME_UNIT: f64 = 1e-4;
/// The light keys' clock, frames a second (Skybrush's byte code's).
pub const LIGHT_FPS: f64 = crate::skyc::lights::FPS;
/// The data layout's version.
pub const VERSION: u64 = 1;

/// One vehicle as the page plays it.
#[derive(Clone, Debug, PartialEq)]
pub struct Vehicle {
    /// Its name (as the `.skyc` names it).
    pub name: String,
    /// Its trajectory, in flight time, contiguous.
    pub pieces: Vec<Piece>,
    /// Its light program as keys: (flight time s, colour, whether it fades
    /// from the previous key to this one, ending at that time; else it is
    /// set then).
    pub lights: Vec<(f64, [u8; 3], bool)>,
}

/// The vehicles as the page carries them: their names and the binary
/// block of their trajectories and lights (the layout in the module's
/// doc), with the box and the time span of their flight. Made one vehicle
/// at a time ([`Fleet::of`]), so that a large fleet's pieces are never all
/// held at once: a vehicle's pieces (112 bytes each) are encoded in a few
/// bytes and dropped before the next vehicle's are made.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Fleet {
    /// The vehicles' names, in order.
    pub names: Vec<String>,
    /// The binary block.
    pub data: Vec<u8>,
    /// The box of every piece's start and end point.
    pub bounds: [[f64; 3]; 2],
    /// The first piece's start and the last one's end, flight time, s.
    pub span: [f64; 2],
}

impl Fleet {
    /// The fleet of `count` vehicles, each made by `vehicle(i)` and
    /// encoded before the next is made.
    pub fn of(count: usize, mut vehicle: impl FnMut(usize) -> Vehicle) -> Fleet {
        let mut e = Encoder::new(count);
        let mut names = Vec::with_capacity(count);
        for i in 0..count {
            let v = vehicle(i);
            e.push(&v);
            names.push(v.name);
        }
        let (data, bounds, span) = e.finish();
        Fleet { names, data, bounds, span }
    }
}

/// A keyframe (or a cue) on the timeline.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Mark {
    /// Its name (`#N`, its 1-based number, when it has none).
    pub name: String,
    /// Show time, s.
    pub show_t: f64,
    /// Flight time, s.
    pub t: f64,
}

/// An audience viewpoint.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct View {
    /// Its name.
    pub name: String,
    /// Where the audience stands, m.
    pub position: [f64; 3],
    /// The camera's vertical field of view, degrees.
    #[serde(rename = "fovDeg")]
    pub fov_deg: f64,
}

/// A finding of the verification, shown at its instant.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Finding {
    /// The check (`separation`, `speed`, …, as in `report.json`).
    pub kind: String,
    /// The vehicle, or the pair (0-based, in vehicle order).
    pub vehicles: Vec<usize>,
    /// The worst instant, flight time, s.
    pub t: f64,
    /// The stretch beyond the limit, s.
    pub from: f64,
    /// Its end, s.
    pub to: f64,
    /// Where: the vehicle's position at `t`, or the pair's midpoint, m.
    pub position: [f64; 3],
    /// The figure reached.
    pub value: f64,
    /// The limit.
    pub limit: f64,
    /// What it is, in words.
    pub message: String,
}

/// Everything the page shows.
#[derive(Clone, Debug, PartialEq)]
pub struct Scene {
    /// The show's title.
    pub title: String,
    /// The vehicles, in order, as the page carries them.
    pub fleet: Fleet,
    /// The keyframes.
    pub keyframes: Vec<Mark>,
    /// The cues (named keyframes, or a `.skyc` file's cues).
    pub cues: Vec<Mark>,
    /// The audience viewpoints; the first is `cam=audience`.
    pub viewpoints: Vec<View>,
    /// The launch pads (each vehicle's start position).
    pub pads: Vec<[f64; 3]>,
    /// The geofences' corners (x, y).
    pub fences: Vec<Vec<[f64; 2]>>,
    /// The keep-out volumes: footprint corners (x, y), floor and ceiling
    /// (none: the ground, no top).
    pub keep_out: Vec<KeepOutView>,
    /// North as a unit (x, y) direction of the show's frame.
    pub north: [f64; 2],
    /// The flight time of show time 0, s.
    pub show_start: f64,
    /// Whether the trajectories were verified and passed.
    pub verified: bool,
    /// The banner's words (empty when verified).
    pub status: String,
    /// The verification's findings, in time order.
    pub findings: Vec<Finding>,
    /// The soundtrack, played in step with the show, if it has one.
    pub audio: Option<Audio>,
}

/// A soundtrack embedded in the page.
#[derive(Clone, Debug, PartialEq)]
pub struct Audio {
    /// Its file name (without the folder).
    pub name: String,
    /// Its MIME type.
    pub mime: &'static str,
    /// The flight time at which the track's time 0 plays, s.
    pub start: f64,
    /// Its length, s.
    pub duration: f64,
    /// The file's bytes.
    pub bytes: std::sync::Arc<Vec<u8>>,
}

impl Audio {
    /// The show's soundtrack as the page plays it, when the asset store
    /// holds its bytes; `show_start` is the flight time of show time 0.
    #[must_use]
    pub fn of_show(show: &ir::Show, show_start: f64) -> Option<Audio> {
        let m = show.music.as_ref()?;
        let f = m.file.as_ref()?;
        Some(Audio {
            name: std::path::Path::new(&f.path)
                .file_name()
                .map_or_else(|| f.path.clone(), |n| n.to_string_lossy().into_owned()),
            mime: f.format.mime(),
            start: show_start + m.offset_s,
            duration: f.duration_s,
            bytes: show.assets.audio(&f.sha256)?,
        })
    }
}

/// North in the show's frame for a site whose +X has compass heading
/// `heading_deg` (clockwise from north): `(cos h, sin h)`; +Y without an
/// origin.
#[must_use]
pub fn north(origin: Option<&ir::GeoOrigin>) -> [f64; 2] {
    origin.map_or([0.0, 1.0], |o| {
        let h = o.heading_deg.to_radians();
        [h.cos(), h.sin()]
    })
}

/// Position at flight time `t` on contiguous `pieces` (held before the
/// first and after the last).
#[must_use]
pub fn position(pieces: &[Piece], t: f64) -> [f64; 3] {
    let Some(first) = pieces.first() else { return [0.0; 3] };
    if t <= first.t0 {
        return first.ctrl[0];
    }
    let i = pieces.partition_point(|p| p.t1 < t);
    let Some(p) = pieces.get(i) else {
        return pieces.last().map_or([0.0; 3], |p| p.ctrl[3]);
    };
    let u = if p.t1 > p.t0 { ((t - p.t0) / (p.t1 - p.t0)).clamp(0.0, 1.0) } else { 1.0 };
    p.at(u)
}

/// The keys of a Skybrush light program (undecodable: none, drawn dark
/// grey by the page).
fn keys_of(code: &[u8]) -> Vec<(f64, [u8; 3], bool)> {
    crate::skyc::lights::decode(code).map(|d| d.keys).unwrap_or_default()
}

/// A vehicle's light keys from its plan track, through the same byte code
/// `show.skyc` carries.
fn plan_lights(plan: &Plan, i: usize) -> Vec<(f64, [u8; 3], bool)> {
    let Some(track) = plan.tracks.get(i) else { return vec![] };
    let times: Vec<f64> = (0..track.colours.len()).map(|k| plan.time(k)).collect();
    keys_of(&crate::skyc::lights::encode(&times, &track.colours))
}

/// A planned track as straight moves between its frames' positions.
fn plan_pieces(plan: &Plan, i: usize) -> Vec<Piece> {
    let Some(track) = plan.tracks.get(i) else { return vec![] };
    track
        .positions
        .windows(2)
        .enumerate()
        .map(|(k, w)| Piece::line(w[0], w[1], plan.time(k), plan.time(k + 1)))
        .collect()
}

/// The words of a violation.
fn message(v: &Violation, names: &[String]) -> String {
    let who: Vec<&str> = v.vehicles.iter().map(|&i| names.get(i).map_or("?", String::as_str)).collect();
    let unit = match v.check {
        Check::Separation
        | Check::MinAltitude
        | Check::MaxAltitude
        | Check::Geofence
        | Check::KeepOut
        | Check::Audience => " m",
        Check::Clearance => "",
        Check::Speed | Check::HorizontalSpeed | Check::Climb | Check::Descent | Check::NavAltitude => " m/s",
        Check::Acceleration | Check::VerticalAcceleration => " m/s²",
        Check::Jerk => " m/s³",
    };
    let num = |x: f64| if x.is_finite() { format!("{x:.3}{unit}") } else { "a jump".to_string() };
    format!(
        "{} of {}: {} (limit {}) at t = {:.3} s",
        v.check.name().replace('_', " "),
        who.join(" and "),
        num(v.value),
        num(v.limit),
        v.t_s
    )
}

/// The findings of `violations` on the vehicles `names`, the pieces of
/// vehicle `i` by `pieces(i)`.
fn findings<'p>(
    violations: &[Violation],
    names: &[String],
    pieces: impl Fn(usize) -> Option<&'p [Piece]>,
) -> Vec<Finding> {
    violations
        .iter()
        .map(|v| {
            let ps: Vec<[f64; 3]> = v.vehicles.iter().filter_map(|&i| pieces(i)).map(|x| position(x, v.t_s)).collect();
            #[allow(clippy::cast_precision_loss)]
            let n = ps.len().max(1) as f64;
            let position = std::array::from_fn(|k| ps.iter().map(|p| p[k]).sum::<f64>() / n);
            Finding {
                kind: v.check.name().to_string(),
                vehicles: v.vehicles.clone(),
                t: v.t_s,
                from: v.from_s,
                to: v.to_s,
                position,
                value: v.value,
                limit: v.limit,
                message: message(v, names),
            }
        })
        .collect()
}

/// The banner of a show with `n` findings.
fn not_verified(n: usize) -> String {
    format!("not verified: {n} finding{}", if n == 1 { "" } else { "s" })
}

/// Vehicle `i` of a build as the page plays it: its final spline's pieces
/// where the spline stage gave them, else its planned track as straight
/// moves; its lights from its plan track.
#[must_use]
pub fn build_vehicle(plan: &Plan, splines: Option<&Splines>, i: usize) -> Vehicle {
    Vehicle {
        name: crate::skyc::drone_name(i),
        pieces: match splines.and_then(|s| s.vehicles.get(i)) {
            Some(v) => (0..v.spline.segments()).map(|k| v.spline.piece(k)).collect(),
            None => plan_pieces(plan, i),
        },
        lights: plan_lights(plan, i),
    }
}

/// The scene of a build: the final splines (after repair) where the
/// spline stage gave them, else the planned tracks as straight moves
/// ("not verified"); `None` without a plan (the show stopped before its
/// tracks: there is nothing to play).
#[must_use]
pub fn of_build(show: &ir::Show, passes: &crate::compiled::Passes) -> Option<Scene> {
    let plan = passes.plan.as_ref()?;
    let n = plan.tracks.len();
    let splines: Option<&Splines> = passes.splines.as_ref().filter(|s| s.vehicles.len() == n);
    let fleet = Fleet::of(n, |i| build_vehicle(plan, splines, i));
    let start = plan.show_start();
    let keyframes: Vec<Mark> = show
        .timeline
        .keyframes
        .iter()
        .enumerate()
        .map(|(i, k)| Mark {
            name: k.name.clone().unwrap_or_else(|| format!("#{}", i + 1)),
            show_t: k.time,
            t: start + k.time,
        })
        .collect();
    let cues = show
        .timeline
        .keyframes
        .iter()
        .filter_map(|k| k.name.as_ref().map(|n| Mark { name: n.clone(), show_t: k.time, t: start + k.time }))
        .collect();
    let viewpoints = show
        .viewpoints
        .iter()
        .map(|v| View { name: v.name.clone(), position: v.position, fov_deg: v.fov.to_degrees() })
        .collect();
    let violations = passes.verified.as_ref().map(|v| v.verification.violations.as_slice()).unwrap_or_default();
    // The pieces of the vehicles the findings name, made again (the
    // fleet's were dropped as they were encoded).
    let involved: std::collections::BTreeMap<usize, Vec<Piece>> = violations
        .iter()
        .flat_map(|v| v.vehicles.iter().copied())
        .filter(|&i| i < n)
        .collect::<std::collections::BTreeSet<usize>>()
        .into_iter()
        .map(|i| (i, build_vehicle(plan, splines, i).pieces))
        .collect();
    let findings = findings(violations, &fleet.names, |i| involved.get(&i).map(Vec::as_slice));
    let passed = passes.verified.as_ref().is_some_and(|v| v.verification.violations.is_empty());
    let status = if splines.is_none() {
        "not verified: the trajectories could not be made; the planned tracks are played as straight moves".to_string()
    } else if passes.verified.is_none() {
        "not verified: the verification did not run".to_string()
    } else if !passed {
        not_verified(findings.len())
    } else {
        String::new()
    };
    Some(Scene {
        title: show.title.clone(),
        pads: plan.tracks.iter().map(|t| t.launch).collect(),
        fleet,
        keyframes,
        cues,
        viewpoints,
        fences: show.site.geofence.iter().map(|f| f.points.clone()).collect(),
        keep_out: show
            .site
            .keep_out
            .iter()
            .map(|k| KeepOutView { corners: k.points.clone(), floor: k.floor, ceiling: k.ceiling })
            .collect(),
        north: north(show.site.origin.as_ref()),
        show_start: start,
        verified: splines.is_some() && passed,
        status,
        findings,
        audio: Audio::of_show(show, start),
    })
}

/// The scene of `showc verify FILE.skyc`: the imported trajectories (the
/// file's clock taken as flight time), their lights as the file gives
/// them, its cues as the keyframe marks, its geofences and north, its
/// soundtrack (`media.audio`, from its `startTime`) and the check's
/// violations.
#[must_use]
pub fn of_skyc(show: &crate::skyc::import::Show, violations: &[Violation], failed: bool) -> Scene {
    let fleet = Fleet::of(show.drones.len(), |i| {
        let d = &show.drones[i];
        Vehicle {
            name: d.name.clone(),
            pieces: d.pieces.clone(),
            lights: d.lights.as_deref().map(keys_of).unwrap_or_default(),
        }
    });
    let findings = findings(violations, &fleet.names, |i| show.drones.get(i).map(|d| d.pieces.as_slice()));
    // The file's cues are its keyframe marks (its clock is the flight time
    // and, with no show start of its own, the show time too).
    let cues: Vec<Mark> = show.cues.iter().map(|c| Mark { name: c.name.clone(), show_t: c.time, t: c.time }).collect();
    let origin = show.location.as_ref().map(|l| ir::GeoOrigin {
        latitude_deg: l.latitude_deg,
        longitude_deg: l.longitude_deg,
        altitude_m: l.altitude_m.unwrap_or(0.0),
        heading_deg: l.orientation_deg,
    });
    Scene {
        title: show.title.clone().unwrap_or_default(),
        pads: show.drones.iter().map(|d| d.home.unwrap_or_else(|| position(&d.pieces, f64::NEG_INFINITY))).collect(),
        fleet,
        keyframes: cues.clone(),
        cues,
        viewpoints: vec![],
        fences: show.fences.clone(),
        keep_out: show
            .keep_out
            .iter()
            .map(|k| KeepOutView { corners: k.clone(), floor: None, ceiling: None })
            .collect(),
        north: north(origin.as_ref()),
        show_start: 0.0,
        verified: !failed,
        status: if failed { not_verified(findings.len()) } else { String::new() },
        findings,
        // The file's soundtrack, on the same clock as its trajectories.
        audio: show.audio.as_ref().map(|a| Audio {
            name: a.name.clone(),
            mime: a.format.mime(),
            start: a.start,
            duration: a.duration,
            bytes: a.bytes.clone(),
        }),
    }
}

fn signed(out: &mut Vec<u8>, v: i64) {
    #[allow(clippy::cast_sign_loss)]
    varint(out, ((v << 1) ^ (v >> 63)) as u64);
}

/// `x` in units of `unit`, rounded (saturating far beyond any show).
fn quant(x: f64, unit: f64) -> i64 {
    #[allow(clippy::cast_possible_truncation)]
    let q = (x / unit).round().clamp(-4e18, 4e18) as i64;
    q
}

/// The binary block of `vehicles` (the layout in the module's doc).
#[must_use]
pub fn encode(vehicles: &[Vehicle]) -> Vec<u8> {
    let mut e = Encoder::new(vehicles.len());
    for v in vehicles {
        e.push(v);
    }
    e.finish().0
}

/// The binary block written one vehicle at a time, with the box and time
/// span of the pieces seen.
struct Encoder {
    out: Vec<u8>,
    lo: [f64; 3],
    hi: [f64; 3],
    span: [f64; 2],
}

impl Encoder {
    /// A block for `count` vehicles (the header written).
    fn new(count: usize) -> Encoder {
        let mut out = b"SHPV".to_vec();
        varint(&mut out, VERSION);
        varint(&mut out, count as u64);
        Encoder { out, lo: [f64::INFINITY; 3], hi: [f64::NEG_INFINITY; 3], span: [f64::INFINITY, f64::NEG_INFINITY] }
    }

    /// The block, the box of every piece's start and end point, and the
    /// span of time (zeros for no piece).
    fn finish(self) -> (Vec<u8>, [[f64; 3]; 2], [f64; 2]) {
        if self.lo[0] > self.hi[0] {
            return (self.out, [[0.0; 3]; 2], [0.0, 0.0]);
        }
        (self.out, [self.lo, self.hi], self.span)
    }

    /// Writes vehicle `v`.
    fn push(&mut self, v: &Vehicle) {
        for p in &v.pieces {
            for c in [p.ctrl[0], p.ctrl[3]] {
                for (k, &x) in c.iter().enumerate() {
                    self.lo[k] = self.lo[k].min(x);
                    self.hi[k] = self.hi[k].max(x);
                }
            }
            self.span = [self.span[0].min(p.t0), self.span[1].max(p.t1)];
        }
        let out = &mut self.out;
        let qp = |p: [f64; 3]| p.map(|x| quant(x, LENGTH_UNIT));
        // Pieces, merging runs of still ones; a gap is held still.
        let mut body = vec![];
        let mut count = 0u64;
        let start = v.pieces.first().map_or((0.0, [0.0; 3]), |p| (p.t0, p.ctrl[0]));
        let t_start = quant(start.0, TIME_UNIT);
        let mut last = qp(start.1);
        let mut t_last = t_start;
        let mut still_until: Option<i64> = None;
        let flush = |body: &mut Vec<u8>, count: &mut u64, until: &mut Option<i64>, t_last: &mut i64| {
            if let Some(t) = until.take() {
                #[allow(clippy::cast_sign_loss)]
                varint(body, (((t - *t_last).max(0) as u64) << 1) | 1);
                *count += 1;
                *t_last = t;
            }
        };
        for p in &v.pieces {
            let (t0, t1) = (quant(p.t0, TIME_UNIT), quant(p.t1, TIME_UNIT));
            let c = p.ctrl.map(qp);
            if c.iter().all(|x| *x == last) {
                still_until = Some(t1.max(t0));
                continue;
            }
            if t0 > t_last && still_until.is_none_or(|u| u < t0) {
                still_until = Some(t0);
            }
            flush(&mut body, &mut count, &mut still_until, &mut t_last);
            // A jump (the piece not starting where the last ended) is a
            // move of no duration to its start first.
            if c[0] != last {
                varint(&mut body, 0);
                for _ in 0..3 {
                    for k in 0..3 {
                        signed(&mut body, c[0][k] - last[k]);
                    }
                    last = c[0];
                }
                count += 1;
            }
            #[allow(clippy::cast_sign_loss)]
            varint(&mut body, ((t1 - t_last).max(0) as u64) << 1);
            let mut prev = last;
            for pt in [c[1], c[2], c[3]] {
                for k in 0..3 {
                    signed(&mut body, pt[k] - prev[k]);
                }
                prev = pt;
            }
            last = c[3];
            t_last = t1.max(t_last);
            count += 1;
        }
        flush(&mut body, &mut count, &mut still_until, &mut t_last);
        varint(out, count);
        signed(out, t_start);
        for x in qp(start.1) {
            signed(out, x);
        }
        out.extend_from_slice(&body);
        // Lights.
        varint(out, v.lights.len() as u64);
        let mut f_last = 0i64;
        for &(t, c, fade) in &v.lights {
            let f = quant(t, 1.0 / LIGHT_FPS).max(f_last);
            #[allow(clippy::cast_sign_loss)]
            varint(out, (((f - f_last) as u64) << 1) | u64::from(fade));
            out.extend_from_slice(&c);
            f_last = f;
        }
    }
}

/// A vehicle read back from the binary block: its pieces (still ones as
/// four equal points) and light keys.
#[derive(Clone, Debug, PartialEq)]
pub struct Decoded {
    /// Its trajectory.
    pub pieces: Vec<Piece>,
    /// Its light keys.
    pub lights: Vec<(f64, [u8; 3], bool)>,
}

/// What [`decode`] says of a time, point or light clock that overflows.
const OUT_OF_RANGE: &str = "a time or a coordinate out of range";

/// Reads the binary block back.
///
/// # Errors
/// Not the layout of [`encode`] (cut short, another magic or version, a
/// value that overflows).
pub fn decode(bytes: &[u8]) -> Result<Vec<Decoded>, String> {
    struct R<'a>(crate::skyc::lights::Reader<'a>);
    impl R<'_> {
        fn byte(&mut self) -> Result<u8, String> {
            self.0.byte().ok_or_else(|| "cut short".to_string())
        }
        fn next(&mut self) -> Result<u64, String> {
            self.0.varint().ok_or_else(|| "cut short, or a varint too long".to_string())
        }
        fn zig(&mut self) -> Result<i64, String> {
            let u = self.next()?;
            #[allow(clippy::cast_possible_wrap)]
            Ok(((u >> 1) as i64) ^ -((u & 1) as i64))
        }
    }
    if bytes.get(..4) != Some(b"SHPV".as_slice()) {
        return Err("not a preview data block".into());
    }
    let mut r = R(crate::skyc::lights::Reader::new(bytes));
    r.0.pos = 4;
    if r.next()? != VERSION {
        return Err("another version".into());
    }
    let n = r.next()?;
    let mut out = vec![];
    #[allow(clippy::cast_precision_loss)]
    let (tu, lu) = (|q: i64| q as f64 * TIME_UNIT, |q: i64| q as f64 * LENGTH_UNIT);
    for _ in 0..n {
        let count = r.next()?;
        let mut t = r.zig()?;
        let mut p = [r.zig()?, r.zig()?, r.zig()?];
        let mut pieces = vec![];
        for _ in 0..count {
            let h = r.next()?;
            #[allow(clippy::cast_possible_wrap)]
            let t1 = t.checked_add((h >> 1) as i64).ok_or(OUT_OF_RANGE)?;
            let start = p.map(lu);
            let mut c = [start; 4];
            if h & 1 == 0 {
                for slot in c.iter_mut().skip(1) {
                    for x in &mut p {
                        *x = x.checked_add(r.zig()?).ok_or(OUT_OF_RANGE)?;
                    }
                    *slot = p.map(lu);
                }
            }
            pieces.push(Piece::cubic(c, tu(t), tu(t1)));
            t = t1;
        }
        let k = r.next()?;
        let mut lights = vec![];
        let mut f = 0u64;
        for _ in 0..k {
            let h = r.next()?;
            f = f.checked_add(h >> 1).ok_or(OUT_OF_RANGE)?;
            let c = [r.byte()?, r.byte()?, r.byte()?];
            #[allow(clippy::cast_precision_loss)]
            lights.push((f as f64 / LIGHT_FPS, c, h & 1 == 1));
        }
        out.push(Decoded { pieces, lights });
    }
    Ok(out)
}

/// The JSON block: everything but the trajectories and lights.
#[derive(Serialize)]
struct Meta<'a> {
    version: u64,
    title: &'a str,
    verified: bool,
    status: &'a str,
    vehicles: Vec<&'a str>,
    #[serde(rename = "lengthUnit")]
    length_unit: f64,
    #[serde(rename = "timeUnit")]
    time_unit: f64,
    #[serde(rename = "lightFps")]
    light_fps: f64,
    /// Flight time of show time 0, s.
    #[serde(rename = "showStart")]
    show_start: f64,
    /// The first and last instant of any trajectory, s.
    span: [f64; 2],
    /// The box of every piece's start and end point: [min, max].
    #[serde(rename = "box")]
    bounds: [[f64; 3]; 2],
    /// Frame step of the ←/→ keys, s.
    step: f64,
    keyframes: &'a [Mark],
    cues: &'a [Mark],
    viewpoints: &'a [View],
    pads: &'a [[f64; 3]],
    fences: &'a [Vec<[f64; 2]>],
    #[serde(skip_serializing_if = "<[_]>::is_empty")]
    keep_out: &'a [KeepOutView],
    north: [f64; 2],
    findings: &'a [Finding],
}

/// A keep-out volume as the player draws it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct KeepOutView {
    /// The footprint's corners (x, y), m.
    pub corners: Vec<[f64; 2]>,
    /// Its floor, m (none: the ground).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub floor: Option<f64>,
    /// Its ceiling, m (none: no top).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ceiling: Option<f64>,
}

/// The frame step of the ←/→ keys, s.
pub const STEP_S: f64 = 1.0 / 25.0;

/// A JSON text safe inside a `<script>` element (no `<`, so no
/// `</script>`; only strings hold one).
fn script_json<T: Serialize>(v: &T) -> String {
    serde_json::to_string(v).unwrap_or_else(|_| "{}".into()).replace('<', "\\u003c")
}

/// Text safe in HTML.
fn escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// The page of `scene`: the same scene gives the same bytes.
#[must_use]
pub fn html(scene: &Scene) -> String {
    let (bounds, span) = (scene.fleet.bounds, scene.fleet.span);
    let meta = Meta {
        version: VERSION,
        title: &scene.title,
        verified: scene.verified,
        status: &scene.status,
        vehicles: scene.fleet.names.iter().map(String::as_str).collect(),
        length_unit: LENGTH_UNIT,
        time_unit: TIME_UNIT,
        light_fps: LIGHT_FPS,
        show_start: scene.show_start,
        span,
        bounds,
        step: STEP_S,
        keyframes: &scene.keyframes,
        cues: &scene.cues,
        viewpoints: &scene.viewpoints,
        pads: &scene.pads,
        fences: &scene.fences,
        keep_out: &scene.keep_out,
        north: scene.north,
        findings: &scene.findings,
    };
    let data = base64::engine::general_purpose::STANDARD.encode(&scene.fleet.data);
    let title = if scene.title.is_empty() { "preview".to_string() } else { format!("{} — preview", scene.title) };
    // Placeholders are replaced in one pass, in the order they appear, so
    // that nothing inserted is searched again.
    let mut out = String::with_capacity(PAGE.len() + CSS.len() + JS.len() + data.len() + 4096);
    let mut rest = PAGE;
    let parts: [(&str, String); 5] = [
        ("@TITLE@", escape(&title)),
        ("/*@CSS@*/", CSS.to_string()),
        ("@META@", script_json(&meta)),
        ("@DATA@", data),
        ("/*@JS@*/", JS.to_string()),
    ];
    for (key, value) in &parts {
        if let Some(i) = rest.find(key) {
            out.push_str(&rest[..i]);
            out.push_str(value);
            rest = &rest[i + key.len()..];
        }
    }
    out.push_str(rest);
    if let Some(a) = &scene.audio {
        let meta = serde_json::json!({ "name": a.name, "mime": a.mime, "start": a.start, "duration": a.duration });
        let b64 = base64::engine::general_purpose::STANDARD.encode(a.bytes.as_slice());
        let block = format!(
            "<audio id=\"showc-audio\" preload=\"auto\" src=\"data:{};base64,{b64}\"></audio>\n<script type=\"application/json\" id=\"showc-audio-meta\">{}</script>\n<script>\n{AUDIO_JS}</script>\n",
            a.mime,
            script_json(&meta),
        );
        if let Some(i) = out.rfind("</body>") {
            out.insert_str(i, &block);
        }
    }
    out
}

/// The player alone (markup, style and script, no data), bytes: what the
/// page weighs before the show.
#[must_use]
pub fn player_size() -> usize {
    PAGE.len() + CSS.len() + JS.len()
}

/// The player's script, for syntax checks.
#[must_use]
pub fn script() -> &'static str {
    JS
}
