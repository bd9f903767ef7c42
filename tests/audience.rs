//! Audience areas: the seats lowered as documented, the figures in
//! `report.json`, the diagnostics of bad areas (beyond their UI cases), and
//! the book's table (goals chapter) held to what
//! `examples/audience_areas` computes.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;

use showc::driver;
use showc::ir;

#[path = "../examples/audience_areas/table.rs"]
mod table;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn show(viewpoint: &str) -> String {
    format!(
        "import std::vehicles::paper_quadrotor\nimport std::shapes::sphere\nshow \"t\" {{\n    fleet 20 × paper_quadrotor\n    {viewpoint}\n    at 0 s \"ball\" hold 2 s {{ sphere(radius: 3 m) at (0 m, 0 m, 10 m) }}\n}}\n"
    )
}

fn lower(viewpoint: &str) -> ir::Show {
    let c = driver::compile_bytes("t.show", show(viewpoint).as_bytes(), None);
    assert!(!c.diags.has_errors(), "{viewpoint}: {:?}", c.diags);
    c.ir.unwrap()
}

fn codes(viewpoint: &str) -> Vec<String> {
    let c = driver::compile_bytes("t.show", show(viewpoint).as_bytes(), None);
    c.diags.iter().filter_map(|d| d.code().map(|c| c.to_string())).collect()
}

#[test]
fn a_rectangle_is_a_centred_grid_of_seats() {
    let ir =
        lower("viewpoint field area rect(centre: (0 m, -50 m), size: (60 m, 20 m)) eye 1.7 m spacing 2 m weight 0.5");
    let v = &ir.viewpoints[0];
    let a = v.area.as_ref().unwrap();
    assert_eq!(a.corners, [[-30.0, -60.0], [30.0, -60.0], [30.0, -40.0], [-30.0, -40.0]]);
    assert_eq!((a.eye_height, a.spacing), (1.7, 2.0));
    // The viewpoint's position is the area's centre, at the eye height.
    assert_eq!(v.position, [0.0, -50.0, 1.7]);
    let seats = a.seats();
    assert_eq!(seats.len(), 300);
    // Rows of increasing y, each of increasing x, a cell's centre each.
    assert_eq!(seats[0], [-29.0, -59.0, 1.7]);
    assert_eq!(seats[1], [-27.0, -59.0, 1.7]);
    assert_eq!(seats[299], [29.0, -41.0, 1.7]);
    assert_eq!(seats, a.seats(), "the same seats every time");
    // A width not a whole number of spacings: the grid centred in it.
    let ir = lower("viewpoint area rect(centre: (0 m, 0 m), size: (5 m, 1 m)) spacing 2 m");
    let s = ir.viewpoints[0].area.as_ref().unwrap().seats();
    assert_eq!(s, [[-1.0, 0.0, 1.7], [1.0, 0.0, 1.7]]);
    // A density is a spacing: 0.25 seats per m² is a seat every 2 m.
    let ir = lower("viewpoint area rect(centre: (0 m, -50 m), size: (60 m, 20 m)) density 0.25");
    assert_eq!(ir.viewpoints[0].area.as_ref().unwrap().seats(), seats);
    // The defaults: eye 1.7 m, a seat every 2 m.
    let ir = lower("viewpoint area rect(centre: (0 m, -50 m), size: (60 m, 20 m))");
    assert_eq!(ir.viewpoints[0].area.as_ref().unwrap().seats(), seats);
    assert_eq!(ir.viewpoints[0].name, "viewpoint_0");
}

