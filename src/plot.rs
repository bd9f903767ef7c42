//! Small, deterministic SVG plots: scatter panels of points and goals, for
//! the book's figures and the report. Coordinates are printed with a fixed
//! precision so the same data always gives the same bytes.

use std::fmt::Write as _;

/// One panel: 2-D points in a box.
pub struct Panel {
    /// The title above the panel.
    pub title: String,
    /// Background points (the sampled shape), drawn small and grey.
    pub cloud: Vec<[f64; 2]>,
    /// Goals, drawn as coloured dots (colour 0-1 RGB).
    pub dots: Vec<([f64; 2], [f64; 3])>,
}

/// Panels in a grid of `columns`, each `size` pixels square, one scale for
/// all (so panels compare), y up.
#[must_use]
pub fn grid(panels: &[Panel], columns: usize, size: f64, caption: &str) -> String {
    let columns = columns.max(1);
    let rows = panels.len().div_ceil(columns);
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in panels {
        for q in p.cloud.iter().chain(p.dots.iter().map(|(q, _)| q)) {
            for i in 0..2 {
                lo[i] = lo[i].min(q[i]);
                hi[i] = hi[i].max(q[i]);
            }
        }
    }
    if !lo[0].is_finite() {
        lo = [0.0; 2];
        hi = [1.0; 2];
    }
    let span = (hi[0] - lo[0]).max(hi[1] - lo[1]).max(1e-9) * 1.1;
    let mid = [(lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0];
    let head = 22.0;
    #[allow(clippy::cast_precision_loss)]
    let (w, h) = (columns as f64 * size, rows as f64 * (size + head) + 24.0);
    let mut s = String::new();
    let _ = write!(
        s,
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w:.0}\" height=\"{h:.0}\" viewBox=\"0 0 {w:.0} {h:.0}\" font-family=\"sans-serif\" font-size=\"13\">\n<rect width=\"100%\" height=\"100%\" fill=\"#ffffff\"/>\n"
    );
    for (k, p) in panels.iter().enumerate() {
        #[allow(clippy::cast_precision_loss)]
        let (ox, oy) = ((k % columns) as f64 * size, (k / columns) as f64 * (size + head));
        let map = |q: &[f64; 2]| {
            let x = ox + size / 2.0 + (q[0] - mid[0]) / span * size;
            let y = oy + head + size / 2.0 - (q[1] - mid[1]) / span * size;
            (x, y)
        };
        let _ = writeln!(
            s,
            "<rect x=\"{:.1}\" y=\"{:.1}\" width=\"{:.1}\" height=\"{:.1}\" fill=\"none\" stroke=\"#cccccc\"/>",
            ox + 2.0,
            oy + head,
            size - 4.0,
            size - 4.0
        );
        let _ = writeln!(
            s,
            "<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"middle\">{}</text>",
            ox + size / 2.0,
            oy + 16.0,
            escape(&p.title)
        );
        let _ = write!(s, "<g fill=\"#b8b8b8\">");
        for q in &p.cloud {
            let (x, y) = map(q);
            let _ = write!(s, "<circle cx=\"{x:.1}\" cy=\"{y:.1}\" r=\"0.8\"/>");
        }
        let _ = writeln!(s, "</g>");
        for (q, c) in &p.dots {
            let (x, y) = map(q);
            let hex = c.map(|v| {
                #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
                let b = (v.clamp(0.0, 1.0) * 255.0).round() as u8;
                b
            });
            let _ = writeln!(
                s,
                "<circle cx=\"{x:.1}\" cy=\"{y:.1}\" r=\"4.5\" fill=\"#{:02x}{:02x}{:02x}\" stroke=\"#000000\" stroke-width=\"0.8\"/>",
                hex[0], hex[1], hex[2]
            );
        }
    }
    let _ = writeln!(s, "<text x=\"8\" y=\"{:.1}\" fill=\"#444444\">{}</text>", h - 8.0, escape(caption));
    s.push_str("</svg>\n");
    s
}

