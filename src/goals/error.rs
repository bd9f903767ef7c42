//! The goals pass's errors: too few points, a shape too small for its
//! vehicles (with the edits that fix it), a file that changed under the
//! build.

use miette::Diagnostic;
use thiserror::Error;

use crate::source::Span;

impl crate::diag::Suggest for GoalError {
    fn suggestions(&self) -> Vec<crate::diag::Suggestion> {
        match self {
            GoalError::TooSmall { suggestions, .. } | GoalError::OutOfView { suggestions, .. } => suggestions.clone(),
            _ => vec![],
        }
    }
}

impl crate::diag::Finding for GoalError {
    /// A file that changed under the build is an input error.
    fn unflyable(&self) -> bool {
        !matches!(self, GoalError::File { .. })
    }
}

/// Errors of the goals pass.
#[derive(Debug, Error, Diagnostic, Clone, serde::Serialize, serde::Deserialize)]
pub enum GoalError {
    /// The shapes give fewer distinct points than there are vehicles.
    #[error("{what} gives {points} point{} to draw, but {vehicles} vehicles draw it", if *points == 1 { "" } else { "s" })]
    #[diagnostic(code(showc::goals::too_few_points))]
    TooFewPoints {
        /// What is drawn.
        what: String,
        /// Points sampled.
        points: usize,
        /// Vehicles.
        vehicles: usize,
        /// The placement.
        #[label("drawn here")]
        span: Span,
        /// What to change.
        #[help]
        help: Option<String>,
    },
    /// The shapes are too small for their vehicles at the fleet's minimum
    /// separation.
    #[error(
        "{what} is too small for {vehicles} vehicles: at show time {time} s its goals come {spacing} m apart, and the fleet needs {needed} m"
    )]
    #[diagnostic(code(showc::goals::too_small))]
    TooSmall {
        /// What is drawn.
        what: String,
        /// Vehicles.
        vehicles: usize,
        /// Show time of the first frame where it happens.
        time: String,
        /// The smallest distance between two goals, m.
        spacing: String,
        /// The fleet's minimum separation, m.
        needed: String,
        /// The placement.
        #[label("drawn here")]
        span: Span,
        /// What to change.
        #[help]
        help: Option<String>,
        /// The edits that fix it.
        suggestions: Vec<crate::diag::Suggestion>,
    },
    /// A viewpoint does not see some goals: they are outside its view cone
    /// (a warning: they are flown, unseen from there).
    #[error(
        "viewpoint `{viewpoint}` does not see {unseen} of the {goals} goals at show time {time} s{more}: they are outside its {fov}° field of view"
    )]
    #[diagnostic(code(showc::goals::out_of_view), severity(Warning))]
    OutOfView {
        /// The viewpoint's name.
        viewpoint: String,
        /// Goals unseen in the first frame where some are.
        unseen: usize,
        /// The frame's goals.
        goals: usize,
        /// That frame's show time, s.
        time: String,
        /// The viewpoint's field of view, degrees.
        fov: String,
        /// The other keyframes where it happens, in words (or nothing).
        more: String,
        /// The viewpoint.
        #[label("seen from here")]
        span: Span,
        /// The keyframe of that frame.
        #[label("goals outside the view")]
        keyframe: Span,
        /// What to change.
        #[help]
        help: Option<String>,
        /// The edit that widens the field of view.
        suggestions: Vec<crate::diag::Suggestion>,
    },
    /// A mesh or SVG file changed or vanished since the show was checked.
    #[error("`{path}`: {reason}")]
    #[diagnostic(code(showc::io::changed), help("compile again; the file must not change during a build"))]
    File {
        /// The file.
        path: String,
        /// Why.
        reason: String,
        /// The placement.
        #[label("drawn here")]
        span: Span,
    },
}
