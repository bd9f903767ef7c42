//! Reading a Skybrush compiled show (`.skyc`) designed anywhere: its
//! drones' trajectories as Bézier pieces on one time axis (each drone's
//! point times shifted by its `takeoffTime`), its validation limits, its
//! geofences and its geographic origin — what `showc verify FILE.skyc`
//! checks. Everything the loader of Skybrush refuses is refused here too,
//! with the entry and the JSON path of the fault.
//!
//! Any JSON value may be a JSON Reference (`{"$ref": "uri#/pointer"}`), as
//! in Skybrush's loader: the URI is resolved against the entry that holds
//! it, the fragment is a JSON Pointer into the entry it names, chains are
//! followed, and a reference with sibling keys is the target merged with
//! them. A loop and a chain deeper than [`MAX_REF_DEPTH`] are refused.
//!
//! Memory follows the file's real content: entries are decompressed as a
//! stream into the JSON parser, at most [`MAX_ENTRY_BYTES`] each and
//! [`MAX_ARCHIVE_BYTES`] in all, and times and coordinates are held to the
//! domains of a show's (`crate::limits`).

use std::borrow::Cow;
use std::rc::Rc;

use miette::Diagnostic;
use serde_json::Value;
use thiserror::Error;

use crate::limits::{COORDINATE, DURATION, Limit};
use crate::spline::bezier::Piece;

/// The most bytes one entry of the archive may decompress to (256 MiB).
pub const MAX_ENTRY_BYTES: u64 = 256 << 20;

/// The most bytes the whole archive may decompress to (1 GiB), every
/// entry read counted (an entry named by several `$ref`s each time).
pub const MAX_ARCHIVE_BYTES: u64 = 1 << 30;

/// The longest chain of `$ref`s followed to reach one value.
pub const MAX_REF_DEPTH: usize = 32;

/// The deepest a value may sit, counting the nesting of every entry its
/// `$ref`s pass through.
pub const MAX_NESTING: usize = 512;

/// The most JSON values `$ref`s may expand to: references inside one entry
/// are not re-read, so this, not the bytes, bounds their copies.
pub const MAX_VALUES: usize = 50_000_000;

/// The most drones Skybrush's loader accepts from one file (its
/// `MAX_DRONE_COUNT`).
pub const SKYBRUSH_MAX_DRONES: usize = crate::skyc::MAX_DRONES;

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
    /// A `$ref` that cannot be followed: a loop, a chain too deep, a
    /// target that does not exist.
    #[error("`{file}`: {place}: $ref \"{reference}\" {reason}")]
    #[diagnostic(code(showc::skyc::reference), help("{help}"))]
    Reference {
        /// The file.
        file: String,
        /// The entry holding the `$ref` and its JSON path there
        /// (`show.json at /swarm/drones/0/settings/trajectory`).
        place: String,
        /// The `$ref` as written.
        reference: String,
        /// What is wrong.
        reason: String,
        /// What to do.
        help: String,
    },
    /// The archive decompresses (or its `$ref`s expand) beyond a cap.
    #[error("`{file}`: {what}")]
    #[diagnostic(
        code(showc::skyc::too_large),
        help(
            "showc reads at most 256 MiB of JSON from one entry, 1 GiB from the whole archive and 50 million values expanded by $refs; a file beyond them is damaged or built to exhaust memory (a zip bomb)"
        )
    )]
    TooLarge {
        /// The file.
        file: String,
        /// What went over which cap.
        what: String,
    },
    /// A time or a coordinate outside the domain of a show's.
    #[error("`{file}`: {place}: {found}, outside the domain of {domain}")]
    #[diagnostic(code(showc::skyc::out_of_range), help("{help}"))]
    OutOfRange {
        /// The file.
        file: String,
        /// The entry and the JSON path (`t.json at /points/2/0`).
        place: String,
        /// What it is and its value with its unit (`the time of the end
        /// of drone_01's piece 3 is 1e9 s`).
        found: String,
        /// The kind of quantity and its valid range (`a duration: from 0 s
        /// to 86400 s (24 h)`).
        domain: String,
        /// Why the domain is what it is.
        help: String,
    },
}

