//! The show block to `ir::Show`: fleet, layouts, site, viewpoints and
//! settings. The timeline is in `timeline.rs`.

use super::error::LowerError;
use super::eval::Eval;
use super::props::{Props, Range, block_of, count, expr_of, number};
use super::timeline;
use super::types::{Ty, check, fmt_num};
use super::value::{LayoutVal, Value};
use super::vehicle::lower_vehicle;
use crate::ir::{
    self, Failure, FailureMode, Fence, Gains, GeoOrigin, KeepOut, Layout, LayoutKind, OutputSettings, Sampling,
    ShowSpans, Simulation, Site, SplineSettings, Turbulence, Viewpoint,
};
use crate::source::Span;
use crate::syntax::ast::{self, Stmt};
use crate::units::Dim;

/// The most vehicles a fleet may have.
pub const MAX_FLEET: u64 = 100_000;

/// Settings blocks a show may hold.
pub const SETTINGS_BLOCKS: &[&str] = &["site", "sampling", "spline", "simulation", "output", "assignment"];

/// Lowers a show. Returns `None` if anything needed is missing (the
/// reasons are in `ev.errors`).
#[allow(clippy::too_many_lines)]
pub fn lower_show(ev: &mut Eval<'_>, show: &ast::ShowDef) -> Option<ir::Show> {
    let mut fleet_stmt: Option<(&ast::Expr, &Vec<ast::Ident>, Span)> = None;
    let mut launch: Option<(&ast::Expr, Span)> = None;
    let mut land: Option<(Option<&ast::Expr>, Span)> = None;
    let mut park: Option<(&ast::Expr, Span)> = None;
    let mut frames: Option<(&ast::Expr, Span)> = None;
    let mut settings: std::collections::BTreeMap<&str, (&ast::PropBlock, Span)> = std::collections::BTreeMap::new();
    let mut viewpoints = vec![];
    let mut music_stmt: Option<&ast::Music> = None;
    let mut tempo_stmt: Option<&ast::Tempo> = None;
    let mut keyframes = vec![];
    let mut lets = vec![];
    let dup = |ev: &mut Eval<'_>, what: &str, span: Span, first: Span| {
        ev.errors.push(LowerError::DuplicateStatement { what: what.into(), span, first });
    };
    for s in &show.stmts {
        match s {
            Stmt::Fleet { count, vehicle, span } => match fleet_stmt {
                Some((_, _, f)) => dup(ev, "fleet", *span, f),
                None => fleet_stmt = Some((count, vehicle, *span)),
            },
            Stmt::Launch { layout, span } => match launch {
                Some((_, f)) => dup(ev, "launch", *span, f),
                None => launch = Some((layout, *span)),
            },
            Stmt::Land { layout, span } => match land {
                Some((_, f)) => dup(ev, "land", *span, f),
                None => land = Some((layout.as_ref(), *span)),
            },
            Stmt::Park { layout, span } => match park {
                Some((_, f)) => dup(ev, "park", *span, f),
                None => park = Some((layout, *span)),
            },
            Stmt::Frames { rate, span } => match frames {
                Some((_, f)) => dup(ev, "frames", *span, f),
                None => frames = Some((rate, *span)),
            },
            Stmt::Viewpoint(v) => viewpoints.push(v),
            Stmt::Music(m) => match music_stmt {
                Some(f) => dup(ev, "music", m.span, f.span),
                None => music_stmt = Some(m),
            },
            Stmt::Tempo(t) => match tempo_stmt {
                Some(f) => dup(ev, "tempo", t.span, f.span),
                None => tempo_stmt = Some(t),
            },
            Stmt::Let(l) => lets.push(l),
            Stmt::Keyframe(k) => keyframes.push(k),
            Stmt::Settings { name, props, span } => {
                if !SETTINGS_BLOCKS.contains(&name.name.as_str()) {
                    let help = super::suggest::did_you_mean(&name.name, SETTINGS_BLOCKS.iter().copied())
                        .map(|s| format!("did you mean `{s}`?"))
                        .or_else(|| Some(format!("the settings blocks are {}", SETTINGS_BLOCKS.join(", "))));
                    ev.errors.push(LowerError::UnknownBlock { name: name.name.clone(), span: name.span, help });
                } else if let Some((_, f)) = settings.get(name.name.as_str()) {
                    dup(ev, &name.name, *span, *f);
                } else {
                    settings.insert(name.name.as_str(), (props, *span));
                }
            }
        }
    }

    // The show's `let`s, in order; a keyframe may use any of them.
    let mark = ev.mark();
    for l in &lets {
        let v = ev.eval(&l.value);
        ev.bind(&l.name.name, v, l.name.span, true);
    }

    let Some((count_expr, vehicle_path, fleet_span)) = fleet_stmt else {
        ev.errors.push(LowerError::MissingStatement {
            what: "fleet".into(),
            span: show.title.span,
            help: Some("say how many vehicles of which type: `fleet 15 × paper_quadrotor`".into()),
        });
        ev.unbind_to(mark);
        return None;
    };
    let n = count(ev, count_expr, "the fleet's size", 1, MAX_FLEET);
    let vehicle = fleet_vehicle(ev, vehicle_path, fleet_span);

    let site = site(ev, settings.get("site").map(|s| s.0));
    let (Some(n), Some((vehicle, vehicle_span, vehicle_edit))) = (n, vehicle) else {
        ev.unbind_to(mark);
        return None;
    };
    #[allow(clippy::cast_possible_truncation)]
    let n = n as usize;

    let launch_layout = match launch {
        Some((e, _)) => layout(ev, e, "the launch layout", n, &vehicle, Some(&site)),
        None => {
            let grid = grid_positions(n, None, None, [default_spacing(&vehicle); 2], [0.0; 3]);
            // The default pads too must be on the site: blamed on the fleet,
            // which they are laid out for.
            on_ground(ev, &grid.positions, "the default launch grid", &site, |_| fleet_span).then_some(grid)
        }
    };
    let landing = match land {
        Some((Some(e), _)) => layout(ev, e, "the landing layout", n, &vehicle, Some(&site)),
        _ => launch_layout.clone().map(|l| Layout { kind: LayoutKind::Launch, positions: l.positions }),
    };
    let park_layout = match park {
        Some((e, _)) => layout(ev, e, "the park layout", n, &vehicle, None),
        None => launch_layout.as_ref().map(|l| Layout {
            kind: l.kind.clone(),
            positions: l.positions.iter().map(|p| [p[0], p[1], p[2] + site.min_nav_altitude.max(2.0)]).collect(),
        }),
    };

    let period = match frames {
        None => 0.5,
        Some((e, _)) => frame_period(ev, e).unwrap_or(0.5),
    };

    let vps: Vec<Viewpoint> = viewpoints.iter().enumerate().filter_map(|(i, v)| viewpoint(ev, v, i)).collect();
    if viewpoints.len() == vps.len() {
        let launch_span = launch.map_or(fleet_span, |l| l.0.span);
        let land_span = match land {
            Some((Some(e), _)) => e.span,
            _ => launch_span,
        };
        let pads = [
            (launch_layout.as_ref(), "the launch layout", launch_span),
            (landing.as_ref(), "the landing layout", land_span),
        ];
        audience_kept(ev, &site, &vps, &pads);
    }
    let (music, music_time) = super::music::lower_music(ev, music_stmt, tempo_stmt);
    let timeline = timeline::lower_timeline(ev, show, &keyframes, period, n, &music_time);
    if let (Some(m), Some(t)) = (&music, &timeline) {
        super::music::past_end(ev, m, &t.keyframes);
    }

    // The show's `let`s are in scope in every settings block.
    let sampling = sampling(ev, settings.get("sampling").map(|s| s.0), n);
    let spline = spline(ev, settings.get("spline").map(|s| s.0));
    let simulation = simulation(ev, settings.get("simulation").map(|s| s.0), n);
    let output = output(ev, settings.get("output").map(|s| s.0));
    let assignment = assignment(ev, settings.get("assignment").map(|s| s.0), n);
    ev.unbind_to(mark);

    let spans = ShowSpans {
        show: show.span,
        fleet: fleet_span,
        launch: launch.map(|l| l.1),
        land: land.map(|l| l.1),
        frames: frames.map(|f| f.1),
        vehicle: vehicle_span,
        vehicle_edit,
    };
    Some(ir::Show {
        ir_version: ir::IR_VERSION,
        title: show.title.value.clone(),
        fleet: ir::Fleet { count: n, vehicle },
        launch: launch_layout?,
        landing: landing?,
        park: park_layout?,
        site,
        viewpoints: vps,
        timeline: timeline?,
        sampling,
        spline,
        simulation,
        output,
        spans,
        music,
        assignment,
        assets: ev.files.assets().clone(),
    })
}