#[test]
fn a_polygon_is_the_grid_clipped_to_it() {
    // A triangle, written clockwise: kept counter-clockwise.
    let ir = lower("viewpoint stand area polygon([(20 m, -40 m), (0 m, -60 m), (-20 m, -40 m)]) spacing 1 m");
    let a = ir.viewpoints[0].area.as_ref().unwrap();
    assert!(a.signed_area() > 0.0);
    assert_eq!(a.corners, [[-20.0, -40.0], [0.0, -60.0], [20.0, -40.0]]);
    let seats = a.seats();
    // Every seat inside the triangle (|x| ≤ y + 60 below y = -40), none
    // of the grid's inside points left out.
    assert!(seats.iter().all(|s| s[0].abs() <= s[1] + 60.0 && s[1] < -40.0));
    // On an edge, the even-odd rule (a ray toward +x) counts a point on
    // the left edge and not one on the right.
    let inside = (0..20).flat_map(|j| (0..40).map(move |i| (i, j))).filter(|&(i, j)| {
        let (x, y) = (-19.5 + f64::from(i), -59.5 + f64::from(j));
        (-(y + 60.0)..y + 60.0).contains(&x)
    });
    assert_eq!(seats.len(), inside.count());
    // Row j holds 2j + 1 seats: 400 in all, the triangle's 400 m².
    assert_eq!(seats.len(), 400);
    // A closing corner equal to the first adds nothing.
    let closed =
        lower("viewpoint stand area polygon([(20 m, -40 m), (0 m, -60 m), (-20 m, -40 m), (20 m, -40 m)]) spacing 1 m");
    assert_eq!(closed.viewpoints[0].area, ir.viewpoints[0].area);
}

#[test]
fn bad_areas_are_diagnostics() {
    let cases = [
        ("viewpoint area polygon([(0 m, -40 m), (10 m, -40 m)])", "showc::show::area"),
        ("viewpoint area polygon([(0 m, -40 m), (10 m, -50 m), (10 m, -40 m), (0 m, -50 m)])", "showc::show::area"),
        ("viewpoint area polygon([(0 m, -40 m), (10 m, -40 m), (20 m, -40 m)])", "showc::show::area"),
        ("viewpoint area rect(centre: (0 m, -50 m), size: (0 m, 20 m))", "showc::value::out_of_range"),
        ("viewpoint area rect(centre: (0 m, -50 m), size: (60 m, 20 m)) spacing 0 m", "showc::value::out_of_range"),
        ("viewpoint area rect(centre: (0 m, -50 m), size: (60 m, 20 m)) eye -1 m", "showc::value::out_of_range"),
        ("viewpoint area rect(centre: (0 m, -50 m), size: (600 m, 200 m)) spacing 0.5 m", "showc::show::seats"),
        (
            "viewpoint area polygon([(0 m, -40 m), (10 m, -40 m), (10 m, -39.8 m), (0.2 m, -39.8 m), (0.2 m, -30 m), (0 m, -30 m)]) spacing 20 m",
            "showc::show::no_seats",
        ),
        ("viewpoint at (0 m, -40 m, 1.7 m) eye 1.7 m", "showc::show::not_an_area"),
        ("viewpoint area sphere(radius: 2 m)", "showc::types::mismatch"),
        ("viewpoint area rect(centre: (0 m, -50 m), size: (6 m, 2 m)) spacing 1 m density 1", "showc::parse::repeated"),
    ];
    for (v, code) in cases {
        let got = codes(v);
        assert!(got.iter().any(|c| c == code), "{v}: {got:?}, not {code}");
    }
}

#[test]
fn a_point_viewpoints_ir_has_no_area() {
    let ir = lower("viewpoint audience at (0 m, -40 m, 1.7 m) weight 0.5");
    assert!(ir.viewpoints[0].area.is_none());
    let ron = showc::report::ir_ron(&ir).unwrap();
    assert!(!ron.contains("area"), "a point viewpoint's IR names no area");
}

