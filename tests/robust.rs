//! Robustness of the front end (`showc::driver::compile_bytes`) and of the
//! passes behind it: whatever the bytes, it returns, without a panic or a
//! stack overflow, and what it says holds together (see `fuzz/src/lib.rs`, the body shared with the
//! cargo-fuzz target): every error has a code and a primary span inside a
//! file, and a text that compiles formats idempotently to a text that
//! compiles to the same IR.
//!
//! Property tests feed it random bytes, soups of the language's tokens,
//! random expressions in a valid show, and mutations of every show of
//! `shows/` and `stdlib/`; fixed cases cover the limits (file size,
//! nesting, long expressions, numbers out of range).
//!
//! Semantic mutants of the shipped shows go through lowering, the work
//! estimate and the passes in-process, and through the release binary's
//! `showc check --report`, each killed at a time limit, where exit 0 must
//! be proven by the report (see the book's "Robustness" chapter).
//!
//! Runs are deterministic: a fixed seed unless `PROPTEST_RNG_SEED` is set,
//! and `PROPTEST_CASES` scales every property (e.g. 10000 for a long local
//! run). No failure file is written.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use proptest::prelude::*;
use proptest::sample::Index;
use proptest::test_runner::{Config, RngSeed};
use showc::driver;

#[path = "../fuzz/src/lib.rs"]
mod fuzz_body;

/// A stack like the default test thread's: the library must not rely on the
/// CLI's large stack to survive deep input.
const STACK: usize = 2 * 1024 * 1024;

/// The most processor time one case's work may use (debug builds are
/// slower than release). Counted as [`check_mutant`] counts a check's: the
/// processor time the system says the work used (Linux; the clock
/// elsewhere), so that a loaded machine's waiting is not counted against
/// the show; the clock's time, ten times the budget, bounds the wait.
const CASE_BUDGET: Duration = Duration::from_secs(20);

fn config(cases: u32) -> Config {
    let base = Config::default();
    let scaled = std::env::var("PROPTEST_CASES").ok().and_then(|s| s.parse().ok()).unwrap_or(cases);
    Config {
        cases: scaled,
        rng_seed: if base.rng_seed == RngSeed::Random { RngSeed::Fixed(0x5eed_5b0c) } else { base.rng_seed },
        failure_persistence: None,
        max_shrink_time: 60_000,
        ..base
    }
}

/// Compiles `bytes` (as a file of `dir`) and checks every property.
fn run(name: &str, bytes: &[u8], dir: Option<PathBuf>) -> Result<driver::Compiled, String> {
    // Lowering and the checks below run on this thread alone (no pass
    // runs here), so this thread's processor time is the work's.
    let t = Instant::now();
    let cpu0 = thread_cpu_time();
    let c = driver::compile_bytes(name, bytes, dir.clone());
    fuzz_body::check_compiled(&c)?;
    if let Ok(text) = std::str::from_utf8(bytes) {
        let compiled = (!c.diags.has_errors()).then_some(&c);
        fuzz_body::check_fmt(text, compiled, dir)?;
    }
    let took = t.elapsed();
    let cpu = cpu0.and_then(|a| Some(thread_cpu_time()?.saturating_sub(a)));
    let over = match cpu {
        Some(cpu) => cpu > CASE_BUDGET || took > 10 * CASE_BUDGET,
        None => took > CASE_BUDGET,
    };
    if over {
        return Err(format!("{name}: took {took:?} ({cpu:?} of processor time)"));
    }
    Ok(c)
}

/// The case budget counts the work's processor time, not the clock's:
/// a thread that waits (as a case does on a loaded machine) uses almost
/// none, one that computes uses its time.
#[test]
fn the_case_budget_counts_processor_time() {
    let Some(a) = thread_cpu_time() else {
        eprintln!("skipped: no per-thread processor time on this system");
        return;
    };
    std::thread::sleep(Duration::from_millis(400));
    let b = thread_cpu_time().unwrap();
    assert!(b - a < Duration::from_millis(150), "waiting used {:?}", b - a);
    // Computing: the time advances (however loaded the machine, within
    // a minute of the clock), and never faster than the clock.
    let t = Instant::now();
    let mut x = 0u64;
    let mut c = b;
    while c - b < Duration::from_millis(300) && t.elapsed() < Duration::from_secs(60) {
        for _ in 0..100_000 {
            x = std::hint::black_box(x.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1));
        }
        c = thread_cpu_time().unwrap();
    }
    assert!(c - b >= Duration::from_millis(300), "computing for {:?} used {:?} ({x})", t.elapsed(), c - b);
    assert!(c - b <= t.elapsed() + Duration::from_millis(20), "{:?} in {:?}", c - b, t.elapsed());
}

/// Runs `f` on a thread with a [`STACK`]-sized stack.
fn on_small_stack<T: Send + 'static>(f: impl FnOnce() -> T + Send + 'static) -> T {
    std::thread::Builder::new().stack_size(STACK).spawn(f).unwrap().join().unwrap()
}

fn codes(c: &driver::Compiled) -> Vec<String> {
    c.diags.codes()
}

// ---------------------------------------------------------------- the corpus

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn collect_shows(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(rd) = std::fs::read_dir(dir) else { return };
    let mut entries: Vec<PathBuf> = rd.filter_map(|e| e.ok().map(|e| e.path())).collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            collect_shows(&p, out);
        } else if p.extension().is_some_and(|e| e == "show") {
            out.push(p);
        }
    }
}

/// A show of the repository: its name (relative), folder and text.
struct Seed {
    name: String,
    dir: PathBuf,
    text: String,
}

/// Every show of `shows/` and `stdlib/`, in a fixed order. Shows that take
/// long to compile (the scale records) are left to the corpus test: a
/// mutation case should cost milliseconds.
fn seeds() -> &'static [Seed] {
    static SEEDS: OnceLock<Vec<Seed>> = OnceLock::new();
    SEEDS.get_or_init(|| {
        let mut files = vec![];
        collect_shows(&root().join("shows"), &mut files);
        collect_shows(&root().join("stdlib"), &mut files);
        files
            .into_iter()
            .filter_map(|p| {
                let text = std::fs::read_to_string(&p).ok()?;
                let name = p.strip_prefix(root()).unwrap_or(&p).to_string_lossy().replace('\\', "/");
                let dir = p.parent()?.to_path_buf();
                let t = Instant::now();
                let _ = driver::compile_bytes(&name, text.as_bytes(), Some(dir.clone()));
                (t.elapsed() < Duration::from_millis(250)).then_some(Seed { name, dir, text })
            })
            .collect()
    })
}

// ---------------------------------------------------------------- tokens

/// The language's tokens, and a few near misses.
/// The language's tokens besides its keywords (`showc::syntax::KEYWORDS`),
/// and a few near misses.
const OTHER_TOKENS: &[&str] = &[
    "off",
    "site",
    "(",
    ")",
    "[",
    "]",
    "{",
    "}",
    ",",
    ":",
    "::",
    "=",
    "..",
    ".",
    "+",
    "-",
    "*",
    "×",
    "x",
    "/",
    "^",
    "<",
    "<=",
    ">",
    ">=",
    "==",
    "!=",
    "@",
    "#",
    "\"",
    "\"a\"",
    "\"\\u{41}\"",
    "\"\\q\"",
    "0",
    "1",
    "2.5",
    "1e3",
    ".5",
    "1_000",
    "1e400",
    "0.0",
    "3",
    "15",
    "m",
    "s",
    "m/s",
    "m/s²",
    "m/s^2",
    "deg",
    "°",
    "Hz",
    "%",
    "rad",
    "km",
    "kg",
    "ms",
    "min",
    "µs",
    "x",
    "y",
    "z",
    "ball",
    "sphere",
    "human",
    "box",
    "torus",
    "mesh",
    "text",
    "grid",
    "line",
    "circle",
    "rgb",
    "paper_quadrotor",
    "std",
    "std::shapes",
    "std::vehicles",
    "std::shapes::sphere",
    "std::vehicles::paper_quadrotor",
    "@sphere",
    "@box",
    "@point",
    "radius",
    "spacing",
    "height",
    "pose",
    "#ff8800",
    "#fff",
    "#zz",
    "// c\n",
    "/* c */",
    "/*",
    "*/",
    "\n",
    "é",
    "\u{FEFF}",
    "\0",
    "\t",
];