fn fleet_vehicle(ev: &mut Eval<'_>, path: &[ast::Ident], span: Span) -> Option<(ir::Vehicle, Span, ir::VehicleEdit)> {
    let pspan = path.first().map_or(span, |f| f.span.to(path.last().map_or(f.span, |l| l.span)));
    let e = ast::Expr { kind: ast::ExprKind::Path(path.to_vec()), span: pspan };
    match ev.eval(&e) {
        Value::Vehicle(id) => {
            let v = lower_vehicle(ev, id, 0)?;
            let ast::Item::Vehicle(def) = &ev.prog.modules[id.module].ast.items[id.item] else {
                return None;
            };
            let edit = ir::VehicleEdit {
                fleet_path: pspan,
                path: path.iter().map(|i| i.name.as_str()).collect::<Vec<_>>().join("::"),
                body: def.props.span,
                props: def.props.props.iter().map(|p| (p.key.name.clone(), p.span)).collect(),
                local: ev.prog.sources.file_of(def.span.start) == ev.prog.sources.file_of(span.start),
            };
            Some((v, def.name.span, edit))
        }
        Value::Error => None,
        other => {
            ev.errors.push(LowerError::TypeMismatch {
                expected: "a vehicle".into(),
                found: other.describe(),
                span: pspan,
                help: Some(
                    "define one with `vehicle NAME { ... }` or import one: `import std::vehicles::paper_quadrotor`"
                        .into(),
                ),
            });
            None
        }
    }
}

/// The spacing of the default launch grid: twice the minimum separation,
/// room for the vehicles to take off side by side and to fan out from the
/// pads into the first formation without closing in on their neighbours
/// (the repair does not bend climbs, so the pads set the room there).
fn default_spacing(v: &ir::Vehicle) -> f64 {
    (v.min_separation * 2.0).max(2.0 * v.radius + 0.5)
}

/// Positions of a grid of `n` vehicles, row by row along X.
#[must_use]
pub fn grid_positions(
    n: usize,
    rows: Option<usize>,
    cols: Option<usize>,
    spacing: [f64; 2],
    origin: [f64; 3],
) -> Layout {
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss, clippy::cast_precision_loss)]
    let (rows, cols) = match (rows, cols) {
        (Some(r), Some(c)) => (r, c),
        (Some(r), None) => (r, n.div_ceil(r.max(1))),
        (None, Some(c)) => (n.div_ceil(c.max(1)), c),
        (None, None) => {
            let c = (n as f64).sqrt().ceil().max(1.0) as usize;
            (n.div_ceil(c), c)
        }
    };
    #[allow(clippy::cast_precision_loss)]
    let positions = (0..n)
        .map(|i| {
            let (r, c) = (i / cols.max(1), i % cols.max(1));
            [origin[0] + c as f64 * spacing[0], origin[1] + r as f64 * spacing[1], origin[2]]
        })
        .collect();
    Layout { kind: LayoutKind::Grid { rows, cols, spacing }, positions }
}

