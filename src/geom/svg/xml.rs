//! The small tag and attribute scanner that reads an SVG document (not a
//! full XML parser), with entity decoding.

use super::SvgError;

/// An opening tag.
pub(super) struct Tag<'a> {
    pub(super) name: &'a str,
    attrs: Vec<(&'a str, String)>,
    pub(super) self_closing: bool,
    pub(super) line: usize,
}

impl Tag<'_> {
    pub(super) fn attr(&self, name: &str) -> Option<&str> {
        self.attrs.iter().find(|(n, _)| *n == name).map(|(_, v)| v.as_str())
    }
}

pub(super) enum Event<'a> {
    Open(Tag<'a>),
    Close { name: &'a str, line: usize },
}

/// A minimal XML scanner: tags, attributes, comments, CDATA, processing
/// instructions and a DOCTYPE (skipped); text is ignored.
pub(super) struct Scanner<'a> {
    pub(super) s: &'a str,
    pub(super) pos: usize,
    pub(super) line: usize,
}

fn find(hay: &[u8], from: usize, needle: &[u8]) -> Option<usize> {
    hay.get(from..)?.windows(needle.len()).position(|w| w == needle).map(|i| from + i)
}

pub(super) fn decode_entities(raw: &str) -> String {
    if !raw.contains('&') {
        return raw.to_owned();
    }
    let mut out = String::with_capacity(raw.len());
    let mut rest = raw;
    while let Some(i) = rest.find('&') {
        out.push_str(&rest[..i]);
        rest = &rest[i..];
        let decoded = rest.find(';').and_then(|j| {
            let name = &rest[1..j];
            let c = match name {
                "amp" => Some('&'),
                "lt" => Some('<'),
                "gt" => Some('>'),
                "quot" => Some('"'),
                "apos" => Some('\''),
                _ => {
                    let num = name.strip_prefix('#')?;
                    let code = match num.strip_prefix(['x', 'X']) {
                        Some(hex) => u32::from_str_radix(hex, 16).ok()?,
                        None => num.parse().ok()?,
                    };
                    char::from_u32(code)
                }
            };
            c.map(|c| (c, j))
        });
        match decoded {
            Some((c, j)) => {
                out.push(c);
                rest = &rest[j + 1..];
            }
            None => {
                // Unknown entity: kept as written; a number parse will fail.
                out.push('&');
                rest = &rest[1..];
            }
        }
    }
    out.push_str(rest);
    out
}

