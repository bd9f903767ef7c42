//! Errors and warnings of the lowering stage: names, units, types, values,
//! the show's structure and its timeline. Each has a stable code.

use miette::Diagnostic;
use thiserror::Error;

use crate::source::Span;

/// A problem found while lowering a show.
#[derive(Debug, Error, Diagnostic)]
pub enum LowerError {
    // ------------------------------------------------------------ names
    /// A name that is not defined.
    #[error("unknown name `{name}`")]
    #[diagnostic(code(showc::names::unknown))]
    UnknownName {
        /// The name.
        name: String,
        /// Where.
        #[label("not defined here")]
        span: Span,
        /// A suggestion.
        #[help]
        help: Option<String>,
    },

    /// A name defined twice in one scope.
    #[error("`{name}` is defined twice")]
    #[diagnostic(code(showc::names::duplicate))]
    Duplicate {
        /// The name.
        name: String,
        /// The second definition.
        #[label("defined again here")]
        span: Span,
        /// The first.
        #[label("first defined here")]
        first: Span,
        /// What to change.
        #[help]
        help: Option<String>,
    },

    /// An import of a name the module does not have (`name` empty: an
    /// import of a whole module that names nothing in it).
    #[error("{}", if .name.is_empty() {
        format!("`import {}` does not say which names to import", .module)
    } else {
        format!("module `{}` has no `{}`", .module, .name)
    })]
    #[diagnostic(code(showc::names::unknown_import))]
    UnknownImport {
        /// The module.
        module: String,
        /// The name.
        name: String,
        /// Where.
        #[label("{label}")]
        span: Span,
        /// What the label says.
        label: String,
        /// What the module has.
        #[help]
        help: Option<String>,
    },

    /// A module that does not exist.
    #[error("unknown module `{module}`")]
    #[diagnostic(code(showc::names::unknown_module))]
    UnknownModule {
        /// The module path.
        module: String,
        /// Where.
        #[label("no such module")]
        span: Span,
        /// What there is.
        #[help]
        help: Option<String>,
    },

    /// Files that import each other.
    #[error("import cycle: {chain}")]
    #[diagnostic(
        code(showc::names::import_cycle),
        help("move what both files need into a third file that both import")
    )]
    ImportCycle {
        /// The files, in order.
        chain: String,
        /// The import that closes the cycle.
        #[label("this import leads back to a file that is being imported")]
        span: Span,
    },

    /// A constant whose value depends on itself.
    #[error("`{name}` is defined in terms of itself")]
    #[diagnostic(code(showc::names::cycle), help("give `{name}` a value that does not use `{name}`"))]
    DefinitionCycle {
        /// The name.
        name: String,
        /// Where it is used.
        #[label("used here while its own value is computed")]
        span: Span,
    },

    // ------------------------------------------------------------ files
    /// A file that cannot be read.
    #[error("cannot read `{path}`: {reason}")]
    #[diagnostic(
        code(showc::io::unreadable),
        help("check the path; relative paths start at the folder of the file that names them")
    )]
    Unreadable {
        /// The path as resolved.
        path: String,
        /// Why.
        reason: String,
        /// Where it is named.
        #[label("named here")]
        span: Span,
    },

    /// A soundtrack whose bytes are no audio the compiler decodes.
    #[error("cannot decode `{path}` as audio: {reason}")]
    #[diagnostic(code(showc::music::undecodable))]
    MusicUndecodable {
        /// The path as resolved.
        path: String,
        /// Why.
        reason: String,
        /// Where it is named.
        #[label("named here")]
        span: Span,
        /// What to change.
        #[help]
        help: Option<String>,
    },

    // ------------------------------------------------------------ music
    /// A time in bars or beats in a show without a tempo.
    #[error("`{unit}` counts beats, but the show says no tempo")]
    #[diagnostic(code(showc::music::no_tempo))]
    NoTempo {
        /// `bar` or `beat`.
        unit: &'static str,
        /// The keyframe's time.
        #[label("a time in {unit}s")]
        span: Span,
        /// What to change.
        #[help]
        help: Option<String>,
    },
    /// A beat outside a `beats` list.
    #[error("{what} comes {side} listed beat: the list has {count} beats")]
    #[diagnostic(code(showc::music::beat_range))]
    BeatOutOfList {
        /// The bar or beat as written (`beat 40`).
        what: String,
        /// "before the first" or "after the last".
        side: &'static str,
        /// How many beats the list has.
        count: usize,
        /// The keyframe's time.
        #[label("{what}")]
        span: Span,
        /// The list.
        #[label("the beats")]
        list: Span,
        /// What to change.
        #[help]
        help: Option<String>,
    },
    /// A `beats` list that does not increase.
    #[error("beat {index} at {time} does not come after beat {prev_index} at {previous}")]
    #[diagnostic(code(showc::music::beat_order))]
    BeatOrder {
        /// Its number (from 1).
        index: usize,
        /// Its time.
        time: String,
        /// The one before.
        prev_index: usize,
        /// Its time.
        previous: String,
        /// Where.
        #[label("not after the beat before")]
        span: Span,
        /// What to change.
        #[help]
        help: Option<String>,
    },
    /// A meter the compiler does not count.
    #[error("`{meter}` is not a meter: {reason}")]
    #[diagnostic(code(showc::music::meter))]
    Meter {
        /// As written.
        meter: String,
        /// Why.
        reason: String,
        /// Where.
        #[label("this meter")]
        span: Span,
        /// What to change.
        #[help]
        help: Option<String>,
    },
    /// A keyframe after the track has ended (a warning).
    #[error("keyframe at {time} comes after the music ends at {end}")]
    #[diagnostic(code(showc::music::past_end), severity(Warning))]
    PastEnd {
        /// Its show time.
        time: String,
        /// The track's end in show time.
        end: String,
        /// The keyframe.
        #[label("after the music")]
        span: Span,
        /// The `music` statement.
        #[label("the track, {duration} long")]
        music: Span,
        /// The track's length.
        duration: String,
        /// What to change.
        #[help]
        help: Option<String>,
    },

    /// A soundtrack a `.skyc` cannot carry (a warning).
    #[error("a .skyc carries MP3 audio only; this {format} file plays in the preview but is left out of show.skyc")]
    #[diagnostic(code(showc::music::not_in_skyc), severity(Warning))]
    NotInSkyc {
        /// The format's name.
        format: &'static str,
        /// The `music` statement's file.
        #[label("a {format} file")]
        span: Span,
        /// What to change.
        #[help]
        help: Option<String>,
    },

    // ------------------------------------------------------------ units
    /// A unit the compiler does not know.
    #[error("unknown unit `{unit}`")]
    #[diagnostic(code(showc::units::unknown))]
    UnknownUnit {
        /// The unit.
        unit: String,
        /// Where.
        #[label("not a unit")]
        span: Span,
        /// Suggestion and the list of units.
        #[help]
        help: Option<String>,
    },

    /// A quantity of the wrong dimension.
    #[error("expected {expected}, found {found}")]
    #[diagnostic(code(showc::units::mismatch))]
    UnitMismatch {
        /// What is needed.
        expected: String,
        /// What is given.
        found: String,
        /// Where.
        #[label("this is {found}")]
        span: Span,
        /// What to write.
        #[help]
        help: Option<String>,
    },

    /// A plain number where a unit is needed.
    #[error("this number needs a unit: expected {expected}")]
    #[diagnostic(code(showc::units::missing))]
    MissingUnit {
        /// What is needed.
        expected: String,
        /// Where.
        #[label("no unit")]
        span: Span,
        /// An example.
        #[help]
        help: Option<String>,
    },

    // ------------------------------------------------------------ types
    /// A value of the wrong kind.
    #[error("expected {expected}, found {found}")]
    #[diagnostic(code(showc::types::mismatch))]
    TypeMismatch {
        /// What is needed.
        expected: String,
        /// What is given.
        found: String,
        /// Where.
        #[label("this is {found}")]
        span: Span,
        /// What to change.
        #[help]
        help: Option<String>,
    },

    /// An argument that the callee does not take.
    #[error("`{callee}` has no parameter `{name}`")]
    #[diagnostic(code(showc::types::unknown_argument))]
    UnknownArgument {
        /// The callee.
        callee: String,
        /// The argument's name.
        name: String,
        /// Where.
        #[label("unknown parameter")]
        span: Span,
        /// The parameters.
        #[help]
        help: Option<String>,
    },

    /// A required argument not given.
    #[error("`{callee}` needs `{name}`")]
    #[diagnostic(code(showc::types::missing_argument))]
    MissingArgument {
        /// The callee.
        callee: String,
        /// The missing parameter.
        name: String,
        /// The call.
        #[label("`{name}` is not given")]
        span: Span,
        /// An example.
        #[help]
        help: Option<String>,
    },

    /// More positional arguments than parameters.
    #[error("`{callee}` takes {max} argument{}, {given} given", if *.max == 1 { "" } else { "s" })]
    #[diagnostic(code(showc::types::too_many_arguments))]
    TooManyArguments {
        /// The callee.
        callee: String,
        /// How many it takes.
        max: usize,
        /// How many were given.
        given: usize,
        /// The first extra one.
        #[label("extra argument")]
        span: Span,
        /// The parameters.
        #[help]
        help: Option<String>,
    },

    /// The same argument given twice.
    #[error("`{name}` is given twice")]
    #[diagnostic(code(showc::types::duplicate_argument), help("remove one of them"))]
    DuplicateArgument {
        /// The parameter.
        name: String,
        /// The second one.
        #[label("given again here")]
        span: Span,
    },

    /// A parameter type the language does not have.
    #[error("unknown type `{name}`")]
    #[diagnostic(code(showc::types::unknown_type))]
    UnknownType {
        /// The type name.
        name: String,
        /// Where.
        #[label("not a type")]
        span: Span,
        /// The types.
        #[help]
        help: Option<String>,
    },

    /// A call of something that is not a function or shape.
    #[error("`{name}` is {what}, not something to call")]
    #[diagnostic(code(showc::types::not_callable))]
    NotCallable {
        /// The name.
        name: String,
        /// What it is.
        what: String,
        /// Where.
        #[label("called here")]
        span: Span,
        /// What to do.
        #[help]
        help: Option<String>,
    },

    // ------------------------------------------------------------ values
    /// A number outside what makes sense.
    #[error("{what} must be {constraint}, found {value}")]
    #[diagnostic(code(showc::value::out_of_range))]
    OutOfRange {
        /// What it is.
        what: String,
        /// What it must be.
        constraint: String,
        /// What it is.
        value: String,
        /// Where.
        #[label("{what} is {value}")]
        span: Span,
        /// What to change.
        #[help]
        help: Option<String>,
    },

    /// A computation that gave infinity or NaN.
    #[error("{what} is not a finite number")]
    #[diagnostic(code(showc::value::not_finite))]
    NotFinite {
        /// What it is.
        what: String,
        /// Where.
        #[label("evaluates to {value}")]
        span: Span,
        /// The value.
        value: String,
        /// What to change.
        #[help]
        help: Option<String>,
    },

    /// A fraction where a whole number is needed.
    #[error("{what} must be a whole number, found {value}")]
    #[diagnostic(code(showc::value::not_integer))]
    NotInteger {
        /// What it is.
        what: String,
        /// The value.
        value: String,
        /// Where.
        #[label("not a whole number")]
        span: Span,
    },

    /// A colour literal that is not `#rgb` or `#rrggbb`.
    #[error("`{text}` is not a colour")]
    #[diagnostic(
        code(showc::value::colour),
        help("write a colour as #rrggbb (#ff8800) or #rgb (#f80), or rgb(255, 136, 0)")
    )]
    BadColour {
        /// The literal.
        text: String,
        /// Where.
        #[label("not #rrggbb")]
        span: Span,
    },

    // ------------------------------------------------------------ show
    /// A file with no show where one is needed.
    #[error("this file has no show")]
    #[diagnostic(
        code(showc::show::missing),
        help("add a `show \"Title\" {{ fleet ... }}` block; a file without one is a library to import")
    )]
    NoShow {
        /// The file.
        #[label("no `show` block in this file")]
        span: Span,
    },

    /// More than one show in a file.
    #[error("a file holds one show; this is a second")]
    #[diagnostic(code(showc::show::multiple), help("put each show in a file of its own"))]
    MultipleShows {
        /// The second show.
        #[label("second show")]
        span: Span,
        /// The first.
        #[label("first show")]
        first: Span,
    },

    /// A statement a show needs that is not there.
    #[error("the show has no {what}")]
    #[diagnostic(code(showc::show::missing_statement))]
    MissingStatement {
        /// What is missing.
        what: String,
        /// The show.
        #[label("in this show")]
        span: Span,
        /// An example.
        #[help]
        help: Option<String>,
    },

    /// A statement that may appear once, given twice.
    #[error("`{what}` is given twice")]
    #[diagnostic(code(showc::show::duplicate_statement), help("keep one of them"))]
    DuplicateStatement {
        /// The statement.
        what: String,
        /// The second one.
        #[label("again here")]
        span: Span,
        /// The first.
        #[label("first here")]
        first: Span,
    },

    /// A property a block does not have.
    #[error("`{block}` has no property `{key}`")]
    #[diagnostic(code(showc::show::unknown_property))]
    UnknownProperty {
        /// The block.
        block: String,
        /// The key.
        key: String,
        /// Where.
        #[label("unknown property")]
        span: Span,
        /// A suggestion and the list.
        #[help]
        help: Option<String>,
    },

    /// A property a block needs.
    #[error("`{block}` needs `{key}`")]
    #[diagnostic(code(showc::show::missing_property))]
    MissingProperty {
        /// The block.
        block: String,
        /// The key.
        key: String,
        /// The block.
        #[label("`{key}` is not given")]
        span: Span,
        /// An example.
        #[help]
        help: Option<String>,
    },

    /// A settings block the language does not have.
    #[error("unknown settings block `{name}`")]
    #[diagnostic(code(showc::show::unknown_block))]
    UnknownBlock {
        /// The name.
        name: String,
        /// Where.
        #[label("not a settings block")]
        span: Span,
        /// A suggestion and the list.
        #[help]
        help: Option<String>,
    },

    /// A word that is not one of the allowed choices.
    #[error("`{word}` is not a {what}")]
    #[diagnostic(code(showc::show::unknown_choice))]
    UnknownChoice {
        /// The word.
        word: String,
        /// What kind of word is expected.
        what: String,
        /// Where.
        #[label("unknown {what}")]
        span: Span,
        /// The choices.
        #[help]
        help: Option<String>,
    },

    /// A layout with the wrong number of positions.
    #[error("{what} gives {found} positions for a fleet of {expected}")]
    #[diagnostic(code(showc::show::layout_count))]
    LayoutCount {
        /// Which layout.
        what: String,
        /// Positions given.
        found: usize,
        /// Fleet size.
        expected: usize,
        /// Where.
        #[label("{found} positions")]
        span: Span,
        /// What to change.
        #[help]
        help: Option<String>,
    },

    /// A geofence polygon that is not convex or not a polygon.
    #[error("this geofence is not a convex polygon: {reason}")]
    #[diagnostic(code(showc::show::geofence))]
    BadGeofence {
        /// Why.
        reason: String,
        /// Where.
        #[label("geofence")]
        span: Span,
        /// What to change.
        #[help]
        help: Option<String>,
    },

    /// An audience area that is not a simple polygon of positive area.
    #[error("this audience area is not a polygon of seats: {reason}")]
    #[diagnostic(code(showc::show::area))]
    BadArea {
        /// Why.
        reason: String,
        /// Where.
        #[label("{reason}")]
        span: Span,
        /// What to change.
        #[help]
        help: Option<String>,
    },

    /// An audience area whose seat grid holds no seat.
    #[error("this audience area holds no seat: no point of its grid, {spacing} apart, is inside it")]
    #[diagnostic(code(showc::show::no_seats))]
    NoSeats {
        /// The spacing, formatted.
        spacing: String,
        /// Where.
        #[label("no seat inside")]
        span: Span,
        /// What to change.
        #[help]
        help: Option<String>,
    },

    /// An audience area with more seats than the machine looks at.
    #[error("this audience area holds {seats} seats, more than {max}")]
    #[diagnostic(code(showc::show::seats))]
    TooManySeats {
        /// How many, formatted.
        seats: String,
        /// The most, formatted.
        max: String,
        /// Where.
        #[label("{seats} seats")]
        span: Span,
        /// What to change.
        #[help]
        help: Option<String>,
    },

    /// A clause of an area (`eye`, `spacing`, `density`) on a point
    /// viewpoint.
    #[error("`{clause}` is a clause of an audience area, and this viewpoint is a point")]
    #[diagnostic(code(showc::show::not_an_area))]
    NotAnArea {
        /// The clause.
        clause: String,
        /// Where its value is.
        #[label("`{clause}` of a point")]
        span: Span,
        /// What to change.
        #[help]
        help: Option<String>,
    },

    /// A keep-out volume that is not a simple polygon's prism.
    #[error("this keep-out volume is not a polygon's prism: {reason}")]
    #[diagnostic(code(showc::show::keep_out))]
    BadKeepOut {
        /// Why.
        reason: String,
        /// Where.
        #[label("keep-out volume")]
        span: Span,
        /// What to change.
        #[help]
        help: Option<String>,
    },

    /// A launch pad or landing spot inside a keep-out volume.
    #[error("position {index} of {what}, ({position}), is inside a keep-out volume")]
    #[diagnostic(code(showc::site::in_keep_out))]
    InKeepOut {
        /// Which layout.
        what: String,
        /// The position's index (vehicle order).
        index: usize,
        /// The position, formatted.
        position: String,
        /// The position (or the layout).
        #[label("inside the keep-out volume")]
        span: Span,
        /// The volume.
        #[label("the keep-out volume")]
        volume: Span,
        /// What to change.
        #[help]
        help: Option<String>,
    },

    /// A launch pad or landing spot nearer an audience than the site allows.
    #[error("position {index} of {what}, ({position}), is {distance}")]
    #[diagnostic(code(showc::site::near_audience))]
    NearAudience {
        /// Which layout.
        what: String,
        /// The position's index (vehicle order).
        index: usize,
        /// The position, formatted.
        position: String,
        /// Its horizontal distance from which audience, against the
        /// limit, formatted.
        distance: String,
        /// The layout.
        #[label("too near the audience")]
        span: Span,
        /// The viewpoint.
        #[label("this audience")]
        viewpoint: Span,
        /// What to change.
        #[help]
        help: Option<String>,
    },

    /// `audience_distance` in a show without a viewpoint: nothing to keep
    /// the distance from, so nothing would be checked.
    #[error("the site's audience_distance is set, but the show has no viewpoint to keep it from")]
    #[diagnostic(code(showc::site::no_audience))]
    NoAudience {
        /// The `audience_distance` value.
        #[label("kept from no audience")]
        span: Span,
        /// What to change.
        #[help]
        help: Option<String>,
    },

    /// A launch pad or landing spot below the ground.
    #[error("position {index} of {what} is {depth} below the ground (z = {z})")]
    #[diagnostic(code(showc::site::below_ground))]
    BelowGround {
        /// Which layout.
        what: String,
        /// The position's index (vehicle order).
        index: usize,
        /// Its height, formatted.
        z: String,
        /// How far below, formatted.
        depth: String,
        /// The position (or the layout).
        #[label("below the ground")]
        span: Span,
        /// What to change.
        #[help]
        help: Option<String>,
    },

    /// A launch pad or landing spot above the site's highest altitude.
    #[error("position {index} of {what} is at z = {z}, above the site's max_altitude ({ceiling})")]
    #[diagnostic(code(showc::site::above_ceiling))]
    AboveCeiling {
        /// Which layout.
        what: String,
        /// The position's index (vehicle order).
        index: usize,
        /// Its height, formatted.
        z: String,
        /// The site's `max_altitude`, formatted.
        ceiling: String,
        /// The position (or the layout).
        #[label("above the site's ceiling")]
        span: Span,
        /// What to change.
        #[help]
        help: Option<String>,
    },

    /// A launch pad or landing spot outside the site's geofence.
    #[error("position {index} of {what}, ({position}), is outside the geofence")]
    #[diagnostic(code(showc::site::outside_geofence))]
    OutsideGeofence {
        /// Which layout.
        what: String,
        /// The position's index (vehicle order).
        index: usize,
        /// The position, formatted.
        position: String,
        /// The position (or the layout).
        #[label("outside the geofence")]
        span: Span,
        /// The fence.
        #[label("the geofence")]
        fence: Span,
        /// What to change.
        #[help]
        help: Option<String>,
    },

    // ------------------------------------------------------------ timeline
    /// Keyframes out of order.
    #[error("keyframe at {time} {relation} {previous}")]
    #[diagnostic(code(showc::timeline::order))]
    KeyframeOrder {
        /// Its time.
        time: String,
        /// How it stands to the previous one ("comes before the previous
        /// one at", "comes before the end of the previous one's hold at",
        /// "starts as the previous one's hold ends, at").
        relation: &'static str,
        /// The previous keyframe's end.
        previous: String,
        /// Where.
        #[label("at {time}")]
        span: Span,
        /// The previous one.
        #[label("previous keyframe")]
        prev_span: Span,
        /// What to change.
        #[help]
        help: Option<String>,
    },

    /// Two keyframes at one time.
    #[error("two keyframes at {time}")]
    #[diagnostic(code(showc::timeline::same_time))]
    SameTime {
        /// The time.
        time: String,
        /// The second.
        #[label("second keyframe at {time}")]
        span: Span,
        /// The first.
        #[label("first keyframe")]
        prev_span: Span,
        /// What to change.
        #[help]
        help: Option<String>,
    },

    /// A keyframe between goal frames (warning: it is moved).
    #[error("{what} {time} falls between goal frames; it is taken as {snapped}")]
    #[diagnostic(code(showc::timeline::off_grid), severity(Warning))]
    OffGrid {
        /// What falls off the grid ("keyframe at", "a hold of").
        what: &'static str,
        /// Its time.
        time: String,
        /// Where it is moved.
        snapped: String,
        /// Where.
        #[label("goal frames are every {period}")]
        span: Span,
        /// The frame period.
        period: String,
        /// What to change.
        #[help]
        help: Option<String>,
    },

    /// A keyframe with nothing in it.
    #[error("this keyframe shows nothing")]
    #[diagnostic(
        code(showc::timeline::empty_keyframe),
        help("place at least one shape, for example `{{ ball at (0 m, 0 m, 10 m) }}`")
    )]
    EmptyKeyframe {
        /// Where.
        #[label("empty keyframe")]
        span: Span,
    },

    // ------------------------------------------------------------ files of shapes
    /// A mesh, SVG or text that cannot be used.
    #[error("{what}: {reason}")]
    #[diagnostic(code(showc::shape::invalid))]
    InvalidShapeFile {
        /// What it is (file name).
        what: String,
        /// Why.
        reason: String,
        /// Where it is named.
        #[label("here")]
        span: Span,
        /// What to change.
        #[help]
        help: Option<String>,
    },

    // ------------------------------------------------------------ evaluation
    /// Shapes that call each other too deeply.
    #[error("shape calls nest more than {limit} deep")]
    #[diagnostic(
        code(showc::eval::too_deep),
        help("a shape that calls itself needs a condition that stops it; check for unbounded recursion")
    )]
    TooDeep {
        /// The limit.
        limit: usize,
        /// The call that goes past it.
        #[label("this call")]
        span: Span,
    },

    /// Evaluation that takes too long.
    #[error("this show takes more than {limit} evaluation steps")]
    #[diagnostic(
        code(showc::eval::budget),
        help("a loop or a recursion is far too large; shapes need tens of parts, not millions")
    )]
    Budget {
        /// The limit.
        limit: u64,
        /// Where it ran out.
        #[label("still evaluating here")]
        span: Span,
    },

    // ------------------------------------------------------------ lints
    /// A binding that nothing uses.
    #[error("`{name}` is never used")]
    #[diagnostic(
        code(showc::lint::unused),
        severity(Warning),
        help("remove it, or start its name with `_` if it is meant to be unused")
    )]
    Unused {
        /// The name.
        name: String,
        /// Where.
        #[label("defined here")]
        span: Span,
    },

    /// A keyframe identical to the one before it.
    #[error("this keyframe changes nothing from the one at {previous}")]
    #[diagnostic(code(showc::lint::unchanged_keyframe), severity(Warning))]
    Unchanged {
        /// The previous keyframe's time.
        previous: String,
        /// Where.
        #[label("same formation as before")]
        span: Span,
        /// What to write instead.
        #[help]
        help: Option<String>,
    },

    /// `balance_weight` in an `assignment` block whose balance is off.
    #[error("`balance_weight` does nothing without `balance energy`")]
    #[diagnostic(code(showc::show::balance_unused), severity(Warning))]
    BalanceUnused {
        /// The weight's key.
        #[label("a weight of a balance that is off")]
        span: Span,
        /// What to change.
        #[help]
        help: Option<String>,
        /// The edit that clears it.
        edit: crate::diag::Suggestion,
    },

    /// `balance energy` for a fleet larger than it takes.
    #[error("`balance energy` takes fleets of at most {most} vehicles; this one has {vehicles}")]
    #[diagnostic(code(showc::show::balance_fleet))]
    BalanceFleet {
        /// The fleet's size.
        vehicles: usize,
        /// The largest it takes.
        most: usize,
        /// The `energy` word.
        #[label("the energy balance")]
        span: Span,
        /// What to change.
        #[help]
        help: Option<String>,
        /// The edit that clears it.
        edit: crate::diag::Suggestion,
    },
}