/// A layout: a grid or a list of positions, one per vehicle, each within
/// the domain's reach, none two closer than the vehicles touch. With a
/// `ground` site (launch pads and landing spots), each position is on or
/// above the ground and inside every geofence.
fn layout(
    ev: &mut Eval<'_>,
    e: &ast::Expr,
    what: &str,
    n: usize,
    vehicle: &ir::Vehicle,
    ground: Option<&Site>,
) -> Option<Layout> {
    let v = ev.eval(e);
    let (layout, span) = match v {
        Value::Layout(LayoutVal::Grid { rows, cols, spacing, origin, span }) => {
            if let (Some(r), Some(c)) = (rows, cols) {
                if r * c < n {
                    ev.errors.push(LowerError::LayoutCount {
                        what: what.into(),
                        found: r * c,
                        expected: n,
                        span,
                        help: Some(format!("a grid of {r} × {c} holds {}; give more rows or columns, or leave one out to fit the fleet", r * c)),
                    });
                    return None;
                }
            }
            (grid_positions(n, rows, cols, spacing, origin), span)
        }
        Value::List(items) => {
            let mut pts = Vec::with_capacity(items.len());
            for it in items {
                match check(it, &Ty::Vec3(Dim::LENGTH), e.span) {
                    Ok(Value::Vector(c, _)) => pts.push([c[0], c[1], c[2]]),
                    Ok(_) => return None,
                    Err(err) => {
                        ev.errors.push(err);
                        return None;
                    }
                }
            }
            if pts.len() != n {
                ev.errors.push(LowerError::LayoutCount {
                    what: what.into(),
                    found: pts.len(),
                    expected: n,
                    span: e.span,
                    help: Some("give one position per vehicle, or use `grid(spacing: 2 m)`".into()),
                });
                return None;
            }
            (Layout { kind: LayoutKind::Explicit, positions: pts }, e.span)
        }
        Value::Error => return None,
        other => {
            ev.errors.push(LowerError::TypeMismatch {
                expected: "a layout: `grid(spacing: 2 m) at (x, y, z)` or a list of positions".into(),
                found: other.describe(),
                span: e.span,
                help: None,
            });
            return None;
        }
    };
    // Where position i is written: its element of a list literal, else the
    // whole layout.
    let at = |i: usize| match &e.kind {
        ast::ExprKind::List(items) if items.len() == layout.positions.len() => items[i].span,
        _ => span,
    };
    if let Some((i, p)) = layout.positions.iter().enumerate().find(|(_, p)| !within_reach(&p[..])) {
        ev.errors.push(LowerError::OutOfRange {
            what: format!("position {i} of {what}"),
            constraint: format!("within {} m (100 km) of the origin", fmt_num(crate::limits::MAX_DISTANCE_M)),
            value: format!("{} m away", fmt_num(crate::math::hypot_len(&p[..]))),
            span: at(i),
            help: Some(
                "a show is flown within 100 km of its origin: check the spacing, the units and the exponent".into(),
            ),
        });
        return None;
    }
    if let Some(site) = ground {
        if !on_ground(ev, &layout.positions, what, site, at) {
            return None;
        }
    }
    // Two vehicles closer than twice their radius touch on the ground;
    // closer than their separation is the verification's to report (the
    // climbs side by side), as it says where and when.
    let sep = 2.0 * vehicle.radius;
    if let Some((d, i, j)) = crate::geom::closest::closest_pair(&layout.positions).filter(|c| c.0 < sep) {
        ev.errors.push(LowerError::OutOfRange {
            what: format!("the distance between positions {i} and {j} of {what}"),
            constraint: format!("at least twice the vehicles' radius ({} m)", fmt_num(sep)),
            value: format!("{} m", fmt_num(d)),
            span: at(j),
            help: Some(format!(
                "the vehicles would touch on the ground: spread the positions to at least {} m apart{}",
                fmt_num(sep),
                if matches!(layout.kind, LayoutKind::Grid { .. }) {
                    format!(" (`grid(spacing: {} m)`)", fmt_num(sep))
                } else {
                    String::new()
                }
            )),
        });
        return None;
    }
    Some(layout)
}

/// Checks pads or landing spots against the ground (z ≥ 0) and every
/// geofence of the site, reporting the first position that is not on the
/// site at `at(i)`, where it is written.
fn on_ground(ev: &mut Eval<'_>, positions: &[[f64; 3]], what: &str, site: &Site, at: impl Fn(usize) -> Span) -> bool {
    if let Some((i, p)) = positions.iter().enumerate().find(|(_, p)| p[2] < 0.0) {
        ev.errors.push(LowerError::BelowGround {
            what: what.into(),
            index: i,
            z: format!("{} m", fmt_num(p[2])),
            depth: format!("{} m", fmt_num(-p[2])),
            span: at(i),
            help: Some(format!(
                "vehicles {} on the ground, z = 0 m: give every position z ≥ 0 m (`at (x, y, 0 m)`)",
                if what.contains("landing") { "land" } else { "take off" }
            )),
        });
        return false;
    }
    // A vehicle on its pad is on the ground, so the pad is under the
    // ceiling: one above it would start the flight out of bounds (and
    // make the passes plan a descent of kilometres).
    if let Some((i, p)) = positions.iter().enumerate().find(|(_, p)| p[2] > site.max_altitude) {
        ev.errors.push(LowerError::AboveCeiling {
            what: what.into(),
            index: i,
            z: format!("{} m", fmt_num(p[2])),
            ceiling: format!("{} m", fmt_num(site.max_altitude)),
            span: at(i),
            help: Some(format!(
                "pads and landing spots are on the ground: give every position z between 0 m and {} m (`at (x, y, 0 m)`)",
                fmt_num(site.max_altitude)
            )),
        });
        return false;
    }
    for f in &site.geofence {
        if let Some((i, p)) = positions.iter().enumerate().find(|(_, p)| !inside(&f.points, [p[0], p[1]])) {
            ev.errors.push(LowerError::OutsideGeofence {
                what: what.into(),
                index: i,
                position: format!("{} m, {} m", fmt_num(p[0]), fmt_num(p[1])),
                span: at(i),
                fence: f.span,
                help: Some(format!(
                    "every pad and landing spot is inside the geofence: move {what} into it, or widen the fence"
                )),
            });
            return false;
        }
    }
    for k in &site.keep_out {
        let region = crate::geom::region::Region::new(k.points.clone());
        let within = |z: f64| k.floor.is_none_or(|f| z >= f) && k.ceiling.is_none_or(|c| z <= c);
        if let Some((i, p)) =
            positions.iter().enumerate().find(|(_, p)| within(p[2]) && region.signed_distance([p[0], p[1]]) < 0.0)
        {
            ev.errors.push(LowerError::InKeepOut {
                what: what.into(),
                index: i,
                position: format!("{} m, {} m", fmt_num(p[0]), fmt_num(p[1])),
                span: at(i),
                volume: k.span,
                help: Some(format!("no pad or landing spot is inside a keep-out volume: move {what} out of it")),
            });
            return false;
        }
    }
    true
}

