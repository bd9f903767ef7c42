//! Unit-level tests of lowering: small shows through
//! `driver::compile_bytes`, asserting on the IR (SI units, defaults,
//! shapes, the timeline) and on the diagnostics of wrong input.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::f64::consts::PI;

use showc::driver::{self, Compiled};
use showc::ir::{self, Ease, LayoutKind, Scene, SeparationModel, Shape, Spare};

// ---------------------------------------------------------------- helpers

const PRELUDE: &str = "import std::vehicles::*\nimport std::shapes::*\nimport std::colors::*\n";

fn compile(src: &str) -> Compiled {
    driver::compile_bytes("test.show", src.as_bytes(), None)
}

/// Lowers a whole file; panics with the diagnostics on any error.
fn lower_file(src: &str) -> ir::Show {
    let c = compile(src);
    assert!(!c.diags.has_errors(), "errors for\n{src}\n{:?}", c.diags);
    c.ir.expect("an IR when there is no error")
}

/// `show "t" { BODY }` after imports of the stdlib.
fn wrap(body: &str) -> String {
    format!("{PRELUDE}show \"t\" {{\n{body}\n}}\n")
}

/// Lowers a show body.
fn lower(body: &str) -> ir::Show {
    lower_file(&wrap(body))
}

const FLEET: &str = "fleet 4 × paper_quadrotor\n";

/// A show of 4 paper quadrotors and one keyframe placing `shape`.
fn one_shape(shape: &str) -> Shape {
    let ir = lower(&format!("{FLEET}at 0 s {{ {shape} }}"));
    ir.timeline.keyframes[0].actors[0].shape.clone()
}

/// The codes of every diagnostic of a show body, sorted.
fn body_codes(body: &str) -> Vec<String> {
    let c = compile(&wrap(body));
    let mut v = c.diags.codes();
    v.sort();
    v
}

/// Asserts that the diagnostics include `code`, that there is an error,
/// and no IR.
#[track_caller]
fn fails_with(body: &str, code: &str) -> Compiled {
    let c = compile(&wrap(body));
    let got = c.diags.codes();
    assert!(got.iter().any(|g| g == code), "expected {code} for\n{body}\ngot {got:?}");
    assert!(c.diags.has_errors(), "{body}");
    assert!(c.ir.is_none(), "{body}");
    c
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1.0)
}

#[track_caller]
fn approx(a: f64, b: f64) {
    assert!(close(a, b), "{a} != {b}");
}

#[track_caller]
fn approx3(a: [f64; 3], b: [f64; 3]) {
    assert!(a.iter().zip(b).all(|(x, y)| close(*x, y)), "{a:?} != {b:?}");
}

fn deg(x: f64) -> f64 {
    x * PI / 180.0
}

