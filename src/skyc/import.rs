//! Reading a Skybrush compiled show (`.skyc`) designed anywhere: its
//! drones' trajectories as Bézier pieces on one time axis (each drone's
//! point times shifted by its `takeoffTime`), its validation limits and its
//! geofences — what `showc verify FILE.skyc` checks. Everything the loader
//! of Skybrush refuses is refused here too, with the entry and the JSON
//! path of the fault.

use std::io::Read as _;

use miette::Diagnostic;
use serde_json::Value;
use thiserror::Error;

use crate::verify::bezier::Piece;

/// What is wrong with a `.skyc` file.
#[derive(Debug, Error, Diagnostic)]
pub enum ImportError {
    /// Not a zip archive (or a damaged one).
    #[error("`{file}` is not a readable .skyc file: {reason}")]
    #[diagnostic(
        code(showc::skyc::unreadable),
        help("a .skyc file is a zip archive with show.json at its root; export it again")
    )]
    Unreadable {
        /// The file.
        file: String,
        /// Why.
        reason: String,
    },
    /// A version this reader (and Skybrush) does not know.
    #[error("`{file}`: {entry} has version {version}; only version 1 is known")]
    #[diagnostic(code(showc::skyc::version), help("export the show again with a Skybrush-compatible tool"))]
    Version {
        /// The file.
        file: String,
        /// The entry.
        entry: String,
        /// The version found.
        version: String,
    },
    /// Something the format does not allow, at a JSON path of an entry.
    #[error("`{file}`: {entry} at {at}: {reason}")]
    #[diagnostic(code(showc::skyc::invalid), help("{help}"))]
    Invalid {
        /// The file.
        file: String,
        /// The entry (`show.json`, `drones/…/trajectory.json`).
        entry: String,
        /// The JSON path, such as `/points/3`.
        at: String,
        /// What is wrong.
        reason: String,
        /// What to do.
        help: String,
    },
}

/// The limits a show states for itself (`settings.validation`).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Validation {
    /// `maxAltitude`, m.
    pub max_altitude: Option<f64>,
    /// `maxVelocityXY`, m/s.
    pub max_velocity_xy: Option<f64>,
    /// `maxVelocityZ` (descent, and climb unless `maxVelocityZUp`), m/s.
    pub max_velocity_z: Option<f64>,
    /// `maxVelocityZUp`, m/s.
    pub max_velocity_z_up: Option<f64>,
    /// `minDistance`, m.
    pub min_distance: Option<f64>,
    /// `maxAccelerationXY`, m/s².
    pub max_acceleration_xy: Option<f64>,
    /// `maxAccelerationZ`, m/s².
    pub max_acceleration_z: Option<f64>,
    /// `minNavAltitude`, m.
    pub min_nav_altitude: Option<f64>,
}

/// One drone.
#[derive(Clone, Debug, PartialEq)]
pub struct Drone {
    /// Its name (`settings.name`, or its place in the swarm).
    pub name: String,
    /// Its takeoff position, if given.
    pub home: Option<[f64; 3]>,
    /// Its trajectory's `takeoffTime`, s.
    pub takeoff_time: f64,
    /// Its trajectory on the show's clock.
    pub pieces: Vec<Piece>,
}

/// A show read from a `.skyc` file.
#[derive(Clone, Debug, PartialEq)]
pub struct Show {
    /// `meta.title`.
    pub title: Option<String>,
    /// The drones, in the file's order.
    pub drones: Vec<Drone>,
    /// Its stated limits.
    pub validation: Validation,
    /// Its inclusion geofences, (x, y) corners.
    pub fences: Vec<Vec<[f64; 2]>>,
}

struct Archive<'a> {
    file: &'a str,
    zip: zip::ZipArchive<std::io::Cursor<&'a [u8]>>,
}

