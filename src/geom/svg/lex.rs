//! The cursor over attribute text with SVG's number and separator rules,
//! and the error of path data at a character position.

use super::{P, SvgError};

/// A cursor over attribute text with SVG's number and separator rules.
pub(super) struct Lexer<'a> {
    pub(super) s: &'a [u8],
    pub(super) pos: usize,
}

impl<'a> Lexer<'a> {
    pub(super) fn new(s: &'a str) -> Self {
        Self { s: s.as_bytes(), pos: 0 }
    }

    pub(super) fn peek(&self) -> Option<u8> {
        self.s.get(self.pos).copied()
    }

    pub(super) fn skip_wsp(&mut self) {
        while matches!(self.peek(), Some(b' ' | b'\t' | b'\n' | b'\r' | b'\x0c')) {
            self.pos += 1;
        }
    }

    /// Whitespace with at most one comma in it.
    pub(super) fn skip_wsp_comma(&mut self) {
        self.skip_wsp();
        if self.peek() == Some(b',') {
            self.pos += 1;
            self.skip_wsp();
        }
    }

    pub(super) fn at_number(&self) -> bool {
        matches!(self.peek(), Some(b'0'..=b'9' | b'.' | b'+' | b'-'))
    }

    /// An SVG number at the cursor: `-1`, `.5`, `1e-3`, `5.`; `.5.5` is two
    /// numbers and `-1-2` too.
    pub(super) fn number(&mut self) -> Option<f64> {
        let s = self.s;
        let start = self.pos;
        let digit = |i: usize| s.get(i).is_some_and(u8::is_ascii_digit);
        let mut i = start;
        if matches!(s.get(i), Some(b'+' | b'-')) {
            i += 1;
        }
        let mut digits = 0;
        while digit(i) {
            i += 1;
            digits += 1;
        }
        if s.get(i) == Some(&b'.') {
            i += 1;
            while digit(i) {
                i += 1;
                digits += 1;
            }
        }
        if digits == 0 {
            return None;
        }
        if matches!(s.get(i), Some(b'e' | b'E')) {
            let mut j = i + 1;
            if matches!(s.get(j), Some(b'+' | b'-')) {
                j += 1;
            }
            if digit(j) {
                while digit(j) {
                    j += 1;
                }
                i = j;
            }
        }
        let v: f64 = std::str::from_utf8(s.get(start..i)?).ok()?.parse().ok()?;
        self.pos = i;
        Some(v)
    }
}

/// An error at a byte offset of path data, before it gets its position.
pub(super) struct PathErr {
    offset: usize,
    message: String,
}

impl PathErr {
    pub(super) fn into_error(self, d: &str) -> SvgError {
        let position = d.get(..self.offset).map_or(self.offset, |s| s.chars().count()) + 1;
        SvgError::PathData { position, message: self.message }
    }
}

pub(super) fn found(lx: &Lexer<'_>) -> String {
    match lx.peek() {
        None => "the end".into(),
        Some(_) => {
            let rest = String::from_utf8_lossy(lx.s.get(lx.pos..).unwrap_or_default());
            match rest.chars().next() {
                Some(c) => format!("'{c}'"),
                None => "the end".into(),
            }
        }
    }
}

impl Lexer<'_> {
    pub(super) fn err(&self, message: String) -> PathErr {
        PathErr { offset: self.pos, message }
    }

    /// A number after optional separators, for command `cmd`.
    pub(super) fn arg(&mut self, cmd: u8) -> Result<f64, PathErr> {
        self.skip_wsp_comma();
        match self.number() {
            Some(v) if v.is_finite() => Ok(v),
            Some(_) => Err(self.err("the number is too large".into())),
            None => Err(self.err(format!("expected a number for '{}', found {}", char::from(cmd), found(self)))),
        }
    }

    pub(super) fn pair(&mut self, cmd: u8) -> Result<P, PathErr> {
        Ok([self.arg(cmd)?, self.arg(cmd)?])
    }

    pub(super) fn flag(&mut self) -> Result<bool, PathErr> {
        self.skip_wsp_comma();
        match self.peek() {
            Some(b'0') => {
                self.pos += 1;
                Ok(false)
            }
            Some(b'1') => {
                self.pos += 1;
                Ok(true)
            }
            _ => Err(self.err(format!("expected an arc flag (0 or 1), found {}", found(self)))),
        }
    }
}