fn root() -> std::path::PathBuf {
    std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn paper(name: &str) -> ir::Show {
    let path = root().join("shows/paper").join(name);
    let c = driver::compile_file(&path);
    assert!(c.diags.is_empty(), "{name}: {:?}", c.diags);
    c.ir.expect("the paper shows lower")
}

/// The vehicle a `vehicle` item gives, flown by a fleet of 2.
fn vehicle(def: &str, name: &str) -> ir::Vehicle {
    let src = format!("{PRELUDE}{def}\nshow \"t\" {{\nfleet 2 × {name}\nat 0 s {{ sphere(radius: 3 m) }}\n}}\n");
    lower_file(&src).fleet.vehicle
}

/// Peels transforms off a shape, outermost first, naming each.
fn layers(s: &Shape) -> (Vec<String>, &Shape) {
    let mut out = vec![];
    let mut cur = s;
    loop {
        cur = match cur {
            Shape::Translate { offset, shape } => {
                out.push(format!("at{offset:?}"));
                shape
            }
            Shape::Rotate { angles, shape } => {
                out.push(format!("rotate{:?}", angles.map(|a| (a.to_degrees() * 1e6).round() / 1e6)));
                shape
            }
            Shape::Scale { factors, shape } => {
                out.push(format!("scale{factors:?}"));
                shape
            }
            Shape::Colour { rgb, shape } => {
                out.push(format!("colour{:?}", rgb.0.map(|c| (c * 255.0).round())));
                shape
            }
            Shape::Dark(shape) => {
                out.push("dark".into());
                shape
            }
            other => return (out, other),
        };
    }
}

// ---------------------------------------------------------------- units

#[test]
fn lengths_in_si() {
    let s = one_shape("sphere(radius: 150 cm) at (1 km, 20 cm, 5 mm)");
    let Shape::Translate { offset, shape } = s else { panic!("{s:?}") };
    approx3(offset, [1000.0, 0.2, 0.005]);
    let Shape::Sphere { radius } = *shape else { panic!() };
    approx(radius, 1.5);
    let Shape::Sphere { radius } = one_shape("sphere(radius: 2500 mm)") else { panic!() };
    approx(radius, 2.5);
    let Shape::Sphere { radius } = one_shape("sphere(radius: 0.003 km)") else { panic!() };
    approx(radius, 3.0);
    let Shape::Sphere { radius } = one_shape("sphere(radius: 3m)") else { panic!() };
    approx(radius, 3.0);
}

#[test]
fn times_in_si() {
    let ir = lower(&format!(
        "{FLEET}frames 4 Hz\nat 0 s {{ sphere() }}\nat 250 ms {{ cube() }}\nat 0.01 h {{ sphere() }}\nat 1 min hold 0.5 min {{ cube() }}"
    ));
    let t: Vec<f64> = ir.timeline.keyframes.iter().map(|k| k.time).collect();
    assert_eq!(t.len(), 4);
    approx(t[0], 0.0);
    approx(t[1], 0.25);
    approx(t[2], 36.0);
    approx(t[3], 60.0);
    approx(ir.timeline.keyframes[3].hold, 30.0);
    approx(ir.timeline.frame_period, 0.25);
    approx(ir.timeline.end(), 90.0);
}

#[test]
fn angles_in_si() {
    for (src, want) in [("90 deg", 90.0), ("90°", 90.0), ("90 °", 90.0), ("1.5 rad", 1.5f64.to_degrees())] {
        let s = one_shape(&format!("cube() rotate {src}"));
        let Shape::Rotate { angles, .. } = s else { panic!("{src}: {s:?}") };
        approx3(angles, [0.0, 0.0, deg(want)]);
    }
    let s = one_shape("cube() rotate (10 deg, 20°, 0.5 rad)");
    let Shape::Rotate { angles, .. } = s else { panic!() };
    approx3(angles, [deg(10.0), deg(20.0), 0.5]);
}

#[test]
fn speeds_and_accelerations_in_si() {
    let v = vehicle(
        "vehicle v { radius 0.3 m\n height 0.5 m\n max_speed 36 km/h\n max_accel 2 m/s^2\n max_climb 120 m/min\n max_vertical_accel 1 m/s/s\n max_descent 100 cm/s }",
        "v",
    );
    approx(v.max_speed, 10.0);
    approx(v.max_accel, 2.0);
    approx(v.max_climb, 2.0);
    approx(v.max_vertical_accel, 1.0);
    approx(v.max_descent, 1.0);
    let v = vehicle("vehicle v { radius 0.3 m\n height 0.5 m\n max_speed 3 m/s\n max_accel 2 m/s² }", "v");
    approx(v.max_accel, 2.0);
    let v =
        vehicle("vehicle v { radius 30 cm\n height 500 mm\n max_speed 3 m/s\n max_accel 2 m·s^-2\n mass 800 g }", "v");
    approx(v.radius, 0.3);
    approx(v.height, 0.5);
    approx(v.max_accel, 2.0);
    approx(v.mass, 0.8);
}

#[test]
fn frame_rate_as_frequency_or_period() {
    let ir = lower(&format!("{FLEET}frames 4 Hz\nat 0 s {{ sphere() }}"));
    approx(ir.timeline.frame_period, 0.25);
    let ir = lower(&format!("{FLEET}frames 0.5 s\nat 0 s {{ sphere() }}"));
    approx(ir.timeline.frame_period, 0.5);
    let ir = lower(&format!("{FLEET}frames 200 ms\nat 0 s {{ sphere() }}"));
    approx(ir.timeline.frame_period, 0.2);
    let ir = lower(&format!("{FLEET}at 0 s {{ sphere() }}"));
    approx(ir.timeline.frame_period, 0.5);
}

#[test]
fn unit_errors() {
    fails_with(&format!("{FLEET}at 0 s {{ sphere(radius: 3 s) }}"), "showc::units::mismatch");
    fails_with(&format!("{FLEET}at 0 s {{ sphere(radius: 3) }}"), "showc::units::missing");
    fails_with(&format!("{FLEET}at 0 s {{ sphere(radius: 3 meters) }}"), "showc::units::unknown");
    fails_with(&format!("{FLEET}at 0 m {{ sphere() }}"), "showc::units::mismatch");
    fails_with(&format!("{FLEET}frames 2 m\nat 0 s {{ sphere() }}"), "showc::units::mismatch");
    fails_with(&format!("{FLEET}at 0 s {{ sphere() at (0 m, 0 s, 1 m) }}"), "showc::units::mismatch");
    fails_with(&format!("{FLEET}at 0 s {{ cube() rotate 2 }}"), "showc::units::missing");
    fails_with(&format!("{FLEET}at 0 s {{ cube() scale 2 m }}"), "showc::units::mismatch");
    fails_with(&format!("{FLEET}at 0 s {{ sphere(radius: 1 m + 1 s) }}"), "showc::units::mismatch");
    // The unknown unit's span is the unit's name inside the compound unit.
    let src = wrap(&format!("{FLEET}at 0 s {{ sphere(radius: 3 m/sec) }}"));
    let c = compile(&src);
    let d = c.diags.iter().next().unwrap();
    let span = showc::diag::primary_span(d.as_ref()).unwrap();
    assert_eq!(c.sources.text(span), "sec");
}

#[test]
fn arithmetic_keeps_units() {
    let Shape::Sphere { radius } = one_shape("sphere(radius: 2 m * 3 / 2 + 50 cm)") else { panic!() };
    approx(radius, 3.5);
    let Shape::Sphere { radius } = one_shape("sphere(radius: sqrt(9 m^2))") else { panic!() };
    approx(radius, 3.0);
    let Shape::Sphere { radius } = one_shape("sphere(radius: (2 m)^2 / 1 m)") else { panic!() };
    approx(radius, 4.0);
    let Shape::Sphere { radius } = one_shape("sphere(radius: 10 m * sin(30 deg))") else { panic!() };
    approx(radius, 5.0);
    // -2 ^ 2 is -(2^2).
    let s = one_shape("sphere() at (-2 ^ 2 * 1 m, 0 m, 0 m)");
    let Shape::Translate { offset, .. } = s else { panic!() };
    approx(offset[0], -4.0);
    // a - b - c is (a - b) - c.
    let s = one_shape("sphere() at (10 m - 3 m - 2 m, 0 m, 0 m)");
    let Shape::Translate { offset, .. } = s else { panic!() };
    approx(offset[0], 5.0);
}

// ---------------------------------------------------------------- vehicles

#[test]
fn paper_quadrotor_preset() {
    let ir = lower(&format!("{FLEET}at 0 s {{ sphere(radius: 3 m) }}"));
    let v = &ir.fleet.vehicle;
    assert_eq!(v.name, "paper_quadrotor");
    approx(v.radius, 0.35);
    approx(v.height, 0.8);
    approx(v.max_speed, 3.5);
    approx(v.max_accel, 2.0);
    // Unwritten limits default to the general ones.
    approx(v.max_horizontal_speed, 3.5);
    approx(v.max_climb, 3.5);
    approx(v.max_descent, 3.5);
    approx(v.max_vertical_accel, 2.0);
    // Margin 0.1 m; min separation 2r + margin.
    approx(v.margin, 0.1);
    approx(v.min_separation, 2.0 * 0.35 + 0.1);
    assert_eq!(v.separation, SeparationModel::Cylinder);
    approx(v.mass, 1.5);
    approx(v.thrust_to_weight, 2.0);
    approx(v.max_tilt, deg(35.0));
    approx(v.attitude_time_constant, 0.1);
}

#[test]
fn other_presets() {
    let ir = lower("fleet 4 × show_drone\nat 0 s { sphere(radius: 5 m) }");
    let v = &ir.fleet.vehicle;
    approx(v.min_separation, 2.0);
    approx(v.margin, 0.3);
    approx(v.max_climb, 3.0);
    approx(v.max_descent, 2.0);
    approx(v.max_tilt, deg(30.0));
    let ir = lower("fleet 4 × indoor_micro\nat 0 s { sphere(radius: 1 m) }");
    assert_eq!(ir.fleet.vehicle.separation, SeparationModel::Ellipsoid { horizontal: 0.12, vertical: 0.3 });
    approx(ir.fleet.vehicle.attitude_time_constant, 0.05);
}

#[test]
fn vehicle_defaults_for_a_new_vehicle() {
    let v = vehicle("vehicle v { radius 0.2 m\n height 0.3 m\n max_speed 5 m/s\n max_accel 3 m/s² }", "v");
    approx(v.margin, 0.1);
    approx(v.min_separation, 0.5);
    approx(v.max_horizontal_speed, 5.0);
    approx(v.max_climb, 5.0);
    approx(v.max_descent, 5.0);
    approx(v.max_vertical_accel, 3.0);
    approx(v.mass, 1.0);
    approx(v.thrust_to_weight, 2.0);
    // A margin changes the derived separation.
    let v =
        vehicle("vehicle v { radius 0.2 m\n height 0.3 m\n max_speed 5 m/s\n max_accel 3 m/s²\n margin 0.5 m }", "v");
    approx(v.min_separation, 0.9);
    // A partial limit written above the general one is an error at it, not
    // a silent cap.
    let src = format!(
        "{PRELUDE}vehicle v {{ radius 0.2 m\n height 0.3 m\n max_speed 5 m/s\n max_accel 3 m/s²\n max_climb 9 m/s }}\nshow \"t\" {{\nfleet 2 × v\nat 0 s {{ sphere(radius: 3 m) }}\n}}\n"
    );
    let c = compile(&src);
    assert_eq!(c.diags.codes(), vec!["showc::value::out_of_range"]);
    assert!(c.ir.is_none());
    // A derived one stays within it.
    let v = vehicle("vehicle v { radius 0.2 m\n height 0.3 m\n max_speed 5 m/s\n max_accel 3 m/s² }", "v");
    approx(v.max_climb, 5.0);
}

#[test]
fn vehicles_inherit_from_presets() {
    let v = vehicle("vehicle heavy : paper_quadrotor { mass 3 kg }", "heavy");
    assert_eq!(v.name, "heavy");
    approx(v.radius, 0.35);
    approx(v.height, 0.8);
    approx(v.max_speed, 3.5);
    approx(v.max_accel, 2.0);
    approx(v.mass, 3.0);
    approx(v.min_separation, 0.8);
    // The stdlib path as the base works too.
    let v = vehicle("vehicle q : std::vehicles::show_drone { max_tilt 20 deg }", "q");
    approx(v.min_separation, 2.0);
    approx(v.max_horizontal_speed, 8.0);
    approx(v.max_tilt, deg(20.0));
    // Chains of two.
    let v = vehicle("vehicle a : paper_quadrotor { mass 2 kg }\nvehicle b : a { height 1 m }", "b");
    approx(v.mass, 2.0);
    approx(v.height, 1.0);
    approx(v.radius, 0.35);
}

#[test]
fn derived_limits_follow_the_child_when_the_base_did_not_set_them() {
    // paper_quadrotor does not set min_separation: it is 2r + margin of
    // whatever radius the vehicle has, not the base's 0.8 m.
    let v = vehicle("vehicle big : paper_quadrotor { radius 0.5 m }", "big");
    approx(v.radius, 0.5);
    approx(v.min_separation, 1.1);
    let v = vehicle("vehicle wide : paper_quadrotor { margin 0.4 m }", "wide");
    approx(v.min_separation, 1.1);
    // Nor horizontal, climb and descent limits: they follow max_speed.
    let v = vehicle("vehicle fast : paper_quadrotor { max_speed 5 m/s\n max_accel 3 m/s² }", "fast");
    approx(v.max_horizontal_speed, 5.0);
    approx(v.max_climb, 5.0);
    approx(v.max_descent, 5.0);
    approx(v.max_vertical_accel, 3.0);
    // What the base did set is inherited as written.
    let v = vehicle("vehicle fast : show_drone { max_speed 10 m/s\n radius 0.25 m }", "fast");
    approx(v.max_horizontal_speed, 8.0);
    approx(v.max_climb, 3.0);
    approx(v.min_separation, 2.0);
}

#[test]
fn vehicle_errors() {
    let c =
        compile(&format!("{PRELUDE}vehicle v {{ radius 0.2 m }}\nshow \"t\" {{ fleet 2 × v\nat 0 s {{ sphere() }} }}"));
    let got = c.diags.codes();
    assert!(got.iter().filter(|c| *c == "showc::show::missing_property").count() >= 3, "{got:?}");
    assert!(c.ir.is_none());
    let c = compile(&format!(
        "{PRELUDE}vehicle v {{ radius 0.5 m\n height 1 m\n max_speed 3 m/s\n max_accel 2 m/s²\n min_separation 0.6 m }}\nshow \"t\" {{ fleet 2 × v\nat 0 s {{ sphere() }} }}"
    ));
    assert!(c.diags.codes().contains(&"showc::value::out_of_range".to_string()), "{:?}", c.diags);
    let c = compile(&format!(
        "{PRELUDE}vehicle v {{ radius 0.5 m\n height 1 m\n max_speed 3 m/s\n max_accel 2 m/s²\n speed 2 m/s }}\nshow \"t\" {{ fleet 2 × v\nat 0 s {{ sphere() }} }}"
    ));
    assert!(c.diags.codes().contains(&"showc::show::unknown_property".to_string()), "{:?}", c.diags);
    // Whatever is wrong with a vehicle, lowering it never fails silently.
    let c = compile(&format!(
        "{PRELUDE}vehicle big : show_drone {{ radius 1.5 m }}\nshow \"t\" {{ fleet 2 × big\nat 0 s {{ sphere() }} }}"
    ));
    assert!(c.ir.is_some() || c.diags.has_errors(), "no IR and no error");
    // Here the inherited 2 m is less than twice the new radius: the error
    // points at the radius that makes it so.
    assert_eq!(c.diags.codes(), ["showc::value::out_of_range"]);
    let span = showc::diag::primary_span(c.diags.iter().next().unwrap().as_ref()).unwrap();
    assert_eq!(c.sources.text(span), "1.5 m");
}

#[test]
fn fleet_count_and_errors() {
    for n in [1, 7, 15, 40] {
        let ir = lower(&format!("fleet {n} × paper_quadrotor\nat 0 s {{ sphere(radius: 5 m) }}"));
        assert_eq!(ir.fleet.count, n);
        assert_eq!(ir.launch.positions.len(), n);
        assert_eq!(ir.landing.positions.len(), n);
        assert_eq!(ir.park.positions.len(), n);
        assert_eq!(ir.timeline.keyframes[0].vehicles, n);
    }
    let ir = lower("let n = 3 * 2\nfleet n × paper_quadrotor\nat 0 s { sphere(radius: 5 m) }");
    assert_eq!(ir.fleet.count, 6);
    fails_with("fleet 0 × paper_quadrotor\nat 0 s { sphere() }", "showc::value::out_of_range");
    fails_with("fleet 2.5 × paper_quadrotor\nat 0 s { sphere() }", "showc::value::not_integer");
    fails_with("fleet 2 m × paper_quadrotor\nat 0 s { sphere() }", "showc::units::mismatch");
    fails_with("fleet 2 × sphere\nat 0 s { sphere() }", "showc::types::mismatch");
    fails_with("fleet 2 × nothing\nat 0 s { sphere() }", "showc::names::unknown");
    fails_with("at 0 s { sphere() }", "showc::show::missing_statement");
    fails_with(
        "fleet 2 × paper_quadrotor\nfleet 3 × paper_quadrotor\nat 0 s { sphere() }",
        "showc::show::duplicate_statement",
    );
}

// ---------------------------------------------------------------- layouts

#[test]
fn launch_grid_positions() {
    let ir = lower(
        "fleet 5 × paper_quadrotor\nlaunch grid(spacing: 2 m) at (1 m, -4 m, 0 m)\nat 0 s { sphere(radius: 5 m) }",
    );
    // 5 vehicles: 3 columns (along X), 2 rows (along Y), row by row.
    assert_eq!(ir.launch.kind, LayoutKind::Grid { rows: 2, cols: 3, spacing: [2.0, 2.0] });
    let want = [[1.0, -4.0, 0.0], [3.0, -4.0, 0.0], [5.0, -4.0, 0.0], [1.0, -2.0, 0.0], [3.0, -2.0, 0.0]];
    assert_eq!(ir.launch.positions.len(), 5);
    for (p, w) in ir.launch.positions.iter().zip(want) {
        approx3(*p, w);
    }
    let ir =
        lower("fleet 5 × paper_quadrotor\nlaunch grid(spacing: (2 m, 3 m), rows: 1)\nat 0 s { sphere(radius: 5 m) }");
    assert_eq!(ir.launch.kind, LayoutKind::Grid { rows: 1, cols: 5, spacing: [2.0, 3.0] });
    approx3(ir.launch.positions[4], [8.0, 0.0, 0.0]);
    let ir = lower("fleet 5 × paper_quadrotor\nlaunch grid(spacing: 150 cm, cols: 2)\nat 0 s { sphere(radius: 5 m) }");
    assert_eq!(ir.launch.kind, LayoutKind::Grid { rows: 3, cols: 2, spacing: [1.5, 1.5] });
    approx3(ir.launch.positions[4], [0.0, 3.0, 0.0]);
}

#[test]
fn default_launch_grid_has_room_for_the_vehicles() {
    let ir = lower("fleet 9 × paper_quadrotor\nat 0 s { sphere(radius: 5 m) }");
    let LayoutKind::Grid { rows, cols, spacing } = ir.launch.kind else { panic!("{:?}", ir.launch.kind) };
    assert_eq!((rows, cols), (3, 3));
    assert!(spacing[0] >= ir.fleet.vehicle.min_separation, "{spacing:?}");
    assert!(spacing[0] >= 2.0 * ir.fleet.vehicle.radius + 0.5, "{spacing:?}");
    assert_eq!(spacing[0], spacing[1]);
    approx3(ir.launch.positions[0], [0.0, 0.0, 0.0]);
    approx3(ir.launch.positions[4], [spacing[0], spacing[0], 0.0]);
    // With wider vehicles the default spacing grows.
    let ir = lower("fleet 4 × show_drone\nat 0 s { sphere(radius: 5 m) }");
    let LayoutKind::Grid { spacing, .. } = ir.launch.kind else { panic!() };
    assert!(spacing[0] >= 2.0, "{spacing:?}");
}

#[test]
fn explicit_launch_positions() {
    let ir =
        lower("fleet 2 × paper_quadrotor\nlaunch [(0 m, 0 m, 0 m), (3 m, 0 m, 0 m)]\nat 0 s { sphere(radius: 5 m) }");
    assert_eq!(ir.launch.kind, LayoutKind::Explicit);
    approx3(ir.launch.positions[1], [3.0, 0.0, 0.0]);
    fails_with(
        "fleet 3 × paper_quadrotor\nlaunch [(0 m, 0 m, 0 m), (3 m, 0 m, 0 m)]\nat 0 s { sphere() }",
        "showc::show::layout_count",
    );
    fails_with(
        "fleet 4 × paper_quadrotor\nlaunch grid(spacing: 2 m, rows: 1, cols: 3)\nat 0 s { sphere() }",
        "showc::show::layout_count",
    );
    // Vehicles that would touch on the ground.
    fails_with(
        "fleet 4 × paper_quadrotor\nlaunch grid(spacing: 50 cm)\nat 0 s { sphere() }",
        "showc::value::out_of_range",
    );
    fails_with(
        "fleet 2 × paper_quadrotor\nlaunch [(0 m, 0 m, 0 m), (0.5 m, 0 m, 0 m)]\nat 0 s { sphere() }",
        "showc::value::out_of_range",
    );
    fails_with(
        "fleet 2 × paper_quadrotor\nlaunch grid(rows: 2)\nat 0 s { sphere() }",
        "showc::types::missing_argument",
    );
}

#[test]
fn landing_defaults_to_the_launch_positions() {
    let ir = lower(
        "fleet 4 × paper_quadrotor\nlaunch grid(spacing: 2 m) at (5 m, 5 m, 0 m)\nat 0 s { sphere(radius: 5 m) }\nland",
    );
    assert_eq!(ir.landing.kind, LayoutKind::Launch);
    assert_eq!(ir.landing.positions, ir.launch.positions);
    let ir = lower("fleet 4 × paper_quadrotor\nlaunch grid(spacing: 2 m)\nat 0 s { sphere(radius: 5 m) }");
    assert_eq!(ir.landing.positions, ir.launch.positions);
    assert!(ir.spans.land.is_none());
    let ir = lower(
        "fleet 4 × paper_quadrotor\nland at grid(spacing: 3 m) at (0 m, 50 m, 0 m)\nat 0 s { sphere(radius: 5 m) }",
    );
    assert_eq!(ir.landing.kind, LayoutKind::Grid { rows: 2, cols: 2, spacing: [3.0, 3.0] });
    approx3(ir.landing.positions[3], [3.0, 53.0, 0.0]);
    assert!(ir.spans.land.is_some());
}

#[test]
fn park_defaults_above_the_launch_grid() {
    let ir = lower("fleet 4 × paper_quadrotor\nlaunch grid(spacing: 2 m)\nat 0 s { sphere(radius: 5 m) }");
    assert_eq!(ir.park.positions.len(), 4);
    for (p, l) in ir.park.positions.iter().zip(&ir.launch.positions) {
        approx3(*p, [l[0], l[1], l[2] + ir.site.min_nav_altitude.max(2.0)]);
        assert!(p[2] >= ir.site.min_nav_altitude);
    }
    let ir =
        lower("fleet 2 × paper_quadrotor\npark [(0 m, 20 m, 5 m), (2 m, 20 m, 5 m)]\nat 0 s { sphere(radius: 5 m) }");
    assert_eq!(ir.park.kind, LayoutKind::Explicit);
    approx3(ir.park.positions[1], [2.0, 20.0, 5.0]);
    let ir =
        lower("fleet 3 × paper_quadrotor\npark grid(spacing: 2 m) at (0 m, 30 m, 4 m)\nat 0 s { sphere(radius: 5 m) }");
    approx3(ir.park.positions[2], [0.0, 32.0, 4.0]);
}

// ---------------------------------------------------------------- site

#[test]
fn site_defaults() {
    let ir = lower(&format!("{FLEET}at 0 s {{ sphere(radius: 5 m) }}"));
    approx(ir.site.min_altitude, 0.0);
    approx(ir.site.max_altitude, 120.0);
    approx(ir.site.min_nav_altitude, 2.0);
    assert!(ir.site.geofence.is_empty());
    assert!(ir.site.origin.is_none());
}

#[test]
fn site_settings_and_geofence() {
    let ir = lower(&format!(
        "{FLEET}site {{ min_altitude 3 m\n max_altitude 0.1 km\n min_nav_altitude 5 m\n geofence [(-50 m, -50 m), (50 m, -50 m), (50 m, 50 m), (-50 m, 50 m)]\n origin {{ latitude 46.5 deg, longitude 6.6 deg, altitude 400 m, heading 90 deg }} }}\nat 0 s {{ sphere(radius: 5 m) at (0 m, 0 m, 20 m) }}"
    ));
    approx(ir.site.min_altitude, 3.0);
    approx(ir.site.max_altitude, 100.0);
    approx(ir.site.min_nav_altitude, 5.0);
    assert_eq!(ir.site.geofence.len(), 1);
    assert_eq!(ir.site.geofence[0].points, vec![[-50.0, -50.0], [50.0, -50.0], [50.0, 50.0], [-50.0, 50.0]]);
    let o = ir.site.origin.as_ref().unwrap();
    approx(o.latitude_deg, 46.5);
    approx(o.longitude_deg, 6.6);
    approx(o.altitude_m, 400.0);
    approx(o.heading_deg, 90.0);
    // A clockwise fence is stored counter-clockwise.
    let ir = lower(&format!(
        "{FLEET}site {{ geofence [(-50 m, 50 m), (50 m, 50 m), (50 m, -50 m), (-50 m, -50 m)] }}\nat 0 s {{ sphere(radius: 5 m) }}"
    ));
    let pts = &ir.site.geofence[0].points;
    let area2: f64 = (0..pts.len())
        .map(|i| {
            let (a, b) = (pts[i], pts[(i + 1) % pts.len()]);
            a[0] * b[1] - b[0] * a[1]
        })
        .sum();
    assert!(area2 > 0.0, "{pts:?}");
    // Two fences: a vehicle must be inside both.
    let ir = lower(&format!(
        "{FLEET}site {{ geofence [(0 m, 0 m), (10 m, 0 m), (0 m, 10 m)]\n geofence [(0 m, 0 m), (20 m, 0 m), (0 m, 20 m)] }}\nat 0 s {{ sphere(radius: 5 m) }}"
    ));
    assert_eq!(ir.site.geofence.len(), 2);
}

#[test]
fn site_errors() {
    fails_with(
        &format!("{FLEET}site {{ geofence [(0 m, 0 m), (10 m, 0 m)] }}\nat 0 s {{ sphere() }}"),
        "showc::show::geofence",
    );
    fails_with(
        &format!(
            "{FLEET}site {{ geofence [(0 m, 0 m), (10 m, 0 m), (5 m, 2 m), (10 m, 10 m), (0 m, 10 m)] }}\nat 0 s {{ sphere() }}"
        ),
        "showc::show::geofence",
    );
    fails_with(&format!("{FLEET}site {{ max_altitude 1 m }}\nat 0 s {{ sphere() }}"), "showc::value::out_of_range");
    fails_with(&format!("{FLEET}site {{ ceiling 10 m }}\nat 0 s {{ sphere() }}"), "showc::show::unknown_property");
    fails_with(&format!("{FLEET}sight {{ max_altitude 10 m }}\nat 0 s {{ sphere() }}"), "showc::show::unknown_block");
    fails_with(
        &format!("{FLEET}site {{ origin {{ latitude 100 deg, longitude 0 deg }} }}\nat 0 s {{ sphere() }}"),
        "showc::value::out_of_range",
    );
    fails_with(
        &format!("{FLEET}site {{ origin {{ longitude 0 deg }} }}\nat 0 s {{ sphere() }}"),
        "showc::show::missing_property",
    );
}

// ---------------------------------------------------------------- viewpoints

#[test]
fn viewpoints() {
    let ir = lower(&format!(
        "{FLEET}viewpoint audience at (0 m, -40 m, 1.7 m) weight 0.5\nviewpoint at (10 m, 0 m, 0 m) weight inf\nviewpoint top at (0 m, 0 m, 100 m)\nviewpoint flat at (1 m, 0 m, 0 m) weight 0\nat 0 s {{ sphere(radius: 5 m) }}"
    ));
    let vp = &ir.viewpoints;
    assert_eq!(vp.len(), 4);
    assert_eq!(vp[0].name, "audience");
    approx3(vp[0].position, [0.0, -40.0, 1.7]);
    assert_eq!(vp[0].weight, Some(0.5));
    assert_eq!(vp[1].name, "viewpoint_1");
    assert_eq!(vp[1].weight, None, "inf is volumetric only");
    assert_eq!(vp[2].name, "top");
    assert_eq!(vp[3].weight, Some(0.0));
    let ir = lower(&format!("{FLEET}at 0 s {{ sphere(radius: 5 m) }}"));
    assert!(ir.viewpoints.is_empty());
}

#[test]
fn a_viewpoints_field_of_view() {
    let ir = lower(&format!(
        "{FLEET}viewpoint a at (0 m, -40 m, 1.7 m) weight 0.5 fov 75°\nviewpoint b at (10 m, 0 m, 0 m) fov 1 rad weight 0\nviewpoint c at (0 m, 40 m, 0 m)\nat 0 s {{ sphere(radius: 5 m) }}"
    ));
    let vp = &ir.viewpoints;
    assert!((vp[0].fov - 75f64.to_radians()).abs() < 1e-12 && vp[0].weight == Some(0.5));
    assert!((vp[1].fov - 1.0).abs() < 1e-12 && vp[1].weight == Some(0.0));
    assert_eq!(vp[2].fov, ir::DEFAULT_FOV);
    assert!((ir::DEFAULT_FOV - 60f64.to_radians()).abs() < 1e-15);
    assert!(vp[0].fov_span.is_some() && vp[2].fov_span.is_none());
    for bad in ["0°", "180°", "-5 deg", "179.5°"] {
        fails_with(
            &format!("{FLEET}viewpoint at (0 m, -40 m, 0 m) fov {bad}\nat 0 s {{ sphere() }}"),
            "showc::value::out_of_range",
        );
    }
    fails_with(
        &format!("{FLEET}viewpoint at (0 m, -40 m, 0 m) fov 60\nat 0 s {{ sphere() }}"),
        "showc::types::mismatch",
    );
    fails_with(
        &format!("{FLEET}viewpoint at (0 m, -40 m, 0 m) fov 2 m\nat 0 s {{ sphere() }}"),
        "showc::types::mismatch",
    );
    // 179° is the widest.
    let ir = lower(&format!("{FLEET}viewpoint at (0 m, -40 m, 0 m) fov 179°\nat 0 s {{ sphere() }}"));
    assert!((ir.viewpoints[0].fov - 179f64.to_radians()).abs() < 1e-12);
    // An IR written before the field of view reads with the default.
    let full = showc::report::ir_ron(&ir).unwrap();
    let ron = full.replace("fov: 3.12413936106985,", "");
    assert_ne!(ron, full, "no fov in the RON");
    let back: ir::Show = ron::from_str(&ron).unwrap();
    assert_eq!(back.viewpoints[0].fov, ir::DEFAULT_FOV);
}

#[test]
fn viewpoint_errors() {
    fails_with(
        &format!("{FLEET}viewpoint at (0 m, 0 m, 0 m) weight -1\nat 0 s {{ sphere() }}"),
        "showc::value::out_of_range",
    );
    fails_with(
        &format!("{FLEET}viewpoint at (0 m, 0 m, 0 m) weight 2 m\nat 0 s {{ sphere() }}"),
        "showc::types::mismatch",
    );
    fails_with(&format!("{FLEET}viewpoint at (0 m, 0 m) weight 1\nat 0 s {{ sphere() }}"), "showc::types::mismatch");
    fails_with(&format!("{FLEET}viewpoint at (0, 0, 0) weight 1\nat 0 s {{ sphere() }}"), "showc::units::missing");
}

// ---------------------------------------------------------------- shapes

#[test]
fn primitives_and_their_parameters() {
    assert_eq!(one_shape("sphere(radius: 3 m)"), Shape::Sphere { radius: 3.0 });
    assert_eq!(one_shape("sphere()"), Shape::Sphere { radius: 1.0 });
    assert_eq!(one_shape("box(width: 1 m, depth: 2 m, height: 3 m)"), Shape::Box { size: [1.0, 2.0, 3.0] });
    assert_eq!(one_shape("box(height: 3 m)"), Shape::Box { size: [1.0, 1.0, 3.0] });
    assert_eq!(one_shape("cube(size: 2 m)"), Shape::Box { size: [2.0, 2.0, 2.0] });
    assert_eq!(one_shape("cylinder(radius: 2 m, height: 5 m)"), Shape::Cylinder { radius: 2.0, height: 5.0 });
    assert_eq!(
        one_shape("capsule(from: (0 m, 0 m, 0 m), to: (0 m, 0 m, 4 m), radius: 1 m)"),
        Shape::Capsule { from: [0.0, 0.0, 0.0], to: [0.0, 0.0, 4.0], radius: 1.0 }
    );
    assert_eq!(
        one_shape("capsule(from: (0 m, 0 m, 0 m), to: (0 m, 0 m, 4 m))"),
        Shape::Capsule { from: [0.0, 0.0, 0.0], to: [0.0, 0.0, 4.0], radius: 0.5 }
    );
    assert_eq!(one_shape("torus(major: 5 m, minor: 1 m)"), Shape::Torus { major: 5.0, minor: 1.0 });
    assert_eq!(one_shape("torus()"), Shape::Torus { major: 3.0, minor: 1.0 });
    assert_eq!(one_shape("shell(outer: 12 m, inner: 9 m)"), Shape::Shell { outer: 12.0, inner: 9.0 });
    assert_eq!(one_shape("shell()"), Shape::Shell { outer: 2.0, inner: 1.0 });
    assert_eq!(one_shape("shell(outer: 3 m, inner: 0 m)"), Shape::Shell { outer: 3.0, inner: 0.0 });
    assert_eq!(one_shape("cone(radius: 2 m, height: 6 m)"), Shape::Cone { radius: 2.0, height: 6.0 });
    assert_eq!(one_shape("point()"), Shape::Point);
    assert_eq!(
        one_shape("line(from: (0 m, 0 m, 0 m), to: (10 m, 0 m, 0 m))"),
        Shape::Line { from: [0.0, 0.0, 0.0], to: [10.0, 0.0, 0.0] }
    );
    assert_eq!(one_shape("rect(width: 8 m, height: 3 m)"), Shape::Rect { size: [8.0, 3.0] });
    assert_eq!(one_shape("square(size: 5 m)"), Shape::Rect { size: [5.0, 5.0] });
    assert_eq!(one_shape("disc(radius: 4 m)"), Shape::Disc { radius: 4.0 });
    assert_eq!(
        one_shape("polygon(points: [(0 m, 0 m), (4 m, 0 m), (0 m, 3 m)])"),
        Shape::Polygon { points: vec![[0.0, 0.0], [4.0, 0.0], [0.0, 3.0]] }
    );
    // The intrinsics directly.
    assert_eq!(one_shape("@sphere(2 m)"), Shape::Sphere { radius: 2.0 });
    assert_eq!(one_shape("@box((1 m, 2 m, 3 m))"), Shape::Box { size: [1.0, 2.0, 3.0] });
}

#[test]
fn generated_polygons() {
    let Shape::Polygon { points } = one_shape("regular_polygon(sides: 4, radius: 2 m)") else { panic!() };
    assert_eq!(points.len(), 4);
    // The first corner is on top (90 deg), the rest counter-clockwise.
    assert!(close(points[0][0], 0.0) && close(points[0][1], 2.0), "{points:?}");
    assert!(close(points[1][0], -2.0) && close(points[1][1], 0.0), "{points:?}");
    let Shape::Polygon { points } = one_shape("star(points: 5, outer: 4 m, inner: 2 m)") else { panic!() };
    assert_eq!(points.len(), 10);
    for (i, p) in points.iter().enumerate() {
        let r = (p[0] * p[0] + p[1] * p[1]).sqrt();
        approx(r, if i % 2 == 0 { 4.0 } else { 2.0 });
    }
}

#[test]
fn primitive_errors() {
    fails_with(&format!("{FLEET}at 0 s {{ sphere(radius: -1 m) }}"), "showc::value::out_of_range");
    fails_with(&format!("{FLEET}at 0 s {{ sphere(radius: 0 m) }}"), "showc::value::out_of_range");
    fails_with(&format!("{FLEET}at 0 s {{ sphere(radius: 1 m, size: 2 m) }}"), "showc::types::unknown_argument");
    fails_with(&format!("{FLEET}at 0 s {{ sphere(radius: 1 m, radius: 2 m) }}"), "showc::types::duplicate_argument");
    fails_with(&format!("{FLEET}at 0 s {{ sphere(1 m, 2 m) }}"), "showc::types::too_many_arguments");
    fails_with(&format!("{FLEET}at 0 s {{ line(from: (0 m, 0 m, 0 m)) }}"), "showc::types::missing_argument");
    fails_with(&format!("{FLEET}at 0 s {{ polygon(points: [(0 m, 0 m), (1 m, 0 m)]) }}"), "showc::value::out_of_range");
    fails_with(&format!("{FLEET}at 0 s {{ shell(outer: 2 m, inner: 2 m) }}"), "showc::value::out_of_range");
    fails_with(&format!("{FLEET}at 0 s {{ shell(outer: 2 m, inner: -0.5 m) }}"), "showc::value::out_of_range");
    fails_with(&format!("{FLEET}at 0 s {{ shell(outer: 0 m, inner: 0 m) }}"), "showc::value::out_of_range");
    fails_with(&format!("{FLEET}at 0 s {{ @nothing(1 m) }}"), "showc::names::unknown");
    fails_with(&format!("{FLEET}at 0 s {{ 3 m }}"), "showc::types::mismatch");
    fails_with(&format!("{FLEET}at 0 s {{ sphere }}"), "showc::types::mismatch");
}

#[test]
fn transforms_apply_in_written_order() {
    let s = one_shape("cube(size: 2 m) scale 2 rotate 90 deg at (1 m, 2 m, 3 m)");
    let (l, inner) = layers(&s);
    assert_eq!(l, ["at[1.0, 2.0, 3.0]", "rotate[0.0, 0.0, 90.0]", "scale[2.0, 2.0, 2.0]"]);
    assert_eq!(*inner, Shape::Box { size: [2.0, 2.0, 2.0] });
    let s = one_shape("cube() at (1 m, 2 m, 3 m) rotate 90 deg scale (1, 2, 3)");
    let (l, _) = layers(&s);
    assert_eq!(l, ["scale[1.0, 2.0, 3.0]", "rotate[0.0, 0.0, 90.0]", "at[1.0, 2.0, 3.0]"]);
    let s = one_shape("cube() rotate (90 deg, 0 deg, 45 deg)");
    let (l, _) = layers(&s);
    assert_eq!(l, ["rotate[90.0, 0.0, 45.0]"]);
    fails_with(&format!("{FLEET}at 0 s {{ cube() scale 0 }}"), "showc::value::out_of_range");
    fails_with(&format!("{FLEET}at 0 s {{ cube() scale -1 }}"), "showc::value::out_of_range");
}

#[test]
fn colours_and_lights_off() {
    let s = one_shape("sphere() color #ff8800");
    let (l, _) = layers(&s);
    assert_eq!(l, ["colour[255.0, 136.0, 0.0]"]);
    let s = one_shape("sphere() colour #f80");
    let (l, _) = layers(&s);
    assert_eq!(l, ["colour[255.0, 136.0, 0.0]"]);
    let s = one_shape("sphere() color gold");
    let (l, _) = layers(&s);
    assert_eq!(l, ["colour[255.0, 215.0, 0.0]"]);
    let s = one_shape("sphere() color rgb(10, 20, 30)");
    let Shape::Colour { rgb, .. } = s else { panic!() };
    approx3(rgb.0, [10.0 / 255.0, 20.0 / 255.0, 30.0 / 255.0]);
    let s = one_shape("sphere() color hsv(120 deg, 1, 1)");
    let Shape::Colour { rgb, .. } = s else { panic!() };
    approx3(rgb.0, [0.0, 1.0, 0.0]);
    // Parts of a union keep their own colours; one part can be dark.
    let s = one_shape("union(sphere() color red, cube() at (3 m, 0 m, 0 m) lights off) color blue");
    let Shape::Colour { rgb, shape } = s else { panic!() };
    approx3(rgb.0, [0.0, 0.0, 1.0]);
    let Shape::Union(parts) = *shape else { panic!() };
    assert_eq!(layers(&parts[0]).0, ["colour[255.0, 0.0, 0.0]"]);
    assert_eq!(layers(&parts[1]).0, ["dark", "at[3.0, 0.0, 0.0]"]);
    fails_with(&format!("{FLEET}at 0 s {{ sphere() color #ggg }}"), "showc::value::colour");
    fails_with(&format!("{FLEET}at 0 s {{ sphere() color #ff88 }}"), "showc::value::colour");
    fails_with(&format!("{FLEET}at 0 s {{ sphere() color 3 }}"), "showc::types::mismatch");
    fails_with(&format!("{FLEET}at 0 s {{ sphere() color rgb(300, 0, 0) }}"), "showc::value::out_of_range");
}

#[test]
fn unions() {
    let s = one_shape("union(sphere(), cube() at (5 m, 0 m, 0 m), torus())");
    let Shape::Union(parts) = s else { panic!() };
    assert_eq!(parts.len(), 3);
    assert_eq!(parts[0], Shape::Sphere { radius: 1.0 });
    assert_eq!(parts[2], Shape::Torus { major: 3.0, minor: 1.0 });
    // Lists are flattened into the union.
    let s = one_shape("union(for i in 0..3 { sphere() at (i * 3 m, 0 m, 0 m) })");
    let Shape::Union(parts) = s else { panic!() };
    assert_eq!(parts.len(), 3);
    let Shape::Translate { offset, .. } = &parts[2] else { panic!() };
    approx3(*offset, [6.0, 0.0, 0.0]);
    fails_with(&format!("{FLEET}at 0 s {{ union() }}"), "showc::types::missing_argument");
    fails_with(&format!("{FLEET}at 0 s {{ union(sphere(), 3 m) }}"), "showc::types::mismatch");
}

#[test]
fn shapes_defined_in_the_show_file() {
    let src = format!(
        "{PRELUDE}shape pair(gap: length = 4 m, size: length) {{\n let half = gap / 2\n union(sphere(radius: size) at (-half, 0 m, 0 m), sphere(radius: size) at (half, 0 m, 0 m))\n}}\nshow \"t\" {{ {FLEET} at 0 s {{ pair(size: 1 m) }} }}"
    );
    let ir = lower_file(&src);
    let Shape::Union(parts) = &ir.timeline.keyframes[0].actors[0].shape else { panic!() };
    let Shape::Translate { offset, shape } = &parts[0] else { panic!() };
    approx3(*offset, [-2.0, 0.0, 0.0]);
    assert_eq!(**shape, Shape::Sphere { radius: 1.0 });
    // The declared types are checked.
    let src = format!(
        "{PRELUDE}shape s(size: length) {{ sphere(radius: size) }}\nshow \"t\" {{ {FLEET} at 0 s {{ s(size: 2 s) }} }}"
    );
    let c = compile(&src);
    assert!(c.diags.codes().contains(&"showc::units::mismatch".to_string()), "{:?}", c.diags);
    let src =
        format!("{PRELUDE}shape s(size: length) {{ sphere(radius: size) }}\nshow \"t\" {{ {FLEET} at 0 s {{ s() }} }}");
    assert!(compile(&src).diags.codes().contains(&"showc::types::missing_argument".to_string()));
    let src =
        format!("{PRELUDE}shape s(size: lenght) {{ sphere() }}\nshow \"t\" {{ {FLEET} at 0 s {{ s(size: 1 m) }} }}");
    assert!(compile(&src).diags.codes().contains(&"showc::types::unknown_type".to_string()));
}

#[test]
fn the_stdlib_human_with_a_stride() {
    let h = 10.0;
    for stride in [0.0, 15.0, -25.0] {
        let s = one_shape(&format!("human(height: {h} m, stride: {stride} deg)"));
        let Shape::Union(parts) = &s else { panic!("{s:?}") };
        assert_eq!(parts.len(), 7, "head, torso, shoulders, two legs, two arms");
        // The head.
        let Shape::Translate { offset, shape } = &parts[0] else { panic!() };
        approx3(*offset, [0.0, 0.0, 0.93 * h]);
        approx(
            match **shape {
                Shape::Sphere { radius } => radius,
                _ => panic!(),
            },
            0.065 * h,
        );
        // The forward leg: from the hip, swung by the stride, its length kept.
        let Shape::Capsule { from, to, radius } = parts[3] else { panic!() };
        let (hip, leg, a) = (0.52 * h, 0.5 * h, deg(stride));
        approx3(from, [0.0, 0.07 * h, hip]);
        approx3(to, [leg * a.sin(), 0.07 * h, hip - leg * a.cos()]);
        approx(radius, 0.045 * h);
        // The other leg swings the other way.
        let Shape::Capsule { to, .. } = parts[4] else { panic!() };
        approx3(to, [-leg * a.sin(), -0.07 * h, hip - leg * a.cos()]);
        // The arms swing opposite by arm_swing (0.8) times the stride.
        let Shape::Capsule { to, .. } = parts[5] else { panic!() };
        let (sh, arm, sw) = (0.8 * h, 0.38 * h, -a * 0.8);
        approx3(to, [arm * sw.sin(), 0.16 * h, sh - arm * sw.cos()]);
    }
    // Default height 10 m, stride 0.
    let s = one_shape("human()");
    let Shape::Union(parts) = &s else { panic!() };
    let Shape::Capsule { to, .. } = parts[3] else { panic!() };
    approx3(to, [0.0, 0.7, 0.2]);
}

#[test]
fn text_and_its_glyphs() {
    let s = one_shape("text(\"SHOW\", size: 8 m)");
    assert_eq!(s, Shape::Text { text: "SHOW".into(), size: 8.0 });
    let s = one_shape("text(\"Hi 2!\")");
    assert_eq!(s, Shape::Text { text: "Hi 2!".into(), size: 2.0 });
    // Every character has a glyph in the built-in font: it lights cells.
    for c in "SHOW".chars() {
        let g = showc::geom::font::glyph(c).unwrap();
        assert!(g.iter().any(|row| *row != 0), "{c}");
    }
    let cells = showc::geom::font::layout("SHOW").unwrap();
    assert!(cells.len() > 20, "{}", cells.len());
    // A character the font cannot draw is an error at the string.
    let c = compile(&wrap(&format!("{FLEET}at 0 s {{ text(\"café\") }}")));
    assert!(c.diags.has_errors() && c.ir.is_none(), "{:?}", c.diags);
    let d = c.diags.iter().next().unwrap();
    let span = showc::diag::primary_span(d.as_ref()).unwrap();
    assert!(c.sources.text(span).contains("caf"), "{:?}", c.sources.text(span));
}

// ---------------------------------------------------------------- timeline

#[test]
fn keyframe_times_and_frames() {
    let ir = lower(&format!(
        "{FLEET}frames 2 Hz\nat 0 s {{ sphere() at (0 m, 0 m, 0 m) }}\nat 2 s {{ sphere() at (4 m, 0 m, 0 m) }}\nat 3 s {{ sphere() }}"
    ));
    let tl = &ir.timeline;
    let times: Vec<f64> = tl.keyframes.iter().map(|k| k.time).collect();
    assert_eq!(times, [0.0, 2.0, 3.0]);
    assert_eq!(tl.keyframes.iter().map(|k| k.index).collect::<Vec<_>>(), [0, 1, 2]);
    assert_eq!(tl.frames.len(), 7);
    for (i, f) in tl.frames.iter().enumerate() {
        assert_eq!(f.index, i);
        approx(f.time, 0.5 * i as f64);
    }
    // Frames at keyframes show them; frames between move toward the next.
    assert_eq!((tl.frames[0].keyframe, tl.frames[0].toward), (0, None));
    assert_eq!((tl.frames[1].keyframe, tl.frames[1].toward), (0, Some(1)));
    assert_eq!((tl.frames[4].keyframe, tl.frames[4].toward), (1, None));
    assert_eq!((tl.frames[5].keyframe, tl.frames[5].toward), (1, Some(2)));
    assert_eq!((tl.frames[6].keyframe, tl.frames[6].toward), (2, None));
    // The moving frames interpolate the position linearly.
    let Scene::Actors(a) = &tl.frames[1].scene else { panic!() };
    let Shape::Translate { offset, .. } = &a[0].shape else { panic!("{:?}", a[0].shape) };
    approx3(*offset, [1.0, 0.0, 0.0]);
    // The source line of each keyframe's head.
    assert_eq!(tl.keyframes[1].line, PRELUDE.lines().count() + 1 + 4);
}

#[test]
fn after_is_relative_to_the_end_of_the_previous_keyframe() {
    let ir = lower(&format!(
        "{FLEET}at 0 s hold 2 s {{ sphere() }}\nafter 3 s {{ cube() }}\nafter 1 s hold 1 s {{ sphere() }}\nafter 500 ms {{ cube() }}"
    ));
    let times: Vec<f64> = ir.timeline.keyframes.iter().map(|k| k.time).collect();
    assert_eq!(times, [0.0, 5.0, 6.0, 7.5]);
    // A first keyframe `after` starts from show time 0.
    let ir = lower(&format!("{FLEET}after 2 s {{ sphere() }}\nafter 1 s {{ cube() }}"));
    let times: Vec<f64> = ir.timeline.keyframes.iter().map(|k| k.time).collect();
    assert_eq!(times, [2.0, 3.0]);
}

#[test]
fn times_snap_to_the_frame_grid_with_a_warning() {
    let src = wrap(&format!(
        "{FLEET}frames 2 Hz\nat 0 s {{ sphere() }}\nat 1.2 s {{ cube() }}\nat 3 s hold 0.7 s {{ sphere() }}"
    ));
    let c = compile(&src);
    assert!(!c.diags.has_errors(), "{:?}", c.diags);
    let codes = c.diags.codes();
    assert_eq!(codes.iter().filter(|c| *c == "showc::timeline::off_grid").count(), 2, "{codes:?}");
    let ir = c.ir.unwrap();
    approx(ir.timeline.keyframes[1].time, 1.0);
    approx(ir.timeline.keyframes[2].hold, 0.5);
    // The warning points at the keyframe's head.
    let d = c.diags.iter().find(|d| d.code().unwrap().to_string() == "showc::timeline::off_grid").unwrap();
    let span = showc::diag::primary_span(d.as_ref()).unwrap();
    assert_eq!(c.sources.text(span), "at 1.2 s");
    // On the grid: no warning.
    assert!(body_codes(&format!("{FLEET}frames 4 Hz\nat 0 s {{ sphere() }}\nat 1.25 s {{ cube() }}")).is_empty());
}

#[test]
fn keyframe_order_errors() {
    fails_with(&format!("{FLEET}at 2 s {{ sphere() }}\nat 1 s {{ cube() }}"), "showc::timeline::order");
    fails_with(&format!("{FLEET}at 0 s hold 5 s {{ sphere() }}\nat 3 s {{ cube() }}"), "showc::timeline::order");
    fails_with(&format!("{FLEET}at 1 s {{ sphere() }}\nat 1 s {{ cube() }}"), "showc::timeline::same_time");
    // Two keyframes that snap to the same frame.
    fails_with(
        &format!("{FLEET}frames 1 Hz\nat 0 s {{ sphere() }}\nat 0.2 s {{ cube() }}"),
        "showc::timeline::same_time",
    );
    fails_with(&format!("{FLEET}at -1 s {{ sphere() }}"), "showc::value::out_of_range");
    fails_with(FLEET, "showc::show::missing_statement");
    fails_with(&format!("{FLEET}at 0 s {{ }}"), "showc::timeline::empty_keyframe");
}

#[test]
fn names_become_cues() {
    let ir = lower(&format!(
        "{FLEET}at 0 s \"intro\" {{ sphere() }}\nat 5 s {{ cube() }}\nat 10 s \"finale\" {{ sphere() }}"
    ));
    let names: Vec<Option<&str>> = ir.timeline.keyframes.iter().map(|k| k.name.as_deref()).collect();
    assert_eq!(names, [Some("intro"), None, Some("finale")]);
}

#[test]
fn hold_keeps_the_formation_still() {
    let ir = lower(&format!(
        "{FLEET}frames 2 Hz\nat 0 s hold 1 s {{ sphere() at (0 m, 0 m, 0 m) }}\nat 2 s {{ sphere() at (2 m, 0 m, 0 m) }}"
    ));
    let tl = &ir.timeline;
    approx(tl.keyframes[0].hold, 1.0);
    approx(tl.end(), 2.0);
    let holds: Vec<bool> = tl.frames.iter().map(|f| f.hold).collect();
    assert_eq!(holds, [true, true, true, false, false]);
    assert_eq!(tl.frames[2].toward, None);
    assert_eq!(tl.frames[3].toward, Some(1));
    // The move starts at the end of the hold.
    let Scene::Actors(a) = &tl.frames[3].scene else { panic!() };
    let Shape::Translate { offset, .. } = &a[0].shape else { panic!() };
    approx3(*offset, [1.0, 0.0, 0.0]);
    // The last keyframe's hold extends the timeline.
    let ir = lower(&format!("{FLEET}at 0 s hold 10 s {{ sphere() }}"));
    assert_eq!(ir.timeline.frames.len(), 21);
    approx(ir.timeline.end(), 10.0);
    fails_with(&format!("{FLEET}at 0 s hold 0 s {{ sphere() }}"), "showc::value::out_of_range");
}

#[test]
fn easing_times_the_move() {
    let frame_x = |ease: &str| -> Vec<f64> {
        let ir = lower(&format!(
            "{FLEET}frames 4 Hz\nat 0 s {{ sphere() at (0 m, 0 m, 0 m) }}\nat 1 s{ease} {{ sphere() at (8 m, 0 m, 0 m) }}"
        ));
        ir.timeline
            .frames
            .iter()
            .map(|f| match &f.scene {
                Scene::Actors(a) => match &a[0].shape {
                    Shape::Translate { offset, .. } => offset[0],
                    other => panic!("{other:?}"),
                },
                other => panic!("{other:?}"),
            })
            .collect()
    };
    let lin = frame_x("");
    assert!(lin.iter().zip([0.0, 2.0, 4.0, 6.0, 8.0]).all(|(a, b)| close(*a, b)), "{lin:?}");
    let inout = frame_x(" ease in_out");
    let want: Vec<f64> = [0.0, 0.25, 0.5, 0.75, 1.0].iter().map(|t| 8.0 * t * t * (3.0 - 2.0 * t)).collect();
    assert!(inout.iter().zip(&want).all(|(a, b)| close(*a, *b)), "{inout:?}");
    let ein = frame_x(" ease in");
    assert!(close(ein[1], 8.0 * 0.0625), "{ein:?}");
    let eout = frame_x(" ease out");
    assert!(close(eout[1], 8.0 * 0.25 * 1.75), "{eout:?}");
    let ir = lower(&format!("{FLEET}at 0 s {{ sphere() }}\nat 1 s ease in_out {{ cube() }}"));
    assert_eq!(ir.timeline.keyframes[1].ease, Ease::InOut);
    assert_eq!(ir.timeline.keyframes[0].ease, Ease::Linear);
    fails_with(
        &format!("{FLEET}at 0 s {{ sphere() }}\nat 1 s ease sideways {{ cube() }}"),
        "showc::show::unknown_choice",
    );
}

#[test]
fn different_shapes_morph() {
    let ir = lower(&format!("{FLEET}frames 2 Hz\nat 0 s {{ sphere(radius: 3 m) }}\nat 2 s {{ cube(size: 4 m) }}"));
    let tl = &ir.timeline;
    let Scene::Morph { from, to, alpha } = &tl.frames[1].scene else { panic!("{:?}", tl.frames[1].scene) };
    approx(*alpha, 0.25);
    assert_eq!(from[0].shape, Shape::Sphere { radius: 3.0 });
    assert_eq!(to[0].shape, Shape::Box { size: [4.0, 4.0, 4.0] });
    let Scene::Morph { alpha, .. } = &tl.frames[3].scene else { panic!() };
    approx(*alpha, 0.75);
    // The same primitive with other parameters is interpolated, not morphed.
    let ir = lower(&format!("{FLEET}frames 2 Hz\nat 0 s {{ sphere(radius: 2 m) }}\nat 1 s {{ sphere(radius: 4 m) }}"));
    let Scene::Actors(a) = &ir.timeline.frames[1].scene else { panic!() };
    assert_eq!(a[0].shape, Shape::Sphere { radius: 3.0 });
    // Different actor names morph too.
    let ir = lower(&format!("{FLEET}frames 2 Hz\nat 0 s {{ a: sphere() }}\nat 1 s {{ b: sphere() }}"));
    assert!(matches!(ir.timeline.frames[1].scene, Scene::Morph { .. }));
}

#[test]
fn actors_are_named_by_label_let_or_position() {
    let ir =
        lower(&format!("{FLEET}let ball = sphere()\nat 0 s {{ ball at (1 m, 0 m, 0 m)\n hero: cube()\n torus() }}"));
    let names: Vec<&str> = ir.timeline.keyframes[0].actors.iter().map(|a| a.name.as_str()).collect();
    assert_eq!(names, ["ball", "hero", "torus"]);
    let ir = lower(&format!("{FLEET}at 0 s {{ (sphere()) \n @box((1 m, 1 m, 1 m)) }}"));
    let names: Vec<&str> = ir.timeline.keyframes[0].actors.iter().map(|a| a.name.as_str()).collect();
    assert_eq!(names[0], "sphere");
    fails_with(&format!("{FLEET}at 0 s {{ sphere() \n sphere() at (5 m, 0 m, 0 m) }}"), "showc::names::duplicate");
}

#[test]
fn using_part_of_the_fleet() {
    let ir = lower(
        "fleet 10 × paper_quadrotor\nframes 2 Hz\nat 0 s { sphere(radius: 5 m) }\nat 2 s using 4 spare dark { cube(size: 4 m) }\nat 4 s using 6 { cube(size: 4 m) }\nat 6 s { sphere(radius: 5 m) }",
    );
    let tl = &ir.timeline;
    let kf: Vec<(usize, Spare)> = tl.keyframes.iter().map(|k| (k.vehicles, k.spare)).collect();
    assert_eq!(kf, [(10, Spare::Park), (4, Spare::Dark), (6, Spare::Park), (10, Spare::Park)]);
    // At a keyframe, its count; on the way to one, the larger of the two.
    let f = |t: f64| tl.frames.iter().find(|f| close(f.time, t)).unwrap();
    assert_eq!(f(2.0).vehicles, 4);
    assert_eq!(f(1.0).vehicles, 10);
    assert_eq!(f(3.0).vehicles, 6);
    assert_eq!(f(3.0).spare, Spare::Park);
    assert_eq!(f(2.0).spare, Spare::Dark);
    let ir = lower("fleet 10 × paper_quadrotor\nat 0 s using 3 spare park { sphere(radius: 5 m) }");
    assert_eq!(ir.timeline.keyframes[0].spare, Spare::Park);
    fails_with("fleet 10 × paper_quadrotor\nat 0 s using 11 { sphere() }", "showc::value::out_of_range");
    fails_with("fleet 10 × paper_quadrotor\nat 0 s using 0 { sphere() }", "showc::value::out_of_range");
    fails_with("fleet 10 × paper_quadrotor\nat 0 s using 3 spare hide { sphere() }", "showc::show::unknown_choice");
    fails_with("fleet 10 × paper_quadrotor\nat 0 s using 3 using 4 { sphere() }", "showc::show::duplicate_statement");
}

#[test]
fn dark_moves() {
    let ir =
        lower(&format!("{FLEET}frames 2 Hz\nat 0 s {{ sphere() }}\nat 1 s dark {{ cube() }}\nat 2 s {{ sphere() }}"));
    let tl = &ir.timeline;
    assert!(tl.keyframes[1].dark_transition);
    assert!(!tl.keyframes[2].dark_transition);
    let dark: Vec<bool> = tl.frames.iter().map(|f| f.dark).collect();
    assert_eq!(dark, [false, true, false, false, false]);
}

#[test]
fn unchanged_keyframes_warn() {
    let codes = body_codes(&format!("{FLEET}at 0 s {{ sphere() }}\nat 2 s {{ sphere() }}"));
    assert_eq!(codes, ["showc::lint::unchanged_keyframe"]);
    // A hold, another count of vehicles or a changed shape is a change.
    assert!(body_codes(&format!("{FLEET}at 0 s hold 1 s {{ sphere() }}\nat 2 s {{ sphere() }}")).is_empty());
    assert!(body_codes(&format!("{FLEET}at 0 s {{ sphere() }}\nat 2 s using 2 {{ sphere() }}")).is_empty());
    assert!(body_codes(&format!("{FLEET}at 0 s {{ sphere() }}\nat 2 s {{ sphere(radius: 2 m) }}")).is_empty());
}

#[test]
fn unused_lets_warn() {
    let codes = body_codes(&format!("{FLEET}let unused = 3\nat 0 s {{ sphere() }}"));
    assert_eq!(codes, ["showc::lint::unused"]);
}

#[test]
fn frame_rate_limits() {
    fails_with(&format!("{FLEET}frames 1000 Hz\nat 0 s {{ sphere() }}"), "showc::value::out_of_range");
    fails_with(&format!("{FLEET}frames 2 min\nat 0 s {{ sphere() }}"), "showc::value::out_of_range");
    fails_with(&format!("{FLEET}frames 2\nat 0 s {{ sphere() }}"), "showc::units::missing");
    fails_with(&format!("{FLEET}frames 2 Hz\nframes 4 Hz\nat 0 s {{ sphere() }}"), "showc::show::duplicate_statement");
}

// ---------------------------------------------------------------- settings

#[test]
fn settings_defaults() {
    let ir = lower(&format!("{FLEET}at 0 s {{ sphere(radius: 5 m) }}"));
    assert_eq!(ir.sampling, ir::Sampling { points_per_vehicle: 100, seed: 1, max_iterations: 100, tolerance: 1e-6 });
    assert_eq!(ir.spline, ir::SplineSettings { speed_samples: 4 });
    approx(ir.simulation.step, 0.01);
    assert_eq!(ir.simulation.seed, 1);
    let g = &ir.simulation.gains;
    assert_eq!(
        (g.along_p, g.along_d, g.cross_p, g.cross_d, g.feed_forward, g.lookahead),
        (3.0, 0.5, 3.0, 0.2, 0.1, 0.0)
    );
    approx(ir.simulation.control_rate, 20.0);
    approx(ir.simulation.horizon, 2.0);
    let d = &ir.simulation.disturbances;
    assert_eq!((d.wind_speed, d.wind_from, d.position_noise), (0.0, 0.0, 0.0));
    assert_eq!(d.turbulence, ir::Turbulence::None);
    assert!(d.failures.is_empty());
    assert_eq!(ir.simulation.thresholds, ir::SimThresholds { max_tracking_p99: None, max_synchrony_p99: None });
    approx(ir.output.table_rate, 10.0);
    assert_eq!(ir.title, "t");
    assert_eq!(ir.ir_version, ir::IR_VERSION);
}

#[test]
fn settings_blocks() {
    let ir = lower(&format!(
        "{FLEET}sampling {{ points_per_vehicle 50, seed 7, max_iterations 20, tolerance 0.001 }}\nspline {{ speed_samples 8 }}\nsimulation {{ step 5 ms\n control_rate 50 Hz\n horizon 3 s\n seed 3\n noise 2 cm\n gains {{ along_p 2, lookahead 1 s }}\n wind {{ speed 18 km/h, from 90 deg, turbulence moderate }}\n thresholds {{ tracking_p99 0.5 m }} }}\noutput {{ table_rate 25 Hz }}\nat 0 s {{ sphere(radius: 5 m) }}"
    ));
    assert_eq!(ir.sampling, ir::Sampling { points_per_vehicle: 50, seed: 7, max_iterations: 20, tolerance: 0.001 });
    assert_eq!(ir.spline.speed_samples, 8);
    let s = &ir.simulation;
    approx(s.step, 0.005);
    assert_eq!(s.seed, 3);
    approx(s.disturbances.position_noise, 0.02);
    approx(s.gains.along_p, 2.0);
    approx(s.gains.along_d, 0.5);
    approx(s.gains.lookahead, 1.0);
    approx(s.control_rate, 50.0);
    approx(s.horizon, 3.0);
    approx(s.disturbances.wind_speed, 5.0);
    approx(s.disturbances.wind_from, PI / 2.0);
    assert_eq!(s.disturbances.turbulence, ir::Turbulence::Moderate);
    assert_eq!(s.thresholds.max_tracking_p99, Some(0.5));
    assert_eq!(s.thresholds.max_synchrony_p99, None);
    approx(ir.output.table_rate, 25.0);
}

#[test]
fn settings_errors() {
    fails_with(&format!("{FLEET}sampling {{ points 5 }}\nat 0 s {{ sphere() }}"), "showc::show::unknown_property");
    fails_with(&format!("{FLEET}sampling {{ seed 1.5 }}\nat 0 s {{ sphere() }}"), "showc::value::not_integer");
    fails_with(&format!("{FLEET}spline {{ speed_samples 0 }}\nat 0 s {{ sphere() }}"), "showc::value::out_of_range");
    fails_with(&format!("{FLEET}simulation {{ step 1 s }}\nat 0 s {{ sphere() }}"), "showc::value::out_of_range");
    fails_with(
        &format!("{FLEET}simulation {{ wind {{ turbulence extreme }} }}\nat 0 s {{ sphere() }}"),
        "showc::show::unknown_choice",
    );
    fails_with(&format!("{FLEET}output {{ table_rate 10 }}\nat 0 s {{ sphere() }}"), "showc::units::missing");
    fails_with(
        &format!("{FLEET}output {{ table_rate 10 Hz }}\noutput {{ table_rate 20 Hz }}\nat 0 s {{ sphere() }}"),
        "showc::show::duplicate_statement",
    );
    fails_with(
        &format!("{FLEET}sampling {{ seed 1\n seed 2 }}\nat 0 s {{ sphere() }}"),
        "showc::show::duplicate_statement",
    );
}

// ---------------------------------------------------------------- determinism

#[test]
fn lowering_is_deterministic() {
    let src = wrap(&format!(
        "{FLEET}frames 4 Hz\nviewpoint at (0 m, -30 m, 2 m) weight 0.5\nlet w = human(height: 8 m) color gold\nat 0 s {{ w(stride: 20 deg) at (0 m, 0 m, 3 m) }}\nafter 2 s ease in_out {{ w(stride: -20 deg) at (2 m, 0 m, 3 m) }}\nafter 2 s {{ cube(size: 4 m) at (0 m, 0 m, 5 m) }}"
    ));
    let a = lower_file(&src);
    let b = lower_file(&src);
    assert_eq!(a, b);
    let ra = showc::report::ir_ron(&a).unwrap();
    let rb = showc::report::ir_ron(&b).unwrap();
    assert_eq!(ra, rb);
    // The RON reads back into the same IR.
    let back: ir::Show = ron::from_str(&ra).unwrap();
    assert_eq!(back, a);
    assert_eq!(showc::report::ir_ron(&back).unwrap(), ra);
}

// ---------------------------------------------------------------- the paper's shows

#[test]
fn paper_fig5_sphere_on_a_square() {
    let ir = paper("fig5_sphere_square.show");
    assert_eq!(ir.title, "Sphere on a square");
    assert_eq!(ir.fleet.count, 15);
    let v = &ir.fleet.vehicle;
    assert_eq!(v.name, "paper_quadrotor");
    assert_eq!((v.radius, v.height, v.max_speed, v.max_accel), (0.35, 0.8, 3.5, 2.0));
    let times: Vec<f64> = ir.timeline.keyframes.iter().map(|k| k.time).collect();
    assert_eq!(times, [0.0, 5.0, 10.0, 15.0, 20.0]);
    approx(ir.timeline.frame_period, 0.5);
    assert_eq!(ir.timeline.frames.len(), 41);
    assert_eq!(ir.viewpoints.len(), 1);
    assert_eq!(ir.viewpoints[0].name, "audience");
    approx3(ir.viewpoints[0].position, [0.0, -40.0, 1.7]);
    assert_eq!(ir.viewpoints[0].weight, Some(0.5));
    // The sphere's centre goes round the square at 10 m altitude.
    let centres: Vec<[f64; 3]> = ir
        .timeline
        .keyframes
        .iter()
        .map(|k| match &k.actors[0].shape {
            Shape::Translate { offset, shape } => {
                let (l, inner) = layers(shape);
                assert_eq!(l, ["colour[255.0, 136.0, 0.0]"]);
                assert_eq!(*inner, Shape::Sphere { radius: 3.0 });
                *offset
            }
            other => panic!("{other:?}"),
        })
        .collect();
    assert_eq!(centres, [[0.0, 0.0, 10.0], [10.0, 0.0, 10.0], [10.0, 10.0, 10.0], [0.0, 10.0, 10.0], [0.0, 0.0, 10.0]]);
    assert!(ir.timeline.keyframes.iter().all(|k| k.actors[0].name == "ball"));
    // Halfway from 0 s to 5 s the sphere is halfway along the first side.
    let Scene::Actors(a) = &ir.timeline.frames[5].scene else { panic!() };
    let Shape::Translate { offset, .. } = &a[0].shape else { panic!() };
    approx3(*offset, [5.0, 0.0, 10.0]);
    // Launch grid with 2 m spacing at the origin, landing back on it.
    assert_eq!(ir.launch.kind, LayoutKind::Grid { rows: 4, cols: 4, spacing: [2.0, 2.0] });
    approx3(ir.launch.positions[14], [4.0, 6.0, 0.0]);
    assert_eq!(ir.landing.positions, ir.launch.positions);
}

#[test]
fn paper_fig1_sphere_viewed_along_x() {
    let ir = paper("fig1_sphere.show");
    assert_eq!(ir.fleet.count, 20);
    assert_eq!(ir.viewpoints.len(), 1);
    let vp = &ir.viewpoints[0];
    assert_eq!(vp.weight, Some(0.5));
    // The viewpoint looks along x at the sphere: it differs from the
    // sphere's centre only in x.
    let Shape::Colour { shape, .. } = &ir.timeline.keyframes[0].actors[0].shape else { panic!() };
    let Shape::Translate { offset, .. } = &**shape else { panic!() };
    let d = [offset[0] - vp.position[0], offset[1] - vp.position[1], offset[2] - vp.position[2]];
    assert!(d[0].abs() > 10.0 && d[1] == 0.0 && d[2] == 0.0, "{d:?}");
    assert_eq!(ir.timeline.keyframes.len(), 1);
    approx(ir.timeline.keyframes[0].hold, 10.0);
    approx(ir.timeline.end(), 10.0);
    assert_eq!(ir.launch.positions.len(), 20);
    approx3(ir.launch.positions[0], [-5.0, -5.0, 0.0]);
}

#[test]
fn paper_fig2_human_viewed_along_y() {
    let ir = paper("fig2_human.show");
    assert_eq!(ir.fleet.count, 40);
    let vp = &ir.viewpoints[0];
    assert_eq!(vp.weight, Some(0.5));
    // Along y: the viewpoint differs from the figure's origin in y (and
    // is at about the figure's middle height).
    let (l, inner) = layers(&ir.timeline.keyframes[0].actors[0].shape);
    assert_eq!(l, ["colour[79.0, 195.0, 255.0]", "at[0.0, 0.0, 3.0]"]);
    let offset = [0.0, 0.0, 3.0];
    assert_eq!(offset[0], vp.position[0]);
    assert!((vp.position[1] - offset[1]).abs() > 10.0);
    let Shape::Union(parts) = inner else { panic!() };
    assert_eq!(parts.len(), 7);
    // A 15 degree stride: the forward leg (half the height long) leans
    // forward by sin(15 deg). The height is read from the head (at 0.93 h).
    let Shape::Translate { offset: head, .. } = &parts[0] else { panic!() };
    let h = head[2] / 0.93;
    assert!(h >= 10.0, "a figure the audience can see: {h} m");
    let Shape::Capsule { to, .. } = parts[3] else { panic!() };
    approx(to[0], 0.5 * h * deg(15.0).sin());
    approx(ir.timeline.keyframes[0].hold, 10.0);
}

#[test]
fn paper_fig7_walking_human() {
    let ir = paper("fig7_walking_human.show");
    assert_eq!(ir.fleet.count, 15);
    let tl = &ir.timeline;
    let times: Vec<f64> = tl.keyframes.iter().map(|k| k.time).collect();
    assert_eq!(times, [0.0, 3.0, 6.0, 9.0, 12.0, 15.0, 18.0, 21.0, 24.0]);
    approx(tl.end(), 24.0);
    assert_eq!(tl.frames.len(), 49);
    assert_eq!(ir.viewpoints[0].weight, Some(0.5));
    // Between steps the stride angle is interpolated, so the legs keep
    // their length (a blend of the parts would shorten them).
    let leg = |f: &ir::Frame| -> (f64, [f64; 3]) {
        let Scene::Actors(a) = &f.scene else { panic!("frame {} morphs", f.index) };
        let Shape::Translate { offset, shape } = &a[0].shape else { panic!() };
        let (_, inner) = layers(shape);
        let Shape::Union(parts) = inner else { panic!() };
        let Shape::Capsule { from, to, .. } = parts[3] else { panic!() };
        let l = ((to[0] - from[0]).powi(2) + (to[1] - from[1]).powi(2) + (to[2] - from[2]).powi(2)).sqrt();
        (l, *offset)
    };
    for f in &tl.frames {
        let (l, _) = leg(f);
        approx(l, 5.0);
    }
    // Halfway between the first two steps: stride 0, at x = 1.5 m.
    let (_, at) = leg(&tl.frames[3]);
    approx3(at, [1.5, 0.0, 3.0]);
    let Scene::Actors(a) = &tl.frames[3].scene else { panic!() };
    let Shape::Translate { shape, .. } = &a[0].shape else { panic!() };
    let (_, inner) = layers(shape);
    let Shape::Union(parts) = inner else { panic!() };
    let Shape::Capsule { from, to, .. } = parts[3] else { panic!() };
    approx(to[0], from[0]);
}

#[test]
fn every_paper_show_lowers_without_diagnostics() {
    for name in ["fig1_sphere.show", "fig2_human.show", "fig5_sphere_square.show", "fig7_walking_human.show"] {
        let ir = paper(name);
        let vp = &ir.viewpoints[0];
        assert_eq!(vp.weight, Some(0.5), "{name}");
        assert!(ir.fleet.count >= 15, "{name}");
        assert_eq!(ir.fleet.vehicle.name, "paper_quadrotor");
        // Launch positions stay apart by the vehicle's diameter.
        let p = &ir.launch.positions;
        for i in 0..p.len() {
            for j in i + 1..p.len() {
                let d = ((p[i][0] - p[j][0]).powi(2) + (p[i][1] - p[j][1]).powi(2)).sqrt();
                assert!(d >= 2.0 * ir.fleet.vehicle.radius, "{name}: {i} {j}");
            }
        }
    }
}

// ---------------------------------------------------------------- more lowering

#[test]
fn colours_interpolate_between_keyframes() {
    let ir = lower(&format!(
        "{FLEET}frames 2 Hz\nat 0 s {{ b: sphere() color #ff0000 }}\nat 1 s {{ b: sphere() color #0000ff }}"
    ));
    let Scene::Actors(a) = &ir.timeline.frames[1].scene else { panic!() };
    let Shape::Colour { rgb, .. } = &a[0].shape else { panic!() };
    approx3(rgb.0, [0.5, 0.0, 0.5]);
}

#[test]
fn recalling_a_configured_shape_keeps_its_arguments_and_modifiers() {
    let ir = lower(&format!(
        "{FLEET}let walker = human(height: 20 m) color #ffd8a8\nat 0 s {{ walker(stride: 30 deg) at (0 m, 0 m, 3 m) }}"
    ));
    let s = &ir.timeline.keyframes[0].actors[0].shape;
    assert_eq!(ir.timeline.keyframes[0].actors[0].name, "walker");
    let (l, inner) = layers(s);
    assert_eq!(l, ["at[0.0, 0.0, 3.0]", "colour[255.0, 216.0, 168.0]"]);
    let Shape::Union(parts) = inner else { panic!() };
    // Height 20 m kept, stride 30 deg given.
    let Shape::Capsule { to, .. } = parts[3] else { panic!() };
    approx3(to, [10.0 * deg(30.0).sin(), 1.4, 10.4 - 10.0 * deg(30.0).cos()]);
}

#[test]
fn expressions_in_shapes() {
    let s = one_shape("union(for i in 0..4 { if i == 2 { cube() } else { sphere(radius: (i + 1) * 1 m) } })");
    let Shape::Union(parts) = s else { panic!() };
    assert_eq!(
        parts,
        [
            Shape::Sphere { radius: 1.0 },
            Shape::Sphere { radius: 2.0 },
            Shape::Box { size: [1.0, 1.0, 1.0] },
            Shape::Sphere { radius: 4.0 }
        ]
    );
    let s = one_shape("sphere(radius: max(1 m, 2 m, 150 cm) + abs(-1 m))");
    assert_eq!(s, Shape::Sphere { radius: 3.0 });
    let s = one_shape("sphere() at ((1 m, 2 m, 3 m) * 2)");
    let Shape::Translate { offset, .. } = s else { panic!("{s:?}") };
    approx3(offset, [2.0, 4.0, 6.0]);
    let s = one_shape("sphere(radius: (3 m, 4 m, 0 m).y)");
    assert_eq!(s, Shape::Sphere { radius: 4.0 });
}

#[test]
fn keyframe_times_from_names() {
    let ir = lower(&format!("{FLEET}let t = 2 s\nat t {{ sphere() }}\nat (t + 1 s) {{ cube() }}"));
    let times: Vec<f64> = ir.timeline.keyframes.iter().map(|k| k.time).collect();
    assert_eq!(times, [2.0, 3.0]);
}

#[test]
fn grid_with_room_to_spare() {
    let ir =
        lower("fleet 5 × paper_quadrotor\nlaunch grid(spacing: 2 m, rows: 3, cols: 3)\nat 0 s { sphere(radius: 5 m) }");
    assert_eq!(ir.launch.kind, LayoutKind::Grid { rows: 3, cols: 3, spacing: [2.0, 2.0] });
    assert_eq!(ir.launch.positions.len(), 5);
    approx3(ir.launch.positions[4], [2.0, 2.0, 0.0]);
}

#[test]
fn imports_in_every_form() {
    let ir = lower_file(
        "import std::vehicles::{paper_quadrotor as pq}\nimport std::shapes::sphere\nimport std::colors::*\nshow \"t\" { fleet 2 × pq\nat 0 s { sphere() color gold } }",
    );
    assert_eq!(ir.fleet.vehicle.name, "paper_quadrotor");
    // A path to a stdlib item of an imported module.
    let ir = lower_file(
        "import std::vehicles::paper_quadrotor\nimport std::shapes::*\nshow \"t\" { fleet 2 × paper_quadrotor\nat 0 s { std::shapes::cube(size: 2 m) } }",
    );
    assert_eq!(ir.timeline.keyframes[0].actors[0].shape, Shape::Box { size: [2.0, 2.0, 2.0] });
    // A relative file, read from the show's folder.
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("parts.show"),
        "import std::shapes::sphere\nshape blob(r: length = 2 m) { sphere(radius: r) }\nlet big = 5 m\n",
    )
    .unwrap();
    let src = "import std::vehicles::paper_quadrotor\nimport \"parts.show\"::{blob, big as size}\nshow \"t\" { fleet 2 × paper_quadrotor\nat 0 s { blob(r: size) } }";
    let c = driver::compile_bytes("main.show", src.as_bytes(), Some(dir.path().to_path_buf()));
    assert!(!c.diags.has_errors(), "{:?}", c.diags);
    assert_eq!(c.ir.unwrap().timeline.keyframes[0].actors[0].shape, Shape::Sphere { radius: 5.0 });
    // Errors.
    let c = compile("import std::shapes::{spehre}\nshow \"t\" { }");
    assert!(c.diags.codes().contains(&"showc::names::unknown_import".to_string()), "{:?}", c.diags);
    let c = compile("import std::nothing::*\nshow \"t\" { }");
    assert!(c.diags.codes().contains(&"showc::names::unknown_module".to_string()), "{:?}", c.diags);
    let c = compile("import \"parts.show\"::*\nshow \"t\" { }");
    assert!(c.diags.codes().contains(&"showc::io::unreadable".to_string()), "{:?}", c.diags);
}