/// A file Skybrush itself would refuse though showc can check it.
#[derive(Debug, Error, Diagnostic)]
pub enum ImportWarning {
    /// More drones than Skybrush's loader accepts.
    #[error(
        "`{file}` has {count} drones; Skybrush's loader refuses a show of more than {max} (its MAX_DRONE_COUNT), so Skybrush Live and Viewer will not load this file"
    )]
    #[diagnostic(
        code(showc::skyc::too_many_drones),
        severity(Warning),
        help(
            "split the show into files of at most {max} drones each (showc build does so itself), each loaded into its own Skybrush instance"
        )
    )]
    TooManyDrones {
        /// The file.
        file: String,
        /// Its drones.
        count: usize,
        /// Skybrush's limit.
        max: usize,
    },
    /// A soundtrack (`media.audio`) that cannot be played: the file is
    /// checked and previewed without it.
    #[error("`{file}`: {entry} at {at}: {reason}; the preview is silent")]
    #[diagnostic(code(showc::skyc::audio), severity(Warning), help("{help}"))]
    Audio {
        /// The file.
        file: String,
        /// The entry (`show.json`, or the one a `$ref` led to).
        entry: String,
        /// The JSON path there (`/media/audio/data`).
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

/// Where the show's origin is on the Earth
/// (`environment.location`), in Skybrush Studio's layout: `origin` is
/// `[latitude·1e7, longitude·1e7, altitude above sea level·1e3]` (the
/// altitude optional), `orientation` the heading of +X, degrees clockwise
/// from north.
#[derive(Clone, Debug, PartialEq)]
pub struct Location {
    /// Latitude, degrees.
    pub latitude_deg: f64,
    /// Longitude, degrees.
    pub longitude_deg: f64,
    /// Altitude of Z = 0 above mean sea level, m, if given.
    pub altitude_m: Option<f64>,
    /// Heading of +X, degrees clockwise from north.
    pub orientation_deg: f64,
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
    /// Its light program's byte code (`lights.json`'s `data`, decoded
    /// from base64), if it has one that reads; nothing checks it.
    pub lights: Option<Vec<u8>>,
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
    /// Its exclusion polygons (keep-out areas, from the ground up), (x, y)
    /// corners.
    pub keep_out: Vec<Vec<[f64; 2]>>,
    /// Its geographic origin, if it has one.
    pub location: Option<Location>,
    /// Its cues (`settings.cues.items`), in time order.
    pub cues: Vec<Cue>,
    /// Its soundtrack (`media.audio`), if it has one that plays.
    pub audio: Option<Audio>,
    /// Why a soundtrack it names is left out ([`ImportWarning::Audio`]).
    pub audio_skipped: Option<AudioSkipped>,
}

/// The soundtrack of a `.skyc` file (`media.audio`), decoded once to know
/// its format and length.
#[derive(Clone, Debug, PartialEq)]
pub struct Audio {
    /// Its file name (`filename`; `audio` and the format's extension when
    /// it has none).
    pub name: String,
    /// Its container, found in its bytes (`mediaType` is only a hint).
    pub format: crate::music::AudioFormat,
    /// The time on the file's clock (the trajectories') at which the
    /// track's time 0 plays, s (`startTime`; 0 when absent).
    pub start: f64,
    /// Its length, s.
    pub duration: f64,
    /// The file's bytes.
    pub bytes: std::sync::Arc<Vec<u8>>,
}

/// A `media.audio` that cannot be played, and why.
#[derive(Clone, Debug, PartialEq)]
pub struct AudioSkipped {
    /// The entry (`show.json`, or the one a `$ref` led to).
    pub entry: String,
    /// The JSON path there (`/media/audio/data`).
    pub at: String,
    /// What is wrong.
    pub reason: String,
    /// What to do.
    pub help: String,
}

/// A cue of a `.skyc` file: a named instant of the show.
#[derive(Clone, Debug, PartialEq)]
pub struct Cue {
    /// Its time, s, on the file's clock (the trajectories').
    pub time: f64,
    /// Its name (`cue N`, from 1, when it has none).
    pub name: String,
}

/// What Skybrush would refuse in `show` though showc checks it: more
/// drones than its loader takes.
#[must_use]
pub fn warnings(file: &str, show: &Show) -> Vec<ImportWarning> {
    let mut out = vec![];
    if show.drones.len() > SKYBRUSH_MAX_DRONES {
        out.push(ImportWarning::TooManyDrones {
            file: file.into(),
            count: show.drones.len(),
            max: SKYBRUSH_MAX_DRONES,
        });
    }
    if let Some(a) = &show.audio_skipped {
        out.push(ImportWarning::Audio {
            file: file.into(),
            entry: a.entry.clone(),
            at: a.at.clone(),
            reason: a.reason.clone(),
            help: a.help.clone(),
        });
    }
    out
}

/// An entry of the archive, parsed.
#[derive(Clone)]
struct Doc {
    name: String,
    root: Rc<Value>,
}

/// A reader that fails once more than `left` bytes come through, and says
/// so in `over`.
struct Capped<R> {
    inner: R,
    left: u64,
    read: u64,
    over: bool,
}

impl<R: std::io::Read> std::io::Read for Capped<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let room = usize::try_from(self.left.saturating_add(1)).unwrap_or(usize::MAX).min(buf.len());
        let n = self.inner.read(&mut buf[..room])?;
        let n64 = n as u64;
        if n64 > self.left {
            self.over = true;
            return Err(std::io::Error::other("over the cap"));
        }
        self.left -= n64;
        self.read += n64;
        Ok(n)
    }
}

struct Archive<'a> {
    file: &'a str,
    zip: zip::ZipArchive<std::io::Cursor<&'a [u8]>>,
    /// Bytes decompressed so far.
    read: u64,
    /// Values expanded from `$ref`s so far.
    values: usize,
}

/// A `$ref` target: an entry and a JSON Pointer into it.
type Target = (String, String);

fn percent_decode(s: &str) -> String {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%'
            && i + 2 < b.len()
            && let (Some(h), Some(l)) = ((b[i + 1] as char).to_digit(16), (b[i + 2] as char).to_digit(16))
        {
            out.push(u8::try_from(h * 16 + l).unwrap_or(b'?'));
            i += 3;
            continue;
        }
        out.push(b[i]);
        i += 1;
    }
    String::from_utf8_lossy(&out).into_owned()
}

/// The entry a reference's path names, from the entry `base` that holds
/// it (RFC 3986: relative to its folder; `/` the archive's root; `.` and
/// `..` segments removed), or why it names none.
fn join(base: &str, path: &str) -> Result<String, &'static str> {
    let path = path.strip_prefix("zip:").unwrap_or(path);
    if path.contains("://") || path.split('/').next().is_some_and(|s| s.contains(':')) {
        return Err("points outside the archive: a .skyc file's references name its own entries");
    }
    let mut parts: Vec<&str> = if path.starts_with('/') {
        vec![]
    } else {
        let mut b: Vec<&str> = base.split('/').collect();
        b.pop();
        b
    };
    for seg in path.split('/') {
        match seg {
            "" | "." => {}
            ".." => {
                if parts.pop().is_none() {
                    return Err("climbs out of the archive's root");
                }
            }
            s => parts.push(s),
        }
    }
    Ok(parts.join("/"))
}

