//! The assignment pass end to end: every vehicle's plan from pad to landing
//! spot, each hand-over optimal (against an independent solver), every goal
//! drawn by one vehicle, the takeoff and landing within the limits and as
//! short as the limits allow, spares where the show says, determinism, and
//! assignment.json.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::{root, showc};

use showc::assign::{self, Method, Phase, Plan, Role, motion};
use showc::driver;
use showc::goals::Goals;
use showc::ir;
use showc::math::dist2;

fn planned(file: &str) -> (ir::Show, Goals, Plan) {
    let mut c = driver::compile_file(&root().join(file));
    let p = driver::run_passes(&mut c, showc::stage::Stage::Assign);
    assert!(!c.diags.has_errors(), "{file}: {:?}", c.diags.codes());
    (c.ir.unwrap(), p.goals.unwrap(), p.plan.unwrap())
}

fn planned_text(text: &str) -> (ir::Show, Goals, Plan, Vec<String>) {
    let mut c = driver::compile_bytes("test.show", text.as_bytes(), None);
    let p = driver::run_passes(&mut c, showc::stage::Stage::Assign);
    assert!(!c.diags.has_errors(), "{:?}", c.diags.codes());
    (c.ir.unwrap(), p.goals.unwrap(), p.plan.unwrap(), c.diags.codes())
}

/// The optimal cost of matching `rows` to `cols` by the independent solver.
fn reference(rows: &[[f64; 3]], cols: &[[f64; 3]]) -> f64 {
    let cost: Vec<f64> = rows.iter().flat_map(|p| cols.iter().map(move |q| dist2(*p, *q))).collect();
    lsap::get_assigned_cost(rows.len(), cols.len(), &cost, false).unwrap()
}

fn at(p: &Plan, k: usize) -> Vec<[f64; 3]> {
    p.tracks.iter().map(|t| t.positions[k]).collect()
}

fn phase(p: &Plan, ph: Phase) -> Option<(usize, usize)> {
    p.phases.iter().find(|s| s.phase == ph).map(|s| (s.from, s.to))
}

/// Every invariant a plan must keep, whatever the show.
fn check_plan(show: &ir::Show, goals: &Goals, p: &Plan) {
    let n = show.fleet.count;
    assert_eq!(p.tracks.len(), n);
    for t in &p.tracks {
        assert_eq!(t.positions.len(), p.frames);
        assert_eq!(t.goals.len(), p.frames);
        assert_eq!(t.roles.len(), p.frames);
        assert!(t.positions.iter().flatten().all(|x| x.is_finite()));
    }
    // On the pads at 0 s, on distinct landing spots at the end.
    for (i, t) in p.tracks.iter().enumerate() {
        assert_eq!(t.positions[0], show.launch.positions[i], "vehicle {i} starts on its pad");
        assert_eq!(*t.positions.last().unwrap(), t.landing, "vehicle {i} ends on its spot");
    }
    let mut spots: Vec<[u64; 3]> = p.tracks.iter().map(|t| t.landing.map(f64::to_bits)).collect();
    let mut want: Vec<[u64; 3]> = show.landing.positions.iter().map(|q| q.map(f64::to_bits)).collect();
    spots.sort_unstable();
    want.sort_unstable();
    assert_eq!(spots, want, "the landing spots are the layout's, each used once");
    // Show frame k is flight frame show_frame0 + k; each goal drawn by one
    // vehicle, at the goal.
    assert_eq!(p.show_frame0 + goals.frames.len() - 1, phase(p, Phase::Show).unwrap().1);
    for (k, g) in goals.frames.iter().enumerate() {
        let fk = p.show_frame0 + k;
        let drawn: Vec<(usize, u32)> = p
            .tracks
            .iter()
            .enumerate()
            .filter(|(_, t)| t.goals[fk] != assign::NO_GOAL)
            .map(|(i, t)| (i, t.goals[fk]))
            .collect();
        let mut ids: Vec<u32> = drawn.iter().map(|d| d.1).collect();
        ids.sort_unstable();
        ids.dedup();
        assert_eq!(ids.len(), drawn.len(), "frame {k}: a goal drawn twice");
        let moving = p.tracks.iter().any(|t| t.roles[fk] == Role::Move);
        if !moving {
            assert_eq!(drawn.len(), g.positions.len().min(n), "frame {k}: every goal drawn");
        }
        for (i, gi) in drawn {
            assert_eq!(p.tracks[i].positions[fk], g.positions[gi as usize], "frame {k} vehicle {i}");
        }
    }
    // Frame to frame, no vehicle jumps beyond what its limits allow in the
    // planned phases (takeoff and landing: within the planning margin).
    let v = &show.fleet.vehicle;
    for ph in [Phase::Climb, Phase::Approach, Phase::Return, Phase::Descend] {
        let Some((a, b)) = phase(p, ph) else { continue };
        for k in a..b {
            for t in &p.tracks {
                let (x, y) = (t.positions[k], t.positions[k + 1]);
                let speed = dist2(x, y).sqrt() / p.frame_period;
                assert!(speed <= v.max_speed * motion::PLAN_MARGIN + 1e-9, "{ph:?} step {k}: {speed} m/s");
                let dz = (y[2] - x[2]) / p.frame_period;
                assert!(dz <= v.max_climb * motion::PLAN_MARGIN + 1e-9, "{ph:?} climb {dz}");
                assert!(-dz <= v.max_descent * motion::PLAN_MARGIN + 1e-9, "{ph:?} descent {dz}");
            }
        }
    }
}