/// Every token: the keywords and the rest.
fn tokens() -> Vec<&'static str> {
    showc::syntax::KEYWORDS.iter().chain(OTHER_TOKENS).copied().collect()
}

/// Units that a mutation may put in place of another.
const UNITS: &[&str] = &[
    "m", "km", "cm", "mm", "s", "ms", "min", "h", "Hz", "kHz", "kg", "g", "N", "rad", "deg", "°", "m/s", "m/s²",
    "m/s^2", "deg/s", "km/h", "m^9", "s^-1", "furlong", "",
];

/// Splits a text into tokens, white space and comments included, so that
/// joining them gives the text back.
fn tokenize(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut chars = text.char_indices().peekable();
    while let Some(&(i, c)) = chars.peek() {
        let rest = &text[i..];
        let len = if rest.starts_with("//") {
            rest.find('\n').unwrap_or(rest.len())
        } else if rest.starts_with("/*") {
            rest.find("*/").map_or(rest.len(), |e| e + 2)
        } else if c == '"' {
            rest[1..].find('"').map_or(rest.len(), |e| e + 2)
        } else if c.is_whitespace() {
            rest.find(|x: char| !x.is_whitespace()).unwrap_or(rest.len())
        } else if c.is_ascii_digit() {
            rest.find(|x: char| !(x.is_ascii_alphanumeric() || x == '.' || x == '_')).unwrap_or(rest.len())
        } else if c.is_alphanumeric() || c == '_' || c == '@' || c == '#' {
            rest.char_indices()
                .skip(1)
                .find(|(_, x)| !(x.is_alphanumeric() || *x == '_'))
                .map_or(rest.len(), |(e, _)| e)
        } else if ["::", "..", "<=", ">=", "==", "!="].iter().any(|op| rest.starts_with(op)) {
            2
        } else {
            c.len_utf8()
        };
        out.push(rest[..len].to_string());
        while chars.peek().is_some_and(|&(j, _)| j < i + len) {
            chars.next();
        }
    }
    out
}

/// One change to a show's text.
#[derive(Debug, Clone)]
enum Mutation {
    DeleteToken(Index),
    DuplicateToken(Index),
    SwapTokens(Index, Index),
    InsertToken(Index, Index),
    CopyToken(Index, Index),
    FlipDigit(Index, u8),
    ChangeUnit(Index, Index),
    DeleteByte(Index),
    InsertByte(Index, u8),
    TruncateAt(Index),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        3 => any::<Index>().prop_map(Mutation::DeleteToken),
        2 => any::<Index>().prop_map(Mutation::DuplicateToken),
        2 => (any::<Index>(), any::<Index>()).prop_map(|(a, b)| Mutation::SwapTokens(a, b)),
        3 => (any::<Index>(), any::<Index>()).prop_map(|(a, b)| Mutation::InsertToken(a, b)),
        2 => (any::<Index>(), any::<Index>()).prop_map(|(a, b)| Mutation::CopyToken(a, b)),
        3 => (any::<Index>(), 0u8..10).prop_map(|(a, d)| Mutation::FlipDigit(a, d)),
        3 => (any::<Index>(), any::<Index>()).prop_map(|(a, b)| Mutation::ChangeUnit(a, b)),
        1 => any::<Index>().prop_map(Mutation::DeleteByte),
        1 => (any::<Index>(), any::<u8>()).prop_map(|(a, b)| Mutation::InsertByte(a, b)),
        1 => any::<Index>().prop_map(Mutation::TruncateAt),
    ]
}

/// Whether a token is a unit (a word right after a number and a space).
fn unit_positions(tokens: &[String]) -> Vec<usize> {
    (2..tokens.len())
        .filter(|&i| {
            tokens[i - 2].starts_with(|c: char| c.is_ascii_digit())
                && tokens[i - 1].chars().all(|c| c == ' ')
                && tokens[i].starts_with(|c: char| c.is_alphabetic() || c == '°' || c == '%')
        })
        .collect()
}

fn apply(text: &str, mutations: &[Mutation]) -> Vec<u8> {
    let mut tokens = tokenize(text);
    let mut bytes: Option<Vec<u8>> = None;
    for m in mutations {
        // Byte mutations may break UTF-8: after the first one, work on bytes.
        if let Some(b) = bytes.as_mut() {
            match m {
                Mutation::DeleteByte(i) if !b.is_empty() => {
                    b.remove(i.index(b.len()));
                }
                Mutation::InsertByte(i, x) => b.insert(i.index(b.len() + 1), *x),
                Mutation::TruncateAt(i) => b.truncate(i.index(b.len() + 1)),
                _ => {}
            }
            continue;
        }
        let n = tokens.len();
        match m {
            Mutation::DeleteToken(i) if n > 0 => {
                tokens.remove(i.index(n));
            }
            Mutation::DuplicateToken(i) if n > 0 => {
                let t = tokens[i.index(n)].clone();
                tokens.insert(i.index(n), t);
            }
            Mutation::SwapTokens(a, b) if n > 0 => tokens.swap(a.index(n), b.index(n)),
            Mutation::InsertToken(at, t) => {
                let all = self::tokens();
                tokens.insert(at.index(n + 1), all[t.index(all.len())].to_string());
            }
            Mutation::CopyToken(from, to) if n > 0 => {
                let t = tokens[from.index(n)].clone();
                tokens.insert(to.index(n + 1), t);
            }
            Mutation::FlipDigit(i, d) => {
                let digits: Vec<usize> =
                    (0..n).filter(|&k| tokens[k].starts_with(|c: char| c.is_ascii_digit())).collect();
                if !digits.is_empty() {
                    let k = digits[i.index(digits.len())];
                    let t = &tokens[k];
                    let places: Vec<usize> =
                        t.char_indices().filter(|(_, c)| c.is_ascii_digit()).map(|x| x.0).collect();
                    let p = places[i.index(places.len())];
                    let mut s = t.clone();
                    s.replace_range(p..=p, &d.to_string());
                    tokens[k] = s;
                }
            }
            Mutation::ChangeUnit(i, u) => {
                let units = unit_positions(&tokens);
                if !units.is_empty() {
                    let k = units[i.index(units.len())];
                    tokens[k] = UNITS[u.index(UNITS.len())].to_string();
                }
            }
            Mutation::DeleteByte(_) | Mutation::InsertByte(..) | Mutation::TruncateAt(_) => {
                let mut b = tokens.concat().into_bytes();
                match m {
                    Mutation::DeleteByte(i) if !b.is_empty() => {
                        b.remove(i.index(b.len()));
                    }
                    Mutation::InsertByte(i, x) => b.insert(i.index(b.len() + 1), *x),
                    Mutation::TruncateAt(i) => b.truncate(i.index(b.len() + 1)),
                    _ => {}
                }
                bytes = Some(b);
            }
            _ => {}
        }
    }
    bytes.unwrap_or_else(|| tokens.concat().into_bytes())
}