/// The site's `audience_distance` against the viewpoints: there must be
/// one to keep it from (else nothing would be checked), and every pad and
/// landing spot keeps it.
fn audience_kept(ev: &mut Eval<'_>, site: &Site, vps: &[Viewpoint], pads: &[(Option<&Layout>, &str, Span); 2]) {
    let (Some(limit), Some(span)) = (site.audience_distance, site.audience_distance_span) else { return };
    if vps.is_empty() {
        ev.errors.push(LowerError::NoAudience {
            span,
            help: Some("say where the audience is (`viewpoint crowd at (0 m, -40 m, 1.7 m)`), or leave `audience_distance` out".into()),
        });
        return;
    }
    for (layout, what, at) in pads {
        let Some(layout) = layout else { continue };
        for vp in vps {
            let region = crate::geom::region::Region::new(vp.footprint());
            let near = layout
                .positions
                .iter()
                .enumerate()
                .map(|(i, p)| (i, p, region.signed_distance([p[0], p[1]])))
                .filter(|x| x.2 < limit)
                .min_by(|a, b| a.2.total_cmp(&b.2));
            if let Some((i, p, d)) = near {
                let shown = |x: f64| fmt_num((x * 1000.0).round() / 1000.0);
                ev.errors.push(LowerError::NearAudience {
                    what: (*what).into(),
                    index: i,
                    position: format!("{} m, {} m", shown(p[0]), shown(p[1])),
                    distance: format!(
                        "{} m from viewpoint {}, nearer than the site's audience_distance of {} m",
                        shown(d.max(0.0)),
                        vp.name,
                        shown(limit)
                    ),
                    span: *at,
                    viewpoint: vp.span,
                    help: Some(format!(
                        "move {what} at least {} m further from the audience, or lower `audience_distance` if the site's permit allows",
                        shown(((limit - d) * 10.0).ceil() / 10.0)
                    )),
                });
                return;
            }
        }
    }
}

/// Whether a point is inside (or on) a convex polygon given counter-clockwise.
fn inside(poly: &[[f64; 2]], p: [f64; 2]) -> bool {
    let n = poly.len();
    (0..n).all(|i| {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        let cross = (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]);
        // A pad on the fence line is inside (to a micrometre per metre).
        cross >= -1e-6 * ((b[0] - a[0]).hypot(b[1] - a[1])).max(1.0)
    })
}

fn within_reach(p: &[f64]) -> bool {
    crate::math::hypot_len(p) <= crate::limits::MAX_DISTANCE_M
}

fn frame_period(ev: &mut Eval<'_>, e: &ast::Expr) -> Option<f64> {
    let v = ev.eval(e);
    let (x, d) = match v {
        Value::Num(x, d) => (x, d),
        Value::Error => return None,
        other => {
            ev.errors.push(LowerError::TypeMismatch {
                expected: "a frame rate (2 Hz) or a period (0.5 s)".into(),
                found: other.describe(),
                span: e.span,
                help: None,
            });
            return None;
        }
    };
    let period = match d {
        Dim::FREQUENCY => 1.0 / x,
        Dim::TIME => x,
        _ => {
            // A rate or a period, both are fine: say so.
            let mut err = super::types::unit_error(Dim::FREQUENCY, d, e.span);
            if let LowerError::MissingUnit { expected, help, .. } | LowerError::UnitMismatch { expected, help, .. } =
                &mut err
            {
                *expected = "a frame rate or the time between frames".into();
                *help = Some("give a rate or a period: `frames 2 Hz` or `frames 0.5 s`".into());
            }
            ev.errors.push(err);
            return None;
        }
    };
    if !(0.01..=60.0).contains(&period) || !period.is_finite() {
        // In the unit it is written in: `0 Hz`, not an infinite period.
        let value = if d == Dim::FREQUENCY { format!("{} Hz", fmt_num(x)) } else { format!("{} s", fmt_num(x)) };
        ev.errors.push(LowerError::OutOfRange {
            what: "the time between goal frames".into(),
            constraint: "from 0.01 s to 60 s (100 Hz to 1/60 Hz)".into(),
            value,
            span: e.span,
            help: Some("goal frames are keyframes of the trajectories; 1 to 10 Hz suits most shows".into()),
        });
        return None;
    }
    Some(period)
}

