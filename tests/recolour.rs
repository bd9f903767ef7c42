//! Colours never move a drone, and the lights can be found again from the
//! IR alone: for every shipped show (and small shows of each frame kind),
//! the IR with its colour values scrambled gives bit-identical goal
//! positions, plan positions and splines, and `goals::recolour` /
//! `assign::recolour` turn the results for one IR into the passes' own
//! results for the other (`goals.json` and `assignment.json` byte for byte).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use showc::compiled::{Compiled, Passes};
use showc::goals::Start;
use showc::ir::{self, Rgb, Scene, Shape};
use showc::{assign, driver, goals, stage::Stage};

/// Every colour node of a shape tree.
fn colours_mut<'a>(s: &'a mut Shape, out: &mut Vec<&'a mut Rgb>) {
    match s {
        Shape::Colour { rgb, shape } => {
            out.push(rgb);
            colours_mut(shape, out);
        }
        Shape::Translate { shape, .. }
        | Shape::Rotate { shape, .. }
        | Shape::Scale { shape, .. }
        | Shape::Dark(shape) => {
            colours_mut(shape, out);
        }
        Shape::Union(parts) => {
            for p in parts {
                colours_mut(p, out);
            }
        }
        _ => {}
    }
}

/// Every colour value of the IR: the keyframes' actors and every frame's
/// scene.
fn ir_colours(show: &mut ir::Show) -> Vec<&mut Rgb> {
    let mut out = vec![];
    let tl = &mut show.timeline;
    for kf in &mut tl.keyframes {
        for a in &mut kf.actors {
            colours_mut(&mut a.shape, &mut out);
        }
    }
    for f in &mut tl.frames {
        let actors: Vec<&mut ir::Actor> = match &mut f.scene {
            Scene::Actors(actors) => actors.iter_mut().collect(),
            Scene::Morph { from, to, .. } => from.iter_mut().chain(to.iter_mut()).collect(),
        };
        for a in actors {
            colours_mut(&mut a.shape, &mut out);
        }
    }
    out
}

/// Maps every distinct colour of the IR to another distinct one: sorted by
/// their bits, colour i becomes colour i + 1 (the last the first), so that
/// colours lowering blended between two keyframes no longer lie between
/// them; a single colour becomes its complement. Returns how many there
/// were.
fn scramble(show: &mut ir::Show) -> usize {
    let key = |c: &Rgb| c.0.map(f64::to_bits);
    let mut distinct: Vec<[u64; 3]> = ir_colours(show).iter().map(|c| key(c)).collect();
    distinct.sort_unstable();
    distinct.dedup();
    let n = distinct.len();
    for c in ir_colours(show) {
        let i = distinct.binary_search(&key(c)).unwrap();
        let new = if n == 1 { Rgb(c.0.map(|x| 1.0 - x)) } else { Rgb(distinct[(i + 1) % n].map(f64::from_bits)) };
        assert_ne!(key(&new), key(c));
        *c = new;
    }
    n
}

/// Every colour of the IR made one (grey): the IR as a key that leaves
/// the colour values out sees it. Unlike a scramble, this makes colours
/// equal that were not, which the passes must not see either.
fn flatten(show: &mut ir::Show) {
    for c in ir_colours(show) {
        *c = Rgb([0.5; 3]);
    }
}

/// What is done to the IR's colours.
#[derive(Clone, Copy)]
enum Colours {
    AsWritten,
    Scrambled,
    Flattened,
}

/// The show compiled, its colours as `how` says; with the number of
/// distinct colours scrambled.
fn compiled(text: Option<&str>, path: &str, how: Colours) -> (Compiled, usize) {
    let mut c = match text {
        Some(t) => driver::compile_bytes(path, t.as_bytes(), None),
        None => driver::compile_file(std::path::Path::new(path)),
    };
    let ir = c.ir.as_mut().unwrap_or_else(|| panic!("{path} lowers"));
    let n = match how {
        Colours::AsWritten => 0,
        Colours::Scrambled => scramble(ir),
        Colours::Flattened => {
            flatten(ir);
            0
        }
    };
    (c, n)
}