// ---------------------------------------------------------------- random expressions

/// Random expressions of the language, well formed (mostly not well typed).
fn expr() -> impl Strategy<Value = String> {
    let leaf = prop_oneof![
        (0u32..1000, prop::sample::select(UNITS)).prop_map(|(n, u)| format!("{n} {u}")),
        prop::sample::select(
            &["0", "1", "2.5", "1e308", "1e-308", "-0", "inf", "true", "false", "\"s\"", "#ff8800"][..]
        )
        .prop_map(str::to_string),
        prop::sample::select(&["x", "y", "ball", "sphere", "human", "red", "pi", "@sphere", "a.b"][..])
            .prop_map(str::to_string),
    ];
    leaf.prop_recursive(5, 48, 4, |inner| {
        let op =
            prop::sample::select(&["+", "-", "*", "/", "^", "..", "<", "<=", "==", "!=", ">", ">=", "and", "or"][..]);
        let callee = prop::sample::select(
            &["sphere", "box", "torus", "human", "grid", "rgb", "sin", "sqrt", "abs", "min", "max", "@sphere", "@box"]
                [..],
        );
        let name = prop::sample::select(&["radius", "size", "spacing", "width", "pose", "stride", "height"][..]);
        prop_oneof![
            (inner.clone(), op, inner.clone()).prop_map(|(a, o, b)| format!("{a} {o} {b}")),
            inner.clone().prop_map(|a| format!("-{a}")),
            inner.clone().prop_map(|a| format!("not {a}")),
            inner.clone().prop_map(|a| format!("({a})")),
            prop::collection::vec(inner.clone(), 0..4).prop_map(|v| format!("({})", v.join(", "))),
            prop::collection::vec(inner.clone(), 0..4).prop_map(|v| format!("[{}]", v.join(", "))),
            (callee, prop::collection::vec((prop::option::of(name), inner.clone()), 0..3)).prop_map(|(f, args)| {
                let args: Vec<String> =
                    args.into_iter().map(|(n, a)| n.map_or_else(|| a.clone(), |n| format!("{n}: {a}"))).collect();
                format!("{f}({})", args.join(", "))
            }),
            (inner.clone(), inner.clone(), inner.clone())
                .prop_map(|(c, a, b)| format!("if {c} {{ {a} }} else {{ {b} }}")),
            (inner.clone(), inner.clone()).prop_map(|(r, b)| format!("for x in {r} {{ {b} }}")),
            (inner.clone(), inner.clone()).prop_map(|(a, b)| format!("{a} at {b}")),
            (inner.clone(), inner.clone()).prop_map(|(a, b)| format!("{a} color {b}")),
            (inner.clone(), inner).prop_map(|(a, b)| format!("{a} rotate {b}")),
        ]
    })
}

/// A valid show with random expressions in its holes.
fn show_with(holes: &[String]) -> String {
    let h = |i: usize| holes.get(i).map_or("1 m", String::as_str);
    format!(
        "import std::vehicles::paper_quadrotor\nimport std::shapes::*\nimport std::colors::*\n\n\
         shape thing(r: length = 1 m) {{\n    let k = {}\n    sphere(radius: r)\n}}\n\n\
         let x = {}\nlet y = {}\n\n\
         show \"random\" {{\n    fleet 4 × paper_quadrotor\n    launch grid(spacing: 2 m) at (0 m, 0 m, 0 m)\n\
         \x20   frames 2 Hz\n    let ball = {}\n\n    at 0 s {{ {} }}\n    at {} {{ {} at (0 m, 0 m, 10 m) }}\n    land\n}}\n",
        h(0),
        h(1),
        h(2),
        h(3),
        h(4),
        h(5),
        h(6)
    )
}

// ---------------------------------------------------------------- properties

proptest! {
    #![proptest_config(config(300))]

    #[test]
    fn random_bytes(bytes in prop::collection::vec(any::<u8>(), 0..600)) {
        run("bytes.show", &bytes, None).map_err(TestCaseError::fail)?;
    }

    #[test]
    fn random_text(text in "\\PC{0,300}") {
        run("text.show", text.as_bytes(), None).map_err(TestCaseError::fail)?;
    }
}

proptest! {
    #![proptest_config(config(600))]

    #[test]
    fn token_soup(
        tokens in prop::collection::vec(prop::sample::select(tokens()), 0..120),
        seps in prop::collection::vec(prop::sample::select(&["", " ", " ", "\n"][..]), 120),
    ) {
        let text: String = tokens.iter().zip(&seps).map(|(t, s)| format!("{t}{s}")).collect();
        run("soup.show", text.as_bytes(), None).map_err(TestCaseError::fail)?;
    }

    #[test]
    fn token_soup_in_a_show(tokens in prop::collection::vec(prop::sample::select(tokens()), 0..30)) {
        let soup = tokens.join(" ");
        let text = show_with(&[soup.clone(), soup.clone(), soup.clone(), soup.clone(), soup.clone(), soup.clone(), soup]);
        run("soup.show", text.as_bytes(), None).map_err(TestCaseError::fail)?;
    }

    #[test]
    fn random_expressions(holes in prop::collection::vec(expr(), 7)) {
        let text = show_with(&holes);
        run("expr.show", text.as_bytes(), None).map_err(TestCaseError::fail)?;
    }
}

proptest! {
    #![proptest_config(config(1500))]

    #[test]
    fn mutated_shows(seed in any::<Index>(), mutations in prop::collection::vec(mutation(), 1..6)) {
        let seeds = seeds();
        prop_assume!(!seeds.is_empty());
        let s = &seeds[seed.index(seeds.len())];
        let bytes = apply(&s.text, &mutations);
        run(&s.name, &bytes, Some(s.dir.clone())).map_err(TestCaseError::fail)?;
    }
}

proptest! {
    #![proptest_config(config(600))]

    /// The passes after lowering take user input too (shapes, sizes,
    /// counts, weights): a mutated show that lowers goes through them, and
    /// they report or succeed, with finite goals, never a panic. Fleets and
    /// timelines are kept small so the cases stay fast.
    #[test]
    fn mutated_shows_through_the_passes(seed in any::<Index>(), mutations in prop::collection::vec(mutation(), 1..4)) {
        let seeds = seeds();
        prop_assume!(!seeds.is_empty());
        let s = &seeds[seed.index(seeds.len())];
        let bytes = apply(&s.text, &mutations);
        let mut c = run(&s.name, &bytes, Some(s.dir.clone())).map_err(TestCaseError::fail)?;
        let small = c.ir.as_ref().is_some_and(|ir| ir.fleet.count <= 60 && ir.timeline.frames.len() <= 120);
        if !small {
            // Most mutations do not lower: nothing reaches the passes.
            return Ok(());
        }
        let passes = driver::run_passes(&mut c, showc::stage::Stage::Spline);
        for code in c.diags.codes() {
            prop_assert!(code.starts_with("showc::"), "a diagnostic without a code: {code:?}");
        }
        if let Some(g) = &passes.goals {
            for f in &g.frames {
                prop_assert!(f.positions.iter().flatten().all(|x| x.is_finite()), "frame {}", f.frame);
            }
            // Goals give a plan, every position finite.
            let plan = passes.plan.as_ref();
            prop_assert!(plan.is_some(), "goals but no plan");
            for t in plan.map(|p| p.tracks.as_slice()).unwrap_or_default() {
                prop_assert!(t.positions.iter().flatten().all(|x| x.is_finite()));
            }
            // A plan gives splines, every control point finite.
            let splines = passes.splines.as_ref();
            prop_assert!(splines.is_some(), "a plan but no splines");
            for v in splines.map(|s| s.vehicles.as_slice()).unwrap_or_default() {
                prop_assert!(v.spline.control.iter().flatten().all(|x| x.is_finite()));
            }
        }
    }
}

