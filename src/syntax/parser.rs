//! The parser: text to AST, one function per grammar rule. The only module
//! that knows pest. It never fails: it returns a tree (possibly partial) and
//! the diagnostics.

use std::cell::{Cell, RefCell};

use pest::Parser as _;
use pest::iterators::Pair;
use pest::pratt_parser::{Assoc, Op, PrattParser};

use super::ast::{
    Arg, Beats, BinOp, Body, Expr, ExprKind, File, Ident, Import, ImportFrom, ImportName, ImportWhat, Item, Keyframe,
    KeyframeOption, Let, Meter, Modifier, Music, MusicalUnit, Param, Placement, Prop, PropBlock, PropValue, ShapeDef,
    ShowDef, Stmt, StringLit, Tempo, TimeAnchor, UnOp, VehicleDef, Viewpoint,
};
use super::error::ParseError;
use super::{MAX_EXPR_DEPTH, MAX_FILE_BYTES, MAX_NESTING};
use crate::source::{SourceFile, Span};

#[derive(pest_derive::Parser)]
#[grammar = "../grammar/show.pest"]
struct ShowParser;

/// Parses one file. Returns the tree and every problem found.
pub fn parse(file: &SourceFile) -> (File, Vec<ParseError>) {
    let whole = file.span(0, file.text.len());
    if file.text.len() > MAX_FILE_BYTES {
        let err = ParseError::TooLarge { size: file.text.len(), limit: MAX_FILE_BYTES, span: file.span(0, 0) };
        return (File { items: vec![], span: whole }, vec![err]);
    }
    let lex = prescan(file);
    if !lex.is_empty() {
        return (File { items: vec![], span: whole }, lex);
    }
    // Bounds pest's work on adversarial input (it backtracks); a show file
    // needs far fewer calls than this per byte.
    pest::set_call_limit(std::num::NonZeroUsize::new(2_000 + 400 * file.text.len()));
    let result = ShowParser::parse(Rule::file, &file.text);
    pest::set_call_limit(None);
    match result {
        Ok(mut pairs) => {
            let b = Builder::new(file);
            let Some(top) = pairs.next() else {
                return (File { items: vec![], span: whole }, vec![]);
            };
            let items = top.into_inner().filter(|p| p.as_rule() != Rule::EOI).map(|p| b.item(p)).collect();
            (File { items, span: whole }, b.errors.into_inner())
        }
        Err(e) => (File { items: vec![], span: whole }, vec![syntax_error(file, &e)]),
    }
}

/// Lexical checks pest would report badly or not survive: unterminated
/// strings and comments, unbalanced or too deeply nested brackets.
fn prescan(file: &SourceFile) -> Vec<ParseError> {
    let bytes = file.text.as_bytes();
    let mut stack: Vec<(u8, usize)> = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        match bytes[i] {
            b'/' if bytes.get(i + 1) == Some(&b'/') => {
                while i < bytes.len() && bytes[i] != b'\n' {
                    i += 1;
                }
            }
            b'/' if bytes.get(i + 1) == Some(&b'*') => {
                let start = i;
                i += 2;
                loop {
                    if i + 1 >= bytes.len() {
                        return vec![ParseError::UnterminatedComment { span: file.span(start, start + 2) }];
                    }
                    if bytes[i] == b'*' && bytes[i + 1] == b'/' {
                        i += 1;
                        break;
                    }
                    i += 1;
                }
            }
            b'"' => {
                let start = i;
                i += 1;
                loop {
                    match bytes.get(i) {
                        None | Some(b'\n') => {
                            return vec![ParseError::UnterminatedString { span: file.span(start, start + 1) }];
                        }
                        Some(b'\\') => i += 2,
                        Some(b'"') => break,
                        Some(_) => i += 1,
                    }
                }
            }
            open @ (b'(' | b'[' | b'{') => {
                stack.push((open, i));
                if stack.len() > MAX_NESTING {
                    return vec![ParseError::TooDeep { limit: MAX_NESTING, span: file.span(i, i + 1) }];
                }
            }
            close @ (b')' | b']' | b'}') => {
                let want = match close {
                    b')' => b'(',
                    b']' => b'[',
                    _ => b'{',
                };
                match stack.pop() {
                    Some((open, _)) if open == want => {}
                    Some((open, at)) => {
                        let (line, column) = file.line_col(at);
                        return vec![ParseError::Unbalanced {
                            found: close as char,
                            span: file.span(i, i + 1),
                            label: format!("expected `{}` to close the `{}`", closer(open), open as char),
                            help: Some(format!(
                                "the `{}` opened at line {line}, column {column} is still open here",
                                open as char
                            )),
                        }];
                    }
                    None => {
                        return vec![ParseError::Unbalanced {
                            found: close as char,
                            span: file.span(i, i + 1),
                            label: "nothing to close here".into(),
                            help: Some(format!("remove this `{}`", close as char)),
                        }];
                    }
                }
            }
            _ => {}
        }
        i += 1;
    }
    if let Some(&(open, at)) = stack.last() {
        return vec![ParseError::Unbalanced {
            found: open as char,
            span: file.span(at, at + 1),
            label: "opened here, never closed".into(),
            help: Some(format!("add a `{}`", closer(open))),
        }];
    }
    vec![]
}

fn closer(open: u8) -> char {
    match open {
        b'(' => ')',
        b'[' => ']',
        _ => '}',
    }
}