/// Goals, plan and splines of a show, as bits.
fn json<T: serde::Serialize>(x: &T) -> String {
    serde_json::to_string(x).unwrap()
}

/// A show's passes on its IR (A), on its IR with the colours scrambled
/// (B) and on its IR with every colour one (C), through `through`.
struct Pair {
    a: Passes,
    b: Passes,
    ir_a: ir::Show,
    ir_b: ir::Show,
    colours: usize,
}

fn run(text: Option<&str>, path: &str, how: Colours, through: Stage) -> (Passes, ir::Show, usize) {
    let (mut c, n) = compiled(text, path, how);
    let passes = driver::run_passes(&mut c, through);
    (passes, c.ir.unwrap(), n)
}

/// Point 1: the positions never depend on the colours (A, B and C alike).
/// Point 2: the lights of B from A's results equal the passes' own on B,
/// and those of A from C's results the passes' own on A.
fn check(text: Option<&str>, path: &str, through: Stage) -> Pair {
    let (a, ir_a, _) = run(text, path, Colours::AsWritten, through);
    let (b, ir_b, colours) = run(text, path, Colours::Scrambled, through);
    let (c, _, _) = run(text, path, Colours::Flattened, through);
    let p = Pair { a, b, ir_a, ir_b, colours };
    same_but_lights(&p.a, &p.b, &p.ir_b, path);
    same_but_lights(&c, &p.a, &p.ir_a, path);
    p
}

/// `x` and `y`, the passes on two IRs that differ only in colour values
/// (`ir_y` is `y`'s), move the same; `x`'s results lit for `ir_y` are `y`'s.
fn same_but_lights(x: &Passes, y: &Passes, ir_y: &ir::Show, path: &str) {
    let (ga, gb) = (x.goals.as_ref().expect("goals"), y.goals.as_ref().expect("goals"));
    assert_eq!(ga.frames.len(), gb.frames.len(), "{path}");
    for (fa, fb) in ga.frames.iter().zip(&gb.frames) {
        assert_eq!(json(&fa.positions), json(&fb.positions), "{path}: goal positions of frame {}", fa.frame);
        assert_eq!(fa.start, fb.start, "{path}: frame {}", fa.frame);
        assert_eq!(fa.source, fb.source, "{path}: frame {}", fa.frame);
        assert_eq!(fa.lit, fb.lit, "{path}: frame {}", fa.frame);
    }
    let (pa, pb) = (x.plan.as_ref().expect("plan"), y.plan.as_ref().expect("plan"));
    for (ta, tb) in pa.tracks.iter().zip(&pb.tracks) {
        assert_eq!(json(&ta.positions), json(&tb.positions), "{path}: plan positions");
        assert_eq!(ta.goals, tb.goals, "{path}");
        assert_eq!(ta.roles, tb.roles, "{path}");
    }
    assert_eq!(x.splines.is_some(), y.splines.is_some(), "{path}");
    if let (Some(sa), Some(sb)) = (&x.splines, &y.splines) {
        assert_eq!(json(sa), json(sb), "{path}: splines");
    }
    // x's results lit for y: y's own, byte for byte.
    let mut g = ga.clone();
    goals::recolour(ir_y, &mut g);
    assert_eq!(goals::to_json(&g).unwrap(), goals::to_json(gb).unwrap(), "{path}: goals.json");
    let mut plan = pa.clone();
    assign::recolour(ir_y, &g, &mut plan);
    for (t, tb) in plan.tracks.iter().zip(&pb.tracks) {
        assert_eq!(t.colours, tb.colours, "{path}: plan colours");
    }
    assert_eq!(assign::to_json(ir_y, &plan).unwrap(), assign::to_json(ir_y, pb).unwrap(), "{path}: assignment.json");
}