#[test]
fn the_paper_shows_plan_from_pad_to_landing_spot() {
    for file in [
        "shows/paper/fig5_sphere_square.show",
        "shows/paper/fig7_walking_human.show",
        "shows/examples/ring_to_torus.show",
        "shows/examples/logo_text.show",
    ] {
        let (show, goals, p) = planned(file);
        check_plan(&show, &goals, &p);
    }
}

#[test]
fn takeoff_and_landing_are_optimal_assignments() {
    let (show, goals, p) = planned("shows/paper/fig5_sphere_square.show");
    let (climb_end, show0) = phase(&p, Phase::Approach).unwrap();
    assert_eq!(show0, p.show_frame0);
    // From the climb tops to the first formation.
    let tops = at(&p, climb_end);
    let got: f64 = (0..tops.len()).map(|i| dist2(tops[i], at(&p, show0)[i])).sum();
    let want = reference(&tops, &goals.frames[0].positions);
    assert!((got - want).abs() <= 1e-9 * want, "takeoff {got} vs {want}");
    // From the last frame to above the landing spots.
    let (last, ret_end) = phase(&p, Phase::Return).unwrap();
    let above: Vec<[f64; 3]> = show.landing.positions.iter().map(|q| [q[0], q[1], q[2].max(2.0)]).collect();
    let got: f64 = (0..tops.len()).map(|i| dist2(at(&p, last)[i], at(&p, ret_end)[i])).sum();
    let want = reference(&at(&p, last), &above);
    assert!((got - want).abs() <= 1e-9 * want, "landing {got} vs {want}");
    assert_eq!(p.handovers.first().unwrap().method, Method::Optimal);
    assert!(p.handovers.iter().skip(1).take(4).all(|h| h.method == Method::Kept));
}

#[test]
fn takeoff_takes_the_shortest_time_the_limits_allow() {
    let (show, _, p) = planned("shows/paper/fig5_sphere_square.show");
    let v = &show.fleet.vehicle;
    let (c0, c1) = phase(&p, Phase::Climb).unwrap();
    let (a0, a1) = phase(&p, Phase::Approach).unwrap();
    let approach = motion::limits(&at(&p, a0), &at(&p, a1), v).unwrap();
    // The climb and the approach are each the rest-to-rest minimum rounded
    // up to the frame grid: not a frame more.
    // The climb phase ends with its wait at the top.
    let c1 = c1 - showc::assign::DWELL_FRAMES;
    let climb = motion::limits(&at(&p, c0), &at(&p, c1), v).unwrap();
    for (l, (from, to)) in [(climb, (c0, c1)), (approach, (a0, a1))] {
        let t = p.time(to) - p.time(from);
        assert!(t >= motion::min_time(l) - 1e-9, "{t} < {}", motion::min_time(l));
        assert!(t < motion::min_time(l) + p.frame_period, "{t} ≫ {}", motion::min_time(l));
    }
    // Show time 0 on the flight-time axis.
    assert!((p.show_start() - p.time(a1)).abs() < 1e-12);
    assert!(p.show_start() > 0.0);
}

#[test]
fn spares_park_where_the_show_says() {
    let (show, goals, p) = planned("shows/examples/ring_to_torus.show");
    // The torus keyframe uses 30 of 40: 10 park at their own park positions.
    let torus = show.timeline.keyframes.iter().position(|k| k.name.as_deref() == Some("torus")).unwrap();
    let e = show.timeline.frames.iter().position(|f| f.keyframe == torus && f.toward.is_none()).unwrap();
    let fk = p.show_frame0 + e;
    let parked: Vec<usize> = (0..40).filter(|&i| p.tracks[i].roles[fk] == Role::Park).collect();
    assert_eq!(parked.len(), 10);
    for &i in &parked {
        assert_eq!(p.tracks[i].positions[fk], show.park.positions[i]);
        assert_eq!(p.tracks[i].colours[fk], [0, 0, 0]);
    }
    assert_eq!(goals.frames[e].positions.len(), 30);
    let h = p.handovers.iter().find(|h| h.name == "torus").unwrap();
    assert_eq!((h.method, h.spares), (Method::Optimal, 10));
    // The cone uses all 40 again: nobody is spare.
    let cone = p.handovers.iter().find(|h| h.name == "cone").unwrap();
    assert_eq!(cone.spares, 0);
}