fn viewpoint(ev: &mut Eval<'_>, v: &ast::Viewpoint, i: usize) -> Option<Viewpoint> {
    let (position, area) = if v.area {
        let a = super::area::area(ev, v);
        (a.as_ref().map(crate::ir::Area::centre), a)
    } else {
        (point(ev, v), None)
    };
    let (position, area) = (position?, area);
    let weight = match &v.weight {
        None => None,
        Some(w) => match ev.eval(w) {
            Value::Inf => None,
            Value::Num(x, Dim::NONE) if x >= 0.0 => Some(x),
            Value::Num(x, Dim::NONE) => {
                ev.errors.push(LowerError::OutOfRange {
                    what: "a viewpoint's weight ĉ".into(),
                    constraint: "0 or more (or `inf`)".into(),
                    value: fmt_num(x),
                    span: w.span,
                    help: Some(
                        "ĉ = 0 optimises the 2D view only, `inf` keeps the volumetric goals; 0.5 is a good middle"
                            .into(),
                    ),
                });
                return None;
            }
            Value::Error => return None,
            other => {
                ev.errors.push(LowerError::TypeMismatch {
                    expected: "a plain number or `inf`".into(),
                    found: other.describe(),
                    span: w.span,
                    help: Some("`weight 0.5`".into()),
                });
                return None;
            }
        },
    };
    let fov = match &v.fov {
        None => crate::ir::DEFAULT_FOV,
        Some(f) => fov(ev, f)?,
    };
    let share = match &v.share {
        None => None,
        Some(e) => Some(share(ev, e)?),
    };
    let name = v.name.as_ref().map_or_else(|| format!("viewpoint_{i}"), |n| n.name.clone());
    Some(Viewpoint { name, position, weight, fov, span: v.span, fov_span: v.fov.as_ref().map(|f| f.span), area, share })
}

/// A viewpoint's share of the audience (`share S`): a plain number more
/// than 0.
fn share(ev: &mut Eval<'_>, e: &ast::Expr) -> Option<f64> {
    match ev.eval(e) {
        Value::Num(x, Dim::NONE) if x > 0.0 && x.is_finite() => Some(x),
        Value::Num(x, Dim::NONE) => {
            ev.errors.push(LowerError::OutOfRange {
                what: "a viewpoint's share of the audience".into(),
                constraint: "more than 0 and finite".into(),
                value: fmt_num(x),
                span: e.span,
                help: Some(
                    "a share weighs a viewpoint against the others the goals are optimised for (1 unless given); \
                     to keep a viewpoint's figures without optimising for it, give it no `weight`"
                        .into(),
                ),
            });
            None
        }
        Value::Error => None,
        other => {
            ev.errors.push(LowerError::TypeMismatch {
                expected: "a plain number".into(),
                found: other.describe(),
                span: e.span,
                help: Some("`share 2`: twice the audience of a viewpoint of share 1".into()),
            });
            None
        }
    }
}

/// A point viewpoint's position (`at POS`), m; no area clause on it.
fn point(ev: &mut Eval<'_>, v: &ast::Viewpoint) -> Option<[f64; 3]> {
    if !super::area::point_clauses(ev, v) {
        return None;
    }
    let pos = ev.eval(&v.position);
    let position = match check(pos, &Ty::Vec3(Dim::LENGTH), v.position.span) {
        Ok(Value::Vector(c, _)) if !within_reach(&c) => {
            ev.errors.push(LowerError::OutOfRange {
                what: "a viewpoint".into(),
                constraint: format!("within {} m (100 km) of the origin", fmt_num(crate::limits::MAX_DISTANCE_M)),
                value: format!("{} m away", fmt_num(crate::math::hypot_len(&c))),
                span: v.position.span,
                help: Some("a viewpoint is where the audience stands, within sight of the show".into()),
            });
            return None;
        }
        Ok(Value::Vector(c, _)) => [c[0], c[1], c[2]],
        Ok(_) => return None,
        Err(e) => {
            ev.errors.push(e);
            return None;
        }
    };
    Some(position)
}

/// A viewpoint's field of view: an angle within the cone's range (more
/// than 0°, at most 179°).
fn fov(ev: &mut Eval<'_>, f: &ast::Expr) -> Option<f64> {
    let x = match ev.eval(f) {
        Value::Num(x, d) if d == Dim::ANGLE => x,
        Value::Error => return None,
        other => {
            ev.errors.push(LowerError::TypeMismatch {
                expected: "an angle".into(),
                found: other.describe(),
                span: f.span,
                help: Some("`fov 60°` (or `fov 60 deg`): the full angle of the view cone".into()),
            });
            return None;
        }
    };
    let l = &crate::limits::FOV;
    if !l.contains(x) {
        ev.errors.push(LowerError::OutOfRange {
            what: "a viewpoint's field of view".into(),
            constraint: super::props::limit_text(l, Dim::ANGLE),
            value: super::types::fmt_quantity(x, Dim::ANGLE),
            span: f.span,
            help: Some(
                "the field of view is the full angle of the cone the viewpoint sees; 60° (the default) is a person's comfortable view, a wide-angle camera's about 90°".into(),
            ),
        });
        return None;
    }
    Some(x)
}

