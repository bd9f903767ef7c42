//! Skybrush's LED programs: a byte code of commands (set, fade, sleep, …)
//! with colours as one byte a channel and durations as unsigned varints in
//! frames of 1/50 s. [`encode`] writes a vehicle's light track; [`decode`]
//! reads any program back into the colour in force over time.

/// Frames per second of the byte code's time unit.
pub const FPS: f64 = 50.0;

/// A light program's commands.
mod op {
    pub const END: u8 = 0;
    pub const NOP: u8 = 1;
    pub const SLEEP: u8 = 2;
    pub const WAIT_UNTIL: u8 = 3;
    pub const SET_COLOR: u8 = 4;
    pub const SET_GRAY: u8 = 5;
    pub const SET_BLACK: u8 = 6;
    pub const SET_WHITE: u8 = 7;
    pub const FADE_TO_COLOR: u8 = 8;
    pub const FADE_TO_GRAY: u8 = 9;
    pub const FADE_TO_BLACK: u8 = 10;
    pub const FADE_TO_WHITE: u8 = 11;
    pub const LOOP_BEGIN: u8 = 12;
    pub const LOOP_END: u8 = 13;
    pub const SET_PYRO: u8 = 20;
    pub const SET_PYRO_ALL: u8 = 21;
}

/// Appends `v` as an unsigned LEB128 varint (7 bits a byte, low bits
/// first), the light program's integers and the preview's data.
pub(crate) fn varint(out: &mut Vec<u8>, mut v: u64) {
    loop {
        #[allow(clippy::cast_possible_truncation)]
        let b = (v & 0x7f) as u8;
        v >>= 7;
        if v == 0 {
            out.push(b);
            return;
        }
        out.push(b | 0x80);
    }
}

/// The frame (1/50 s) of time `t`, s.
fn frame(t: f64) -> u64 {
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let f = (t * FPS).round().max(0.0) as u64;
    f
}

/// The program for a light given at instants `times` (s, increasing) with
/// colours `colours`, fading linearly from each to the next (a colour held
/// is a sleep, not a fade). Durations are taken between rounded absolute
/// instants, so rounding never accumulates.
#[must_use]
pub fn encode(times: &[f64], colours: &[[u8; 3]]) -> Vec<u8> {
    let mut out = vec![];
    let n = times.len().min(colours.len());
    if n == 0 {
        out.push(op::END);
        return out;
    }
    out.push(op::SET_COLOR);
    out.extend_from_slice(&colours[0]);
    varint(&mut out, 0);
    // Where the program's clock is, in frames.
    let mut cursor = 0;
    for k in 1..n {
        if colours[k] == colours[k - 1] {
            continue;
        }
        let (start, end) = (frame(times[k - 1]), frame(times[k]));
        if start > cursor {
            out.push(op::SLEEP);
            varint(&mut out, start - cursor);
        }
        let d = end.saturating_sub(start.max(cursor));
        out.push(if d == 0 { op::SET_COLOR } else { op::FADE_TO_COLOR });
        out.extend_from_slice(&colours[k]);
        varint(&mut out, d);
        cursor = start.max(cursor) + d;
    }
    let last = frame(times[n - 1]);
    if last > cursor {
        out.push(op::SLEEP);
        varint(&mut out, last - cursor);
    }
    out.push(op::END);
    out
}

/// What went wrong reading a program.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum DecodeError {
    /// It ends in the middle of a command.
    Truncated(usize),
    /// A command code this reader does not know.
    Unknown(u8, usize),
}

/// A light program as the colour in force from each instant: (time in s,
/// colour at that time, whether it fades from the previous entry).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Decoded {
    /// (t, colour, faded-to): a fade runs from the previous entry's colour
    /// to this one, ending at t; a set takes effect at t.
    pub keys: Vec<(f64, [u8; 3], bool)>,
}

impl Decoded {
    /// The colour at time `t` (s).
    #[must_use]
    pub fn at(&self, t: f64) -> [u8; 3] {
        let mut prev = (0.0, [255u8, 255, 255]);
        for &(kt, c, fade) in &self.keys {
            if t < kt {
                if fade && kt > prev.0 {
                    let f = ((t - prev.0) / (kt - prev.0)).clamp(0.0, 1.0);
                    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
                    return std::array::from_fn(|i| {
                        (f64::from(prev.1[i]) + f * (f64::from(c[i]) - f64::from(prev.1[i]))).round() as u8
                    });
                }
                return prev.1;
            }
            prev = (kt, c);
        }
        prev.1
    }
}

/// Reads the bytes [`varint`] writes: one byte, or one varint (7 bits a
/// byte, low bits first); `None` when the bytes end first or a varint runs
/// past 64 bits. The light programs' decoder and the preview's share it.
pub(crate) struct Reader<'a> {
    bytes: &'a [u8],
    /// The next byte's offset.
    pub(crate) pos: usize,
}

impl<'a> Reader<'a> {
    /// A reader at the start of `bytes`.
    pub(crate) fn new(bytes: &'a [u8]) -> Self {
        Reader { bytes, pos: 0 }
    }