const DARK: &str = r#"import std::vehicles::paper_quadrotor
import std::shapes::{sphere, cube}

show "Dark spares" {
    fleet 20 × paper_quadrotor
    launch grid(spacing: 2 m) at (0 m, 0 m, 0 m)
    frames 2 Hz
    at 0 s { sphere(radius: 4 m) at (0 m, 0 m, 10 m) }
    at 6 s using 12 spare dark { sphere(radius: 3 m) at (0 m, 0 m, 10 m) }
    at 10 s using 12 spare dark { sphere(radius: 3 m) at (6 m, 0 m, 10 m) }
}
"#;

#[test]
fn dark_spares_follow_the_formation_unlit() {
    let (show, goals, p, _) = planned_text(DARK);
    check_plan(&show, &goals, &p);
    let f6 = show.timeline.frames.iter().position(|f| f.keyframe == 1 && f.toward.is_none()).unwrap();
    let f10 = show.timeline.frames.iter().position(|f| f.keyframe == 2 && f.toward.is_none()).unwrap();
    let dark: Vec<usize> = (0..20).filter(|&i| p.tracks[i].roles[p.show_frame0 + f6] == Role::Dark).collect();
    assert_eq!(dark.len(), 8);
    let centre = |k: usize| {
        let g = &goals.frames[k].positions;
        let s = g.iter().fold([0.0; 3], |a, q| [a[0] + q[0], a[1] + q[1], a[2] + q[2]]);
        s.map(|x| x / g.len() as f64)
    };
    for &i in &dark {
        let t = &p.tracks[i];
        let off = |k: usize| {
            let (q, c) = (t.positions[p.show_frame0 + k], centre(k));
            [q[0] - c[0], q[1] - c[1], q[2] - c[2]]
        };
        // The formation moves 6 m; the spare keeps its offset from it.
        for k in f6..=f10 {
            let d = dist2(off(k), off(f6));
            assert!(d < 1e-18, "vehicle {i} frame {k}: moved {d} off its place");
            assert_eq!(t.colours[p.show_frame0 + k], [0, 0, 0]);
        }
    }
}

#[test]
fn a_fleet_on_a_raised_stage_climbs_nothing_and_lands_back() {
    // Pads above the safe altitude: no climb, no descent.
    let (show, goals, p, _) = planned_text(
        "import std::vehicles::paper_quadrotor\nimport std::shapes::sphere\nshow \"s\" {\n    fleet 4 × paper_quadrotor\n    launch grid(spacing: 3 m) at (0 m, 0 m, 5 m)\n    at 0 s { sphere(radius: 3 m) at (0 m, 0 m, 12 m) }\n}\n",
    );
    check_plan(&show, &goals, &p);
    assert!(phase(&p, Phase::Climb).is_none() && phase(&p, Phase::Descend).is_none(), "{:?}", p.phases);
}

#[test]
fn clearance_is_reported_and_warned_below_the_separation() {
    let (_, _, p, codes) = planned_text(
        "import std::vehicles::paper_quadrotor\nimport std::shapes::sphere\nshow \"s\" {\n    fleet 9 × paper_quadrotor\n    launch grid(spacing: 0.75 m) at (0 m, 0 m, 0 m)\n    at 0 s { sphere(radius: 3 m) at (0 m, 0 m, 10 m) }\n}\n",
    );
    assert!(codes.iter().all(|c| c == "showc::assign::close_handover") && !codes.is_empty(), "{codes:?}");
    let (c, t) = p.handovers[0].clearance.unwrap();
    assert!(c.distance < 0.8 && c.distance > 0.0 && t > 0.0 && t <= p.show_start());
    assert!((p.pad_spacing.unwrap() - 0.75).abs() < 1e-12);
    // Pads far apart: no warning, and the smallest distance still reported.
    let (_, _, p, codes) = planned_text(
        "import std::vehicles::paper_quadrotor\nimport std::shapes::sphere\nshow \"s\" {\n    fleet 4 × paper_quadrotor\n    launch grid(spacing: 4 m) at (0 m, 0 m, 0 m)\n    at 0 s { sphere(radius: 3 m) at (0 m, 0 m, 10 m) }\n}\n",
    );
    assert!(codes.is_empty(), "{codes:?}");
    assert!(p.handovers[0].clearance.unwrap().0.distance >= 0.8);
}

