//! The opt-in energy-balanced assignment (`assignment { balance energy }`):
//! the setting lowers, formats back, keys the pass cache and leaves the
//! default untouched; with it on the plan is the same on one thread and
//! two; and the book's table (energy chapter) is what
//! `examples/energy_balance` computes.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;

use showc::driver;
use showc::stage::Stage;

#[path = "../examples/energy_balance/table.rs"]
mod table;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A show of eight on a ring that one of them leaves and rejoins, with
/// `block` in it.
fn show(block: &str) -> String {
    format!(
        "import std::vehicles::paper_quadrotor\nimport std::shapes::sphere\n\n\
         shape ring(beads: count = 8, radius: length = 6 m) {{\n    let step = 360 deg / beads\n    \
         union(for i in 0..beads {{ sphere(radius: 0.3 m) at (radius * cos(i * step), radius * sin(i * step), 0 m) }})\n}}\n\n\
         show \"t\" {{\n    fleet 8 × paper_quadrotor\n    launch grid(spacing: 3 m) at (0 m, 0 m, 0 m)\n    {block}\n    \
         at 0 s hold 2 s {{ ring() at (3 m, 3 m, 14 m) }}\n    \
         at 12 s using 7 hold 2 s {{ ring() at (3 m, 3 m, 14 m) }}\n    \
         at 24 s hold 2 s {{ ring() at (3 m, 3 m, 14 m) }}\n    land\n}}\n"
    )
}

fn compiled(block: &str) -> showc::compiled::Compiled {
    let c = driver::compile_bytes("t.show", show(block).as_bytes(), None);
    assert!(!c.diags.has_errors(), "{:?}", c.diags);
    c
}

#[test]
fn the_setting_lowers_and_formats_back() {
    let ir = compiled("assignment { balance energy, balance_weight 2 }").ir.unwrap();
    assert_eq!(ir.assignment.balance_energy, Some(2.0));
    let ir = compiled("assignment { balance energy }").ir.unwrap();
    assert_eq!(ir.assignment.balance_energy, Some(1.0), "the default weight");
    for off in ["", "assignment { balance distance }"] {
        let ir = compiled(off).ir.unwrap();
        assert_eq!(ir.assignment.balance_energy, None);
        // The default is not in the IR's text: shipped ir.ron is unchanged.
        assert!(!showc::report::ir_ron(&ir).unwrap().contains("assignment"), "{off}");
    }
    let text = show("assignment {\n        balance energy\n        balance_weight 2\n    }");
    let formatted = showc::syntax::fmt::format_source(&text).unwrap();
    assert!(formatted.contains("balance energy") && formatted.contains("balance_weight 2"), "{formatted}");
    assert_eq!(showc::syntax::fmt::format_source(&formatted).unwrap(), formatted, "formatting is stable");
    let again = driver::compile_bytes("t.show", formatted.as_bytes(), None);
    assert_eq!(again.ir.unwrap().assignment.balance_energy, Some(2.0));
}

#[test]
fn off_is_the_default_plan_and_on_changes_the_cache_key() {
    let mut none = compiled("");
    let mut off = compiled("assignment { balance distance }");
    let a = driver::run_passes(&mut none, Stage::Assign).plan.unwrap();
    let b = driver::run_passes(&mut off, Stage::Assign).plan.unwrap();
    assert_eq!(a, b);
    assert!(a.handovers.iter().all(|h| h.method != showc::assign::Method::Balanced));
    let mut on = compiled("assignment { balance energy }");
    let p = driver::run_passes(&mut on, Stage::Assign).plan.unwrap();
    assert!(p.handovers.iter().any(|h| h.method == showc::assign::Method::Balanced), "{:?}", p.handovers);
    // The pass cache keys the assignment by the IR, setting included.
    let cache = showc::cache::Cache::memory();
    let key_off = showc::cache::ShowKey::of(off.ir.as_ref().unwrap()).unwrap();
    let key_on = showc::cache::ShowKey::of(on.ir.as_ref().unwrap()).unwrap();
    let out = showc::stage::StageOutput::new(Stage::Assign, Some(b.clone()), showc::diag::Diagnostics::default(), 0.0);
    cache.store(&key_off, Stage::Assign, &[], &out);
    assert!(cache.load::<showc::assign::Plan>(&key_off, Stage::Assign, &[]).is_some());
    assert!(cache.load::<showc::assign::Plan>(&key_on, Stage::Assign, &[]).is_none());
}

#[test]
fn balanced_plans_are_the_same_on_one_thread_and_two() {
    let plan_on = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let mut c = compiled("assignment { balance energy, balance_weight 3 }");
            let p = driver::run_passes(&mut c, Stage::Assign).plan.unwrap();
            showc::assign::to_json(c.ir.as_ref().unwrap(), &p).unwrap()
        })
    };
    assert_eq!(plan_on(1), plan_on(2));
}

/// The table between the book's markers.
fn book_table(md: &str) -> String {
    let start = md.find("<!-- balance-table -->").expect("the table's start marker") + "<!-- balance-table -->".len();
    let end = md.find("<!-- /balance-table -->").expect("the table's end marker");
    md[start..end].trim().to_string() + "\n"
}

#[test]
fn the_books_balance_table_is_what_the_example_computes() {
    let rows = table::rows(&root()).unwrap();
    let md = std::fs::read_to_string(root().join("book/src/energy.md")).unwrap();
    assert_eq!(
        book_table(&md),
        table::markdown(&rows),
        "book/src/energy.md's balance table is not `cargo run --release --example energy_balance`"
    );
    for r in &rows {
        let [off, on] = r.cases;
        assert_eq!(off.balanced, 0, "{}: balance distance balances nothing", r.name);
        assert!(on.balanced >= 1, "{}: the balance is used", r.name);
        assert!(off.assign_s.is_finite() && on.assign_s.is_finite() && off.assign_s >= 0.0 && on.assign_s >= 0.0);
    }
}