impl<'a> Scanner<'a> {
    fn bytes(&self) -> &'a [u8] {
        self.s.as_bytes()
    }

    fn advance_to(&mut self, to: usize) {
        let to = to.min(self.s.len());
        let skipped = self.bytes().get(self.pos..to).unwrap_or_default();
        self.line += skipped.iter().filter(|&&b| b == b'\n').count();
        self.pos = to;
    }

    pub(super) fn xml(&self, line: usize, message: impl Into<String>) -> SvgError {
        SvgError::Xml { line, message: message.into() }
    }

    /// Skips past `end`, starting at `from`; an error if it never comes.
    fn skip_past(&mut self, from: usize, end: &[u8], what: &str) -> Result<(), SvgError> {
        let line = self.line;
        match find(self.bytes(), from, end) {
            Some(i) => {
                self.advance_to(i + end.len());
                Ok(())
            }
            None => Err(self.xml(line, format!("{what} is never closed"))),
        }
    }

    pub(super) fn next(&mut self) -> Result<Option<Event<'a>>, SvgError> {
        loop {
            let b = self.bytes();
            let Some(lt) = find(b, self.pos, b"<") else {
                self.advance_to(b.len());
                return Ok(None);
            };
            self.advance_to(lt);
            let rest = b.get(lt..).unwrap_or_default();
            if rest.starts_with(b"<!--") {
                self.skip_past(lt + 4, b"-->", "a comment")?;
            } else if rest.starts_with(b"<![CDATA[") {
                self.skip_past(lt + 9, b"]]>", "a CDATA section")?;
            } else if rest.starts_with(b"<?") {
                self.skip_past(lt + 2, b"?>", "a processing instruction")?;
            } else if rest.starts_with(b"<!") {
                self.skip_doctype(lt)?;
            } else if rest.starts_with(b"</") {
                let line = self.line;
                let Some(gt) = find(b, lt, b">") else {
                    return Err(self.xml(line, "a closing tag is never finished"));
                };
                let name = self.s.get(lt + 2..gt).unwrap_or_default().trim();
                self.advance_to(gt + 1);
                return Ok(Some(Event::Close { name, line }));
            } else {
                return self.open_tag(lt).map(Some);
            }
        }
    }

    fn skip_doctype(&mut self, lt: usize) -> Result<(), SvgError> {
        let b = self.bytes();
        let line = self.line;
        let mut depth = 0usize;
        let mut quote: Option<u8> = None;
        let mut i = lt + 2;
        while let Some(&c) = b.get(i) {
            match (quote, c) {
                (Some(q), _) if c == q => quote = None,
                (Some(_), _) => {}
                (None, b'"' | b'\'') => quote = Some(c),
                (None, b'[') => depth += 1,
                (None, b']') => depth = depth.saturating_sub(1),
                (None, b'>') if depth == 0 => {
                    self.advance_to(i + 1);
                    return Ok(());
                }
                _ => {}
            }
            i += 1;
        }
        Err(self.xml(line, "a <!DOCTYPE ...> declaration is never closed"))
    }

    fn open_tag(&mut self, lt: usize) -> Result<Event<'a>, SvgError> {
        let b = self.bytes();
        let line = self.line;
        let is_name_end = |c: u8| c.is_ascii_whitespace() || c == b'/' || c == b'>';
        let mut i = lt + 1;
        while b.get(i).is_some_and(|&c| !is_name_end(c)) {
            i += 1;
        }
        let name = self.s.get(lt + 1..i).unwrap_or_default();
        if name.is_empty() || name.starts_with(|c: char| !(c.is_alphabetic() || c == '_' || c == ':')) {
            return Err(self.xml(line, "a '<' that does not start a tag (write &lt; in text)"));
        }
        let unclosed = |s: &Self| s.xml(line, format!("the tag <{name}> is never closed"));
        let mut attrs = Vec::new();
        loop {
            while b.get(i).is_some_and(u8::is_ascii_whitespace) {
                i += 1;
            }
            match b.get(i) {
                None => return Err(unclosed(self)),
                Some(b'>') => {
                    self.advance_to(i + 1);
                    return Ok(Event::Open(Tag { name, attrs, self_closing: false, line }));
                }
                Some(b'/') => {
                    if b.get(i + 1) != Some(&b'>') {
                        return Err(self.xml(line, format!("a stray '/' in the tag <{name}>")));
                    }
                    self.advance_to(i + 2);
                    return Ok(Event::Open(Tag { name, attrs, self_closing: true, line }));
                }
                Some(_) => {}
            }
            let a = i;
            while b.get(i).is_some_and(|&c| !(c.is_ascii_whitespace() || c == b'=' || c == b'>' || c == b'/')) {
                i += 1;
            }
            let attr = self.s.get(a..i).unwrap_or_default();
            while b.get(i).is_some_and(u8::is_ascii_whitespace) {
                i += 1;
            }
            if b.get(i) != Some(&b'=') {
                return Err(
                    self.xml(line, format!("the attribute '{attr}' of <{name}> has no value (write {attr}=\"...\")"))
                );
            }
            i += 1;
            while b.get(i).is_some_and(u8::is_ascii_whitespace) {
                i += 1;
            }
            let quote = match b.get(i) {
                Some(&q @ (b'"' | b'\'')) => q,
                None => return Err(unclosed(self)),
                Some(_) => {
                    return Err(self.xml(line, format!("the value of '{attr}' in <{name}> must be in quotes")));
                }
            };
            let Some(close) = find(b, i + 1, &[quote]) else {
                return Err(unclosed(self));
            };
            let value = decode_entities(self.s.get(i + 1..close).unwrap_or_default());
            if !attrs.iter().any(|(n, _)| *n == attr) {
                attrs.push((attr, value));
            }
            i = close + 1;
        }
    }
}
