//! `showc`: a compiler for drone light shows.
//!
//! A `.show` script goes through the stages listed in `ARCHITECTURE.md`:
//! [`syntax`] (text to AST), [`lower`] (AST to IR: names, units, types,
//! defaults, the timeline), then the compiler passes, and the outputs.

// Unit tests may unwrap: a panic there is a failed test.
#![cfg_attr(test, allow(clippy::unwrap_used, clippy::expect_used))]

pub mod assign;
pub mod budget;
pub mod cache;
pub mod cli;
pub mod compiled;
pub mod diag;
pub mod driver;
pub mod energy;
pub mod geom;
pub mod goals;
pub mod html;
pub mod interrupt;
pub mod ir;
pub mod limits;
pub use geom::math;
pub mod lower;
pub mod lsap;
pub mod lsp;
pub mod music;
pub mod output;
pub mod plot;
pub mod preview;
pub mod progress;
pub mod report;
pub mod rng;
pub mod rotor;
pub mod sim;
pub mod skyc;
pub mod source;
pub mod spline;
pub mod stage;
pub mod stdlib;
pub mod syntax;
pub mod tables;
pub mod text;
pub mod units;
pub mod verify;
pub mod watch;