// ---------------------------------------------------------------- fixed cases

#[test]
fn the_corpus_is_there_and_the_tokenizer_is_lossless() {
    let seeds = seeds();
    assert!(seeds.len() >= 7, "expected the paper's shows and the stdlib, found {}", seeds.len());
    for s in seeds {
        assert_eq!(tokenize(&s.text).concat(), s.text, "{}", s.name);
        run(&s.name, s.text.as_bytes(), Some(s.dir.clone())).unwrap();
    }
}

#[test]
fn the_fuzz_body_accepts_the_corpus_and_garbage() {
    for s in seeds() {
        fuzz_body::parse_lower_fmt(s.text.as_bytes()).unwrap();
    }
    for bytes in [&b""[..], b"\xff\xfe", b"show", b"((((", b"let x = 1 m +"] {
        fuzz_body::parse_lower_fmt(bytes).unwrap();
    }
}

#[test]
fn empty_and_blank_files() {
    for text in ["", " ", "\n", "\n\n\n", "\t \r\n  ", "\u{FEFF}", "// only a comment\n", "/* c */"] {
        let c = run("blank.show", text.as_bytes(), None).unwrap();
        // Neither a show nor a library: said so at the start of the file
        // (or, as before that rule, an empty library).
        let got = codes(&c);
        assert!(got.is_empty() || got == ["showc::show::missing"], "{text:?}: {got:?}");
    }
}

#[test]
fn nul_bytes() {
    for bytes in [&b"\0"[..], b"\0\0\0\0", b"let x = 1\0 m", b"show \"a\0b\" {}", b"// \0\n"] {
        let c = run("nul.show", bytes, None).unwrap();
        assert!(c.diags.has_errors(), "{bytes:?} is accepted");
    }
}

#[test]
fn invalid_utf8() {
    for bytes in [&b"\xff"[..], b"let x = \xc3", b"\xc3\x28", b"show \"\xed\xa0\x80\" {}", b"// \xfe\n"] {
        let c = run("bad.show", bytes, None).unwrap();
        assert_eq!(codes(&c), ["showc::parse::encoding"], "{bytes:?}");
    }
}

#[test]
fn a_50_mb_file_is_refused_quickly_without_parsing() {
    let line = "let x = 1 m + (2 m * 3) // a line of a large file\n";
    let text = line.repeat(50 * 1024 * 1024 / line.len() + 1);
    assert!(text.len() > 50 * 1024 * 1024);
    let t = Instant::now();
    let c = on_small_stack(move || driver::compile_bytes("big.show", text.as_bytes(), None));
    let took = t.elapsed();
    assert_eq!(codes(&c), ["showc::parse::too_large"]);
    fuzz_body::check_compiled(&c).unwrap();
    assert!(took < Duration::from_secs(2), "took {took:?}");
}

/// Deep and long inputs, each on a thread with a 2 MiB stack.
fn deep(name: &'static str, text: String) -> driver::Compiled {
    on_small_stack(move || {
        let t = Instant::now();
        let c = run(name, text.as_bytes(), None).unwrap();
        assert!(t.elapsed() < Duration::from_secs(10), "{name} took {:?}", t.elapsed());
        c
    })
}

#[test]
fn deep_nesting_of_brackets() {
    let n = 10_000;
    for (open, close) in [("(", ")"), ("[", "]"), ("{", "}")] {
        let c = deep("deep.show", format!("let x = {}1{}\n", open.repeat(n), close.repeat(n)));
        assert_eq!(codes(&c), ["showc::parse::too_deep"], "{open}");
        // Unclosed, and interleaved.
        let c = deep("deep.show", format!("let x = {}1\n", open.repeat(n)));
        assert!(c.diags.has_errors(), "{open}");
    }
    let c = deep("deep.show", format!("let x = {}1{}\n", "([{".repeat(n / 3), "}])".repeat(n / 3)));
    assert!(c.diags.has_errors());
}

#[test]
fn deep_prefix_operators() {
    let n = 10_000;
    for (prefix, operand) in [("-", "1 m"), ("- ", "1 m"), ("not ", "true"), ("-not ", "1")] {
        let c = deep("prefix.show", format!("let x = {}{operand}\n", prefix.repeat(n)));
        assert_eq!(codes(&c), ["showc::parse::too_deep"], "{prefix:?}");
    }
}

#[test]
fn long_flat_expressions() {
    let n = 100_000;
    let c = deep("long.show", format!("let x = 1{}\n", "+1".repeat(n)));
    assert_eq!(codes(&c), ["showc::parse::too_deep"]);
    // Every operator, shorter (each 100,000-term case costs about a second).
    for op in ["+", "-", "*", "/", "^", "..", "<", "==", "and", "or"] {
        let c = deep("long.show", format!("let x = 1{}\n", format!(" {op} 1").repeat(n / 10)));
        assert_eq!(codes(&c), ["showc::parse::too_deep"], "{op}");
    }
    // Regression: a chain of `^` (right-associative) overflowed the stack of
    // the Pratt parser before any depth check ran.
    let c = deep("pow.show", format!("let x = 2{}\n", "^2".repeat(n)));
    assert_eq!(codes(&c), ["showc::parse::too_deep"]);
    let c = deep("pow.show", format!("let x = 2{}\n", "^-2".repeat(n)));
    assert_eq!(codes(&c), ["showc::parse::too_deep"]);
    let c = deep("field.show", format!("let x = a{}\n", ".b".repeat(n)));
    assert_eq!(codes(&c), ["showc::parse::too_deep"]);
    let c = deep("list.show", format!("let x = [{}]\n", "1, ".repeat(n / 5)));
    fuzz_body::check_compiled(&c).unwrap();
}

#[test]
fn long_chains_of_else_if() {
    // Regression: each `else if` nests, without a bracket left open, and the
    // parser's tree builder overflowed its stack on a long chain.
    let c =
        deep("elseif.show", format!("let x = if true {{ 1 }}{} else {{ 2 }}\n", " else if true { 1 }".repeat(10_000)));
    assert_eq!(codes(&c), ["showc::parse::too_deep"]);
    // A chain of a normal length is fine.
    let c =
        deep("elseif.show", format!("let _x = if false {{ 1 }}{} else {{ 2 }}\n", " else if false { 1 }".repeat(50)));
    assert_eq!(codes(&c), Vec::<String>::new());
}

#[test]
fn deep_trees_through_brackets() {
    // Regression: brackets restarted the parser's depth count, so that 120
    // nested parentheses each holding a 250-term sum built a tree 30,000
    // deep, and the later stages overflowed their stack on it.
    let mut s = format!("1{}", " + 1".repeat(250));
    for _ in 0..120 {
        s = format!("({s}){}", " + 1".repeat(250));
    }
    let c = deep("nested.show", format!("let x = {s}\n"));
    assert_eq!(codes(&c), ["showc::parse::too_deep"]);
    let mut s = "1".to_string();
    for _ in 0..120 {
        s = format!("[{s}{}]", " ^ 1".repeat(200));
    }
    let c = deep("nested.show", format!("let x = {s}\n"));
    assert_eq!(codes(&c), ["showc::parse::too_deep"]);
    let mut s = "1".to_string();
    for _ in 0..100 {
        s = format!("if true {{ {s} }} else {{ {} }}", "-".repeat(200) + "1");
    }
    let c = deep("nested.show", format!("let x = {s}\n"));
    assert_eq!(codes(&c), ["showc::parse::too_deep"]);
}