/// Turns pest's error into one with words a person understands.
fn syntax_error(file: &SourceFile, e: &pest::error::Error<Rule>) -> ParseError {
    let pos = match e.location {
        pest::error::InputLocation::Pos(p) | pest::error::InputLocation::Span((p, _)) => p,
    };
    let rest = &file.text[pos.min(file.text.len())..];
    let found_len = token_len(rest);
    // A control character (a NUL of binary data) is named, not printed.
    let control = rest.chars().next().filter(|c| c.is_control() && !matches!(c, '\t' | '\n' | '\r'));
    let found = match control {
        _ if rest.is_empty() => "the end of the file".to_string(),
        Some(c) => format!("the control character U+{:04X}", u32::from(c)),
        None => format!("`{}`", &rest[..found_len]),
    };
    let mut names: Vec<&'static str> = match &e.variant {
        pest::error::ErrorVariant::ParsingError { positives, .. } => {
            positives.iter().filter_map(|r| rule_name(*r)).collect()
        }
        pest::error::ErrorVariant::CustomError { .. } => vec![],
    };
    names.sort_unstable();
    names.dedup();
    let expected = match names.len() {
        0 => "something else".to_string(),
        1 => names[0].to_string(),
        n if n > 6 => {
            let head = names[..5].join(", ");
            format!("{head}, or one of {} other things", n - 5)
        }
        n => format!("{} or {}", names[..n - 1].join(", "), names[n - 1]),
    };
    let non_ascii_letter = rest.chars().next().filter(|c| c.is_alphabetic() && !c.is_ascii());
    let help = if control.is_some() {
        Some(
            "a .show file is text; control characters mean binary data or a damaged file: is this the right file?"
                .into(),
        )
    } else if non_ascii_letter.is_some() {
        Some("names are ASCII letters, digits and `_`; other characters belong in strings and comments".into())
    } else {
        hint(rest, &names).or_else(|| spaced_call_hint(&file.text[..pos.min(file.text.len())], rest))
    };
    ParseError::Syntax { expected, found, span: file.span(pos, pos + found_len), help }
}

/// The length of the token at the start of `rest`, for the error label.
fn token_len(rest: &str) -> usize {
    let mut chars = rest.char_indices();
    let Some((_, c)) = chars.next() else { return 0 };
    if c.is_alphanumeric() || c == '_' {
        rest.char_indices()
            .find(|(_, c)| !(c.is_alphanumeric() || *c == '_' || *c == '.'))
            .map_or(rest.len(), |(i, _)| i)
    } else {
        c.len_utf8()
    }
}

/// The help for `sphere (radius: 1 m)`: a named argument after a name, a
/// space and `(` means the call's parenthesis does not touch its name.
fn spaced_call_hint(before: &str, rest: &str) -> Option<String> {
    if !rest.starts_with(':') || rest.starts_with("::") {
        return None;
    }
    let ident = |c: char| c.is_alphanumeric() || c == '_';
    let b = before.trim_end().trim_end_matches(ident).trim_end();
    let b = b.strip_suffix('(')?;
    let callee = b.trim_end();
    if callee.len() == b.len() || !callee.ends_with(ident) {
        return None;
    }
    let name: String = callee.chars().rev().take_while(|c| ident(*c)).collect::<Vec<_>>().into_iter().rev().collect();
    Some(format!("a call's `(` must touch its name: write `{name}(...)`, not `{name} (...)`"))
}

/// A help line for the common mistakes.
fn hint(rest: &str, expected: &[&str]) -> Option<String> {
    let word: String = rest.chars().take_while(|c| c.is_alphanumeric() || *c == '_').collect();
    // A keyframe option written as a statement of its own.
    let option = match word.as_str() {
        "hold" => Some("hold 10 s"),
        "ease" => Some("ease in_out"),
        "using" => Some("using 20"),
        "spare" => Some("using 20 spare dark"),
        "dark" => Some("dark"),
        _ => None,
    };
    if let Some(example) = option.filter(|_| expected.contains(&"`fleet`")) {
        return Some(format!(
            "`{word}` is a keyframe option: write it after the keyframe's time, as in `at 5 s {example} {{ ... }}`"
        ));
    }
    if expected.contains(&"a name") && super::KEYWORDS.contains(&word.as_str()) {
        return Some(format!("`{word}` is a keyword; choose another name"));
    }
    if rest.starts_with('(') && expected.iter().any(|e| e.contains("property")) {
        return Some("a call's `(` must touch its name: write `f(x)`, not `f (x)`".into());
    }
    if expected.contains(&"a unit") || expected.contains(&"a number with a unit") {
        return Some("write a unit right after the number, on the same line: `3 m`, `2 m/s`".into());
    }
    None
}