impl Archive<'_> {
    fn too_large(&self, what: String) -> ImportError {
        ImportError::TooLarge { file: self.file.into(), what }
    }

    /// Entry `name`'s bytes as they are (a soundtrack), through the caps.
    fn raw(&mut self, name: &str) -> Result<Option<Vec<u8>>, ImportError> {
        use std::io::Read as _;
        let file = self.file.to_string();
        let total_left = MAX_ARCHIVE_BYTES.saturating_sub(self.read);
        let left = MAX_ENTRY_BYTES.min(total_left);
        let f = match self.zip.by_name(name) {
            Ok(f) => f,
            Err(zip::result::ZipError::FileNotFound) => return Ok(None),
            Err(e) => return Err(ImportError::Unreadable { file, reason: format!("{name}: {e}") }),
        };
        let mut capped = Capped { inner: f, left, read: 0, over: false };
        let mut out = vec![];
        let got = capped.read_to_end(&mut out);
        let (over, read) = (capped.over, capped.read);
        drop(capped);
        self.read += read;
        if over {
            return Err(self.too_large(format!(
                "{name} decompresses to more than {} MiB, the most showc reads from one entry (or the archive's {} MiB in all)",
                MAX_ENTRY_BYTES >> 20,
                MAX_ARCHIVE_BYTES >> 20
            )));
        }
        got.map_err(|e| ImportError::Unreadable { file, reason: format!("{name}: {e}") })?;
        Ok(Some(out))
    }

    /// Parses entry `name`, streamed through the caps.
    fn load(&mut self, name: &str) -> Result<Option<Rc<Value>>, ImportError> {
        let file = self.file.to_string();
        let total_left = MAX_ARCHIVE_BYTES.saturating_sub(self.read);
        let left = MAX_ENTRY_BYTES.min(total_left);
        let f = match self.zip.by_name(name) {
            Ok(f) => f,
            Err(zip::result::ZipError::FileNotFound) => return Ok(None),
            Err(e) => return Err(ImportError::Unreadable { file, reason: format!("{name}: {e}") }),
        };
        let mut capped = Capped { inner: f, left, read: 0, over: false };
        let parsed: Result<Value, serde_json::Error> =
            serde_json::from_reader(std::io::BufReader::with_capacity(1 << 16, &mut capped));
        let (over, read) = (capped.over, capped.read);
        drop(capped);
        self.read += read;
        if over {
            return Err(self.too_large(if left < MAX_ENTRY_BYTES {
                format!(
                    "the archive decompresses to more than {} MiB by {name}, the most showc reads from one .skyc file",
                    MAX_ARCHIVE_BYTES >> 20
                )
            } else {
                format!(
                    "{name} decompresses to more than {} MiB, the most showc reads from one entry",
                    MAX_ENTRY_BYTES >> 20
                )
            }));
        }
        match parsed {
            Ok(v) => Ok(Some(Rc::new(v))),
            Err(e) if e.is_io() => Err(ImportError::Unreadable { file, reason: format!("{name}: {e}") }),
            Err(e) => Err(ImportError::Invalid {
                file,
                entry: name.into(),
                at: format!("line {}, column {}", e.line(), e.column()),
                reason: format!("not JSON: {e}"),
                help: "the entry is damaged; export the show again".into(),
            }),
        }
    }

    /// Follows the `$ref` chain at `v` (at JSON path `at` of `base`):
    /// the value reached, the entry it lies in and its path there. Each
    /// target followed is pushed onto `stack` (the references being
    /// expanded), which a loop would meet again.
    fn resolve<'v>(
        &mut self,
        v: &'v Value,
        base: &Doc,
        at: &str,
        stack: &mut Vec<Target>,
    ) -> Result<(Cow<'v, Value>, Doc, String), ImportError> {
        // Borrowed until a reference is followed: nothing is copied.
        let mut v = Cow::Borrowed(v);
        let mut doc = base.clone();
        let mut at = at.to_string();
        while let Some(r) = v.get("$ref") {
            let reference = r.as_str().map_or_else(|| r.to_string(), str::to_string);
            let refuse = |reason: String, help: &str| ImportError::Reference {
                file: self.file.into(),
                place: format!("{} at {}", doc.name, if at.is_empty() { "/" } else { at.as_str() }),
                reference: reference.clone(),
                reason,
                help: help.into(),
            };
            let Some(r) = r.as_str() else {
                return Err(refuse(
                    "is not a string".into(),
                    "a $ref is a string: an entry's path and a #/json/pointer",
                ));
            };
            let (path, fragment) = r.split_once('#').unwrap_or((r, ""));
            let entry = if path.is_empty() {
                doc.name.clone()
            } else {
                join(&doc.name, &percent_decode(path))
                    .map_err(|why| refuse(why.into(), "a $ref names an entry of the same archive"))?
            };
            let pointer = percent_decode(fragment);
            if !pointer.is_empty() && !pointer.starts_with('/') {
                return Err(refuse(
                    format!("has the fragment \"#{fragment}\", which is not a JSON pointer"),
                    "a fragment is empty or a JSON pointer such as #/swarm/drones/0",
                ));
            }
            let target = (entry.clone(), pointer.clone());
            let here = |t: &Target| if t.1.is_empty() { t.0.clone() } else { format!("{}#{}", t.0, t.1) };
            if target.0 == doc.name && target.1 == at {
                return Err(refuse(
                    format!("refers to itself: {} names its own place", here(&target)),
                    "a reference stands for another value; give the value itself",
                ));
            }
            if let Some(k) = stack.iter().position(|t| *t == target) {
                let mut chain: Vec<String> = stack[k..].iter().map(here).collect();
                chain.push(here(&target));
                return Err(refuse(
                    format!("closes a loop of references: {}", chain.join(" → ")),
                    "a reference names the value it stands for; break the loop",
                ));
            }
            if stack.len() >= MAX_REF_DEPTH {
                return Err(refuse(
                    format!("is the {}th reference of a chain; showc follows at most {MAX_REF_DEPTH}", stack.len() + 1),
                    "point the $ref at the value itself rather than through a long chain",
                ));
            }
            let root = if entry == doc.name {
                doc.root.clone()
            } else {
                match self.load(&entry)? {
                    Some(root) => root,
                    None => {
                        return Err(refuse(
                            format!("names {entry}, which the archive does not have"),
                            "every $ref must name an entry of the archive",
                        ));
                    }
                }
            };
            let Some(found) = root.pointer(&pointer) else {
                return Err(refuse(
                    format!("points at {pointer}, which {entry} does not have"),
                    "the fragment after # is a JSON pointer into the entry",
                ));
            };
            let mut found = found.clone();
            // A reference with sibling keys: the target, extended by them.
            if let (Value::Object(m), Value::Object(f)) = (v.as_ref(), &mut found) {
                for (k, x) in m {
                    if k != "$ref" {
                        f.insert(k.clone(), x.clone());
                    }
                }
            }
            stack.push(target);
            v = Cow::Owned(found);
            doc = Doc { name: entry, root };
            at = pointer;
        }
        Ok((v, doc, at))
    }

    /// `v` with every `$ref` in it followed, and the entry and path where
    /// its own value lies.
    fn deref(&mut self, v: &Value, base: &Doc, at: &str) -> Result<(Value, Doc, String), ImportError> {
        let mut stack = vec![];
        let (v, doc, at) = self.resolve(v, base, at, &mut stack)?;
        let out = self.deref_in(v.into_owned(), &doc, &at, &mut stack, 0)?;
        Ok((out, doc, at))
    }

    fn deref_in(
        &mut self,
        v: Value,
        doc: &Doc,
        at: &str,
        stack: &mut Vec<Target>,
        depth: usize,
    ) -> Result<Value, ImportError> {
        self.values += 1;
        if self.values > MAX_VALUES {
            return Err(self.too_large(format!(
                "its $refs expand to more than {MAX_VALUES} JSON values, the most showc builds (reached in {})",
                doc.name
            )));
        }
        if depth > MAX_NESTING {
            return Err(ImportError::Invalid {
                file: self.file.into(),
                entry: doc.name.clone(),
                at: at.into(),
                reason: format!("values nested more than {MAX_NESTING} deep through $refs"),
                help: "a show's JSON is a few levels deep; the file is damaged".into(),
            });
        }
        let child = |at: &str, k: &str| format!("{at}/{}", k.replace('~', "~0").replace('/', "~1"));
        match v {
            Value::Array(a) => {
                let mut out = Vec::with_capacity(a.len());
                for (k, x) in a.into_iter().enumerate() {
                    out.push(self.deref_child(x, doc, &child(at, &k.to_string()), stack, depth)?);
                }
                Ok(Value::Array(out))
            }
            Value::Object(m) => {
                let mut out = serde_json::Map::new();
                for (k, x) in m {
                    let x = self.deref_child(x, doc, &child(at, &k), stack, depth)?;
                    out.insert(k, x);
                }
                Ok(Value::Object(out))
            }
            x => Ok(x),
        }
    }

    fn deref_child(
        &mut self,
        x: Value,
        doc: &Doc,
        at: &str,
        stack: &mut Vec<Target>,
        depth: usize,
    ) -> Result<Value, ImportError> {
        if x.get("$ref").is_some() {
            let n = stack.len();
            let (y, d, a) = self.resolve(&x, doc, at, stack)?;
            let y = y.into_owned();
            let y = self.deref_in(y, &d, &a, stack, depth + 1)?;
            stack.truncate(n);
            Ok(y)
        } else {
            self.deref_in(x, doc, at, stack, depth + 1)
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

/// A JSON value in a message: short.
fn shown(v: &Value) -> String {
    let s = v.to_string();
    if s.chars().count() > 40 { format!("{}…", s.chars().take(40).collect::<String>()) } else { s }
}

/// What a refusal needs to know of where it is.
struct Place<'a> {
    file: &'a str,
    entry: &'a str,
}

impl Place<'_> {
    fn invalid(&self, at: String, reason: &str, help: &str) -> ImportError {
        ImportError::Invalid {
            file: self.file.into(),
            entry: self.entry.into(),
            at: if at.is_empty() { "/".into() } else { at },
            reason: reason.into(),
            help: help.into(),
        }
    }

    /// `x` within `limit`'s domain, or the refusal naming `what`.
    fn within(&self, at: &str, what: &str, x: f64, limit: &Limit) -> Result<f64, ImportError> {
        if limit.contains(x) {
            return Ok(x);
        }
        Err(ImportError::OutOfRange {
            file: self.file.into(),
            place: format!("{} at {at}", self.entry),
            found: format!("{what} is {}", limit.value_text(x)),
            domain: format!("{}: {}", limit.name, limit.range_text()),
            help: format!(
                "showc checks a show of up to 24 h within 100 km of its origin, the domain of a .show file's ({}); a value beyond is a damaged file or a unit mistake",
                limit.why
            ),
        })
    }

    /// An optional number: absent or null is `None`; anything else but a
    /// number is refused, as Skybrush's loader refuses it.
    fn number(&self, obj: &Value, at: &str, key: &str, help: &str) -> Result<Option<f64>, ImportError> {
        match obj.get(key) {
            None | Some(Value::Null) => Ok(None),
            Some(v) => num(v).map(Some).ok_or_else(|| {
                self.invalid(format!("{at}/{key}"), &format!("{key} is {}, not a number", shown(v)), help)
            }),
        }
    }
}