#[test]
fn numbers_out_of_range() {
    let c = run("n.show", b"let _x = 1e400\n", None).unwrap();
    assert_eq!(codes(&c), ["showc::parse::number"]);
    let c = run("n.show", b"let _x = 1e-400\n", None).unwrap();
    assert!(!c.diags.has_errors(), "{:?}", codes(&c));
    let c = run("n.show", b"let _x = 0/0\n", None).unwrap();
    assert!(c.diags.has_errors());
    for text in [
        "let _x = 1e308 * 10",
        "let _x = 1e308 m + 1e308 m",
        "let _x = -1e308 - 1e308",
        "let _x = 1 / 0",
        "let _x = 10 ^ 400",
        "let _x = inf - inf",
        "let _x = 0 * inf",
        "let _x = 99999999999999999999999999999999999999 m",
        "let _x = 1e400 m",
        "let _x = 1_e3",
        "let _x = 1e",
    ] {
        run("n.show", text.as_bytes(), None).unwrap();
    }
}

#[test]
fn numbers_in_a_show() {
    for (value, bad) in [
        ("1e400 s", true),
        ("(1e-400 s + 5 s)", false),
        ("5 s", false),
        ("0/0 * 1 s", true),
        ("1e300 s", true),
        ("inf * 1 s", true),
    ] {
        let text = show_with(&[
            "1 m".into(),
            "1 m".into(),
            "1 m".into(),
            "sphere(radius: 1 m)".into(),
            "ball".into(),
            value.into(),
            "ball".into(),
        ]);
        let c = run("n.show", text.as_bytes(), None).unwrap();
        assert_eq!(c.diags.has_errors(), bad, "{value}: {:?}", codes(&c));
    }
}

#[test]
fn a_unit_glued_to_a_name_formats_back_to_itself() {
    // Regression (found by `mutated_shows`): `2 show_drone` parsed as the
    // quantity `2 show` then a property `_drone`; `showc fmt` wrote
    // `2 show` on its own line, where `show` is the keyword, which does
    // not parse.
    for text in [
        "vehicle v {\n    max_descent 2 show_drone m/s\n}\n",
        "let _a = 2 m_x\n",
        "let _a = 2 m2\n",
        "let _a = 3 m/s_x\n",
    ] {
        run("unit.show", text.as_bytes(), None).unwrap();
    }
}

// ---------------------------------------------------------------- semantic mutations

/// Numbers a semantic mutation puts in place of a show's number: the
/// extremes of every range, and text that is no number.
const EXTREMES: &[&str] = &["0", "-1", "1e308", "4294967296", "nan", "1e-308", "-1e308", "65536"];

/// Units of different dimensions, for swapping one for another.
const SWAPPED_UNITS: &[&str] = &["m", "s", "Hz", "kg", "deg", "m/s", "m/s²", "N", "km"];

/// The shows semantic mutations start from: every show of `shows/` (not
/// the record-scale ones), with its folder.
fn show_seeds() -> Vec<&'static Seed> {
    seeds().iter().filter(|s| s.name.starts_with("shows/") && !s.name.starts_with("shows/scale/")).collect()
}

/// Mutant `i` of `text`: one or two semantic changes — a number set to an
/// extreme, a unit swapped for one of another dimension, a line (a
/// statement) duplicated or deleted — chosen by a generator seeded with
/// `i`, so that mutant `i` is the same on every run. A longer run reuses it
/// with more indices (`SHOWC_MUTANTS`).
pub fn semantic_mutant(text: &str, i: u64) -> String {
    let mut rng = showc::rng::Rng::new(i, 0x6d75_7461_6e74);
    let mut pick = |n: usize| -> usize {
        #[allow(clippy::cast_possible_truncation)]
        let k = (rng.next_u64() % (n.max(1) as u64)) as usize;
        k
    };
    let mut text = text.to_string();
    let changes = 1 + pick(2);
    for _ in 0..changes {
        let kind = pick(4);
        let mut tokens = tokenize(&text);
        match kind {
            0 | 1 if kind == 0 || unit_positions(&tokens).is_empty() => {
                let numbers: Vec<usize> =
                    (0..tokens.len()).filter(|&k| tokens[k].starts_with(|c: char| c.is_ascii_digit())).collect();
                if !numbers.is_empty() {
                    let k = numbers[pick(numbers.len())];
                    tokens[k] = EXTREMES[pick(EXTREMES.len())].to_string();
                }
                text = tokens.concat();
            }
            1 => {
                let units = unit_positions(&tokens);
                let k = units[pick(units.len())];
                let now = tokens[k].clone();
                let others: Vec<&str> = SWAPPED_UNITS.iter().copied().filter(|u| *u != now).collect();
                tokens[k] = others[pick(others.len())].to_string();
                text = tokens.concat();
            }
            _ => {
                // A statement: a line of the show's body with something on
                // it besides brackets and comments.
                let lines: Vec<&str> = text.lines().collect();
                let candidates: Vec<usize> = (0..lines.len())
                    .filter(|&k| {
                        let t = lines[k].trim();
                        !t.is_empty() && !t.starts_with("//") && t != "}" && t != "{"
                    })
                    .collect();
                if candidates.is_empty() {
                    continue;
                }
                let k = candidates[pick(candidates.len())];
                let mut out: Vec<&str> = lines.clone();
                if kind == 2 {
                    out.insert(k, lines[k]);
                } else {
                    out.remove(k);
                }
                text = out.join("\n");
                text.push('\n');
            }
        }
    }
    text
}

/// How far mutants got.
#[derive(Debug, Default)]
struct Reached {
    mutants: usize,
    lowered: usize,
    estimated: usize,
    sampled: usize,
    goals: usize,
    assign: usize,
    spline: usize,
    verify: usize,
    simulate: usize,
    panics: Vec<String>,
    /// Mutants whose passes ended without an error (what `showc check`
    /// exits 0 on) and every section present and passed: all of them.
    proven: usize,
    /// Those that ended without an error yet were not proven: none may.
    unchecked: Vec<String>,
    slowest: Duration,
    /// Which mutant took `slowest` (to replay it with `SHOWC_MUTANTS_FROM`).
    slowest_mutant: String,
}