/// The words a person reads for a rule in "expected ..." messages; `None`
/// for rules that never show (they are covered by their parent's name).
fn rule_name(r: Rule) -> Option<&'static str> {
    Some(match r {
        Rule::ident | Rule::word | Rule::path => "a name",
        Rule::number | Rule::quantity => "a number",
        Rule::unit | Rule::unit_term | Rule::unit_name => "a unit",
        Rule::string | Rule::string_inner => "a string",
        Rule::colour_lit => "a colour",
        Rule::import => "`import`",
        Rule::import_list => "`{` and a list of names",
        Rule::import_glob => "`*`",
        Rule::import_from => "a module path or a file name in quotes",
        Rule::vehicle_def => "`vehicle`",
        Rule::shape_def => "`shape`",
        Rule::show_def => "`show`",
        Rule::let_stmt => "`let`",
        Rule::body => "`{`",
        Rule::prop_block => "`{`",
        Rule::prop => "a property",
        Rule::params | Rule::param => "a parameter",
        Rule::params_end => "`,` or `)`",
        Rule::params_start => "`(` and the parameters",
        Rule::let_eq => "`=`",
        Rule::show_open => "`{`",
        Rule::fleet_stmt => "`fleet`",
        Rule::fleet_times => "`×` and the vehicle type",
        Rule::launch_stmt => "`launch`",
        Rule::land_stmt => "`land`",
        Rule::park_stmt => "`park`",
        Rule::frames_stmt => "`frames`",
        Rule::viewpoint_stmt => "`viewpoint`",
        Rule::music_stmt => "`music`",
        Rule::music_offset => "the track's offset",
        Rule::tempo_stmt => "`tempo`",
        Rule::beats_stmt => "`beats`",
        Rule::beats_list => "a list of beat times",
        Rule::tempo_meter => "a meter",
        Rule::meter_sig => "a meter such as 4/4",
        Rule::tempo_downbeat => "the first downbeat",
        Rule::musical => "`bar` or `beat`",
        Rule::settings => "a settings block",
        Rule::keyframe | Rule::keyframe_at => "a keyframe (`at`)",
        Rule::kf_option => "a keyframe option",
        Rule::placement => "a shape",
        Rule::expr | Rule::unary => "a value",
        Rule::neg | Rule::sub => "`-`",
        Rule::not_op => "`not`",
        Rule::range_op => "`..`",
        Rule::or_op | Rule::and_op => "`and` or `or`",
        Rule::le | Rule::ge | Rule::eq | Rule::ne | Rule::lt | Rule::gt => "a comparison",
        Rule::add | Rule::mul | Rule::div | Rule::pow => "an operator",
        Rule::field => "`.`",
        Rule::modifier | Rule::mod_at | Rule::mod_colour | Rule::mod_rotate | Rule::mod_scale | Rule::mod_lights => {
            "a modifier (`at`, `color`, `rotate`, `scale`)"
        }
        Rule::call | Rule::args => "`(`",
        Rule::arg => "an argument",
        Rule::intrinsic => "a built-in",
        Rule::list => "a list",
        Rule::tuple | Rule::tuple_comma => "`(`",
        Rule::if_expr => "`if`",
        Rule::for_expr => "`for`",
        Rule::bool_lit => "`true` or `false`",
        Rule::inf_lit => "`inf`",
        Rule::EOI => "the end of the file",
        Rule::kw_import => "`import`",
        Rule::kw_vehicle => "`vehicle`",
        Rule::kw_shape => "`shape`",
        Rule::kw_show => "`show`",
        Rule::kw_let => "`let`",
        Rule::kw_as => "`as`",
        Rule::kw_at => "`at`",
        Rule::kw_after => "`after`",
        Rule::kw_for => "`for`",
        Rule::kw_in => "`in`",
        Rule::kw_if => "`if`",
        Rule::kw_else => "`else`",
        Rule::kw_and => "`and`",
        Rule::kw_or => "`or`",
        Rule::kw_not => "`not`",
        Rule::kw_colour | Rule::kw_color => "`color`",
        Rule::kw_rotate => "`rotate`",
        Rule::kw_scale => "`scale`",
        Rule::kw_lights => "`lights`",
        Rule::kw_hold => "`hold`",
        Rule::kw_using => "`using`",
        Rule::kw_ease => "`ease`",
        Rule::kw_dark => "`dark`",
        Rule::kw_spare => "`spare`",
        Rule::kw_weight => "`weight`",
        Rule::kw_fov => "`fov`",
        Rule::vp_weight => "a viewpoint's weight",
        Rule::vp_fov => "a viewpoint's field of view",
        Rule::vp_share => "a viewpoint's share of the audience",
        Rule::vp_area => "an audience area",
        Rule::vp_eye => "an area's eye height",
        Rule::vp_spacing => "an area's seat spacing",
        Rule::vp_density => "an area's seat density",
        Rule::kw_area => "`area`",
        Rule::kw_eye => "`eye`",
        Rule::kw_spacing => "`spacing`",
        Rule::kw_density => "`density`",
        Rule::kw_share => "`share`",
        Rule::kw_fleet => "`fleet`",
        Rule::kw_launch => "`launch`",
        Rule::kw_land => "`land`",
        Rule::kw_frames => "`frames`",
        Rule::kw_viewpoint => "`viewpoint`",
        Rule::kw_park => "`park`",
        Rule::kw_music => "`music`",
        Rule::kw_offset => "`offset`",
        Rule::kw_tempo => "`tempo`",
        Rule::kw_beats => "`beats`",
        Rule::kw_meter => "`meter`",
        Rule::kw_downbeat => "`downbeat`",
        Rule::kw_bar => "`bar`",
        Rule::kw_beat => "`beat`",
        _ => return None,
    })
}

fn pratt() -> PrattParser<Rule> {
    PrattParser::new()
        .op(Op::infix(Rule::range_op, Assoc::Left))
        .op(Op::infix(Rule::or_op, Assoc::Left))
        .op(Op::infix(Rule::and_op, Assoc::Left))
        .op(Op::infix(Rule::eq, Assoc::Left)
            | Op::infix(Rule::ne, Assoc::Left)
            | Op::infix(Rule::lt, Assoc::Left)
            | Op::infix(Rule::le, Assoc::Left)
            | Op::infix(Rule::gt, Assoc::Left)
            | Op::infix(Rule::ge, Assoc::Left))
        .op(Op::infix(Rule::add, Assoc::Left) | Op::infix(Rule::sub, Assoc::Left))
        .op(Op::infix(Rule::mul, Assoc::Left) | Op::infix(Rule::div, Assoc::Left))
        .op(Op::prefix(Rule::neg) | Op::prefix(Rule::not_op))
        .op(Op::infix(Rule::pow, Assoc::Right))
        .op(Op::postfix(Rule::modifier) | Op::postfix(Rule::field))
}

/// Builds AST nodes from pest pairs; collects the errors found on the way.
struct Builder<'f> {
    file: &'f SourceFile,
    pratt: PrattParser<Rule>,
    errors: RefCell<Vec<ParseError>>,
    /// The depth of the deepest expression tree built since the innermost
    /// enclosing primary started (see `expr`): a bracket restarts the Pratt
    /// parser's own count, so the true depth is carried across here.
    depth: Cell<u32>,
    /// Whether the expression depth limit was reported (once per file).
    too_deep: Cell<bool>,
}

type P<'i> = Pair<'i, Rule>;

impl<'f> Builder<'f> {
    fn new(file: &'f SourceFile) -> Self {
        Self { file, pratt: pratt(), errors: RefCell::new(vec![]), depth: Cell::new(0), too_deep: Cell::new(false) }
    }

    fn span(&self, p: &P<'_>) -> Span {
        self.file.span(p.as_span().start(), trimmed_end(&self.file.text, p))
    }

