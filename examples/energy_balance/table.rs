//! The energy-balance table of the book's energy chapter: each paper show
//! compiled through the energy stage with `assignment { balance distance }`
//! (the default) and `{ balance energy }`, and the fleet's worst energy,
//! the spread (max − min, standard deviation) of the energy used, the total
//! energy and the total squared distance of the hand-overs. Shared by
//! `examples/energy_balance` (which prints it) and `tests/energy_balance.rs`
//! (which holds the book's copy to it).

use std::path::Path;

/// The shows: their name and file.
pub const SHOWS: [(&str, &str); 6] = [
    ("Sphere (fig. 1)", "shows/paper/fig1_sphere.show"),
    ("Human (fig. 2)", "shows/paper/fig2_human.show"),
    ("Sphere to square (fig. 5)", "shows/paper/fig5_sphere_square.show"),
    ("Walking human (fig. 7)", "shows/paper/fig7_walking_human.show"),
    ("Cube (table I)", "shows/paper/table1_cube.show"),
    ("Rhino (table I)", "shows/paper/table1_rhino.show"),
];

/// One compilation's figures.
#[derive(Clone, Copy, Debug)]
pub struct Case {
    /// The most energy a vehicle used, Wh.
    pub worst: f64,
    /// The most minus the least, Wh.
    pub spread: f64,
    /// The standard deviation over the fleet, Wh.
    pub sd: f64,
    /// The fleet's total, Wh.
    pub total: f64,
    /// Σ over the hand-overs of Σ |p(to) − p(from)|², m².
    pub squared: f64,
    /// Hand-overs the balance chose (the others kept their least squared
    /// distance).
    pub balanced: usize,
    /// The assignment pass's time, s (not in the held table).
    pub assign_s: f64,
}

/// A show's row: vehicles, and the case off and on.
#[derive(Clone, Debug)]
pub struct Row {
    /// The show.
    pub name: &'static str,
    /// Its fleet.
    pub vehicles: usize,
    /// `balance distance`, `balance energy`.
    pub cases: [Case; 2],
}

/// The show at `file` with `block` after its `fleet` line, through the
/// energy stage.
pub fn case(root: &Path, file: &str, block: &str) -> Result<(Case, usize), String> {
    let text = std::fs::read_to_string(root.join(file)).map_err(|e| format!("{file}: {e}"))?;
    let mut lines: Vec<String> = vec![];
    for l in text.lines() {
        lines.push(l.to_string());
        if l.trim_start().starts_with("fleet ") {
            lines.push(format!("    {block}"));
        }
    }
    let text = lines.join("\n") + "\n";
    let mut c = showc::driver::compile_bytes(file, text.as_bytes(), root.join(file).parent().map(Path::to_path_buf));
    let passes = showc::driver::run_passes(&mut c, showc::stage::Stage::Energy);
    let e = passes.energy.ok_or_else(|| format!("{file} with {block}: no energy ({:?})", c.diags))?;
    let plan = passes.plan.ok_or_else(|| format!("{file}: no plan"))?;
    let used: Vec<f64> = e.vehicles.iter().map(|v| v.used_wh).collect();
    #[allow(clippy::cast_precision_loss)]
    let n = used.len().max(1) as f64;
    let mean = used.iter().sum::<f64>() / n;
    let worst = used.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let least = used.iter().copied().fold(f64::INFINITY, f64::min);
    let sd = (used.iter().map(|u| (u - mean).powi(2)).sum::<f64>() / n).sqrt();
    let assign_s = c.timings.iter().filter(|(k, _)| k.starts_with("assign")).map(|(_, s)| s).sum();
    let balanced = plan.handovers.iter().filter(|h| h.method == showc::assign::Method::Balanced).count();
    Ok((
        Case {
            worst,
            spread: worst - least,
            sd,
            total: used.iter().sum(),
            squared: plan.handovers.iter().map(|h| h.squared_distance).sum(),
            balanced,
            assign_s,
        },
        used.len(),
    ))
}

/// Every show's row.
pub fn rows(root: &Path) -> Result<Vec<Row>, String> {
    SHOWS
        .iter()
        .map(|&(name, file)| {
            let (off, vehicles) = case(root, file, "assignment { balance distance }")?;
            let (on, _) = case(root, file, "assignment { balance energy }")?;
            Ok(Row { name, vehicles, cases: [off, on] })
        })
        .collect()
}

/// The held table, markdown (no times: they differ from run to run).
pub fn markdown(rows: &[Row]) -> String {
    let mut s = String::from(
        "| show | vehicles | balance | worst Wh | spread Wh | s.d. Wh | total Wh | Σ d² m² | balanced hand-overs |\n\
         | --- | ---: | --- | ---: | ---: | ---: | ---: | ---: | ---: |\n",
    );
    for r in rows {
        for (c, which) in r.cases.iter().zip(["distance", "energy"]) {
            s += &format!(
                "| {} | {} | {which} | {:.3} | {:.3} | {:.4} | {:.2} | {:.0} | {} |\n",
                r.name, r.vehicles, c.worst, c.spread, c.sd, c.total, c.squared, c.balanced
            );
        }
    }
    s
}