/// A curve of a line panel.
pub struct Series {
    /// Its legend.
    pub label: String,
    /// Its colour, 0–1 RGB.
    pub colour: [f64; 3],
    /// Dashed (for "before" curves).
    pub dashed: bool,
    /// The points, in order.
    pub points: Vec<[f64; 2]>,
}

/// One panel of curves with its own axes.
pub struct LinePanel {
    /// The title above the panel.
    pub title: String,
    /// Axis labels (x, y).
    pub axes: [String; 2],
    /// The curves.
    pub series: Vec<Series>,
    /// Horizontal reference lines (a limit), with their labels.
    pub levels: Vec<(f64, String)>,
    /// Same scale on both axes (a path seen from above).
    pub equal: bool,
}

fn hex(c: [f64; 3]) -> String {
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let b = c.map(|v| (v.clamp(0.0, 1.0) * 255.0).round() as u8);
    format!("#{:02x}{:02x}{:02x}", b[0], b[1], b[2])
}

/// Panels of curves stacked in one column, each `width` × `height` pixels,
/// with axes, ticks at the ends, legends and reference levels.
#[must_use]
pub fn lines(panels: &[LinePanel], width: f64, height: f64, caption: &str) -> String {
    let (head, margin) = (22.0, 48.0);
    #[allow(clippy::cast_precision_loss)]
    let total = panels.len() as f64 * (height + head + 24.0) + 24.0;
    let mut s = String::new();
    let _ = write!(
        s,
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{width:.0}\" height=\"{total:.0}\" viewBox=\"0 0 {width:.0} {total:.0}\" font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"100%\" height=\"100%\" fill=\"#ffffff\"/>\n"
    );
    for (k, p) in panels.iter().enumerate() {
        #[allow(clippy::cast_precision_loss)]
        let oy = k as f64 * (height + head + 24.0);
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for q in p.series.iter().flat_map(|c| &c.points) {
            for i in 0..2 {
                lo[i] = lo[i].min(q[i]);
                hi[i] = hi[i].max(q[i]);
            }
        }
        for (l, _) in &p.levels {
            lo[1] = lo[1].min(*l);
            hi[1] = hi[1].max(*l);
        }
        if !lo[0].is_finite() {
            lo = [0.0; 2];
            hi = [1.0; 2];
        }
        let (pw, ph) = (width - margin - 12.0, height);
        let mut span = [(hi[0] - lo[0]).max(1e-9), (hi[1] - lo[1]).max(1e-9)];
        if p.equal {
            let sc = (span[0] / pw).max(span[1] / ph);
            span = [sc * pw, sc * ph];
        }
        let (x0, y0) = (margin, oy + head);
        let map = |q: &[f64; 2]| (x0 + (q[0] - lo[0]) / span[0] * pw, y0 + ph - (q[1] - lo[1]) / span[1] * ph);
        let _ = writeln!(
            s,
            "<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"middle\">{}</text>",
            width / 2.0,
            oy + 15.0,
            escape(&p.title)
        );
        let _ = writeln!(
            s,
            "<rect x=\"{x0:.1}\" y=\"{y0:.1}\" width=\"{pw:.1}\" height=\"{ph:.1}\" fill=\"none\" stroke=\"#999999\"/>"
        );
        let _ = writeln!(
            s,
            "<text x=\"{:.1}\" y=\"{:.1}\" font-size=\"10\">{:.3}</text><text x=\"{:.1}\" y=\"{:.1}\" font-size=\"10\">{:.3}</text>",
            2.0,
            y0 + 10.0,
            lo[1] + span[1],
            2.0,
            y0 + ph,
            lo[1]
        );
        let _ = writeln!(
            s,
            "<text x=\"{x0:.1}\" y=\"{:.1}\" font-size=\"10\">{:.3}</text><text x=\"{:.1}\" y=\"{:.1}\" font-size=\"10\" text-anchor=\"end\">{:.3}</text>",
            y0 + ph + 12.0,
            lo[0],
            x0 + pw,
            y0 + ph + 12.0,
            lo[0] + span[0]
        );
        let _ = writeln!(
            s,
            "<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"middle\" fill=\"#444444\">across: {}, up: {}</text>",
            x0 + pw / 2.0,
            y0 + ph + 14.0,
            escape(&p.axes[0]),
            escape(&p.axes[1])
        );
        for (l, label) in &p.levels {
            let (_, y) = map(&[lo[0], *l]);
            let _ = writeln!(
                s,
                "<line x1=\"{x0:.1}\" y1=\"{y:.1}\" x2=\"{:.1}\" y2=\"{y:.1}\" stroke=\"#cc0000\" stroke-dasharray=\"2 3\"/><text x=\"{:.1}\" y=\"{:.1}\" font-size=\"10\" fill=\"#cc0000\" text-anchor=\"end\">{}</text>",
                x0 + pw,
                x0 + pw - 2.0,
                y - 2.0,
                escape(label)
            );
        }
        for (j, c) in p.series.iter().enumerate() {
            let mut d = String::new();
            for (i, q) in c.points.iter().enumerate() {
                let (x, y) = map(q);
                let _ = write!(d, "{}{x:.1},{y:.1}", if i == 0 { "M" } else { " L" });
            }
            let dash = if c.dashed { " stroke-dasharray=\"5 3\"" } else { "" };
            let _ =
                writeln!(s, "<path d=\"{d}\" fill=\"none\" stroke=\"{}\" stroke-width=\"1.3\"{dash}/>", hex(c.colour));
            #[allow(clippy::cast_precision_loss)]
            let ly = y0 + 12.0 + j as f64 * 13.0;
            let _ = writeln!(
                s,
                "<line x1=\"{:.1}\" y1=\"{:.1}\" x2=\"{:.1}\" y2=\"{:.1}\" stroke=\"{}\"{dash}/><text x=\"{:.1}\" y=\"{:.1}\" font-size=\"10\">{}</text>",
                x0 + 6.0,
                ly - 4.0,
                x0 + 24.0,
                ly - 4.0,
                hex(c.colour),
                x0 + 28.0,
                ly,
                escape(&c.label)
            );
        }
    }
    let _ = writeln!(s, "<text x=\"8\" y=\"{:.1}\" fill=\"#444444\">{}</text>", total - 8.0, escape(caption));
    s.push_str("</svg>\n");
    s
}