/// Site defaults: ground to 120 m (a common legal ceiling), horizontal
/// moves above 2 m.
fn site(ev: &mut Eval<'_>, block: Option<&ast::PropBlock>) -> Site {
    let mut site = Site {
        min_altitude: 0.0,
        max_altitude: 120.0,
        min_nav_altitude: 2.0,
        geofence: vec![],
        origin: None,
        keep_out: vec![],
        audience_distance: None,
        audience_distance_span: None,
    };
    let Some(b) = block else { return site };
    let p = Props::new(
        ev,
        "site",
        b,
        &["min_altitude", "max_altitude", "min_nav_altitude", "origin", "audience_distance"],
        &["geofence", "keep_out"],
    );
    site.min_altitude = p.num(ev, "min_altitude", Dim::LENGTH, Range::NonNegative, site.min_altitude);
    site.max_altitude = p.num(ev, "max_altitude", Dim::LENGTH, Range::Positive, site.max_altitude);
    site.min_nav_altitude = p.num(ev, "min_nav_altitude", Dim::LENGTH, Range::NonNegative, site.min_nav_altitude);
    if site.max_altitude <= site.min_altitude.max(site.min_nav_altitude) {
        if let Some(e) = p.expr(ev, "max_altitude") {
            ev.errors.push(LowerError::OutOfRange {
                what: "`max_altitude`".into(),
                constraint: "above the minimum and navigation altitudes".into(),
                value: format!("{} m", fmt_num(site.max_altitude)),
                span: e.span,
                help: None,
            });
        }
    }
    for prop in p.all("geofence") {
        if let Some(e) = expr_of(ev, prop) {
            if let Some(f) = fence(ev, e) {
                site.geofence.push(f);
            }
        }
    }
    for prop in p.all("keep_out") {
        if let Some(k) = keep_out(ev, prop) {
            site.keep_out.push(k);
        }
    }
    if let Some(e) = p.expr(ev, "audience_distance") {
        site.audience_distance_span = Some(e.span);
        site.audience_distance = number(ev, e, "audience_distance", Dim::LENGTH, Range::Positive);
    }
    if let Some(ob) = p.block(ev, "origin") {
        let o = Props::new(ev, "origin", ob, &["latitude", "longitude", "altitude", "heading"], &[]);
        let lat = o.required(ev, "latitude", Dim::ANGLE, Range::Within(-90f64.to_radians(), 90f64.to_radians()));
        let lon = o.required(ev, "longitude", Dim::ANGLE, Range::Within(-180f64.to_radians(), 180f64.to_radians()));
        let alt = o.num(ev, "altitude", Dim::LENGTH, Range::Within(-500.0, 9000.0), 0.0);
        let heading = o.num(ev, "heading", Dim::ANGLE, Range::Within(-360f64.to_radians(), 360f64.to_radians()), 0.0);
        if let (Some(lat), Some(lon)) = (lat, lon) {
            site.origin = Some(GeoOrigin {
                latitude_deg: lat.to_degrees(),
                longitude_deg: lon.to_degrees(),
                altitude_m: alt,
                heading_deg: heading.to_degrees().rem_euclid(360.0),
            });
        }
    }
    site
}

/// A keep-out volume: `keep_out [corners]` (from the ground up, without a
/// top) or `keep_out { corners [...] floor H ceiling H }`.
fn keep_out(ev: &mut Eval<'_>, prop: &ast::Prop) -> Option<KeepOut> {
    let example = "`keep_out { corners [(0 m, 0 m), (10 m, 0 m), (10 m, 10 m), (0 m, 10 m)], ceiling 30 m }`";
    let (corners, floor, ceiling, span) = match &prop.value {
        ast::PropValue::Expr(e) => (e, None, None, e.span),
        ast::PropValue::Block(b) => {
            let k = Props::new(ev, "keep_out", b, &["corners", "floor", "ceiling"], &[]);
            let floor = k.num_opt(ev, "floor", Dim::LENGTH, Range::Within(0.0, crate::limits::MAX_DISTANCE_M));
            let ceiling = k.num_opt(ev, "ceiling", Dim::LENGTH, Range::Within(0.0, crate::limits::MAX_DISTANCE_M));
            let Some(corners) = k.get("corners") else {
                ev.errors.push(LowerError::MissingProperty {
                    block: "keep_out".into(),
                    key: "corners".into(),
                    span: Span::new(b.span.start, b.span.start + 1),
                    help: Some(format!("a keep-out volume is a polygon's prism: {example}")),
                });
                return None;
            };
            let e = expr_of(ev, corners)?;
            if let (Some(f), Some(c)) = (floor, ceiling)
                && f >= c
            {
                ev.errors.push(LowerError::BadKeepOut {
                    reason: format!("its floor ({} m) is not below its ceiling ({} m)", fmt_num(f), fmt_num(c)),
                    span: b.span,
                    help: Some("give the heights between which vehicles keep out, the floor below the ceiling".into()),
                });
                return None;
            }
            (e, floor, ceiling, b.span)
        }
    };
    let pts = corner_list(ev, corners)?;
    let bad = |ev: &mut Eval<'_>, reason: String| {
        ev.errors.push(LowerError::BadKeepOut {
            reason,
            span: corners.span,
            help: Some(format!("give the corners of a polygon in order, its edges never crossing: {example}")),
        });
        None
    };
    if pts.len() < 3 {
        return bad(ev, format!("{} corners; a polygon has at least 3", pts.len()));
    }
    if let Some(p) = pts.iter().find(|p| !within_reach(&p[..])) {
        ev.errors.push(LowerError::OutOfRange {
            what: "a keep-out corner".into(),
            constraint: format!("within {} m (100 km) of the origin", fmt_num(crate::limits::MAX_DISTANCE_M)),
            value: format!("({} m, {} m)", fmt_num(p[0]), fmt_num(p[1])),
            span: corners.span,
            help: Some(
                "a keep-out volume is part of a show site: its corners are metres to kilometres from the origin".into(),
            ),
        });
        return None;
    }
    if !crate::geom::region::Region::new(pts.clone()).is_simple() {
        return bad(ev, "its edges cross or touch, or its corners are on one line".into());
    }
    Some(KeepOut { points: pts, floor, ceiling, span })
}

/// A list of `(x, y)` lengths: a geofence's or keep-out volume's corners.
fn corner_list(ev: &mut Eval<'_>, e: &ast::Expr) -> Option<Vec<[f64; 2]>> {
    let v = ev.eval(e);
    match check(v, &Ty::List(Box::new(Ty::Vec2(Dim::LENGTH))), e.span) {
        Ok(Value::List(items)) => Some(
            items
                .into_iter()
                .filter_map(|v| if let Value::Vector(c, _) = v { Some([c[0], c[1]]) } else { None })
                .collect(),
        ),
        Ok(_) => None,
        Err(err) => {
            ev.errors.push(err);
            None
        }
    }
}