impl LowerError {
    /// The edits that fix it (most lowering errors have none).
    #[must_use]
    pub fn suggestions(&self) -> Vec<crate::diag::Suggestion> {
        match self {
            LowerError::BalanceUnused { edit, .. } | LowerError::BalanceFleet { edit, .. } => vec![edit.clone()],
            _ => vec![],
        }
    }

    /// The span of the primary label, to move it (see `Eval::call_shape`:
    /// a problem found inside the standard library is shown at the call in
    /// the user's file).
    pub fn span_mut(&mut self) -> &mut Span {
        match self {
            LowerError::UnknownName { span, .. }
            | LowerError::Duplicate { span, .. }
            | LowerError::UnknownImport { span, .. }
            | LowerError::UnknownModule { span, .. }
            | LowerError::ImportCycle { span, .. }
            | LowerError::DefinitionCycle { span, .. }
            | LowerError::Unreadable { span, .. }
            | LowerError::UnknownUnit { span, .. }
            | LowerError::UnitMismatch { span, .. }
            | LowerError::MissingUnit { span, .. }
            | LowerError::TypeMismatch { span, .. }
            | LowerError::UnknownArgument { span, .. }
            | LowerError::MissingArgument { span, .. }
            | LowerError::TooManyArguments { span, .. }
            | LowerError::DuplicateArgument { span, .. }
            | LowerError::UnknownType { span, .. }
            | LowerError::NotCallable { span, .. }
            | LowerError::OutOfRange { span, .. }
            | LowerError::NotFinite { span, .. }
            | LowerError::NotInteger { span, .. }
            | LowerError::BadColour { span, .. }
            | LowerError::NoShow { span, .. }
            | LowerError::MultipleShows { span, .. }
            | LowerError::MissingStatement { span, .. }
            | LowerError::DuplicateStatement { span, .. }
            | LowerError::UnknownProperty { span, .. }
            | LowerError::MissingProperty { span, .. }
            | LowerError::UnknownBlock { span, .. }
            | LowerError::UnknownChoice { span, .. }
            | LowerError::BalanceUnused { span, .. }
            | LowerError::BalanceFleet { span, .. }
            | LowerError::LayoutCount { span, .. }
            | LowerError::BadGeofence { span, .. }
            | LowerError::BadArea { span, .. }
            | LowerError::NoSeats { span, .. }
            | LowerError::TooManySeats { span, .. }
            | LowerError::NotAnArea { span, .. }
            | LowerError::BelowGround { span, .. }
            | LowerError::AboveCeiling { span, .. }
            | LowerError::OutsideGeofence { span, .. }
            | LowerError::BadKeepOut { span, .. }
            | LowerError::InKeepOut { span, .. }
            | LowerError::NearAudience { span, .. }
            | LowerError::NoAudience { span, .. }
            | LowerError::KeyframeOrder { span, .. }
            | LowerError::SameTime { span, .. }
            | LowerError::OffGrid { span, .. }
            | LowerError::EmptyKeyframe { span, .. }
            | LowerError::InvalidShapeFile { span, .. }
            | LowerError::TooDeep { span, .. }
            | LowerError::Budget { span, .. }
            | LowerError::Unused { span, .. }
            | LowerError::MusicUndecodable { span, .. }
            | LowerError::NoTempo { span, .. }
            | LowerError::BeatOutOfList { span, .. }
            | LowerError::BeatOrder { span, .. }
            | LowerError::Meter { span, .. }
            | LowerError::PastEnd { span, .. }
            | LowerError::NotInSkyc { span, .. }
            | LowerError::Unchanged { span, .. } => span,
        }
    }
}