/// Runs mutants `from..to` through lowering, the work estimate and, for
/// every `every`-th small one (≤ 50 vehicles, estimated under 1 GB and
/// 4,000 flight frames), all the passes; catches panics.
fn semantic_run(from: u64, to: u64, every: usize) -> Reached {
    let seeds = show_seeds();
    assert!(!seeds.is_empty(), "no shows to mutate");
    let mut r = Reached::default();
    let mut small = 0usize;
    for i in from..to {
        #[allow(clippy::cast_possible_truncation)]
        let s = seeds[(i as usize) % seeds.len()];
        let text = semantic_mutant(&s.text, i);
        r.mutants += 1;
        let name = s.name.clone();
        let dir = s.dir.clone();
        let lowered = std::panic::catch_unwind(|| driver::compile_bytes(&name, text.as_bytes(), Some(dir)));
        let mut c = match lowered {
            Ok(c) => c,
            Err(_) => {
                r.panics.push(format!("mutant {i} of {name} (lowering):\n{text}"));
                continue;
            }
        };
        let Some(ir) = c.ir.as_ref().filter(|_| !c.diags.has_errors()) else { continue };
        r.lowered += 1;
        let est = match std::panic::catch_unwind(|| showc::budget::estimate(ir)) {
            Ok(e) => e,
            Err(_) => {
                r.panics.push(format!("mutant {i} of {name} (estimate):\n{text}"));
                continue;
            }
        };
        r.estimated += 1;
        if !(est.vehicles <= 50 && est.memory_bytes < 1e9 && est.flight_frames < 4000.0) {
            continue;
        }
        small += 1;
        if small % every != 0 {
            continue;
        }
        r.sampled += 1;
        let t = Instant::now();
        let passes = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            driver::run_passes(&mut c, showc::stage::Stage::LAST)
        }));
        let took = t.elapsed();
        if took > r.slowest {
            r.slowest = took;
            r.slowest_mutant = format!("mutant {i} of {name}");
        }
        match passes {
            Ok(p) => {
                r.goals += usize::from(p.goals.is_some());
                r.assign += usize::from(p.plan.is_some());
                r.spline += usize::from(p.splines.is_some());
                r.verify += usize::from(p.verified.is_some());
                r.simulate += usize::from(p.simulated.is_some());
                // Exit 0 is a proof: no error means every stage ran, every
                // section is there, and each passed.
                if !c.diags.has_errors() {
                    let verified = p.verified.as_ref().is_some_and(|v| v.verification.passed());
                    let flown = p.simulated.as_ref().is_some_and(|o| {
                        showc::sim::passes(&o.nominal, &o.thresholds) && showc::sim::passes(&o.disturbed, &o.thresholds)
                    });
                    let sections = p.goals.is_some() && p.plan.is_some() && p.splines.is_some();
                    if c.stages.complete() && sections && verified && flown {
                        r.proven += 1;
                    } else {
                        r.unchecked.push(format!(
                            "mutant {i} of {name}: no error, yet stages {:?}, verified {verified}, flown {flown}:\n{text}",
                            c.stages
                        ));
                    }
                }
            }
            Err(_) => r.panics.push(format!("mutant {i} of {name} (passes):\n{text}")),
        }
    }
    r
}

/// Semantic mutants of every shipped show through lowering, the work
/// estimate and (a deterministic sample of the small ones) every pass: no
/// panic, and enough of them reach each stage that the property cannot
/// silently stop testing the passes. `SHOWC_MUTANTS` sets the count (and
/// `SHOWC_MUTANTS_FROM` the first index, to resume a long run).
#[test]
fn semantic_mutants_reach_the_passes_without_a_panic() {
    let count: u64 = std::env::var("SHOWC_MUTANTS").ok().and_then(|s| s.parse().ok()).unwrap_or(1200);
    let from: u64 = std::env::var("SHOWC_MUTANTS_FROM").ok().and_then(|s| s.parse().ok()).unwrap_or(0);
    let every: usize = std::env::var("SHOWC_MUTANTS_EVERY").ok().and_then(|s| s.parse().ok()).unwrap_or(4);
    let t = Instant::now();
    let r = semantic_run(from, from + count, every);
    eprintln!("semantic mutants {from}..{}: {r:?} in {:?}", from + count, t.elapsed());
    assert!(r.panics.is_empty(), "{} panics; the first:\n{}", r.panics.len(), r.panics[0]);
    assert!(r.unchecked.is_empty(), "{} unchecked passes; the first:\n{}", r.unchecked.len(), r.unchecked[0]);
    assert_eq!(r.mutants as u64, count);
    assert_eq!(r.estimated, r.lowered, "every lowered mutant is estimated: {r:?}");
    // Lower bounds, about two thirds of what the default run reaches (224
    // lowered; 50 through the passes: 50 goals, assign and spline, 48
    // verified, 47 simulated).
    if count == 1200 && from == 0 && every == 4 {
        assert!(r.lowered >= 150, "{r:?}");
        assert!(r.sampled >= 33, "{r:?}");
        assert!(r.goals >= 33 && r.assign >= 33 && r.spline >= 33, "{r:?}");
        assert!(r.verify >= 30 && r.simulate >= 30, "{r:?}");
        assert!(r.proven >= 20, "{r:?}");
    }
}

// ---------------------------------------------------------------- mutants through `showc check`

/// The stages `report.json` lists, in order.
const STAGE_NAMES: [&str; 9] =
    ["parse", "lower", "goals", "viewpoint", "assign", "spline", "verify", "simulate", "energy"];

/// How one mutant's `showc check` ended.
#[derive(Debug, Clone, PartialEq)]
enum Ending {
    /// Exit 0, and the report shows every stage run, every section present
    /// and passed.
    Proven,
    /// Exit 0 without that proof (none may be): what was missing.
    Unchecked(String),
    /// Exit 1: a show that cannot be flown.
    Fail,
    /// Exit 2: an input error.
    Input,
    /// Exit 101 (a panic) or a signal: none may be.
    Crash(String),
    /// Killed after the time limit; not a pass.
    TimedOut,
    /// Any other exit code (none may be).
    Other(i32),
}

/// One mutant through `showc check`.
#[derive(Debug, Clone)]
struct CheckedMutant {
    index: u64,
    seed: String,
    /// Whether the front end accepted it (lowered without errors).
    lowered: bool,
    ending: Ending,
    /// `report.json`'s `stages.run` (empty when there is no report).
    ran: Vec<String>,
    /// An exit 1 or 2 whose report holds no error diagnostic.
    unexplained: bool,
    /// The clock's time it took.
    took: Duration,
    /// The processor time it used (last seen while it ran, Linux only).
    cpu: Duration,
}

impl std::fmt::Display for CheckedMutant {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let ending = match &self.ending {
            Ending::Proven => "exit 0, proven".to_string(),
            Ending::Unchecked(why) => format!("exit 0, UNCHECKED ({why})"),
            Ending::Fail => "exit 1".to_string(),
            Ending::Input => "exit 2".to_string(),
            Ending::Crash(what) => format!("CRASH ({what})"),
            Ending::TimedOut => "TIMED OUT".to_string(),
            Ending::Other(code) => format!("exit {code} (outside the contract)"),
        };
        write!(
            f,
            "mutant {} of {}: {}, {ending}{}, stages run {}, {:.2} s, {:.2} s of processor time",
            self.index,
            self.seed,
            if self.lowered { "lowered" } else { "not lowered" },
            if self.unexplained { ", WITHOUT an error diagnostic" } else { "" },
            self.ran.len(),
            self.took.as_secs_f64(),
            self.cpu.as_secs_f64()
        )
    }
}

/// What exit 0 lacks in `report` (`None`: it is a proof — every stage ran,
/// nothing skipped, every section present, verification and both simulated
/// flights passed, no error diagnostic).
fn unproven(report: &serde_json::Value) -> Option<String> {
    let s = &report["stages"];
    let ran: Vec<&str> = s["run"].as_array().map(|a| a.iter().filter_map(|x| x.as_str()).collect()).unwrap_or_default();
    if ran != STAGE_NAMES {
        return Some(format!("stages run {ran:?}"));
    }
    if s["complete"] != true || s["skipped"].as_array().is_none_or(|a| !a.is_empty()) {
        return Some(format!("stages {s}"));
    }
    if report["understood"] != true || !report["show"].is_object() {
        return Some("the show is not understood".into());
    }
    for section in ["assignment", "trajectories", "verification", "simulation"] {
        if !report[section].is_object() {
            return Some(format!("no {section} section"));
        }
    }
    if report["verification"]["passed"] != true {
        return Some("verification not passed".into());
    }
    let sim = &report["simulation"];
    if sim["passed"] != true || sim["nominal"]["passed"] != true || sim["disturbed"]["passed"] != true {
        return Some("simulation not passed".into());
    }
    if errors_in(report) {
        return Some("an error diagnostic".into());
    }
    None
}

