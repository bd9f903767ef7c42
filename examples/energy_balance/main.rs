//! The book's energy-balance table (energy chapter), from the compiler.
//!
//! `cargo run --release --example energy_balance` prints it (markdown):
//! each paper show through the energy stage with `balance distance` (the
//! default) and `balance energy`, then the assignment pass's time for each
//! (measured, so not in the held table). `tests/energy_balance.rs` holds
//! the book's copy of the table to it.

mod table;

fn main() -> Result<(), String> {
    let root = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let rows = table::rows(&root)?;
    print!("{}", table::markdown(&rows));
    println!();
    println!("| show | assign s (distance) | assign s (energy) |");
    println!("| --- | ---: | ---: |");
    for r in &rows {
        println!("| {} | {:.4} | {:.4} |", r.name, r.cases[0].assign_s, r.cases[1].assign_s);
    }
    Ok(())
}
