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
    }
}