/// Reads a `.skyc` file's bytes (`file` names it in messages).
///
/// # Errors
/// Not a zip, a missing or damaged entry, an entry or archive beyond the
/// caps, a `$ref` that cannot be followed, an unknown version, no drones, a
/// drone without a trajectory, a number that is not one, a point that is
/// not `[t, [x, y, z], [controls]]`, a segment of degree above three, time
/// going backwards, or a time or coordinate beyond a show's domain.
#[allow(clippy::too_many_lines)]
pub fn read(file: &str, bytes: &[u8]) -> Result<Show, ImportError> {
    let zip = zip::ZipArchive::new(std::io::Cursor::new(bytes))
        .map_err(|e| ImportError::Unreadable { file: file.into(), reason: e.to_string() })?;
    let mut ar = Archive { file, zip, read: 0, values: 0 };
    let Some(root) = ar.load("show.json")? else {
        return Err(ImportError::Invalid {
            file: file.into(),
            entry: "show.json".into(),
            at: "/".into(),
            reason: "the entry is missing".into(),
            help: "a .skyc file has show.json at its root".into(),
        });
    };
    let main = Doc { name: "show.json".into(), root: root.clone() };
    let top = Place { file, entry: "show.json" };
    // The top level, one key at a time: the drones are expanded one by one
    // below, never all at once.
    let (top_v, main, top_at) = ar.resolve(&root, &main, "", &mut vec![])?;
    let field = |ar: &mut Archive<'_>, key: &str| -> Result<Value, ImportError> {
        match top_v.get(key) {
            Some(v) => ar.deref(v, &main, &format!("{top_at}/{key}")).map(|r| r.0),
            None => Ok(Value::Null),
        }
    };
    match field(&mut ar, "version")? {
        v if v.as_u64() == Some(1) => {}
        Value::Null => return Err(top.invalid("/version".into(), "no version", "a show.json has \"version\": 1")),
        v => {
            return Err(ImportError::Version { file: file.into(), entry: "show.json".into(), version: v.to_string() });
        }
    }
    let settings = field(&mut ar, "settings")?;
    let val = settings.get("validation").cloned().unwrap_or(Value::Null);
    let g = |k: &str| top.number(&val, "/settings/validation", k, "a validation limit is a number (m, m/s or m/s²)");
    // A vehicle limit's field is its row's in the table of vehicle limits
    // (what the export writes); the altitudes are the site's.
    let limit = |l: &crate::limits::Limit| match crate::limits::VehicleLimit::of_limit(l).and_then(|r| r.skyc) {
        Some(field) => g(field),
        None => Ok(None),
    };
    let validation = Validation {
        max_altitude: g("maxAltitude")?,
        max_velocity_xy: limit(&crate::limits::MAX_HORIZONTAL_SPEED)?,
        max_velocity_z: limit(&crate::limits::MAX_DESCENT)?,
        max_velocity_z_up: limit(&crate::limits::MAX_CLIMB)?,
        min_distance: limit(&crate::limits::MIN_SEPARATION)?,
        max_acceleration_xy: limit(&crate::limits::MAX_ACCEL)?,
        max_acceleration_z: limit(&crate::limits::MAX_VERTICAL_ACCEL)?,
        min_nav_altitude: g("minNavAltitude")?,
    };
    // Inclusion polygons are geofences; exclusion ones (`isInclusion`
    // false), keep-out areas.
    let polygons = |inclusion: bool| -> Vec<Vec<[f64; 2]>> {
        settings
            .get("geofence")
            .and_then(|f| f.get("polygons"))
            .and_then(Value::as_array)
            .map(|ps| {
                ps.iter()
                    .filter(|p| p.get("isInclusion").and_then(Value::as_bool).unwrap_or(true) == inclusion)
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
            .unwrap_or_default()
    };
    let fences = polygons(true);
    let keep_out = polygons(false);
    // The cues: those with a finite time, in time order; a cue is a mark
    // on the timeline, so one that is not understood is left out.
    let mut cues: Vec<Cue> = settings
        .get("cues")
        .and_then(|c| c.get("items"))
        .and_then(Value::as_array)
        .map(|items| {
            items
                .iter()
                .enumerate()
                .filter_map(|(i, c)| {
                    let time = c.get("time").and_then(num).filter(|t| crate::limits::COORDINATE.contains(*t))?;
                    let name =
                        c.get("name").and_then(Value::as_str).map_or_else(|| format!("cue {}", i + 1), str::to_string);
                    Some(Cue { time, name })
                })
                .collect()
        })
        .unwrap_or_default();
    cues.sort_by(|a, b| a.time.total_cmp(&b.time));
    let environment = field(&mut ar, "environment")?;
    let location = match environment.get("location") {
        None | Some(Value::Null) => None,
        Some(l) => Some(location(&top, l)?),
    };
    let title = field(&mut ar, "meta")?.get("title").and_then(Value::as_str).map(str::to_string);
    // The swarm and its drone list, references followed but not expanded.
    let no_drones = || top.invalid("/swarm/drones".into(), "no drones", "a show has at least one drone");
    let Some(swarm) = top_v.get("swarm") else { return Err(no_drones()) };
    let (swarm, sdoc, sat) = ar.resolve(swarm, &main, &format!("{top_at}/swarm"), &mut vec![])?;
    let Some(drones) = swarm.get("drones") else { return Err(no_drones()) };
    let (drones, ddoc, dat) = ar.resolve(drones, &sdoc, &format!("{sat}/drones"), &mut vec![])?;
    let Some(drones) = drones.as_array().filter(|d| !d.is_empty()) else { return Err(no_drones()) };
    let mut out = vec![];
    for (i, d) in drones.iter().enumerate() {
        let at = |rest: &str| format!("/swarm/drones/{i}{rest}");
        let (d, d_doc, d_at) = ar.resolve(d, &ddoc, &format!("{dat}/{i}"), &mut vec![])?;
        let Some(s) = d.get("settings").filter(|s| !s.is_null()) else {
            return Err(top.invalid(
                at("/settings"),
                "a drone without settings",
                "give every drone its settings and trajectory",
            ));
        };
        let (s, s_doc, s_at) = ar.resolve(s, &d_doc, &format!("{d_at}/settings"), &mut vec![])?;
        let get = |ar: &mut Archive<'_>, key: &str| -> Result<Option<(Value, Doc, String)>, ImportError> {
            match s.get(key) {
                None | Some(Value::Null) => Ok(None),
                Some(v) => ar.deref(v, &s_doc, &format!("{s_at}/{key}")).map(Some),
            }
        };
        let Some((t, tdoc, tat)) = get(&mut ar, "trajectory")? else {
            return Err(top.invalid(
                at("/settings/trajectory"),
                "a drone without a trajectory",
                "give every drone its trajectory",
            ));
        };
        let name_v = get(&mut ar, "name")?.map(|n| n.0);
        let home_v = get(&mut ar, "home")?.map(|n| n.0);
        let entry = tdoc.name.clone();
        let place = Place { file, entry: &entry };
        // Its name, or its folder's (`drones/drone_01/…`), or its place.
        let name = name_v.as_ref().and_then(Value::as_str).map(str::to_string).unwrap_or_else(|| {
            let parts: Vec<&str> = entry.split('/').collect();
            match parts.as_slice() {
                ["drones", folder, _] => (*folder).to_string(),
                _ => format!("drone {i}"),
            }
        });
        let home = match &home_v {
            None => None,
            Some(h) => {
                let p = point(h).ok_or_else(|| {
                    top.invalid(
                        at("/settings/home"),
                        &format!("home is {}, not [x, y, z]", shown(h)),
                        "a drone's home is its takeoff position, [x, y, z] in metres",
                    )
                })?;
                for (k, x) in p.iter().enumerate() {
                    top.within(&at(&format!("/settings/home/{k}")), &format!("{name}'s home"), *x, &COORDINATE)?;
                }
                Some(p)
            }
        };
        let pieces_of = drone_pieces(&place, &tat, &name, &t)?;
        // The lights, for the preview only: a program that cannot be read
        // is left out, never an error.
        let lights = match get(&mut ar, "lights") {
            Ok(Some((l, _, _))) => l.get("data").and_then(Value::as_str).and_then(|d| {
                use base64::Engine as _;
                base64::engine::general_purpose::STANDARD.decode(d.trim()).ok()
            }),
            _ => None,
        };
        out.push(Drone { name, home, takeoff_time: pieces_of.0, pieces: pieces_of.1, lights });
    }
    let (audio, audio_skipped) = match top_v.get("media") {
        None | Some(Value::Null) => (None, None),
        Some(m) => match media_audio(&mut ar, m, &main, &format!("{top_at}/media"))? {
            Ok(a) => (a, None),
            Err(why) => (None, Some(why)),
        },
    };
    Ok(Show { title, drones: out, validation, fences, keep_out, location, cues, audio, audio_skipped })
}