#[test]
fn the_report_has_every_areas_seat_figures() {
    let text = show(
        "viewpoint field area rect(centre: (0 m, -50 m), size: (60 m, 20 m)) weight 0.5\n    viewpoint side area rect(centre: (50 m, 0 m), size: (10 m, 30 m)) spacing 5 m",
    );
    let mut c = driver::compile_bytes("t.show", text.as_bytes(), None);
    let passes = driver::run_passes(&mut c, showc::stage::Stage::Viewpoint);
    let goals = passes.goals.as_ref().unwrap();
    let r = showc::report::report(&c, &passes);
    let a = r.audience.as_ref().expect("an audience section");
    assert_eq!(a.areas.len(), 2);
    let (field, side) = (&a.areas[0], &a.areas[1]);
    assert_eq!((field.viewpoint.as_str(), field.seats, field.optimised), ("field", 300, true));
    assert_eq!((side.viewpoint.as_str(), side.seats, side.optimised), ("side", 12, false));
    let f = &goals.frames[0];
    for (area, k) in [(field, 0), (side, 1)] {
        assert_eq!(area.keyframes.len(), 1);
        let kf = &area.keyframes[0];
        assert_eq!((kf.name.as_deref(), kf.show_time_s), (Some("ball"), 0.0));
        assert!(kf.cost_2d_best <= kf.cost_2d_median && kf.cost_2d_median <= kf.cost_2d_worst);
        assert!(kf.cost_2d_best > 0.0 && kf.cost_2d_best < kf.cost_2d_worst);
        let seats = f.coverage.views[k].seats.unwrap();
        assert_eq!(
            (seats.best, seats.median, seats.worst, seats.mean),
            (kf.cost_2d_best, kf.cost_2d_median, kf.cost_2d_worst, kf.cost_2d_mean)
        );
        assert_eq!(f.coverage.views[k].cost_2d, kf.cost_2d_mean);
        assert_eq!(Some(kf.cost_3d), f.coverage.cost_3d);
    }
    // The optimisation lowered the field's mean seat cost.
    assert!(f.coverage.cost_2d.unwrap() < f.coverage.cost_2d_volumetric.unwrap());
    // The keys, in report.json and goals.json.
    let json = showc::report::to_json(&r);
    for key in ["\"audience\"", "\"cost_2d_worst\"", "\"cost_2d_median\"", "\"cost_2d_best\"", "\"optimised\""] {
        assert!(json.contains(key), "no {key}");
    }
    let back: showc::report::Report = serde_json::from_str(&json).unwrap();
    assert_eq!(back.audience, r.audience);
    let gj = showc::goals::to_json(goals).unwrap();
    assert!(gj.contains("\"seats\"") && gj.contains("\"worst\""));
    // A show without an area has no audience section.
    let mut c = driver::compile_bytes("t.show", show("viewpoint a at (0 m, -40 m, 1.7 m) weight 0.5").as_bytes(), None);
    let passes = driver::run_passes(&mut c, showc::stage::Stage::Viewpoint);
    let r = showc::report::report(&c, &passes);
    assert!(r.audience.is_none() && !showc::report::to_json(&r).contains("\"audience\""));
    assert!(!showc::goals::to_json(passes.goals.as_ref().unwrap()).unwrap().contains("\"seats\""));
}

/// The table between the book's markers.
fn book_table(md: &str) -> String {
    let start = md.find("<!-- audience-table -->").expect("the table's start marker") + "<!-- audience-table -->".len();
    let end = md.find("<!-- /audience-table -->").expect("the table's end marker");
    md[start..end].trim().to_string() + "\n"
}

#[test]
fn the_books_audience_table_is_what_the_example_computes() {
    let rows = table::rows(&root()).unwrap();
    let md = std::fs::read_to_string(root().join("book/src/goals.md")).unwrap();
    assert_eq!(
        book_table(&md),
        table::markdown(&rows),
        "book/src/goals.md's audience table is not `cargo run --release --example audience_areas`"
    );
    // The figures are those of each case: the area's optimisation lowers
    // the mean seat (what it minimises) against the volumetric goals.
    for r in &rows {
        assert_eq!(r.seats, 300);
        let [a, _, c] = r.cases;
        assert!(c.median < a.median, "{}: {c:?} against {a:?}", r.name);
    }
}

/// The first goal frame of a show with these viewpoints: its goals and
/// each viewpoint's 2-D cost.
fn first_frame(viewpoints: &str) -> (Vec<[f64; 3]>, Vec<f64>) {
    let mut c = driver::compile_bytes("t.show", show(viewpoints).as_bytes(), None);
    assert!(!c.diags.has_errors(), "{viewpoints}: {:?}", c.diags);
    let passes = driver::run_passes(&mut c, showc::stage::Stage::Viewpoint);
    let f = passes.goals.as_ref().unwrap().frames[0].clone();
    (f.positions, f.coverage.views.iter().map(|v| v.cost_2d).collect())
}