    fn ident(&self, p: &P<'_>) -> Ident {
        Ident { name: p.as_str().to_string(), span: self.span(p) }
    }

    fn path(&self, p: &P<'_>) -> Vec<Ident> {
        let base = p.as_span().start();
        let mut out = Vec::new();
        let mut offset = 0;
        for seg in p.as_str().split("::") {
            let s = base + offset;
            out.push(Ident { name: seg.to_string(), span: self.file.span(s, s + seg.len()) });
            offset += seg.len() + 2;
        }
        out
    }

    fn item(&self, p: P<'_>) -> Item {
        match p.as_rule() {
            Rule::import => Item::Import(self.import(p)),
            Rule::vehicle_def => Item::Vehicle(self.vehicle(p)),
            Rule::shape_def => Item::Shape(self.shape_def(p)),
            Rule::let_stmt => Item::Let(self.let_stmt(p)),
            _ => Item::Show(self.show(p)),
        }
    }

    fn import(&self, p: P<'_>) -> Import {
        let span = self.span(&p);
        let mut from = ImportFrom::Path(vec![]);
        let mut what = ImportWhat::Single;
        for c in p.into_inner() {
            match c.as_rule() {
                Rule::import_from => {
                    let Some(inner) = c.into_inner().next() else {
                        continue;
                    };
                    from = match inner.as_rule() {
                        Rule::string => ImportFrom::File(self.string(inner)),
                        _ => ImportFrom::Path(self.path(&inner)),
                    };
                }
                Rule::import_glob => what = ImportWhat::Glob(self.span(&c)),
                Rule::import_list => {
                    let names = c
                        .into_inner()
                        .map(|n| {
                            let mut it = n.into_inner();
                            let name = it.next().map(|x| self.ident(&x));
                            let alias = it.find(|x| x.as_rule() == Rule::ident).map(|x| self.ident(&x));
                            ImportName { name: name.unwrap_or_else(|| self.missing(span)), alias }
                        })
                        .collect();
                    what = ImportWhat::List(names);
                }
                _ => {}
            }
        }
        Import { from, what, span }
    }

    fn missing(&self, span: Span) -> Ident {
        Ident { name: String::new(), span }
    }

    fn vehicle(&self, p: P<'_>) -> VehicleDef {
        let span = self.span(&p);
        let mut name = self.missing(span);
        let mut base = None;
        let mut props = PropBlock { props: vec![], span };
        for c in p.into_inner() {
            match c.as_rule() {
                Rule::ident => name = self.ident(&c),
                Rule::path => base = Some(self.path(&c)),
                Rule::prop_block => props = self.prop_block(c),
                _ => {}
            }
        }
        VehicleDef { name, base, props, span }
    }

    fn prop_block(&self, p: P<'_>) -> PropBlock {
        let span = self.span(&p);
        let props = p.into_inner().map(|c| self.prop(c)).collect();
        PropBlock { props, span }
    }

    fn prop(&self, p: P<'_>) -> Prop {
        let span = self.span(&p);
        let mut it = p.into_inner();
        let key = it.next().map_or_else(|| self.missing(span), |k| self.ident(&k));
        let value = match it.next() {
            Some(v) if v.as_rule() == Rule::prop_block => PropValue::Block(self.prop_block(v)),
            Some(v) => PropValue::Expr(self.expr(v)),
            None => PropValue::Expr(Expr { kind: ExprKind::Error, span }),
        };
        Prop { key, value, span }
    }

    fn shape_def(&self, p: P<'_>) -> ShapeDef {
        let span = self.span(&p);
        let mut name = self.missing(span);
        let mut params = vec![];
        let mut body = None;
        for c in p.into_inner() {
            match c.as_rule() {
                Rule::ident => name = self.ident(&c),
                Rule::params => params = c.into_inner().map(|x| self.param(x)).collect(),
                Rule::body => body = Some(self.body(c)),
                _ => {}
            }
        }
        let body = body.unwrap_or_else(|| self.error_body(span));
        ShapeDef { name, params, body, span }
    }

    fn param(&self, p: P<'_>) -> Param {
        let span = self.span(&p);
        let mut name = self.missing(span);
        let mut ty = None;
        let mut default = None;
        for c in p.into_inner() {
            match c.as_rule() {
                Rule::ident => name = self.ident(&c),
                Rule::word => ty = Some(self.ident(&c)),
                _ => default = Some(self.expr(c)),
            }
        }
        Param { name, ty, default, span }
    }

    fn error_body(&self, span: Span) -> Body {
        Body { lets: vec![], value: Box::new(Expr { kind: ExprKind::Error, span }), span }
    }

    fn body(&self, p: P<'_>) -> Body {
        let span = self.span(&p);
        let mut lets = vec![];
        let mut value = None;
        for c in p.into_inner() {
            match c.as_rule() {
                Rule::let_stmt => lets.push(self.let_stmt(c)),
                _ => value = Some(self.expr(c)),
            }
        }
        let value = Box::new(value.unwrap_or(Expr { kind: ExprKind::Error, span }));
        Body { lets, value, span }
    }

    fn let_stmt(&self, p: P<'_>) -> Let {
        let span = self.span(&p);
        let mut name = self.missing(span);
        let mut value = Expr { kind: ExprKind::Error, span };
        for c in p.into_inner() {
            match c.as_rule() {
                Rule::kw_let | Rule::let_eq => {}
                Rule::ident => name = self.ident(&c),
                _ => value = self.expr(c),
            }
        }
        Let { name, value, span }
    }