/// The longest a soundtrack's `startTime` may be from the clock's 0: a
/// show's longest duration.
const MAX_AUDIO_START_S: f64 = crate::limits::MAX_DURATION_S;

/// `media` (at `at` of `doc`): its `audio`, if any, or why it cannot be
/// played. A soundtrack is optional in the format (a show flies without
/// it), so a broken one is a warning, never a refusal; only what breaks the
/// archive as a whole (a cap exceeded, a damaged zip) is an error.
fn media_audio(
    ar: &mut Archive<'_>,
    media: &Value,
    doc: &Doc,
    at: &str,
) -> Result<Result<Option<Audio>, AudioSkipped>, ImportError> {
    let layout = "Skybrush reads the soundtrack from media.audio: {\"data\": {\"$ref\": \"./media/audio.mp3\"} or the file in base64, \"mediaType\": \"audio/mpeg\", \"filename\": …, \"startTime\": seconds on the show's clock}";
    let skip = |entry: &str, at: &str, reason: String, help: &str| {
        Ok(Err(AudioSkipped { entry: entry.into(), at: at.into(), reason, help: help.into() }))
    };
    // A `$ref` that cannot be followed is the soundtrack's fault only.
    let followed = |ar: &mut Archive<'_>, v: &Value, d: &Doc, at: &str| match ar.resolve(v, d, at, &mut vec![]) {
        Ok((v, d, a)) => Ok(Ok((v.into_owned(), d, a))),
        Err(ImportError::Reference { reference, reason, .. }) => Ok(Err(AudioSkipped {
            entry: d.name.clone(),
            at: at.into(),
            reason: format!("$ref \"{reference}\" {reason}"),
            help: layout.into(),
        })),
        Err(e) => Err(e),
    };
    let (media, mdoc, mat) = match followed(ar, media, doc, at)? {
        Ok(x) => x,
        Err(why) => return Ok(Err(why)),
    };
    let Some(audio) = media.get("audio").filter(|a| !a.is_null()) else { return Ok(Ok(None)) };
    let aat = format!("{mat}/audio");
    let (audio, adoc, aat) = match followed(ar, audio, &mdoc, &aat)? {
        Ok(x) => x,
        Err(why) => return Ok(Err(why)),
    };
    let Some(fields) = audio.as_object() else {
        return skip(&adoc.name, &aat, format!("the soundtrack is {}, not an object", shown(&audio)), layout);
    };
    let text = |key: &str| -> Result<Option<String>, String> {
        match fields.get(key) {
            None | Some(Value::Null) => Ok(None),
            Some(Value::String(s)) => Ok(Some(s.clone())),
            Some(v) => Err(format!("{key} is {}, not a string", shown(v))),
        }
    };
    let name = match text("filename") {
        Ok(n) => n,
        Err(why) => return skip(&adoc.name, &format!("{aat}/filename"), why, layout),
    };
    let media_type = match text("mediaType") {
        Ok(m) => m,
        Err(why) => return skip(&adoc.name, &format!("{aat}/mediaType"), why, layout),
    };
    let start = match fields.get("startTime") {
        None | Some(Value::Null) => 0.0,
        Some(v) => match num(v) {
            Some(t) if t.abs() <= MAX_AUDIO_START_S => t,
            Some(t) => {
                return skip(
                    &adoc.name,
                    &format!("{aat}/startTime"),
                    format!("startTime is {t} s, more than 24 h (86400 s) from the show's clock's 0"),
                    "startTime is when the track starts on the show's clock, s; a value beyond a show's length is a damaged file or a unit mistake",
                );
            }
            None => {
                return skip(
                    &adoc.name,
                    &format!("{aat}/startTime"),
                    format!("startTime is {}, not a number", shown(v)),
                    layout,
                );
            }
        },
    };
    let dat = format!("{aat}/data");
    let bytes = match fields.get("data") {
        None | Some(Value::Null) => {
            return skip(&adoc.name, &dat, "the soundtrack has no data".into(), layout);
        }
        Some(Value::String(s)) => match base64_of(s) {
            Some(b) => b,
            None => {
                return skip(
                    &adoc.name,
                    &dat,
                    format!("data is {}, not the file in base64", shown(&Value::String(s.clone()))),
                    "give the file's bytes in standard base64 (A-Z, a-z, 0-9, +, /, = padding), or a $ref to an entry of the archive that holds them",
                );
            }
        },
        Some(d) => match d.get("$ref").and_then(Value::as_str) {
            // A reference without a pointer names a whole entry: the
            // file's own bytes (what the export writes).
            Some(r) if r.split_once('#').is_none_or(|(_, f)| f.is_empty()) => {
                let path = r.split_once('#').map_or(r, |(p, _)| p);
                let entry = match join(&adoc.name, &percent_decode(path)) {
                    Ok(e) if !e.is_empty() => e,
                    Ok(_) => return skip(&adoc.name, &dat, format!("$ref \"{r}\" names no entry"), layout),
                    Err(why) => return skip(&adoc.name, &dat, format!("$ref \"{r}\" {why}"), layout),
                };
                match ar.raw(&entry)? {
                    Some(b) => b,
                    None => {
                        return skip(
                            &adoc.name,
                            &dat,
                            format!("$ref \"{r}\" names {entry}, which the archive does not have"),
                            "put the audio file into the archive under the name the $ref gives, or export the show again",
                        );
                    }
                }
            }
            // A reference into JSON: a base64 string there.
            Some(_) => match followed(ar, d, &adoc, &dat)? {
                Ok((Value::String(s), _, _)) => match base64_of(&s) {
                    Some(b) => b,
                    None => {
                        return skip(
                            &adoc.name,
                            &dat,
                            "the string its $ref names is not the file in base64".into(),
                            layout,
                        );
                    }
                },
                Ok((v, _, _)) => {
                    return skip(
                        &adoc.name,
                        &dat,
                        format!("its $ref names {}, not the file in base64", shown(&v)),
                        layout,
                    );
                }
                Err(why) => return Ok(Err(why)),
            },
            None => return skip(&adoc.name, &dat, format!("data is {}, neither base64 nor a $ref", shown(d)), layout),
        },
    };
    let extension = name.as_deref().and_then(|n| std::path::Path::new(n).extension()).and_then(|e| e.to_str());
    let decoded = match crate::music::decode(&bytes, extension, false) {
        Ok(d) => d,
        Err(e) => {
            let said = media_type.as_deref().map_or_else(String::new, |m| format!(" (its mediaType says {m})"));
            return skip(
                &adoc.name,
                &dat,
                format!("the soundtrack's bytes{said} do not decode: {e}"),
                "export the track again as MP3, the format Skybrush plays, and put it into the .skyc file",
            );
        }
    };
    let format = decoded.format;
    let name = name.filter(|n| !n.trim().is_empty()).unwrap_or_else(|| {
        format!(
            "audio.{}",
            match format {
                crate::music::AudioFormat::Mp3 => "mp3",
                crate::music::AudioFormat::Wav => "wav",
                crate::music::AudioFormat::Flac => "flac",
                crate::music::AudioFormat::Ogg => "ogg",
            }
        )
    });
    Ok(Ok(Some(Audio { name, format, start, duration: decoded.duration_s(), bytes: std::sync::Arc::new(bytes) })))
}