#[test]
fn same_plan_on_any_number_of_threads() {
    let file = root().join("shows/examples/ring_to_torus.show");
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let mut c = driver::compile_file(&file);
            let p = driver::run_passes(&mut c, showc::stage::Stage::Assign);
            assign::to_json(c.ir.as_ref().unwrap(), p.plan.as_ref().unwrap()).unwrap()
        })
    };
    let one = run(1);
    assert_eq!(one, run(2));
    assert_eq!(one, run(3));
}

#[test]
fn build_emits_assignment_json() {
    let dir = tempfile::tempdir().unwrap();
    let fig5 = root().join("shows/paper/fig5_sphere_square.show");
    let out = showc(&["build", "--emit", "assignment", "-o", "ok", fig5.to_str().unwrap()], dir.path());
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("ok/assignment.json")).unwrap()).unwrap();
    assert_eq!(v["schema_version"], 1);
    let frames = v["frames"].as_u64().unwrap() as usize;
    let times = v["times_s"].as_array().unwrap();
    assert_eq!(times.len(), frames);
    assert_eq!(times[1].as_f64().unwrap(), v["frame_period_s"].as_f64().unwrap());
    let vehicles = v["vehicles"].as_array().unwrap();
    assert_eq!(vehicles.len(), 15);
    for (i, veh) in vehicles.iter().enumerate() {
        assert_eq!(veh["id"], i);
        assert_eq!(veh["positions"].as_array().unwrap().len(), frames);
        assert_eq!(veh["goals"].as_array().unwrap().len(), frames);
        assert_eq!(veh["colours"].as_array().unwrap().len(), frames);
        let roles = veh["roles"].as_array().unwrap();
        assert_eq!(roles[0]["role"], "climb");
        assert_eq!(roles.last().unwrap()["role"], "descend");
    }
    let h = v["handovers"].as_array().unwrap();
    assert_eq!(h.first().unwrap()["name"], "takeoff");
    assert_eq!(h.last().unwrap()["name"], "landing");
    for x in h {
        let c = &x["clearance_m"];
        assert!(c["value"].as_f64().unwrap() > 0.0 && c["limit"].as_f64().unwrap() > 0.0, "{x}");
        assert_eq!(c["vehicles"].as_array().unwrap().len(), 2);
    }
    let start = v["show_start_s"].as_f64().unwrap();
    assert!((start - v["show_start_frame"].as_f64().unwrap() * v["frame_period_s"].as_f64().unwrap()).abs() < 1e-12);
    // check --report gives show_start_s on the same axis.
    let out = showc(&["check", fig5.to_str().unwrap(), "--report", "r.json"], dir.path());
    assert_eq!(out.status.code(), Some(0));
    let r: serde_json::Value = serde_json::from_slice(&std::fs::read(dir.path().join("r.json")).unwrap()).unwrap();
    assert_eq!(r["show_start_s"].as_f64().unwrap(), start);
    assert!(r["stages"]["run"].as_array().unwrap().iter().any(|s| s == "assign"));
}

#[test]
fn show_time_zero_is_on_the_flight_axis_when_the_first_keyframe_is_later() {
    let text = "import std::vehicles::paper_quadrotor\nimport std::shapes::sphere\nshow \"s\" {\n    fleet 4 × paper_quadrotor\n    at 5 s hold 2 s { sphere(radius: 3 m) at (0 m, 0 m, 10 m) }\n    at 12 s { sphere(radius: 3 m) at (4 m, 0 m, 10 m) }\n}\n";
    let (_, _, p, _) = planned_text(text);
    // The first goal frame (show time 5 s) is when the fleet arrives.
    assert!((p.show_start() + 5.0 - p.time(p.show_frame0)).abs() < 1e-12, "{}", p.show_start());
}

#[test]
fn spares_on_their_way_to_park_are_not_the_drawing() {
    // Half the fleet parks 60 m away in 4 s: the spares cannot get there in
    // time, but nobody watches them (the verification pass checks where
    // they go); the drawing vehicles keep up, so no move is too fast.
    let text = "import std::vehicles::paper_quadrotor\nimport std::shapes::sphere\nshow \"s\" {\n    fleet 10 × paper_quadrotor\n    park grid(spacing: 2 m) at (0 m, 60 m, 5 m)\n    at 0 s { sphere(radius: 3 m) at (0 m, 0 m, 10 m) }\n    at 4 s using 5 { sphere(radius: 3 m) at (0 m, 0 m, 10 m) }\n    at 30 s { sphere(radius: 3 m) at (0 m, 0 m, 12 m) }\n}\n";
    let mut c = driver::compile_bytes("test.show", text.as_bytes(), None);
    let _ = driver::run_passes(&mut c, showc::stage::Stage::Spline);
    assert!(!c.diags.codes().iter().any(|x| x == "showc::spline::infeasible"), "{:?}", c.diags.codes());
}
