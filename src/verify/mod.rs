//! The verification pass (in progress): proves the compiled trajectories
//! keep their limits for every t, not at samples. Today it holds the
//! foundation, [`bezier`]: trajectories as piecewise cubic Bézier curves and
//! the certified minimum distance between two of them; the pass that uses
//! it over a whole fleet comes with the verification issue.

pub mod bezier;