    fn string(&self, p: P<'_>) -> StringLit {
        let span = self.span(&p);
        let inner = p.into_inner().next();
        let raw = inner.as_ref().map_or("", Pair::as_str);
        let base = inner.as_ref().map_or(0, |i| i.as_span().start());
        let mut value = String::with_capacity(raw.len());
        let mut chars = raw.char_indices().peekable();
        while let Some((i, c)) = chars.next() {
            if c != '\\' {
                value.push(c);
                continue;
            }
            let Some((_, e)) = chars.next() else { break };
            match e {
                '"' => value.push('"'),
                '\\' => value.push('\\'),
                'n' => value.push('\n'),
                't' => value.push('\t'),
                'u' if chars.peek().map(|x| x.1) == Some('{') => {
                    let hex: String = raw[i + 3..].chars().take_while(|c| *c != '}').collect();
                    let code = u32::from_str_radix(&hex, 16).ok().and_then(char::from_u32);
                    let len = 3 + hex.len() + 1;
                    match code {
                        Some(ch) if raw[i..].len() >= len => {
                            value.push(ch);
                            for _ in 0..len - 2 {
                                chars.next();
                            }
                        }
                        _ => self.errors.borrow_mut().push(ParseError::Escape {
                            text: raw[i..(i + len).min(raw.len())].to_string(),
                            span: self.file.span(base + i, base + (i + len).min(raw.len())),
                        }),
                    }
                }
                other => self.errors.borrow_mut().push(ParseError::Escape {
                    text: format!("\\{other}"),
                    span: self.file.span(base + i, base + i + 1 + other.len_utf8()),
                }),
            }
        }
        StringLit { value, span }
    }

    fn show(&self, p: P<'_>) -> ShowDef {
        let span = self.span(&p);
        let mut title = StringLit { value: String::new(), span };
        let mut stmts = vec![];
        for c in p.into_inner() {
            match c.as_rule() {
                Rule::kw_show | Rule::show_open => {}
                Rule::string => title = self.string(c),
                _ => stmts.push(self.stmt(c)),
            }
        }
        ShowDef { title, stmts, span }
    }