    /// The next byte.
    pub(crate) fn byte(&mut self) -> Option<u8> {
        let v = *self.bytes.get(self.pos)?;
        self.pos += 1;
        Some(v)
    }

    /// The next varint.
    pub(crate) fn varint(&mut self) -> Option<u64> {
        let mut v = 0u64;
        for shift in (0..64).step_by(7) {
            let b = self.byte()?;
            v |= u64::from(b & 0x7f) << shift;
            if b & 0x80 == 0 {
                return Some(v);
            }
        }
        None
    }
}

/// Reads a program. Loops are unrolled (a forever loop plays once); pyro
/// commands are skipped.
///
/// # Errors
/// A command cut short or a code not in the table.
pub fn decode(bytes: &[u8]) -> Result<Decoded, DecodeError> {
    struct R<'a>(Reader<'a>);
    impl R<'_> {
        fn byte(&mut self) -> Result<u8, DecodeError> {
            self.0.byte().ok_or(DecodeError::Truncated(self.0.pos))
        }
        fn varint(&mut self) -> Result<u64, DecodeError> {
            self.0.varint().ok_or(DecodeError::Truncated(self.0.pos))
        }
        fn rgb(&mut self) -> Result<[u8; 3], DecodeError> {
            Ok([self.byte()?, self.byte()?, self.byte()?])
        }
    }
    // The colour argument of a set or fade command, by its offset from
    // the colour variant: colour, gray, black, white.
    fn colour_of(kind: u8, r: &mut R<'_>) -> Result<[u8; 3], DecodeError> {
        Ok(match kind {
            0 => r.rgb()?,
            1 => {
                let g = r.byte()?;
                [g, g, g]
            }
            2 => [0, 0, 0],
            _ => [255, 255, 255],
        })
    }
    let mut r = R(Reader::new(bytes));
    let mut out = Decoded::default();
    let mut t: u64 = 0;
    // Loop stack: (start offset, iterations left).
    let mut loops: Vec<(usize, u32)> = vec![];
    #[allow(clippy::cast_precision_loss)]
    let secs = |f: u64| f as f64 / FPS;
    let mut steps = 0usize;
    while r.0.pos < bytes.len() {
        steps += 1;
        if steps > 10_000_000 {
            break;
        }
        let at = r.0.pos;
        let c = r.byte()?;
        match c {
            op::END => break,
            op::NOP => {}
            op::SLEEP => t += r.varint()?,
            op::WAIT_UNTIL => t = t.max(r.varint()?),
            op::SET_COLOR | op::SET_GRAY | op::SET_BLACK | op::SET_WHITE => {
                let col = colour_of(c - op::SET_COLOR, &mut r)?;
                let d = r.varint()?;
                out.keys.push((secs(t), col, false));
                t += d;
            }
            op::FADE_TO_COLOR | op::FADE_TO_GRAY | op::FADE_TO_BLACK | op::FADE_TO_WHITE => {
                let col = colour_of(c - op::FADE_TO_COLOR, &mut r)?;
                let d = r.varint()?;
                // The colour in force holds until the fade starts.
                if let Some(&(_, prev, _)) = out.keys.last() {
                    out.keys.push((secs(t), prev, false));
                }
                t += d;
                out.keys.push((secs(t), col, true));
            }
            op::LOOP_BEGIN => {
                let n = r.byte()?;
                loops.push((r.0.pos, if n == 0 { 1 } else { u32::from(n) }));
            }
            op::LOOP_END => {
                if let Some(top) = loops.last_mut() {
                    top.1 = top.1.saturating_sub(1);
                    if top.1 > 0 {
                        r.0.pos = top.0;
                    } else {
                        loops.pop();
                    }
                }
            }
            op::SET_PYRO | op::SET_PYRO_ALL => {
                let _ = r.byte()?;
            }
            other => return Err(DecodeError::Unknown(other, at)),
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn varints_are_seven_bits_a_byte_low_first() {
        let mut v = vec![];
        varint(&mut v, 300);
        assert_eq!(v, [0xac, 0x02]);
        let mut v = vec![];
        varint(&mut v, 5);
        assert_eq!(v, [5]);
    }

    #[test]
    fn a_track_round_trips_through_the_byte_code() {
        let times: Vec<f64> = (0..20).map(|k| f64::from(k) * 0.5).collect();
        let colours: Vec<[u8; 3]> = (0..20)
            .map(|k| match k {
                0..=3 => [0, 0, 0],
                4..=9 => [255, 136, 0],
                10..=12 => [0, 0, 255],
                _ => [0, 0, 0],
            })
            .collect();
        let d = decode(&encode(&times, &colours)).unwrap();
        for (k, &t) in times.iter().enumerate() {
            assert_eq!(d.at(t + 1e-6), colours[k], "at {t}");
        }
        // Half way through the fade from orange to blue (4.5 s → 5 s).
        assert_eq!(d.at(4.75), [128, 68, 128]);
    }
}