/// The bytes of a base64 text (standard alphabet, white space and a
/// `data:…;base64,` prefix allowed), or `None`.
fn base64_of(s: &str) -> Option<Vec<u8>> {
    use base64::Engine as _;
    let s = s.trim();
    let s = if s.starts_with("data:") { s.split_once(";base64,")?.1 } else { s };
    let clean: String = s.chars().filter(|c| !c.is_ascii_whitespace()).collect();
    if clean.is_empty() {
        return None;
    }
    base64::engine::general_purpose::STANDARD.decode(clean).ok()
}

/// `environment.location` in Skybrush Studio's layout.
fn location(top: &Place<'_>, l: &Value) -> Result<Location, ImportError> {
    let help = "Skybrush writes origin as [round(latitude·1e7), round(longitude·1e7), round(altitude·1e3)] (altitude above sea level optional) and orientation as the heading of +X in degrees";
    let at = "/environment/location";
    let origin = l.get("origin").and_then(Value::as_array).ok_or_else(|| {
        top.invalid(format!("{at}/origin"), "the location has no origin [lat·1e7, lon·1e7, amsl·1e3]", help)
    })?;
    let bad = || {
        top.invalid(
            format!("{at}/origin"),
            &format!(
                "origin is {}, not [lat·1e7, lon·1e7] or [lat·1e7, lon·1e7, amsl·1e3]",
                shown(&Value::Array(origin.clone()))
            ),
            help,
        )
    };
    if !(2..=3).contains(&origin.len()) {
        return Err(bad());
    }
    let lat = num(&origin[0]).ok_or_else(bad)? / 1e7;
    let lon = num(&origin[1]).ok_or_else(bad)? / 1e7;
    let amsl = match origin.get(2) {
        None | Some(Value::Null) => None,
        Some(a) => Some(num(a).ok_or_else(bad)? / 1e3),
    };
    if lat.abs() > 90.0 || lon.abs() > 180.0 || amsl.is_some_and(|a| a.abs() > 1e5) {
        return Err(bad());
    }
    let orientation = top.number(l, at, "orientation", help)?.unwrap_or(0.0);
    Ok(Location { latitude_deg: lat, longitude_deg: lon, altitude_m: amsl, orientation_deg: orientation })
}

