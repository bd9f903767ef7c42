//! The assignment pass (in progress): which vehicle flies to which goal,
//! hand-over after hand-over, minimising the total squared distance.
//! Today it holds the exact solver, [`lsap`]; the pass that uses it through
//! a show comes with the assignment issue.

pub mod lsap;