const FRONT: &str = "viewpoint front at (0 m, -40 m, 10 m) weight 0.5";
const SIDE: &str = "viewpoint side at (40 m, 0 m, 10 m) weight 0.5";

#[test]
fn several_viewpoints_share_the_goals_by_their_shares() {
    // Alone, each viewpoint's goals are best for it.
    let (front_only, fc) = first_frame(&format!("{FRONT}\n    viewpoint side at (40 m, 0 m, 10 m)"));
    let (side_only, sc) = first_frame(&format!("viewpoint front at (0 m, -40 m, 10 m)\n    {SIDE}"));
    // A viewpoint without a weight is watched, not optimised for: the
    // goals are the other's alone, and the same whichever is declared first.
    let (side_first, _) = first_frame(&format!("viewpoint side at (40 m, 0 m, 10 m)\n    {FRONT}"));
    assert_eq!(side_first, front_only);
    assert_ne!(front_only, side_only);
    // Both with a weight: both are optimised for, so the side sees better
    // than when the goals were the front's alone, and the front worse than
    // its own optimum.
    let (both, bc) = first_frame(&format!("{FRONT}\n    {SIDE}"));
    assert!(bc[1] < fc[1], "the side: {} with both against {} for the front alone", bc[1], fc[1]);
    assert!(bc[0] > fc[0] && bc[0] < sc[0], "the front: {} between {} and {}", bc[0], fc[0], sc[0]);
    // (That the combination lowers the shares' expected eq. 1 below
    // either viewpoint's own optimum is a unit test of `goals::area`.)
    // Shares weigh them: the side with 4 times the front's audience sees
    // better than with an equal share, the front worse.
    let (_, heavy) = first_frame(&format!("{FRONT}\n    {SIDE} share 4"));
    assert!(heavy[1] < bc[1] && heavy[0] > bc[0], "share 4: {heavy:?} against {bc:?}");
    // Only the ratio counts: shares 2 and 2 are shares 1 and 1.
    let (twice, _) = first_frame(&format!("{FRONT} share 2\n    {SIDE} share 2"));
    let far = both.iter().zip(&twice).map(|(a, b)| dist(a, b)).fold(0.0, f64::max);
    assert!(far < 1e-9, "shares 2:2 against 1:1: {far} m");
    // The order the viewpoints are declared in does not matter (to the
    // sums' rounding).
    let (swapped, _) = first_frame(&format!("{SIDE}\n    {FRONT}"));
    let far = both.iter().zip(&swapped).map(|(a, b)| dist(a, b)).fold(0.0, f64::max);
    assert!(far < 1e-6, "declared the other way round: {far} m");
}

#[test]
fn an_area_and_a_point_combine_the_areas_share_among_its_seats() {
    let field = "viewpoint field area rect(centre: (0 m, -50 m), size: (60 m, 20 m)) weight 0.5";
    let (alone, ac) = first_frame(&format!("{field}\n    viewpoint side at (40 m, 0 m, 10 m)"));
    let (both, bc) = first_frame(&format!("{field}\n    {SIDE}"));
    assert_ne!(alone, both);
    assert!(bc[1] < ac[1], "the side point sees better with its share: {} against {}", bc[1], ac[1]);
    // The area as a whole weighs one share, however many seats it has: a
    // denser field (4 times the seats) pulls no harder on the goals.
    let dense = "viewpoint field area rect(centre: (0 m, -50 m), size: (60 m, 20 m)) spacing 1 m weight 0.5";
    let (_, dc) = first_frame(&format!("{dense}\n    {SIDE}"));
    assert!(
        (dc[1] - bc[1]).abs() < 0.05 * bc[1],
        "the side: {} with the dense field, {} with the sparse",
        dc[1],
        bc[1]
    );
}