impl Archive<'_> {
    fn entry(&mut self, name: &str) -> Result<Value, ImportError> {
        let file = self.file.to_string();
        let mut f = self.zip.by_name(name).map_err(|_| ImportError::Invalid {
            file: file.clone(),
            entry: name.into(),
            at: "/".into(),
            reason: "the entry is missing".into(),
            help: "every $ref must name an entry of the archive".into(),
        })?;
        let mut bytes = vec![];
        f.read_to_end(&mut bytes)
            .map_err(|e| ImportError::Unreadable { file: file.clone(), reason: format!("{name}: {e}") })?;
        serde_json::from_slice(&bytes).map_err(|e| ImportError::Invalid {
            file,
            entry: name.into(),
            at: format!("line {}, column {}", e.line(), e.column()),
            reason: format!("not JSON: {e}"),
            help: "the entry is damaged; export the show again".into(),
        })
    }

    /// `v`, or the entry its `$ref` names (with the entry's name).
    fn resolve(&mut self, v: &Value, here: &str) -> Result<(Value, String), ImportError> {
        match v.get("$ref").and_then(Value::as_str) {
            Some(r) => {
                let name = r.trim_start_matches("./").split('#').next().unwrap_or("").to_string();
                Ok((self.entry(&name)?, name))
            }
            None => Ok((v.clone(), here.to_string())),
        }
    }
}

fn num(v: &Value) -> Option<f64> {
    v.as_f64().filter(|x| x.is_finite())
}

fn point(v: &Value) -> Option<[f64; 3]> {
    let a = v.as_array()?;
    if a.len() != 3 {
        return None;
    }
    Some([num(&a[0])?, num(&a[1])?, num(&a[2])?])
}