#[test]
fn shipped_shows_move_the_same_whatever_their_colours() {
    for path in [
        "shows/paper/fig1_sphere.show",
        "shows/paper/fig2_human.show",
        "shows/paper/fig5_sphere_square.show",
        "shows/paper/fig7_walking_human.show",
        "shows/paper/table1_cube.show",
        "shows/paper/table1_rhino.show",
        "shows/examples/gem_site.show",
        "shows/examples/logo_text.show",
        "shows/examples/ring_to_torus.show",
    ] {
        let p = check(None, path, Stage::Verify);
        if p.colours > 1 {
            let (ga, gb) = (p.a.goals.unwrap(), p.b.goals.unwrap());
            assert!(
                ga.frames.iter().zip(&gb.frames).any(|(x, y)| x.colours != y.colours),
                "{path}: the scramble changed no goal's colour"
            );
        }
    }
}

/// A coloured ball that moves rigidly between two keyframes and changes
/// colour on the way: `placed_map` decides that its goals only move.
const RIGID: &str = r"
import std::vehicles::paper_quadrotor
import std::shapes::{sphere, cube}
import std::colors::{red, blue}

show 'Rigid recolour' {
    fleet 12 × paper_quadrotor
    launch grid(spacing: 2 m) at (0 m, -20 m, 0 m)
    frames 2 Hz
    viewpoint front at (0 m, -40 m, 8 m) weight 0.5
    at 0 s hold 2 s { union(sphere(radius: 3 m) color red, cube(size: 2 m) color blue at (5 m, 0 m, 0 m)) rotate (0°, 0°, 0°) at (0 m, 0 m, 12 m) }
    after 6 s hold 2 s { union(sphere(radius: 3 m) color blue, cube(size: 2 m) color red at (5 m, 0 m, 0 m)) rotate (0°, 0°, 40°) at (4 m, 2 m, 14 m) }
    land
}
";

#[test]
fn a_shape_that_moves_rigidly_and_changes_colour_carries_its_goals() {
    let p = check(Some(&RIGID.replace('\'', "\"")), "rigid.show", Stage::Verify);
    let g = p.a.goals.unwrap();
    // The move's frames only move the goals (before, the colour change made
    // every one of them sample and cluster again).
    let moved = g.frames.iter().filter(|f| f.start == Start::Moved).count();
    assert!(moved >= 10, "{moved} frames moved rigidly: {:?}", g.frames.iter().map(|f| f.start).collect::<Vec<_>>());
}

/// Each frame kind's lights, recoloured from the other IR: the passes on
/// B and A's results lit for B agree (`check`), and the kind is there with
/// colours the scramble changed.
fn kind(text: &str, has: impl Fn(&goals::FrameGoals, &ir::Frame) -> bool) -> Pair {
    let p = check(Some(&text.replace('\'', "\"")), "kind.show", Stage::Assign);
    let g = p.b.goals.as_ref().unwrap();
    let ga = p.a.goals.as_ref().unwrap();
    let frames = &p.ir_b.timeline.frames;
    let hits: Vec<usize> = g.frames.iter().filter(|f| has(f, &frames[f.frame])).map(|f| f.frame).collect();
    assert!(!hits.is_empty(), "no frame of the kind: {:?}", g.frames.iter().map(|f| f.start).collect::<Vec<_>>());
    assert!(
        hits.iter().any(|&k| ga.frames[k].colours != g.frames[k].colours || !g.frames[k].lit.iter().any(|&l| l)),
        "the scramble changed no colour of the kind's frames"
    );
    p
}

const HEAD: &str = "
import std::vehicles::paper_quadrotor
import std::shapes::{sphere, cube, torus}
import std::colors::{red, blue, green, amber}
";

fn show(body: &str) -> String {
    format!(
        "{HEAD}\nshow 'Kinds' {{\n    fleet 10 × paper_quadrotor\n    launch grid(spacing: 2 m) at (0 m, -20 m, 0 m)\n    frames 2 Hz\n{body}\n    land\n}}\n"
    )
}

