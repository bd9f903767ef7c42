//! The simulation's figures (the paper's figures 5 and 6), as SVG.
//!
//! Both are drawn with the deterministic helpers of [`crate::plot`]: the
//! same run gives the same bytes.

use crate::ir;
use crate::plot::{self, LinePanel, Panel, Series};

use super::Run;

/// The colours of the snapshots, in order (the paper marks each time step
/// with its own colour).
const PALETTE: [[f64; 3]; 8] = [
    [0.85, 0.33, 0.10],
    [0.00, 0.45, 0.74],
    [0.47, 0.67, 0.19],
    [0.49, 0.18, 0.56],
    [0.93, 0.69, 0.13],
    [0.30, 0.75, 0.93],
    [0.64, 0.08, 0.18],
    [0.25, 0.25, 0.25],
];

/// The mean path is drawn as points at least this far apart (seen from
/// above), m: dense enough to read as a line, few enough to keep the file
/// small.
const PATH_STEP_M: f64 = 0.15;

/// The speed axis of figure 6 ends on a multiple of this, m/s.
const HEADROOM_STEP: f64 = 0.5;

/// A time for a title: at most two decimals, trailing zeros dropped.
fn seconds(t: f64) -> String {
    let t = if t.abs() < 5e-3 { 0.0 } else { t };
    let s = format!("{t:.2}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    s.to_string()
}

/// The paper's figure 6: the traced vehicle's speed over show time — the
/// simulated |v_sim|, the controller's preferred |v_pref| (the avoidance's
/// input) and the trajectory's own |v_traj| — over the whole flight (the
/// takeoff at negative show times) and, below, between the first and the
/// last snapshot (the show's keyframes), with the keyframes' times marked.
/// `show_start` is the flight time of show time 0
/// ([`crate::assign::Plan::show_start`]).
#[must_use]
pub fn velocity_figure(run: &Run, show_start: f64) -> String {
    let tr = &run.trace;
    let keyframes: Vec<f64> = run.snapshots.iter().map(|s| s.show_t_s).collect();
    let whole =
        speed_panel(run, show_start, None, &keyframes, format!("Vehicle {}: speed over the flight", tr.vehicle));
    let mut panels = vec![whole];
    if let (Some(&a), Some(&b)) = (keyframes.first(), keyframes.last())
        && b > a
    {
        panels.push(speed_panel(
            run,
            show_start,
            Some((a, b)),
            &keyframes,
            format!("Vehicle {}: speed during the show, {} s to {} s", tr.vehicle, seconds(a), seconds(b)),
        ));
    }
    plot::lines(
        &panels,
        800.0,
        260.0,
        "Fig. 6 of the paper from showc: v_sim, simulated; v_pref, the controller's (the avoidance's input); v_traj, \
         the trajectory's.",
    )
}

/// One panel of figure 6: the three speeds with show times within `range`
/// (all if `None`), and a grey line at each keyframe's time.
fn speed_panel(run: &Run, show_start: f64, range: Option<(f64, f64)>, keyframes: &[f64], title: String) -> LinePanel {
    let tr = &run.trace;
    let within = |t: f64| range.is_none_or(|(a, b)| t >= a - 1e-9 && t <= b + 1e-9);
    let curve = |label: &str, colour: [f64; 3], dashed: bool, v: &[f64]| Series {
        label: label.into(),
        colour,
        dashed,
        points: tr.t.iter().zip(v).map(|(t, v)| [t - show_start, *v]).filter(|q| within(q[0])).collect(),
    };
    let curves = [
        curve("v_sim", [0.00, 0.45, 0.74], false, &tr.sim),
        curve("v_pref", [0.85, 0.33, 0.10], false, &tr.pref),
        curve("v_traj", [0.15, 0.15, 0.15], true, &tr.traj),
    ];
    // The keyframe marks: one path up and down the panel from 0 to a round
    // speed above the fastest with room for the legend, its horizontal runs
    // along the frame's bottom and top edges.
    let (mut from, mut to, mut top) = (f64::INFINITY, f64::NEG_INFINITY, 0.0_f64);
    for q in curves.iter().flat_map(|c| &c.points) {
        from = from.min(q[0]);
        to = to.max(q[0]);
        top = top.max(q[1]);
    }
    let top = (top * 1.25 / HEADROOM_STEP).ceil().max(1.0) * HEADROOM_STEP;
    let mut marks = vec![];
    for (k, &t) in keyframes.iter().filter(|&&t| t >= from && t <= to).enumerate() {
        let (first, second) = if k % 2 == 0 { (0.0, top) } else { (top, 0.0) };
        marks.push([t, first]);
        marks.push([t, second]);
    }
    if marks.is_empty() && from.is_finite() {
        // Still 0 to `top`, along the left edge.
        marks = vec![[from, 0.0], [from, top]];
    }
    let mut series = vec![];
    if !marks.is_empty() {
        series.push(Series { label: "keyframes".into(), colour: [0.6, 0.6, 0.6], dashed: false, points: marks });
    }
    series.extend(curves);
    LinePanel { title, axes: ["show time (s)".into(), "speed (m/s)".into()], series, levels: vec![], equal: false }
}

/// The paper's figure 5: one panel per snapshot of the run (title
/// "t = … s", show time), the fleet's simulated positions seen from above
/// (x across, y up; the square the shows of figure 5 move on lies in a
/// horizontal plane), each snapshot in its own colour, over the fleet's
/// whole mean path (grey) in every panel.
#[must_use]
pub fn positions_figure(run: &Run, show: &ir::Show) -> String {
    let mut path: Vec<[f64; 2]> = vec![];
    for p in &run.mean_path {
        let q = [p[0], p[1]];
        let far = path.last().is_none_or(|l| (q[0] - l[0]).hypot(q[1] - l[1]) >= PATH_STEP_M);
        if far {
            path.push(q);
        }
    }
    let panels: Vec<Panel> = run
        .snapshots
        .iter()
        .enumerate()
        .map(|(k, s)| Panel {
            title: format!("t = {} s", seconds(s.show_t_s)),
            cloud: path.clone(),
            dots: s.positions.iter().map(|p| ([p[0], p[1]], PALETTE[k % PALETTE.len()])).collect(),
        })
        .collect();
    // One row up to five snapshots, two rows beyond.
    let columns = if panels.len() <= 5 { panels.len().max(1) } else { panels.len().div_ceil(2) };
    plot::grid(
        &panels,
        columns,
        220.0,
        &format!(
            "Fig. 5 of the paper from showc: \u{201c}{}\u{201d}, {} vehicles seen from above (x across, y up); grey, the fleet's mean path.",
            show.title, show.fleet.count
        ),
    )
}

#[cfg(test)]
mod tests {
    use super::seconds;

    #[test]
    fn times_read_short() {
        assert_eq!(seconds(0.0), "0");
        assert_eq!(seconds(-0.0001), "0");
        assert_eq!(seconds(5.0), "5");
        assert_eq!(seconds(2.5), "2.5");
        assert_eq!(seconds(0.1 + 0.2), "0.3");
        assert_eq!(seconds(12.25), "12.25");
    }
}