/// Reads a `.skyc` file's bytes (`file` names it in messages).
///
/// # Errors
/// Not a zip, a missing or damaged entry, an unknown version, no drones, a
/// drone without a trajectory, a point that is not `[t, [x, y, z],
/// [controls]]`, a segment of degree above three, or time going backwards.
pub fn read(file: &str, bytes: &[u8]) -> Result<Show, ImportError> {
    let zip = zip::ZipArchive::new(std::io::Cursor::new(bytes))
        .map_err(|e| ImportError::Unreadable { file: file.into(), reason: e.to_string() })?;
    let mut ar = Archive { file, zip };
    let main = ar.entry("show.json")?;
    let invalid = |entry: &str, at: String, reason: &str, help: &str| ImportError::Invalid {
        file: file.into(),
        entry: entry.into(),
        at,
        reason: reason.into(),
        help: help.into(),
    };
    match main.get("version") {
        Some(v) if v.as_u64() == Some(1) => {}
        Some(v) => {
            return Err(ImportError::Version { file: file.into(), entry: "show.json".into(), version: v.to_string() });
        }
        None => return Err(invalid("show.json", "/version".into(), "no version", "a show.json has \"version\": 1")),
    }
    let settings = main.get("settings").cloned().unwrap_or(Value::Null);
    let val = settings.get("validation").cloned().unwrap_or(Value::Null);
    let g = |k: &str| val.get(k).and_then(num);
    let validation = Validation {
        max_altitude: g("maxAltitude"),
        max_velocity_xy: g("maxVelocityXY"),
        max_velocity_z: g("maxVelocityZ"),
        max_velocity_z_up: g("maxVelocityZUp"),
        min_distance: g("minDistance"),
        max_acceleration_xy: g("maxAccelerationXY"),
        max_acceleration_z: g("maxAccelerationZ"),
        min_nav_altitude: g("minNavAltitude"),
    };
    let fences = settings
        .get("geofence")
        .and_then(|f| f.get("polygons"))
        .and_then(Value::as_array)
        .map(|ps| {
            ps.iter()
                .filter(|p| p.get("isInclusion").and_then(Value::as_bool).unwrap_or(true))
                .filter_map(|p| {
                    let pts: Vec<[f64; 2]> = p
                        .get("points")?
                        .as_array()?
                        .iter()
                        .filter_map(|q| {
                            let a = q.as_array()?;
                            Some([num(a.first()?)?, num(a.get(1)?)?])
                        })
                        .collect();
                    (pts.len() >= 3).then_some(pts)
                })
                .collect()
        })
        .unwrap_or_default();
    let Some(drones) = main.get("swarm").and_then(|s| s.get("drones")).and_then(Value::as_array) else {
        return Err(invalid("show.json", "/swarm/drones".into(), "no drones", "a show has at least one drone"));
    };
    if drones.is_empty() {
        return Err(invalid("show.json", "/swarm/drones".into(), "no drones", "a show has at least one drone"));
    }
    let mut out = vec![];
    for (i, d) in drones.iter().enumerate() {
        let at = |rest: &str| format!("/swarm/drones/{i}{rest}");
        let s = d.get("settings").cloned().unwrap_or(Value::Null);
        let Some(t) = s.get("trajectory") else {
            return Err(invalid(
                "show.json",
                at("/settings/trajectory"),
                "a drone without a trajectory",
                "give every drone its trajectory",
            ));
        };
        let (traj, entry) = ar.resolve(t, "show.json")?;
        // Its name, or its folder's (`drones/drone_01/…`), or its place.
        let name = s.get("name").and_then(Value::as_str).map(str::to_string).unwrap_or_else(|| {
            let parts: Vec<&str> = entry.split('/').collect();
            match parts.as_slice() {
                ["drones", folder, _] => (*folder).to_string(),
                _ => format!("drone {i}"),
            }
        });
        if let Some(v) = traj.get("version")
            && v.as_u64() != Some(1)
        {
            return Err(ImportError::Version { file: file.into(), entry, version: v.to_string() });
        }
        let takeoff = traj.get("takeoffTime").and_then(num).unwrap_or(0.0);
        let Some(points) = traj.get("points").and_then(Value::as_array) else {
            return Err(invalid(
                &entry,
                "/points".into(),
                "no points",
                "a trajectory is a list of [t, [x, y, z], [controls]]",
            ));
        };
        let mut pieces = vec![];
        let mut prev: Option<(f64, [f64; 3])> = None;
        for (k, p) in points.iter().enumerate() {
            let bad = || {
                invalid(
                    &entry,
                    format!("/points/{k}"),
                    "not [t, [x, y, z], [controls]]",
                    "each point is a time, a position and its segment's inner control points",
                )
            };
            let a = p.as_array().ok_or_else(bad)?;
            let t = a.first().and_then(num).ok_or_else(bad)?;
            let pos = a.get(1).and_then(point).ok_or_else(bad)?;
            let ctrl: Vec<[f64; 3]> = match a.get(2) {
                None | Some(Value::Null) => vec![],
                Some(c) => c.as_array().ok_or_else(bad)?.iter().map(point).collect::<Option<_>>().ok_or_else(bad)?,
            };
            let t = takeoff + t;
            if let Some((t0, p0)) = prev {
                if t < t0 {
                    return Err(invalid(
                        &entry,
                        format!("/points/{k}"),
                        &format!("time goes backwards, from {t0} s to {t} s"),
                        "point times never decrease",
                    ));
                }
                if t > t0 {
                    pieces.push(match ctrl.len() {
                        0 => Piece::line(p0, pos, t0, t),
                        1 => Piece::quadratic([p0, ctrl[0], pos], t0, t),
                        2 => Piece::cubic([p0, ctrl[0], ctrl[1], pos], t0, t),
                        n => {
                            return Err(invalid(
                                &entry,
                                format!("/points/{k}/2"),
                                &format!("a segment of degree {} ({n} inner control points)", n + 1),
                                "Skybrush plays straight, quadratic and cubic segments only",
                            ));
                        }
                    });
                }
            }
            prev = Some((t, pos));
        }
        if prev.is_none() {
            return Err(invalid(&entry, "/points".into(), "no points", "a trajectory has at least one point"));
        }
        if pieces.is_empty()
            && let Some((t, p)) = prev
        {
            // A single point: the drone stays there.
            pieces.push(Piece::line(p, p, t, t + 1e-3));
        }
        out.push(Drone { name, home: s.get("home").and_then(point), takeoff_time: takeoff, pieces });
    }
    Ok(Show {
        title: main.get("meta").and_then(|m| m.get("title")).and_then(Value::as_str).map(str::to_string),
        drones: out,
        validation,
        fences,
    })
}