#[test]
fn a_plain_keyframe_is_lit_again() {
    let text = show(
        "    at 0 s { sphere(radius: 3 m) color red at (0 m, 0 m, 10 m) cube(size: 2 m) color green at (6 m, 0 m, 10 m) }\n    after 6 s { torus(major: 3 m, minor: 1 m) color blue at (0 m, 0 m, 12 m) }",
    );
    kind(&text, |f, _| f.start == Start::Seeded || f.start == Start::Previous);
}

#[test]
fn a_hold_is_lit_again() {
    let text = show("    at 0 s hold 3 s { sphere(radius: 3 m) color red at (0 m, 0 m, 10 m) }");
    kind(&text, |f, _| f.start == Start::Same);
}

#[test]
fn a_repeat_of_an_earlier_keyframe_is_lit_again() {
    let text = show(
        "    at 0 s { sphere(radius: 3 m) color red at (0 m, 0 m, 10 m) }\n    after 4 s { sphere(radius: 2 m) color blue at (0 m, 0 m, 10 m) }\n    after 4 s { sphere(radius: 3 m) color amber at (0 m, 0 m, 10 m) }",
    );
    kind(&text, |f, _| f.start == Start::Repeat);
}

#[test]
fn a_morph_frame_is_lit_again() {
    let text = show(
        "    at 0 s { sphere(radius: 3 m) color red at (0 m, 0 m, 10 m) }\n    after 6 s { torus(major: 3 m, minor: 1 m) color blue rotate (90°, 0°, 0°) at (0 m, 0 m, 12 m) }",
    );
    kind(&text, |f, _| f.start == Start::Morph && matches!(f.source, goals::LightSource::Morph { .. }));
}

#[test]
fn a_dark_frame_is_lit_again() {
    let text = show(
        "    at 0 s { sphere(radius: 3 m) color red at (0 m, 0 m, 10 m) }\n    after 6 s dark { sphere(radius: 3 m) color blue at (4 m, 0 m, 12 m) }",
    );
    let p = kind(&text, |_, f| f.dark);
    // Dark frames are unlit and their tracks black, in both IRs.
    let (plan, frames) = (p.b.plan.unwrap(), &p.ir_b.timeline.frames);
    for t in &plan.tracks {
        for (j, f) in frames.iter().enumerate() {
            if f.dark {
                assert_eq!(t.colours[plan.show_frame0 + j], [0, 0, 0]);
            }
        }
    }
}

#[test]
fn spares_are_lit_again() {
    for spare in ["park", "dark"] {
        let text = show(&format!(
            "    at 0 s hold 2 s {{ sphere(radius: 3 m) color red at (0 m, 0 m, 10 m) }}\n    after 6 s using 6 spare {spare} hold 2 s {{ cube(size: 4 m) color blue at (0 m, 0 m, 12 m) }}\n    after 6 s {{ torus(major: 3 m, minor: 1 m) color green at (0 m, 0 m, 12 m) }}"
        ));
        let p = kind(&text, |f, fr| fr.vehicles < 10 && f.positions.len() == 6);
        // The hand-over moves blend the colours of the vehicles drawing at
        // both ends: some frame of them is lit, and spares are black.
        let plan = p.b.plan.unwrap();
        let roles: Vec<assign::Role> = plan.tracks.iter().flat_map(|t| t.roles.iter().copied()).collect();
        let colours: Vec<[u8; 3]> = plan.tracks.iter().flat_map(|t| t.colours.iter().copied()).collect();
        assert!(roles.iter().zip(&colours).any(|(r, c)| *r == assign::Role::Move && *c != [0, 0, 0]), "{spare}");
        assert!(
            roles
                .iter()
                .zip(&colours)
                .all(|(r, c)| matches!(r, assign::Role::Draw | assign::Role::Move) || *c == [0, 0, 0]),
            "{spare}"
        );
    }
}