    /// The children of a statement with its keyword pairs dropped.
    fn operands<'i>(p: P<'i>) -> impl Iterator<Item = P<'i>> {
        p.into_inner().filter(|c| !is_keyword(c.as_rule()))
    }

    fn stmt(&self, p: P<'_>) -> Stmt {
        let span = self.span(&p);
        let error = Expr { kind: ExprKind::Error, span };
        match p.as_rule() {
            Rule::fleet_stmt => {
                // The `×` between the count and the vehicle is only syntax.
                let mut it = Self::operands(p).filter(|c| c.as_rule() != Rule::fleet_times);
                let count = it.next().map_or_else(|| error.clone(), |c| self.expr(c));
                let vehicle = it.next().map(|v| self.path(&v)).unwrap_or_default();
                Stmt::Fleet { count, vehicle, span }
            }
            Rule::launch_stmt => {
                let layout = Self::operands(p).next().map_or(error, |c| self.expr(c));
                Stmt::Launch { layout, span }
            }
            Rule::land_stmt => Stmt::Land { layout: Self::operands(p).next().map(|c| self.expr(c)), span },
            Rule::park_stmt => {
                let layout = Self::operands(p).next().map_or(error, |c| self.expr(c));
                Stmt::Park { layout, span }
            }
            Rule::frames_stmt => {
                let rate = Self::operands(p).next().map_or(error, |c| self.expr(c));
                Stmt::Frames { rate, span }
            }
            Rule::viewpoint_stmt => {
                let mut name = None;
                let mut position = error;
                let mut weight = None;
                let mut fov = None;
                let mut share = None;
                let (mut eye, mut spacing, mut density) = (None, None, None);
                let mut area = false;
                // Where each clause was first given: a second one is an
                // error at it (the first is kept). `spacing` and `density`
                // say the same (one seat per spacing², or density seats per
                // m²): one of them.
                let (mut weight_at, mut fov_at): (Option<Span>, Option<Span>) = (None, None);
                let mut share_at: Option<Span> = None;
                let (mut eye_at, mut seats_at): (Option<Span>, Option<Span>) = (None, None);
                for c in Self::operands(p) {
                    let (clause, at, slot, help) = match c.as_rule() {
                        Rule::ident => {
                            name = Some(self.ident(&c));
                            continue;
                        }
                        Rule::vp_area => {
                            area = true;
                            if let Some(e) = Self::operands(c).next() {
                                position = self.expr(e);
                            }
                            continue;
                        }
                        Rule::vp_eye => (
                            "eye",
                            &mut eye_at,
                            &mut eye,
                            "an area has one eye height (the seats' eyes above the ground, 1.7 m unless given): keep one `eye` and remove the other",
                        ),
                        Rule::vp_spacing | Rule::vp_density => {
                            let (clause, slot) = if c.as_rule() == Rule::vp_spacing {
                                ("spacing", &mut spacing)
                            } else {
                                ("density", &mut density)
                            };
                            (
                                clause,
                                &mut seats_at,
                                slot,
                                "an area's seats are given once: by their spacing (`spacing 2 m`) or by their density (`density 0.25`, seats per m²); keep one and remove the other",
                            )
                        }
                        Rule::vp_weight => (
                            "weight",
                            &mut weight_at,
                            &mut weight,
                            "a viewpoint has one weight (ĉ, how much its 2-D view counts against the 3-D coverage): keep one `weight` and remove the other",
                        ),
                        Rule::vp_share => (
                            "share",
                            &mut share_at,
                            &mut share,
                            "a viewpoint has one share (its part of the audience, against the other viewpoints'): keep one `share` and remove the other",
                        ),
                        Rule::vp_fov => (
                            "fov",
                            &mut fov_at,
                            &mut fov,
                            "a viewpoint has one field of view (the angle its camera sees, 60° unless given): keep one `fov` and remove the other",
                        ),
                        _ => {
                            position = self.expr(c);
                            continue;
                        }
                    };
                    let here = self.span(&c);
                    if let Some(first) = *at {
                        self.errors.borrow_mut().push(ParseError::Repeated {
                            clause,
                            what: "viewpoint",
                            span: here,
                            first,
                            help: help.to_string(),
                        });
                        continue;
                    }
                    *at = Some(here);
                    *slot = Self::operands(c).next().map(|e| self.expr(e));
                }
                Stmt::Viewpoint(Viewpoint { name, position, weight, fov, span, area, eye, spacing, density, share })
            }
            Rule::music_stmt => {
                let mut path = StringLit { value: String::new(), span };
                let mut offset = None;
                for c in Self::operands(p) {
                    match c.as_rule() {
                        Rule::string => path = self.string(c),
                        _ => offset = Self::operands(c).next().map(|e| self.expr(e)),
                    }
                }
                Stmt::Music(Music { path, offset, span })
            }
            Rule::tempo_stmt | Rule::beats_stmt => Stmt::Tempo(self.tempo(p)),
            Rule::let_stmt => Stmt::Let(self.let_stmt(p)),
            Rule::keyframe => Stmt::Keyframe(self.keyframe(p)),
            _ => {
                let mut it = p.into_inner();
                let name = it.next().map_or_else(|| self.missing(span), |n| self.ident(&n));
                let props = it.next().map_or(PropBlock { props: vec![], span }, |b| self.prop_block(b));
                Stmt::Settings { name, props, span }
            }
        }
    }

    fn tempo(&self, p: P<'_>) -> Tempo {
        let span = self.span(&p);
        let list = p.as_rule() == Rule::beats_stmt;
        let mut value = Expr { kind: ExprKind::Error, span };
        let mut meter: Option<Meter> = None;
        let mut downbeat: Option<Expr> = None;
        let mut downbeat_at: Option<Span> = None;
        for c in Self::operands(p) {
            let here = self.span(&c);
            match c.as_rule() {
                Rule::tempo_meter => {
                    if let Some(first) = meter.as_ref().map(|m| m.clause) {
                        self.errors.borrow_mut().push(ParseError::Repeated {
                            clause: "meter",
                            what: "tempo",
                            span: here,
                            first,
                            help: "a tempo has one meter: keep one `meter` and remove the other".to_string(),
                        });
                        continue;
                    }
                    if let Some(sig) = Self::operands(c).next() {
                        let sig_span = self.span(&sig);
                        let text = sig.as_str();
                        let (b, u) = text.split_once('/').unwrap_or((text, ""));
                        meter = Some(Meter {
                            beats: b.trim().to_string(),
                            unit: u.trim().to_string(),
                            span: sig_span,
                            clause: here,
                        });
                    }
                }
                Rule::tempo_downbeat => {
                    if let Some(first) = downbeat_at {
                        self.errors.borrow_mut().push(ParseError::Repeated {
                            clause: "downbeat",
                            what: "tempo",
                            span: here,
                            first,
                            help: "a tempo has one first downbeat: keep one `downbeat` and remove the other"
                                .to_string(),
                        });
                        continue;
                    }
                    downbeat_at = Some(here);
                    downbeat = Self::operands(c).next().map(|e| self.expr(e));
                }
                _ => value = self.expr(c),
            }
        }
        let beats = if list { Beats::List(value) } else { Beats::Tempo { rate: value, downbeat } };
        Tempo { beats, meter, span }
    }

    fn keyframe(&self, p: P<'_>) -> Keyframe {
        let span = self.span(&p);
        let mut anchor = TimeAnchor::At;
        let mut time = Expr { kind: ExprKind::Error, span };
        let mut head = span;
        let mut musical = None;
        let mut name = None;
        let mut options = vec![];
        let mut placements = vec![];
        for c in p.into_inner() {
            match c.as_rule() {
                Rule::keyframe_at => {
                    head = self.span(&c);
                    for x in c.into_inner() {
                        match x.as_rule() {
                            Rule::kw_after => anchor = TimeAnchor::After,
                            Rule::kw_at => {}
                            Rule::musical => {
                                let unit = match x.clone().into_inner().next().map(|k| k.as_rule()) {
                                    Some(Rule::kw_bar) => MusicalUnit::Bar,
                                    _ => MusicalUnit::Beat,
                                };
                                musical = Some((unit, self.span(&x)));
                            }
                            _ => time = self.expr(x),
                        }
                    }
                }
                Rule::string => name = Some(self.string(c)),
                Rule::kf_option => {
                    if let Some(o) = c.into_inner().next() {
                        options.push(self.kf_option(o));
                    }
                }
                Rule::placement => placements.push(self.placement(c)),
                _ => {}
            }
        }
        Keyframe { anchor, time, musical, name, options, placements, head, span }
    }

    fn kf_option(&self, p: P<'_>) -> KeyframeOption {
        let span = self.span(&p);
        let rule = p.as_rule();
        let arg = Self::operands(p).next();
        let error = Expr { kind: ExprKind::Error, span };
        match rule {
            Rule::kf_ease => KeyframeOption::Ease(arg.map_or_else(|| self.missing(span), |a| self.ident(&a)), span),
            Rule::kf_hold => KeyframeOption::Hold(arg.map_or(error, |a| self.expr(a)), span),
            Rule::kf_using => KeyframeOption::Using(arg.map_or(error, |a| self.expr(a)), span),
            Rule::kf_spare => KeyframeOption::Spare(arg.map_or_else(|| self.missing(span), |a| self.ident(&a)), span),
            _ => KeyframeOption::Dark(span),
        }
    }

    fn placement(&self, p: P<'_>) -> Placement {
        let span = self.span(&p);
        let mut label = None;
        let mut expr = Expr { kind: ExprKind::Error, span };
        for c in p.into_inner() {
            match c.as_rule() {
                Rule::ident => label = Some(self.ident(&c)),
                _ => expr = self.expr(c),
            }
        }
        Placement { label, expr, span }
    }

    /// Reports the expression depth limit (once per file) and gives the
    /// node that replaces the too deep tree.
    fn too_deep(&self, span: Span) -> Expr {
        if !self.too_deep.replace(true) {
            self.errors.borrow_mut().push(ParseError::ExprTooDeep { limit: MAX_EXPR_DEPTH, span });
        }
        Expr { kind: ExprKind::Error, span }
    }

    /// An `expr` or `unary` pair, through the Pratt parser. Every tree it
    /// returns is at most `MAX_EXPR_DEPTH` deep, brackets included, so that
    /// the stages after the parser may recurse over it.
    fn expr(&self, p: P<'_>) -> Expr {
        let span = self.span(&p);
        // Prefix operators and the right-associative `^` recurse in the
        // Pratt parser until the next operator of lower precedence (any
        // other infix): bound such a run before parsing, not after.
        let mut run = 0usize;
        for c in p.clone().into_inner() {
            match c.as_rule() {
                Rule::neg | Rule::not_op | Rule::pow => {
                    run += 1;
                    if run > MAX_EXPR_DEPTH {
                        return self.too_deep(span);
                    }
                }
                Rule::range_op
                | Rule::or_op
                | Rule::and_op
                | Rule::le
                | Rule::ge
                | Rule::eq
                | Rule::ne
                | Rule::lt
                | Rule::gt
                | Rule::add
                | Rule::sub
                | Rule::mul
                | Rule::div => run = 0,
                _ => {}
            }
        }
        let depth_error = |span: Span| (self.too_deep(span), 0);
        let (e, d) = self
            .pratt
            .map_primary(|x| {
                let outer = self.depth.replace(0);
                let e = self.primary(x);
                let d = self.depth.replace(outer) + 1;
                if d as usize > MAX_EXPR_DEPTH {
                    return depth_error(e.span);
                }
                (e, d)
            })
            .map_prefix(|op, (rhs, d)| {
                let span = self.span(&op).to(rhs.span);
                if d as usize > MAX_EXPR_DEPTH {
                    return depth_error(span);
                }
                let o = if op.as_rule() == Rule::neg { UnOp::Neg } else { UnOp::Not };
                (Expr { kind: ExprKind::Unary(o, Box::new(rhs)), span }, d + 1)
            })
            .map_postfix(|(lhs, d), op| {
                let span = lhs.span.to(self.span(&op));
                if d as usize > MAX_EXPR_DEPTH {
                    return depth_error(span);
                }
                let kind = match op.as_rule() {
                    Rule::field => {
                        let id = op.into_inner().next().map_or_else(|| self.missing(span), |i| self.ident(&i));
                        ExprKind::Field(Box::new(lhs), id)
                    }
                    _ => {
                        let mspan = self.span(&op);
                        let m = self.modifier(op);
                        ExprKind::Modified(Box::new(lhs), m, mspan)
                    }
                };
                (Expr { kind, span }, d + 1)
            })
            .map_infix(|(lhs, dl), op, (rhs, dr)| {
                let span = lhs.span.to(rhs.span);
                let d = dl.max(dr) + 1;
                if d as usize > MAX_EXPR_DEPTH {
                    return depth_error(span);
                }
                let o = match op.as_rule() {
                    Rule::range_op => BinOp::Range,
                    Rule::or_op => BinOp::Or,
                    Rule::and_op => BinOp::And,
                    Rule::eq => BinOp::Eq,
                    Rule::ne => BinOp::Ne,
                    Rule::lt => BinOp::Lt,
                    Rule::le => BinOp::Le,
                    Rule::gt => BinOp::Gt,
                    Rule::ge => BinOp::Ge,
                    Rule::add => BinOp::Add,
                    Rule::sub => BinOp::Sub,
                    Rule::mul => BinOp::Mul,
                    Rule::div => BinOp::Div,
                    _ => BinOp::Pow,
                };
                (Expr { kind: ExprKind::Binary(o, Box::new(lhs), Box::new(rhs)), span }, d)
            })
            .parse(p.into_inner());
        self.depth.set(self.depth.get().max(d));
        e
    }

    fn modifier(&self, p: P<'_>) -> Modifier {
        let span = self.span(&p);
        let Some(m) = p.into_inner().next() else {
            return Modifier::LightsOff;
        };
        let rule = m.as_rule();
        let arg = Self::operands(m).next();
        let arg = Box::new(arg.map_or(Expr { kind: ExprKind::Error, span }, |a| self.expr(a)));
        match rule {
            Rule::mod_at => Modifier::At(arg),
            Rule::mod_colour => Modifier::Colour(arg),
            Rule::mod_rotate => Modifier::Rotate(arg),
            Rule::mod_scale => Modifier::Scale(arg),
            _ => Modifier::LightsOff,
        }
    }

    fn primary(&self, p: P<'_>) -> Expr {
        let span = self.span(&p);
        let kind = match p.as_rule() {
            Rule::quantity => return self.quantity(p),
            Rule::bool_lit => ExprKind::Bool(p.as_str() == "true"),
            Rule::inf_lit => ExprKind::Inf,
            Rule::string => ExprKind::Str(self.string(p).value),
            Rule::colour_lit => ExprKind::Colour(p.as_str().to_string()),
            Rule::path => ExprKind::Path(self.path(&p)),
            Rule::intrinsic => ExprKind::Intrinsic(self.intrinsic(&p)),
            Rule::call => {
                let mut it = p.into_inner();
                let callee = it.next().map_or(Expr { kind: ExprKind::Error, span }, |c| {
                    let cs = self.span(&c);
                    let k = if c.as_rule() == Rule::intrinsic {
                        ExprKind::Intrinsic(self.intrinsic(&c))
                    } else {
                        ExprKind::Path(self.path(&c))
                    };
                    Expr { kind: k, span: cs }
                });
                let args = it.next().map(|a| a.into_inner().map(|x| self.arg(x)).collect()).unwrap_or_default();
                ExprKind::Call { callee: Box::new(callee), args }
            }
            Rule::list => ExprKind::List(p.into_inner().map(|x| self.expr(x)).collect()),
            Rule::tuple => {
                let mut items = vec![];
                let mut commas = 0;
                for c in p.into_inner() {
                    if c.as_rule() == Rule::tuple_comma {
                        commas += 1;
                    } else {
                        items.push(self.expr(c));
                    }
                }
                if commas == 0 && items.len() == 1 {
                    ExprKind::Paren(Box::new(items.remove(0)))
                } else {
                    ExprKind::Tuple(items)
                }
            }
            Rule::if_expr => return self.if_expr(p, 0),
            Rule::for_expr => {
                let mut var = self.missing(span);
                let mut iter = Expr { kind: ExprKind::Error, span };
                let mut body = self.error_body(span);
                for c in Self::operands(p) {
                    match c.as_rule() {
                        Rule::ident => var = self.ident(&c),
                        Rule::body => body = self.body(c),
                        _ => iter = self.expr(c),
                    }
                }
                ExprKind::For { var, iter: Box::new(iter), body }
            }
            _ => ExprKind::Error,
        };
        Expr { kind, span }
    }

    fn intrinsic(&self, p: &P<'_>) -> Ident {
        let s = p.as_span();
        Ident { name: p.as_str()[1..].to_string(), span: self.file.span(s.start() + 1, s.end()) }
    }

    /// An `if`; `chain` counts the `else if`s before it, which nest.
    fn if_expr(&self, p: P<'_>, chain: usize) -> Expr {
        let span = self.span(&p);
        if chain > MAX_EXPR_DEPTH {
            return self.too_deep(span);
        }
        let mut cond = Expr { kind: ExprKind::Error, span };
        let mut bodies = vec![];
        for c in Self::operands(p) {
            match c.as_rule() {
                Rule::body => bodies.push(self.body(c)),
                Rule::if_expr => {
                    let e = self.if_expr(c, chain + 1);
                    let s = e.span;
                    bodies.push(Body { lets: vec![], value: Box::new(e), span: s });
                }
                _ => cond = self.expr(c),
            }
        }
        let mut it = bodies.into_iter();
        let then = it.next().unwrap_or_else(|| self.error_body(span));
        let otherwise = it.next().unwrap_or_else(|| self.error_body(span));
        // An `else if` is not parsed through `expr`: count its level here.
        self.depth.set(self.depth.get() + 1);
        Expr { kind: ExprKind::If { cond: Box::new(cond), then, otherwise }, span }
    }

    fn arg(&self, p: P<'_>) -> Arg {
        let span = self.span(&p);
        let mut name = None;
        let mut value = Expr { kind: ExprKind::Error, span };
        for c in p.into_inner() {
            match c.as_rule() {
                Rule::ident => name = Some(self.ident(&c)),
                _ => value = self.expr(c),
            }
        }
        Arg { name, value, span }
    }

    fn quantity(&self, p: P<'_>) -> Expr {
        let span = self.span(&p);
        let mut it = p.into_inner();
        let num = it.next();
        let text = num.as_ref().map_or("", Pair::as_str).to_string();
        let value: f64 = text.replace('_', "").parse().unwrap_or(f64::NAN);
        if !value.is_finite() {
            let s = num.as_ref().map_or(span, |n| self.span(n));
            self.errors.borrow_mut().push(ParseError::Number { text: text.clone(), span: s });
        }
        let unit = it.next().map(|u| (u.as_str().to_string(), self.span(&u)));
        Expr { kind: ExprKind::Quantity { value, text, unit }, span }
    }
}