fn escape(t: &str) -> String {
    t.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn deterministic_and_well_formed() {
        let p = Panel {
            title: "a < b".into(),
            cloud: vec![[0.0, 0.0], [1.0, 1.0]],
            dots: vec![([0.5, 0.5], [1.0, 0.0, 0.0])],
        };
        let a = grid(&[p], 1, 200.0, "caption");
        assert!(a.starts_with("<svg") && a.ends_with("</svg>\n"));
        assert!(a.contains("a &lt; b") && a.contains("#ff0000"));
        let p = Panel {
            title: "a < b".into(),
            cloud: vec![[0.0, 0.0], [1.0, 1.0]],
            dots: vec![([0.5, 0.5], [1.0, 0.0, 0.0])],
        };
        assert_eq!(a, grid(&[p], 1, 200.0, "caption"));
        let panel = || LinePanel {
            title: "speed".into(),
            axes: ["t".into(), "m/s".into()],
            series: vec![Series {
                label: "after".into(),
                colour: [0.0, 0.0, 1.0],
                dashed: false,
                points: vec![[0.0, 0.0], [1.0, 2.0]],
            }],
            levels: vec![(1.5, "vmax".into())],
            equal: false,
        };
        let b = lines(&[panel()], 400.0, 120.0, "c");
        assert!(b.starts_with("<svg") && b.ends_with("</svg>\n") && b.contains("#0000ff") && b.contains("vmax"));
        assert_eq!(b, lines(&[panel()], 400.0, 120.0, "c"));
    }
}
