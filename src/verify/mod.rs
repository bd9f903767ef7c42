//! The verification pass (in progress): proves the compiled trajectories
//! keep their limits for every t, not at samples. Today it holds the
//! foundation, [`bezier`]: trajectories as piecewise cubic Bézier curves,
//! the certified minimum distance between two of them, certified speed and
//! altitude extremes of a piece, and the sweep-and-prune that finds the
//! pairs worth checking; the pass that uses them over a whole fleet comes
//! with the verification issue.

pub mod bezier;