/// Where a pair's text ends, without the white space and comments pest
/// skips before an optional or repeated part that then matches nothing
/// (`land` then a newline, `at 5 s` then a space): a node's span covers
/// exactly its text.
fn trimmed_end(text: &str, p: &P<'_>) -> usize {
    // The ends of the pair, its last child, that one's last child, ...;
    // a loop, not recursion: the chain is as deep as the tree (a long
    // `else if` chain), and this runs on the caller's stack.
    let mut ends = vec![p.as_span().end()];
    let mut node = p.clone();
    while let Some(last) = node.into_inner().last() {
        ends.push(last.as_span().end());
        node = last;
    }
    let mut trimmed = ends.pop().unwrap_or(0);
    while let Some(end) = ends.pop() {
        if !is_trivia(&text[trimmed..end]) {
            trimmed = end;
        }
    }
    trimmed
}

/// Whether `s` is only white space and comments.
fn is_trivia(mut s: &str) -> bool {
    loop {
        s = s.trim_start_matches([' ', '\t', '\r', '\n', '\u{FEFF}']);
        if let Some(rest) = s.strip_prefix("//") {
            s = rest.find('\n').map_or("", |i| &rest[i..]);
        } else if let Some(rest) = s.strip_prefix("/*") {
            match rest.find("*/") {
                Some(i) => s = &rest[i + 2..],
                None => return false,
            }
        } else {
            return s.is_empty();
        }
    }
}