#[test]
fn every_problem_is_reported() {
    let c = compile(&wrap(&format!(
        "{FLEET}at 0 s {{ sphere(radius: 3 furlongs) }}\nat 1 s {{ cube(size: 2 s) }}\nat 2 s {{ torus(major: nothing) }}"
    )));
    let mut got = c.diags.codes();
    got.sort();
    assert_eq!(got, ["showc::names::unknown", "showc::units::mismatch", "showc::units::unknown"], "{:?}", c.diags);
    assert!(c.ir.is_none());
}

#[test]
fn lowering_the_stdlib_as_a_library() {
    for name in ["vehicles", "shapes", "colors"] {
        let path = root().join("stdlib").join(format!("{name}.show"));
        let c = driver::compile_file(&path);
        assert!(c.library, "{name}");
        assert!(c.diags.is_empty(), "{name}: {:?}", c.diags);
        assert!(c.ir.is_none());
    }
}

#[test]
fn the_ron_of_a_paper_show_is_stable() {
    let a = showc::report::ir_ron(&paper("fig5_sphere_square.show")).unwrap();
    let b = showc::report::ir_ron(&paper("fig5_sphere_square.show")).unwrap();
    assert_eq!(a, b);
    // Plain numbers are written as they are, without float noise.
    for needle in
        ["ir_version: 2", "count: 15", "radius: 0.35", "max_speed: 3.5", "frame_period: 0.5", "weight: Some(0.5)"]
    {
        assert!(a.contains(needle), "{needle} not in the RON");
    }
    let back: ir::Show = ron::from_str(&a).unwrap();
    assert_eq!(showc::report::ir_ron(&back).unwrap(), a);
}