/// Whether `report` holds an error diagnostic.
fn errors_in(report: &serde_json::Value) -> bool {
    report["diagnostics"].as_array().is_some_and(|a| a.iter().any(|d| d["severity"] == "error"))
}

/// Copies the files of `from` into `to`, folders included.
fn copy_tree(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        let p = e.path();
        if p.is_dir() {
            copy_tree(&p, &to.join(e.file_name()));
        } else {
            std::fs::copy(&p, to.join(e.file_name())).unwrap();
        }
    }
}

/// Runs mutant `i` through the release binary's `showc check --report`
/// in `work` (a copy of `shows/`, so that the mutant, written beside its
/// seed's copy, resolves its files as the seed does), killing it after
/// `limit`.
fn check_mutant(i: u64, work: &Path, limit: Duration) -> CheckedMutant {
    let seeds = show_seeds();
    #[allow(clippy::cast_possible_truncation)]
    let s = seeds[(i as usize) % seeds.len()];
    let text = semantic_mutant(&s.text, i);
    let c = driver::compile_bytes(&s.name, text.as_bytes(), Some(s.dir.clone()));
    let lowered = c.ir.is_some() && !c.diags.has_errors();
    let folder = s.dir.strip_prefix(root()).unwrap();
    let file = folder.join(format!("mutant{i}.show"));
    std::fs::write(work.join(&file), &text).unwrap();
    let report = work.join("report.json");
    let _ = std::fs::remove_file(&report);
    let stderr = std::fs::File::create(work.join("stderr.txt")).unwrap();
    let t = Instant::now();
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_showc"))
        .env("SHOWC_CACHE", "off")
        .arg("check")
        .arg(&file)
        .arg("--report")
        .arg("report.json")
        .current_dir(work)
        .stdin(std::process::Stdio::null())
        .stdout(std::process::Stdio::null())
        .stderr(stderr)
        .spawn()
        .unwrap();
    let mut cpu = Duration::ZERO;
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break Some(status);
        }
        cpu = cpu_time(child.id()).unwrap_or(cpu);
        // The limit is on the processor time the check used where the
        // system says it (Linux), so that a loaded machine's waiting is not
        // counted against the show; the clock's time, ten times the limit,
        // bounds the wait.
        let over =
            if cfg!(target_os = "linux") { cpu > limit || t.elapsed() > 10 * limit } else { t.elapsed() > limit };
        if over {
            let _ = child.kill();
            let _ = child.wait();
            break None;
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let took = t.elapsed();
    let _ = std::fs::remove_file(work.join(&file));
    let json: serde_json::Value = std::fs::read_to_string(&report)
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .unwrap_or(serde_json::Value::Null);
    let ran: Vec<String> = json["stages"]["run"]
        .as_array()
        .map(|a| a.iter().filter_map(|x| x.as_str().map(str::to_string)).collect())
        .unwrap_or_default();
    let ending = match status {
        None => Ending::TimedOut,
        Some(status) => match status.code() {
            Some(0) => unproven(&json).map_or(Ending::Proven, Ending::Unchecked),
            Some(1) => Ending::Fail,
            Some(2) => Ending::Input,
            Some(101) => {
                let err = std::fs::read_to_string(work.join("stderr.txt")).unwrap_or_default();
                Ending::Crash(format!("exit 101: {}", err.lines().find(|l| l.contains("panicked")).unwrap_or("")))
            }
            Some(code) => Ending::Other(code),
            None => Ending::Crash(format!("{status}")),
        },
    };
    let unexplained = matches!(ending, Ending::Fail | Ending::Input) && !errors_in(&json);
    CheckedMutant { index: i, seed: s.name.clone(), lowered, ending, ran, unexplained, took, cpu }
}

/// The processor time (user and system, every thread) process `pid` has
/// used so far, from `/proc/PID/stat` (Linux; `None` elsewhere or once it
/// has ended).
fn cpu_time(pid: u32) -> Option<Duration> {
    stat_cpu_time(&format!("/proc/{pid}/stat"))
}

/// The processor time the calling thread has used so far (Linux; `None`
/// elsewhere), as [`cpu_time`] reads a process's.
fn thread_cpu_time() -> Option<Duration> {
    stat_cpu_time("/proc/thread-self/stat")
}

/// utime + stime of a `/proc/…/stat` file.
fn stat_cpu_time(path: &str) -> Option<Duration> {
    let stat = std::fs::read_to_string(path).ok()?;
    // After the command's name (in brackets, which may hold spaces), the
    // 12th and 13th fields are utime and stime, in clock ticks (100 a
    // second on Linux).
    let rest = &stat[stat.rfind(')')? + 1..];
    let fields: Vec<&str> = rest.split_whitespace().collect();
    let ticks: u64 = fields.get(11)?.parse::<u64>().ok()? + fields.get(12)?.parse::<u64>().ok()?;
    Some(Duration::from_millis(ticks * 10))
}

/// Mutants `indices` through `showc check`, on `workers` threads, each
/// killed after `limit`; each mutant's line goes to stderr as it ends.
fn check_run(indices: &[u64], workers: usize, limit: Duration) -> Vec<CheckedMutant> {
    let next = std::sync::atomic::AtomicUsize::new(0);
    let done = std::sync::Mutex::new(Vec::new());
    std::thread::scope(|scope| {
        for _ in 0..workers.max(1) {
            scope.spawn(|| {
                let work = tempfile::tempdir().unwrap();
                copy_tree(&root().join("shows"), &work.path().join("shows"));
                loop {
                    let k = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    let Some(&i) = indices.get(k) else { break };
                    let m = check_mutant(i, work.path(), limit);
                    eprintln!("{m}");
                    done.lock().unwrap().push(m);
                }
            });
        }
    });
    let mut done = done.into_inner().unwrap();
    done.sort_by_key(|m| m.index);
    done
}

