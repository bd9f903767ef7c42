//! The `showc` command.
fn main() {}
