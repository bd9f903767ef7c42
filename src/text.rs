//! How numbers and hashes are written as text, the same way by every stage:
//! [`fmt_num`], a number as diagnostics print it, and [`sha256_hex`], the
//! SHA-256 of bytes as the IR, the manifest and the report give it; and
//! [`interned`], a name read back as a `&'static str`. A small
//! module of its own so that the passes need not reach into lowering for
//! them.

use sha2::{Digest, Sha256};

/// A number as diagnostics print it: short, no trailing zeros.
#[must_use]
pub fn fmt_num(x: f64) -> String {
    if x.is_nan() {
        return "NaN".into();
    }
    if x.is_infinite() {
        return if x > 0.0 { "infinity".into() } else { "-infinity".into() };
    }
    let r = (x * 1000.0).round() / 1000.0;
    if r.abs() >= 1e9 || (r != 0.0 && r.abs() < 1e-3) {
        return format!("{x:e}");
    }
    let s = format!("{r:.3}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".into() } else { s.to_string() }
}

/// SHA-256 of bytes, in hex.
#[must_use]
pub fn sha256_hex(bytes: &[u8]) -> String {
    let d = Sha256::digest(bytes);
    d.iter().map(|b| format!("{b:02x}")).collect()
}

/// `s` as a `&'static str` (a code, a check's or a timing's name read
/// back): each distinct one is kept once for the life of the process, so
/// reading entries again and again does not grow the memory.
#[must_use]
pub fn intern(s: &str) -> &'static str {
    static SEEN: std::sync::OnceLock<std::sync::Mutex<std::collections::HashSet<&'static str>>> =
        std::sync::OnceLock::new();
    let mut seen =
        SEEN.get_or_init(std::sync::Mutex::default).lock().unwrap_or_else(std::sync::PoisonError::into_inner);
    if let Some(&k) = seen.get(s) {
        return k;
    }
    let k: &'static str = Box::leak(s.to_owned().into_boxed_str());
    seen.insert(k);
    k
}

/// Reads a string a result holds as `&'static str`, through [`intern`].
///
/// # Errors
/// When the deserialiser's does.
pub fn interned<'de, D: serde::Deserializer<'de>>(d: D) -> Result<&'static str, D::Error> {
    let s = <String as serde::Deserialize>::deserialize(d)?;
    Ok(intern(&s))
}

/// A `&'static str` field a result holds, under a name serde does not take
/// for a borrowed string (it borrows fields written `&str` from the input,
/// which a cache entry cannot lend for ever): read with [`interned`].
pub type StaticStr = &'static str;

#[cfg(test)]
mod tests {
    use super::{fmt_num, sha256_hex};

    #[test]
    fn numbers_are_short_and_hashes_hex() {
        assert_eq!(fmt_num(2.5000), "2.5");
        assert_eq!(fmt_num(-0.0001), "0");
        assert_eq!(fmt_num(1.5e10), "1.5e10");
        assert_eq!(fmt_num(-0.0), "0");
        assert_eq!(fmt_num(f64::INFINITY), "infinity");
        assert_eq!(sha256_hex(b"").len(), 64);
        assert!(sha256_hex(b"").starts_with("e3b0c442"));
    }
}