fn fence(ev: &mut Eval<'_>, e: &ast::Expr) -> Option<Fence> {
    let pts = corner_list(ev, e)?;
    let bad = |ev: &mut Eval<'_>, reason: String| {
        ev.errors.push(LowerError::BadGeofence {
            reason,
            span: e.span,
            help: Some("give the corners of a convex polygon in order: `geofence [(-50 m, -50 m), (50 m, -50 m), (50 m, 50 m), (-50 m, 50 m)]`".into()),
        });
        None
    };
    if pts.len() < 3 {
        return bad(ev, format!("{} corners; a polygon has at least 3", pts.len()));
    }
    if let Some(p) = pts.iter().find(|p| !within_reach(&p[..])) {
        ev.errors.push(LowerError::OutOfRange {
            what: "a geofence corner".into(),
            constraint: format!("within {} m (100 km) of the origin", fmt_num(crate::limits::MAX_DISTANCE_M)),
            value: format!("({} m, {} m)", fmt_num(p[0]), fmt_num(p[1])),
            span: e.span,
            help: Some("a geofence bounds a show site: its corners are metres to kilometres from the origin".into()),
        });
        return None;
    }
    let n = pts.len();
    let cross = |i: usize| {
        let (a, b, c) = (pts[i], pts[(i + 1) % n], pts[(i + 2) % n]);
        (b[0] - a[0]) * (c[1] - b[1]) - (b[1] - a[1]) * (c[0] - b[0])
    };
    let signs: Vec<f64> = (0..n).map(cross).collect();
    let pos = signs.iter().filter(|s| **s > 1e-12).count();
    let neg = signs.iter().filter(|s| **s < -1e-12).count();
    if pos > 0 && neg > 0 {
        return bad(ev, "its corners turn both ways".into());
    }
    if pos == 0 && neg == 0 {
        return bad(ev, "its corners are on one line".into());
    }
    // Winding: the sum of the turns also catches a star that turns one way.
    let area2: f64 = (0..n).map(|i| pts[i][0] * pts[(i + 1) % n][1] - pts[(i + 1) % n][0] * pts[i][1]).sum();
    let mut points = pts;
    if area2 < 0.0 {
        points.reverse();
    }
    let total_turn: f64 = (0..n)
        .map(|i| {
            let (a, b, c) = (points[i], points[(i + 1) % n], points[(i + 2) % n]);
            let u = (b[0] - a[0], b[1] - a[1]);
            let w = (c[0] - b[0], c[1] - b[1]);
            (u.0 * w.1 - u.1 * w.0).atan2(u.0 * w.0 + u.1 * w.1)
        })
        .sum();
    if (total_turn - std::f64::consts::TAU).abs() > 1e-6 {
        return bad(ev, "it crosses itself".into());
    }
    Some(Fence { points, span: e.span })
}

/// The most points one frame may be sampled into: beyond this a frame's
/// point set alone takes more than a gigabyte.
pub const MAX_FRAME_POINTS: u64 = 40_000_000;

fn sampling(ev: &mut Eval<'_>, block: Option<&ast::PropBlock>, n: usize) -> Sampling {
    let mut s = Sampling { points_per_vehicle: 100, seed: 1, max_iterations: 100, tolerance: 1e-6 };
    let Some(b) = block else { return s };
    let p = Props::new(ev, "sampling", b, &["points_per_vehicle", "seed", "max_iterations", "tolerance"], &[]);
    // Points per vehicle times the fleet is what one frame holds.
    let most = (MAX_FRAME_POINTS / (n.max(1) as u64)).clamp(1, 100_000);
    #[allow(clippy::cast_possible_truncation)]
    {
        s.points_per_vehicle = p.count(ev, "points_per_vehicle", 1, most, 100.min(most)) as usize;
        s.max_iterations = p.count(ev, "max_iterations", 1, 100_000, 100) as usize;
    }
    s.seed = p.count(ev, "seed", 0, u64::from(u32::MAX), 1);
    s.tolerance = p.num(ev, "tolerance", Dim::NONE, Range::Within(0.0, 1.0), s.tolerance);
    s
}

fn spline(ev: &mut Eval<'_>, block: Option<&ast::PropBlock>) -> SplineSettings {
    let Some(b) = block else {
        return SplineSettings { speed_samples: 4 };
    };
    let p = Props::new(ev, "spline", b, &["speed_samples"], &[]);
    #[allow(clippy::cast_possible_truncation)]
    SplineSettings { speed_samples: p.count(ev, "speed_samples", 1, 64, 4) as usize }
}

fn output(ev: &mut Eval<'_>, block: Option<&ast::PropBlock>) -> OutputSettings {
    let Some(b) = block else {
        return OutputSettings { table_rate: 10.0 };
    };
    let p = Props::new(ev, "output", b, &["table_rate"], &[]);
    OutputSettings { table_rate: p.num(ev, "table_rate", Dim::FREQUENCY, Range::Within(0.1, 1000.0), 10.0) }
}