/// The figures of a check run: over every mutant, and over those that
/// lowered.
#[derive(Debug, Default)]
#[allow(dead_code)] // read through Debug
struct CheckFigures {
    mutants: usize,
    lowered: usize,
    /// Of the lowered: exit 0 proven, exit 1, exit 2, timed out.
    proven: usize,
    exit_1: usize,
    exit_2: usize,
    timed_out: usize,
    /// Of those that did not lower: exit 2 (all of them should be).
    not_lowered_exit_2: usize,
    /// Of the lowered, how many had each stage run (report.json's `stages.run`).
    reached: Vec<(&'static str, usize)>,
    /// None may be: exit 0 unchecked, crashes, exits outside the
    /// contract, exits 1 or 2 without an error diagnostic.
    unchecked: usize,
    crashes: usize,
    other_exits: usize,
    unexplained: usize,
    /// The longest by the clock, and by processor time.
    slowest: Duration,
    slowest_mutant: String,
    most_cpu: Duration,
    most_cpu_mutant: String,
    /// The clock's time of them all (over the workers).
    total: Duration,
}

fn check_figures(run: &[CheckedMutant]) -> CheckFigures {
    let lowered: Vec<&CheckedMutant> = run.iter().filter(|m| m.lowered).collect();
    let count = |f: &dyn Fn(&CheckedMutant) -> bool| run.iter().filter(|m| f(m)).count();
    let slowest = run.iter().max_by_key(|m| m.took);
    let most_cpu = run.iter().max_by_key(|m| m.cpu);
    CheckFigures {
        mutants: run.len(),
        lowered: lowered.len(),
        proven: lowered.iter().filter(|m| m.ending == Ending::Proven).count(),
        exit_1: lowered.iter().filter(|m| m.ending == Ending::Fail).count(),
        exit_2: lowered.iter().filter(|m| m.ending == Ending::Input).count(),
        timed_out: count(&|m| m.ending == Ending::TimedOut),
        not_lowered_exit_2: count(&|m| !m.lowered && m.ending == Ending::Input),
        reached: STAGE_NAMES
            .iter()
            .map(|s| (*s, lowered.iter().filter(|m| m.ran.iter().any(|r| r == s)).count()))
            .collect(),
        unchecked: count(&|m| matches!(m.ending, Ending::Unchecked(_))),
        crashes: count(&|m| matches!(m.ending, Ending::Crash(_))),
        other_exits: count(&|m| matches!(m.ending, Ending::Other(_))),
        unexplained: count(&|m| m.unexplained),
        slowest: slowest.map_or(Duration::ZERO, |m| m.took),
        slowest_mutant: slowest.map(|m| format!("mutant {} of {}", m.index, m.seed)).unwrap_or_default(),
        most_cpu: most_cpu.map_or(Duration::ZERO, |m| m.cpu),
        most_cpu_mutant: most_cpu.map(|m| format!("mutant {} of {}", m.index, m.seed)).unwrap_or_default(),
        total: run.iter().map(|m| m.took).sum(),
    }
}

/// Asserts what no mutant may do: exit 0 unchecked, crash, exit outside
/// the contract, or exit 1 or 2 without saying why.
fn assert_no_broken_promise(run: &[CheckedMutant]) {
    let bad: Vec<String> = run
        .iter()
        .filter(|m| matches!(m.ending, Ending::Unchecked(_) | Ending::Crash(_) | Ending::Other(_)) || m.unexplained)
        .map(ToString::to_string)
        .collect();
    assert!(bad.is_empty(), "{} broken promises:\n{}", bad.len(), bad.join("\n"));
}

/// A mutant `showc check` finds not flyable (exit 1): table1_rhino without
/// its body, too small for its vehicles.
const EXIT_1_MUTANT: u64 = 469;

/// The smoke run's mutants.
/// (The mutants that lower and are then refused, exit 2, are refused by
/// the memory estimate against the machine's memory, so they are not of
/// known outcome on every machine.)
const SMOKE: [u64; 8] = [0, 1, 2, 3, 8, 9, 18, EXIT_1_MUTANT];

/// Semantic mutants through the release binary's `showc check --report`
/// (see the book's "Robustness" chapter): every exit 0 is proven by its
/// report, none crashes, each is killed after 20 s and counted as timed
/// out. The long run (`SHOWC_CHECK_MUTANTS`, from `SHOWC_CHECK_FROM`, on
/// `SHOWC_CHECK_WORKERS` threads, `fuzz/long_run.sh check`) also fails on a
/// timeout; without the variable, a smoke run of a few mutants keeps the
/// harness itself working in CI.
#[test]
fn semantic_mutants_through_check() {
    let env = |k: &str| std::env::var(k).ok().and_then(|s| s.parse::<u64>().ok());
    let limit = Duration::from_secs(env("SHOWC_CHECK_TIMEOUT").unwrap_or(20));
    let Some(count) = env("SHOWC_CHECK_MUTANTS") else {
        // The smoke run: mutants whose outcome the long run measured (four
        // not lowered, three proven in about a second each, one not
        // flyable).
        let run = check_run(&SMOKE, 2, limit);
        let f = check_figures(&run);
        eprintln!("check mutants {SMOKE:?}: {f:?}");
        assert_no_broken_promise(&run);
        assert_eq!(f.mutants, SMOKE.len());
        assert_eq!((f.lowered, f.not_lowered_exit_2), (4, 4), "{f:?}");
        assert_eq!((f.proven, f.exit_1, f.exit_2, f.timed_out), (3, 1, 0, 0), "{f:?}");
        assert_eq!(f.reached[7], ("simulate", 3), "{f:?}");
        return;
    };
    let from = env("SHOWC_CHECK_FROM").unwrap_or(0);
    #[allow(clippy::cast_possible_truncation)]
    let workers = env("SHOWC_CHECK_WORKERS").unwrap_or(2) as usize;
    let indices: Vec<u64> = (from..from + count).collect();
    let run = check_run(&indices, workers, limit);
    let f = check_figures(&run);
    eprintln!("check mutants {from}..{}: {f:?}", from + count);
    assert_no_broken_promise(&run);
    let timed_out: Vec<String> = run.iter().filter(|m| m.ending == Ending::TimedOut).map(ToString::to_string).collect();
    assert!(timed_out.is_empty(), "{} timed out:\n{}", timed_out.len(), timed_out.join("\n"));
}

#[test]
fn a_mutant_killed_at_its_time_limit_is_timed_out_not_a_pass() {
    // Mutant 8 (of the cube) is proven in under a second; given a
    // millisecond, it is killed.
    let run = check_run(&[8], 1, Duration::from_millis(1));
    assert_eq!(run[0].ending, Ending::TimedOut, "{}", run[0]);
    assert!(run[0].to_string().contains("TIMED OUT"), "{}", run[0]);
    assert_eq!(check_figures(&run).timed_out, 1);
}

#[test]
fn an_exit_0_without_every_section_passed_is_unchecked() {
    let proven = serde_json::json!({
        "stages": { "run": STAGE_NAMES, "skipped": [], "complete": true },
        "understood": true,
        "show": {},
        "assignment": {},
        "trajectories": {},
        "verification": { "passed": true },
        "simulation": { "passed": true, "nominal": { "passed": true }, "disturbed": { "passed": true } },
        "diagnostics": [{ "severity": "warning" }],
    });
    assert_eq!(unproven(&proven), None);
    // Seen on 7747d56: exit 0 with every pass section null.
    for (key, value) in [
        ("assignment", serde_json::Value::Null),
        ("trajectories", serde_json::Value::Null),
        ("verification", serde_json::json!({ "passed": false })),
        (
            "simulation",
            serde_json::json!({ "passed": true, "nominal": { "passed": true }, "disturbed": { "passed": false } }),
        ),
        ("stages", serde_json::json!({ "run": &STAGE_NAMES[..6], "skipped": [], "complete": false })),
        ("diagnostics", serde_json::json!([{ "severity": "error" }])),
    ] {
        let mut r = proven.clone();
        r[key] = value;
        assert!(unproven(&r).is_some(), "{key}");
    }
}

/// Writes mutant `SHOWC_MUTANT` (its seed's name on the first line) to
/// `SHOWC_MUTANT_OUT`, to replay it by hand: `SHOWC_MUTANT=121
/// SHOWC_MUTANT_OUT=m.show cargo test --release --test robust write_mutant
/// -- --ignored`, then `showc check` it from the seed's folder.
#[test]
#[ignore = "a tool for replaying one mutant"]
fn write_mutant() {
    let i: u64 = std::env::var("SHOWC_MUTANT").unwrap().parse().unwrap();
    let seeds = show_seeds();
    #[allow(clippy::cast_possible_truncation)]
    let s = seeds[(i as usize) % seeds.len()];
    let out = std::env::var("SHOWC_MUTANT_OUT").unwrap();
    std::fs::write(&out, format!("// mutant {i} of {}\n{}", s.name, semantic_mutant(&s.text, i))).unwrap();
}