fn is_keyword(r: Rule) -> bool {
    matches!(
        r,
        Rule::kw_import
            | Rule::kw_vehicle
            | Rule::kw_shape
            | Rule::kw_show
            | Rule::kw_let
            | Rule::kw_as
            | Rule::kw_at
            | Rule::kw_after
            | Rule::kw_for
            | Rule::kw_in
            | Rule::kw_if
            | Rule::kw_else
            | Rule::kw_and
            | Rule::kw_or
            | Rule::kw_not
            | Rule::kw_colour
            | Rule::kw_color
            | Rule::kw_rotate
            | Rule::kw_scale
            | Rule::kw_lights
            | Rule::kw_hold
            | Rule::kw_using
            | Rule::kw_ease
            | Rule::kw_dark
            | Rule::kw_spare
            | Rule::kw_weight
            | Rule::kw_fov
            | Rule::kw_fleet
            | Rule::kw_launch
            | Rule::kw_land
            | Rule::kw_frames
            | Rule::kw_viewpoint
            | Rule::kw_park
            | Rule::kw_music
            | Rule::kw_offset
            | Rule::kw_tempo
            | Rule::kw_beats
            | Rule::kw_meter
            | Rule::kw_downbeat
            | Rule::kw_bar
            | Rule::kw_beat
            | Rule::kw_area
            | Rule::kw_eye
            | Rule::kw_spacing
            | Rule::kw_density
            | Rule::kw_share
    )
}