#[test]
fn show_lets_are_in_scope_in_every_settings_block() {
    let ir = lower(
        "fleet 4 × paper_quadrotor\nlet density = 150\nlet gust = 3 m/s\nlet step = 4 ms\nsampling {\n points_per_vehicle density\n}\nsimulation {\n step step\n wind {\n speed gust\n }\n}\nat 0 s { sphere(radius: 3 m) }",
    );
    assert_eq!(ir.sampling.points_per_vehicle, 150);
    approx(ir.simulation.disturbances.wind_speed, 3.0);
    approx(ir.simulation.step, 0.004);
}

#[test]
fn the_file_cache_reads_an_unchanged_mesh_and_soundtrack_once() {
    // What the language server compiles through at every keystroke: a
    // second compilation of unchanged files reads none; a changed file is
    // read again (and a same-bytes rewrite is read but not prepared again).
    let dir = tempfile::tempdir().unwrap();
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    std::fs::copy(root.join("shows/assets/gem.obj"), dir.path().join("gem.obj")).unwrap();
    std::fs::copy(root.join("shows/assets/pulse120.mp3"), dir.path().join("track.mp3")).unwrap();
    let old = std::time::SystemTime::now() - std::time::Duration::from_secs(60);
    for f in ["gem.obj", "track.mp3"] {
        std::fs::File::options().write(true).open(dir.path().join(f)).unwrap().set_modified(old).unwrap();
    }
    let text = "import std::vehicles::show_drone\nimport std::shapes::mesh\nshow \"m\" {\n    fleet 10 × show_drone\n    music \"track.mp3\"\n    at 0 s {\n        mesh(\"gem.obj\", size: 20 m) at (0 m, 0 m, 30 m)\n    }\n}\n";
    let kept = std::sync::Arc::new(showc::lower::FileCache::default());
    let compile = || {
        let (c, _) = showc::driver::compile_keeping(
            "m.show",
            text.as_bytes(),
            Some(dir.path().to_path_buf()),
            Some(std::sync::Arc::clone(&kept)),
        );
        assert!(c.ir.is_some(), "{:?}", c.diags);
        c
    };
    let first = compile();
    assert_eq!(kept.reads(), 2);
    let second = compile();
    assert_eq!(kept.reads(), 2, "unchanged files are not read again");
    assert_eq!(first.ir, second.ir);
    // The mesh changes: read again, and the IR names its new hash.
    let mut obj = std::fs::read_to_string(dir.path().join("gem.obj")).unwrap();
    obj.push_str("\n# a comment\n");
    std::fs::write(dir.path().join("gem.obj"), obj).unwrap();
    std::fs::File::options().write(true).open(dir.path().join("gem.obj")).unwrap().set_modified(old).unwrap();
    let third = compile();
    assert_eq!(kept.reads(), 3);
    assert_ne!(first.ir, third.ir, "the mesh's new hash");
}