#[test]
fn a_share_is_a_positive_plain_number() {
    let ir = lower(&format!("{FRONT} share 2.5"));
    assert_eq!(ir.viewpoints[0].share, Some(2.5));
    assert_eq!(ir.viewpoints[0].share(), 2.5);
    let ir = lower(FRONT);
    assert_eq!((ir.viewpoints[0].share, ir.viewpoints[0].share()), (None, 1.0));
    assert!(!showc::report::ir_ron(&ir).unwrap().contains("share"), "no share written: none in the IR");
    for bad in ["share 0", "share -1", "share 2 m", "share inf"] {
        let c = codes(&format!("{FRONT} {bad}"));
        assert!(!c.is_empty(), "{bad}: no diagnostic");
    }
    // Given twice: said as such.
    assert!(codes(&format!("{FRONT} share 1 share 2")).iter().any(|c| c == "showc::parse::repeated"));
}

fn dist(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// The book's table of several viewpoints (goals chapter): the human of
/// the paper, 30 vehicles, a front and a side stand, each case's 2-D cost
/// from either stand and the 3-D cost.
fn viewpoints_table() -> String {
    let cases = [
        ("no optimisation", "weight inf", "weight inf"),
        ("the front alone", "weight 0.5", ""),
        ("the side alone", "", "weight 0.5"),
        ("both, equal shares", "weight 0.5", "weight 0.5"),
        ("both, the side `share 3`", "weight 0.5", "weight 0.5 share 3"),
    ];
    let mut out = String::from(
        "| goals optimised for | front's 2-D cost (m²) | side's 2-D cost (m²) | 3-D cost (m²) |\n|---|---:|---:|---:|\n",
    );
    for (name, front, side) in cases {
        let text = format!(
            "import std::vehicles::paper_quadrotor\nimport std::shapes::human\n\nshow \"Two stands\" {{\n    fleet 30 × paper_quadrotor\n    viewpoint front at (0 m, -40 m, 1.7 m) {front}\n    viewpoint side at (40 m, 0 m, 1.7 m) {side}\n    at 0 s hold 10 s {{ human(height: 16 m) at (0 m, 0 m, 3 m) }}\n}}\n"
        );
        let mut c = driver::compile_bytes("t.show", text.as_bytes(), None);
        assert!(!c.diags.has_errors(), "{name}: {:?}", c.diags);
        let passes = driver::run_passes(&mut c, showc::stage::Stage::Viewpoint);
        let f = &passes.goals.as_ref().unwrap().frames[0].coverage;
        out += &format!(
            "| {name} | {:.1} | {:.1} | {:.1} |\n",
            f.views[0].cost_2d,
            f.views[1].cost_2d,
            f.cost_3d.unwrap()
        );
    }
    out
}

#[test]
fn the_books_viewpoints_table_is_what_the_compiler_computes() {
    let md = std::fs::read_to_string(root().join("book/src/goals.md")).unwrap();
    let start =
        md.find("<!-- viewpoints-table -->").expect("the table's start marker") + "<!-- viewpoints-table -->".len();
    let end = md.find("<!-- /viewpoints-table -->").expect("the table's end marker");
    let want = viewpoints_table();
    assert_eq!(md[start..end].trim().to_string() + "\n", want, "book/src/goals.md's viewpoints table is now:\n{want}");
}

#[test]
fn a_weight_too_large_to_compute_with_is_inf() {
    // A weight of 1e308 once overflowed the update: goals that were not
    // numbers, "not seen", and no assignment. From 1e12 a weight is `inf`.
    let (inf, _) = first_frame("viewpoint a at (0 m, -40 m, 10 m) weight inf");
    for w in ["1e308", "1e12"] {
        let (huge, costs) = first_frame(&format!("viewpoint a at (0 m, -40 m, 10 m) weight {w}"));
        assert_eq!(huge, inf, "weight {w}");
        assert!(costs.iter().all(|c| c.is_finite()), "weight {w}: {costs:?}");
        let (two, _) = first_frame(&format!("viewpoint a at (0 m, -40 m, 10 m) weight {w}\n    {FRONT}"));
        let (one, _) = first_frame(FRONT);
        assert_eq!(two, one, "weight {w} beside the front");
    }
    assert_eq!(showc::ir::WEIGHT_AS_INF, 1e12);
}