/// The coordinates' names.
const AXES: [&str; 3] = ["x", "y", "z"];

/// A drone's trajectory, `$ref`s followed: its takeoff time and pieces on
/// the show's clock (`at` is its path in `place`'s entry).
fn drone_pieces(place: &Place<'_>, at: &str, name: &str, traj: &Value) -> Result<(f64, Vec<Piece>), ImportError> {
    let schema = "a trajectory is {\"version\": 1, \"points\": [[t, [x, y, z], [controls]], …]}";
    if !traj.is_object() {
        return Err(place.invalid(at.into(), &format!("the trajectory is {}, not an object", shown(traj)), schema));
    }
    match traj.get("version") {
        Some(v) if v.as_u64() == Some(1) => {}
        Some(v) => {
            return Err(ImportError::Version {
                file: place.file.into(),
                entry: place.entry.into(),
                version: v.to_string(),
            });
        }
        None => {
            return Err(place.invalid(
                format!("{at}/version"),
                "the trajectory has no version (Skybrush loads only version 1)",
                "a trajectory has \"version\": 1",
            ));
        }
    }
    let takeoff =
        place.number(traj, at, "takeoffTime", "takeoffTime is the trajectory's start, s: a number")?.unwrap_or(0.0);
    place.within(&format!("{at}/takeoffTime"), &format!("{name}'s takeoffTime"), takeoff, &DURATION)?;
    if let Some(l) = place.number(traj, at, "landingTime", "landingTime is the trajectory's end, s: a number")? {
        place.within(&format!("{at}/landingTime"), &format!("{name}'s landingTime"), l, &DURATION)?;
    }
    let Some(points) = traj.get("points").and_then(Value::as_array).filter(|p| !p.is_empty()) else {
        return Err(place.invalid(
            format!("{at}/points"),
            "no points",
            "a trajectory is a list of at least one [t, [x, y, z], [controls]]",
        ));
    };
    let mut pieces = vec![];
    let mut prev: Option<(f64, [f64; 3])> = None;
    for (k, p) in points.iter().enumerate() {
        let pat = format!("{at}/points/{k}");
        let bad = || {
            place.invalid(
                pat.clone(),
                &format!("{} is not [t, [x, y, z], [controls]]", shown(p)),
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
        let what = if k == 0 { format!("{name}'s first point") } else { format!("the end of {name}'s piece {k}") };
        place.within(&format!("{pat}/0"), &format!("the time of {what}"), t, &DURATION)?;
        for (c, x) in pos.iter().enumerate() {
            place.within(&format!("{pat}/1/{c}"), &format!("{} of {what}", AXES[c]), *x, &COORDINATE)?;
        }
        for (j, q) in ctrl.iter().enumerate() {
            for (c, x) in q.iter().enumerate() {
                let of = format!("{} of control point {} of {name}'s piece {k}", AXES[c], j + 1);
                place.within(&format!("{pat}/2/{j}/{c}"), &of, *x, &COORDINATE)?;
            }
        }
        if let Some((t0, p0)) = prev {
            if t < t0 {
                return Err(place.invalid(
                    pat,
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
                        return Err(place.invalid(
                            format!("{pat}/2"),
                            &format!("a segment of degree {} ({n} inner control points)", n + 1),
                            "Skybrush plays straight, quadratic and cubic segments only",
                        ));
                    }
                });
            }
        }
        prev = Some((t, pos));
    }
    if pieces.is_empty()
        && let Some((t, p)) = prev
    {
        // A single point: the drone stays there.
        pieces.push(Piece::line(p, p, t, t + 1e-3));
    }
    Ok((takeoff, pieces))
}