/// The `assignment` block: `balance distance` (the default, the paper's
/// least total squared distance) or `balance energy`, with its weight
/// `balance_weight` (λ, 0 to 10, default 1).
fn assignment(ev: &mut Eval<'_>, block: Option<&ast::PropBlock>, n: usize) -> ir::AssignSettings {
    let Some(b) = block else { return ir::AssignSettings::default() };
    let p = Props::new(ev, "assignment", b, &["balance", "balance_weight"], &[]);
    let balance = p.word(ev, "balance", "balance", &["distance", "energy"], "distance");
    let weight = p.num_opt(ev, "balance_weight", Dim::NONE, Range::Within(0.0, 10.0));
    if balance != "energy" {
        if let Some(w) = p.get("balance_weight") {
            // The weight of a balance that is off: the designer meant it
            // on (add it), or turned it off on purpose (the weight goes).
            let (edit, help) = match p.get("balance") {
                None => (
                    crate::diag::Suggestion::replace(Span::new(w.span.start, w.span.start), "balance energy, "),
                    "`balance_weight` weighs `balance energy`, which is off: add `balance energy` to the block (or remove the weight)",
                ),
                Some(_) => (
                    crate::diag::Suggestion::replace(w.span, ""),
                    "`balance_weight` weighs `balance energy`, and this block says `balance distance`: remove the weight (or write `balance energy`)",
                ),
            };
            ev.errors.push(LowerError::BalanceUnused { span: w.key.span, help: Some(help.into()), edit });
        }
        return ir::AssignSettings::default();
    }
    if n > ir::AssignSettings::MAX_FLEET {
        if let Some(e) = p.expr(ev, "balance") {
            ev.errors.push(LowerError::BalanceFleet {
                vehicles: n,
                most: ir::AssignSettings::MAX_FLEET,
                span: e.span,
                help: Some(format!(
                    "the energy-balanced matchings hold a cost for every vehicle-goal pair; for a fleet over {} write `balance distance` (the default)",
                    ir::AssignSettings::MAX_FLEET
                )),
                edit: crate::diag::Suggestion::replace(e.span, "distance"),
            });
        }
        return ir::AssignSettings::default();
    }
    ir::AssignSettings { balance_energy: Some(weight.unwrap_or(ir::AssignSettings::DEFAULT_WEIGHT)) }
}

fn simulation(ev: &mut Eval<'_>, block: Option<&ast::PropBlock>, n: usize) -> Simulation {
    let mut s = Simulation::default();
    let Some(b) = block else { return s };
    let p = Props::new(
        ev,
        "simulation",
        b,
        &["step", "control_rate", "horizon", "seed", "gains", "wind", "noise", "thresholds"],
        &["failure"],
    );
    s.step = p.num(ev, "step", Dim::TIME, Range::Within(1e-4, 0.1), s.step);
    s.control_rate = p.num(ev, "control_rate", Dim::FREQUENCY, Range::Within(1.0, 1000.0), s.control_rate);
    s.horizon = p.num(ev, "horizon", Dim::TIME, Range::Within(0.1, 60.0), s.horizon);
    s.seed = p.count(ev, "seed", 0, u64::from(u32::MAX), 1);
    s.disturbances.position_noise = p.num(ev, "noise", Dim::LENGTH, Range::Within(0.0, 10.0), 0.0);
    if let Some(g) = p.block(ev, "gains") {
        let names = ["along_p", "along_d", "cross_p", "cross_d", "feed_forward", "lookahead"];
        let gp = Props::new(ev, "gains", g, &names, &[]);
        let d = s.gains.clone();
        s.gains = Gains {
            along_p: gp.num(ev, "along_p", Dim::NONE, Range::NonNegative, d.along_p),
            along_d: gp.num(ev, "along_d", Dim::NONE, Range::NonNegative, d.along_d),
            cross_p: gp.num(ev, "cross_p", Dim::NONE, Range::NonNegative, d.cross_p),
            cross_d: gp.num(ev, "cross_d", Dim::NONE, Range::NonNegative, d.cross_d),
            feed_forward: gp.num(ev, "feed_forward", Dim::NONE, Range::NonNegative, d.feed_forward),
            lookahead: gp.num(ev, "lookahead", Dim::TIME, Range::Within(0.0, 10.0), d.lookahead),
        };
    }
    if let Some(w) = p.block(ev, "wind") {
        let wp = Props::new(ev, "wind", w, &["speed", "from", "turbulence"], &[]);
        s.disturbances.wind_speed = wp.num(ev, "speed", Dim::SPEED, Range::Within(0.0, 40.0), 0.0);
        s.disturbances.wind_from = wp.num(ev, "from", Dim::ANGLE, Range::Any, 0.0);
        let t = wp.word(ev, "turbulence", "turbulence level", &["none", "light", "moderate", "severe"], "none");
        s.disturbances.turbulence = match t.as_str() {
            "light" => Turbulence::Light,
            "moderate" => Turbulence::Moderate,
            "severe" => Turbulence::Severe,
            _ => Turbulence::None,
        };
    }
    if let Some(t) = p.block(ev, "thresholds") {
        let tp = Props::new(ev, "thresholds", t, &["tracking_p99", "synchrony_p99"], &[]);
        s.thresholds.max_tracking_p99 = tp.num_opt(ev, "tracking_p99", Dim::LENGTH, Range::Positive);
        s.thresholds.max_synchrony_p99 = tp.num_opt(ev, "synchrony_p99", Dim::LENGTH, Range::Positive);
    }
    for f in p.all("failure") {
        let Some(fb) = block_of(ev, f) else { continue };
        let fp = Props::new(ev, "failure", fb, &["drone", "time", "mode"], &[]);
        let vehicle = fp.expr(ev, "drone").and_then(|e| count(ev, e, "the failing vehicle", 0, n as u64 - 1));
        let at = fp.required(ev, "time", Dim::TIME, Range::NonNegative);
        let mode = fp.word(ev, "mode", "failure mode", &["hover", "drop"], "hover");
        if fp.get("drone").is_none() {
            ev.errors.push(LowerError::MissingProperty {
                block: "failure".into(),
                key: "drone".into(),
                span: fb.span,
                help: Some("add `drone 3` (vehicles are numbered from 0)".into()),
            });
        }
        if let (Some(v), Some(at)) = (vehicle, at) {
            #[allow(clippy::cast_possible_truncation)]
            s.disturbances.failures.push(Failure {
                vehicle: v as usize,
                at,
                mode: if mode == "drop" { FailureMode::Drop } else { FailureMode::Hover },
            });
        }
    }
    let _ = number;
    s
}
