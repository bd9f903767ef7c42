//! The built-in 5×7 bitmap font for `text("...")` shapes, and its layout
//! into lit-cell centres.
//!
//! The font covers printable ASCII (`' '` to `'~'`), in the classic 5×7
//! dot-matrix (LCD) style; the glyph table below is drawn for this compiler
//! as ASCII art, `#` for a lit cell. [`glyph`] gives a character's rows and
//! [`layout`] places a whole text, line by line.

use thiserror::Error;

/// Columns in a glyph cell.
pub const COLUMNS: usize = 5;

/// Rows in a glyph cell.
pub const ROWS: usize = 7;

/// Horizontal distance from one letter to the next, in cells.
pub const ADVANCE: f64 = 6.0;

/// Vertical distance from one line's baseline to the next, in cells.
pub const LINE_HEIGHT: f64 = 9.0;

/// A character the built-in font cannot draw.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
#[error(
    "the built-in font has no glyph for {ch:?} (character {} of the text); \
     it covers printable ASCII, from space to '~', and line breaks '\\n'",
    .index + 1
)]
pub struct UnsupportedChar {
    /// The character.
    pub ch: char,
    /// Its 0-based position in the text, counted in characters.
    pub index: usize,
}

/// A glyph's rows, top row first; in each row bit 4 is the leftmost column
/// and bit 0 the rightmost. `None` outside printable ASCII.
pub fn glyph(c: char) -> Option<&'static [u8; ROWS]> {
    let code = u32::from(c);
    if !(0x20..=0x7e).contains(&code) {
        return None;
    }
    GLYPHS.get((code - 0x20) as usize)
}

/// Centres of the lit cells of `text`, in cell units.
///
/// Cells have pitch 1; letters advance [`ADVANCE`] cells, lines
/// [`LINE_HEIGHT`] cells; `'\n'` starts a new line below. The origin is the
/// text's bottom-left: the last line's baseline is y = 0 and its first
/// letter's left edge is x = 0, with y pointing up. A glyph's bottom row sits
/// on the baseline, so its lowest centres are at y = 0.5.
///
/// Points come line by line from the top, letter by letter, then row by row
/// from the top and left to right. The first character without a glyph
/// (anything but printable ASCII and `'\n'`) is the error.
pub fn layout(text: &str) -> Result<Vec<[f64; 2]>, UnsupportedChar> {
    let mut glyph_lines: Vec<Vec<&'static [u8; ROWS]>> = vec![Vec::new()];
    for (index, ch) in text.chars().enumerate() {
        if ch == '\n' {
            glyph_lines.push(Vec::new());
            continue;
        }
        let g = glyph(ch).ok_or(UnsupportedChar { ch, index })?;
        if let Some(line) = glyph_lines.last_mut() {
            line.push(g);
        }
    }
    let mut out = Vec::new();
    let n_lines = glyph_lines.len();
    for (l, line) in glyph_lines.iter().enumerate() {
        let baseline = (n_lines - 1 - l) as f64 * LINE_HEIGHT;
        for (i, g) in line.iter().enumerate() {
            let left = i as f64 * ADVANCE;
            for (r, bits) in g.iter().enumerate() {
                let y = baseline + (ROWS - 1 - r) as f64 + 0.5;
                for c in 0..COLUMNS {
                    if bits & (1 << (COLUMNS - 1 - c)) != 0 {
                        out.push([left + c as f64 + 0.5, y]);
                    }
                }
            }
        }
    }
    Ok(out)
}

/// Reads one glyph's art: 35 cells of `#` (lit) or `.` (dark), row by row;
/// everything else is layout. Bad art fails the build, not a run.
const fn parse_glyph(art: &str) -> [u8; ROWS] {
    let b = art.as_bytes();
    let mut rows = [0u8; ROWS];
    let mut n = 0;
    let mut i = 0;
    while i < b.len() {
        let c = b[i];
        if c == b'#' || c == b'.' {
            assert!(n < COLUMNS * ROWS, "glyph art has more than 35 cells");
            if c == b'#' {
                rows[n / COLUMNS] |= 1 << (COLUMNS - 1 - n % COLUMNS);
            }
            n += 1;
        }
        i += 1;
    }
    assert!(n == COLUMNS * ROWS, "glyph art has fewer than 35 cells");
    rows
}

/// The glyphs of `' '..='~'`, parsed at compile time.
static GLYPHS: [[u8; ROWS]; 95] = {
    let mut out = [[0u8; ROWS]; 95];
    let mut i = 0;
    while i < 95 {
        out[i] = parse_glyph(ART[i]);
        i += 1;
    }
    out
};

/// The glyph art of `' '..='~'`, in order.
const ART: [&str; 95] = [
    // 0x20 space
    "
        .....
        .....
        .....
        .....
        .....
        .....
        .....
    ",
    // 0x21 !
    "
        ..#..
        ..#..
        ..#..
        ..#..
        ..#..
        .....
        ..#..
    ",
    // 0x22 "
    "
        .#.#.
        .#.#.
        .#.#.
        .....
        .....
        .....
        .....
    ",
    // 0x23 #
    "
        .#.#.
        .#.#.
        #####
        .#.#.
        #####
        .#.#.
        .#.#.
    ",
    // 0x24 $
    "
        ..#..
        .####
        #.#..
        .###.
        ..#.#
        ####.
        ..#..
    ",
    // 0x25 %
    "
        ##...
        ##..#
        ...#.
        ..#..
        .#...
        #..##
        ...##
    ",
    // 0x26 &
    "
        .##..
        #..#.
        #.#..
        .#...
        #.#.#
        #..#.
        .##.#
    ",
    // 0x27 apostrophe
    "
        .##..
        ..#..
        .#...
        .....
        .....
        .....
        .....
    ",
    // 0x28 (
    "
        ...#.
        ..#..
        .#...
        .#...
        .#...
        ..#..
        ...#.
    ",
    // 0x29 )
    "
        .#...
        ..#..
        ...#.
        ...#.
        ...#.
        ..#..
        .#...
    ",
    // 0x2a *
    "
        .....
        ..#..
        #.#.#
        .###.
        #.#.#
        ..#..
        .....
    ",
    // 0x2b +
    "
        .....
        ..#..
        ..#..
        #####
        ..#..
        ..#..
        .....
    ",
    // 0x2c ,
    "
        .....
        .....
        .....
        .....
        .##..
        ..#..
        .#...
    ",
    // 0x2d -
    "
        .....
        .....
        .....
        #####
        .....
        .....
        .....
    ",
    // 0x2e .
    "
        .....
        .....
        .....
        .....
        .....
        .##..
        .##..
    ",
    // 0x2f /
    "
        .....
        ....#
        ...#.
        ..#..
        .#...
        #....
        .....
    ",
    // 0x30 0
    "
        .###.
        #...#
        #..##
        #.#.#
        ##..#
        #...#
        .###.
    ",
    // 0x31 1
    "
        ..#..
        .##..
        ..#..
        ..#..
        ..#..
        ..#..
        .###.
    ",
    // 0x32 2
    "
        .###.
        #...#
        ....#
        ...#.
        ..#..
        .#...
        #####
    ",
    // 0x33 3
    "
        #####
        ...#.
        ..#..
        ...#.
        ....#
        #...#
        .###.
    ",
    // 0x34 4
    "
        ...#.
        ..##.
        .#.#.
        #..#.
        #####
        ...#.
        ...#.
    ",
    // 0x35 5
    "
        #####
        #....
        ####.
        ....#
        ....#
        #...#
        .###.
    ",
    // 0x36 6
    "
        ..##.
        .#...
        #....
        ####.
        #...#
        #...#
        .###.
    ",
    // 0x37 7
    "
        #####
        ....#
        ...#.
        ..#..
        .#...
        .#...
        .#...
    ",
    // 0x38 8
    "
        .###.
        #...#
        #...#
        .###.
        #...#
        #...#
        .###.
    ",
    // 0x39 9
    "
        .###.
        #...#
        #...#
        .####
        ....#
        ...#.
        .##..
    ",
    // 0x3a :
    "
        .....
        .##..
        .##..
        .....
        .##..
        .##..
        .....
    ",
    // 0x3b ;
    "
        .....
        .##..
        .##..
        .....
        .##..
        ..#..
        .#...
    ",
    // 0x3c <
    "
        ...#.
        ..#..
        .#...
        #....
        .#...
        ..#..
        ...#.
    ",
    // 0x3d =
    "
        .....
        .....
        #####
        .....
        #####
        .....
        .....
    ",
    // 0x3e >
    "
        .#...
        ..#..
        ...#.
        ....#
        ...#.
        ..#..
        .#...
    ",
    // 0x3f ?
    "
        .###.
        #...#
        ....#
        ...#.
        ..#..
        .....
        ..#..
    ",
    // 0x40 @
    "
        .###.
        #...#
        ....#
        .##.#
        #.#.#
        #.#.#
        .###.
    ",
    // 0x41 A
    "
        .###.
        #...#
        #...#
        #####
        #...#
        #...#
        #...#
    ",
    // 0x42 B
    "
        ####.
        #...#
        #...#
        ####.
        #...#
        #...#
        ####.
    ",
    // 0x43 C
    "
        .###.
        #...#
        #....
        #....
        #....
        #...#
        .###.
    ",
    // 0x44 D
    "
        ###..
        #..#.
        #...#
        #...#
        #...#
        #..#.
        ###..
    ",
    // 0x45 E
    "
        #####
        #....
        #....
        ####.
        #....
        #....
        #####
    ",
    // 0x46 F
    "
        #####
        #....
        #....
        ####.
        #....
        #....
        #....
    ",
    // 0x47 G
    "
        .###.
        #...#
        #....
        #.###
        #...#
        #...#
        .####
    ",
    // 0x48 H
    "
        #...#
        #...#
        #...#
        #####
        #...#
        #...#
        #...#
    ",
    // 0x49 I
    "
        .###.
        ..#..
        ..#..
        ..#..
        ..#..
        ..#..
        .###.
    ",
    // 0x4a J
    "
        ..###
        ...#.
        ...#.
        ...#.
        ...#.
        #..#.
        .##..
    ",
    // 0x4b K
    "
        #...#
        #..#.
        #.#..
        ##...
        #.#..
        #..#.
        #...#
    ",
    // 0x4c L
    "
        #....
        #....
        #....
        #....
        #....
        #....
        #####
    ",
    // 0x4d M
    "
        #...#
        ##.##
        #.#.#
        #.#.#
        #...#
        #...#
        #...#
    ",
    // 0x4e N
    "
        #...#
        #...#
        ##..#
        #.#.#
        #..##
        #...#
        #...#
    ",
    // 0x4f O
    "
        .###.
        #...#
        #...#
        #...#
        #...#
        #...#
        .###.
    ",
    // 0x50 P
    "
        ####.
        #...#
        #...#
        ####.
        #....
        #....
        #....
    ",
    // 0x51 Q
    "
        .###.
        #...#
        #...#
        #...#
        #.#.#
        #..#.
        .##.#
    ",
    // 0x52 R
    "
        ####.
        #...#
        #...#
        ####.
        #.#..
        #..#.
        #...#
    ",
    // 0x53 S
    "
        .####
        #....
        #....
        .###.
        ....#
        ....#
        ####.
    ",
    // 0x54 T
    "
        #####
        ..#..
        ..#..
        ..#..
        ..#..
        ..#..
        ..#..
    ",
    // 0x55 U
    "
        #...#
        #...#
        #...#
        #...#
        #...#
        #...#
        .###.
    ",
    // 0x56 V
    "
        #...#
        #...#
        #...#
        #...#
        #...#
        .#.#.
        ..#..
    ",
    // 0x57 W
    "
        #...#
        #...#
        #...#
        #.#.#
        #.#.#
        #.#.#
        .#.#.
    ",
    // 0x58 X
    "
        #...#
        #...#
        .#.#.
        ..#..
        .#.#.
        #...#
        #...#
    ",
    // 0x59 Y
    "
        #...#
        #...#
        #...#
        .#.#.
        ..#..
        ..#..
        ..#..
    ",
    // 0x5a Z
    "
        #####
        ....#
        ...#.
        ..#..
        .#...
        #....
        #####
    ",
    // 0x5b [
    "
        .###.
        .#...
        .#...
        .#...
        .#...
        .#...
        .###.
    ",
    // 0x5c backslash
    "
        .....
        #....
        .#...
        ..#..
        ...#.
        ....#
        .....
    ",
    // 0x5d ]
    "
        .###.
        ...#.
        ...#.
        ...#.
        ...#.
        ...#.
        .###.
    ",
    // 0x5e ^
    "
        ..#..
        .#.#.
        #...#
        .....
        .....
        .....
        .....
    ",
    // 0x5f _
    "
        .....
        .....
        .....
        .....
        .....
        .....
        #####
    ",
    // 0x60 `
    "
        .#...
        ..#..
        ...#.
        .....
        .....
        .....
        .....
    ",
    // 0x61 a
    "
        .....
        .....
        .###.
        ....#
        .####
        #...#
        .####
    ",
    // 0x62 b
    "
        #....
        #....
        #.##.
        ##..#
        #...#
        #...#
        ####.
    ",
    // 0x63 c
    "
        .....
        .....
        .###.
        #....
        #....
        #...#
        .###.
    ",
    // 0x64 d
    "
        ....#
        ....#
        .##.#
        #..##
        #...#
        #...#
        .####
    ",
    // 0x65 e
    "
        .....
        .....
        .###.
        #...#
        #####
        #....
        .###.
    ",
    // 0x66 f
    "
        ..##.
        .#..#
        .#...
        ###..
        .#...
        .#...
        .#...
    ",
    // 0x67 g
    "
        .....
        .####
        #...#
        #...#
        .####
        ....#
        .###.
    ",
    // 0x68 h
    "
        #....
        #....
        #.##.
        ##..#
        #...#
        #...#
        #...#
    ",
    // 0x69 i
    "
        ..#..
        .....
        .##..
        ..#..
        ..#..
        ..#..
        .###.
    ",
    // 0x6a j
    "
        ...#.
        .....
        ..##.
        ...#.
        ...#.
        #..#.
        .##..
    ",
    // 0x6b k
    "
        #....
        #....
        #..#.
        #.#..
        ##...
        #.#..
        #..#.
    ",
    // 0x6c l
    "
        .##..
        ..#..
        ..#..
        ..#..
        ..#..
        ..#..
        .###.
    ",
    // 0x6d m
    "
        .....
        .....
        ##.#.
        #.#.#
        #.#.#
        #...#
        #...#
    ",
    // 0x6e n
    "
        .....
        .....
        #.##.
        ##..#
        #...#
        #...#
        #...#
    ",
    // 0x6f o
    "
        .....
        .....
        .###.
        #...#
        #...#
        #...#
        .###.
    ",
    // 0x70 p
    "
        .....
        .....
        ####.
        #...#
        ####.
        #....
        #....
    ",
    // 0x71 q
    "
        .....
        .....
        .##.#
        #..##
        .####
        ....#
        ....#
    ",
    // 0x72 r
    "
        .....
        .....
        #.##.
        ##..#
        #....
        #....
        #....
    ",
    // 0x73 s
    "
        .....
        .....
        .###.
        #....
        .###.
        ....#
        ####.
    ",
    // 0x74 t
    "
        .#...
        .#...
        ###..
        .#...
        .#...
        .#..#
        ..##.
    ",
    // 0x75 u
    "
        .....
        .....
        #...#
        #...#
        #...#
        #..##
        .##.#
    ",
    // 0x76 v
    "
        .....
        .....
        #...#
        #...#
        #...#
        .#.#.
        ..#..
    ",
    // 0x77 w
    "
        .....
        .....
        #...#
        #...#
        #.#.#
        #.#.#
        .#.#.
    ",
    // 0x78 x
    "
        .....
        .....
        #...#
        .#.#.
        ..#..
        .#.#.
        #...#
    ",
    // 0x79 y
    "
        .....
        .....
        #...#
        #...#
        .####
        ....#
        .###.
    ",
    // 0x7a z
    "
        .....
        .....
        #####
        ...#.
        ..#..
        .#...
        #####
    ",
    // 0x7b {
    "
        ...#.
        ..#..
        ..#..
        .#...
        ..#..
        ..#..
        ...#.
    ",
    // 0x7c |
    "
        ..#..
        ..#..
        ..#..
        ..#..
        ..#..
        ..#..
        ..#..
    ",
    // 0x7d }
    "
        .#...
        ..#..
        ..#..
        ...#.
        ..#..
        ..#..
        .#...
    ",
    // 0x7e ~
    "
        .....
        .....
        .#...
        #.#.#
        ...#.
        .....
        .....
    ",
];

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;

    #[test]
    fn every_printable_ascii_char_has_a_distinct_glyph() {
        let mut seen = Vec::new();
        for c in ' '..='~' {
            let g = glyph(c).unwrap_or_else(|| panic!("no glyph for {c:?}"));
            assert!(g.iter().all(|&r| r < 32), "{c:?}");
            assert_eq!(g.iter().all(|&r| r == 0), c == ' ', "{c:?}");
            assert!(!seen.contains(g), "{c:?} looks like another glyph");
            seen.push(*g);
        }
        assert_eq!(glyph('\u{1f}'), None);
        assert_eq!(glyph('\u{7f}'), None);
        assert_eq!(glyph('é'), None);
        assert_eq!(glyph('\n'), None);
    }

    #[test]
    fn i_and_dash_look_right() {
        assert_eq!(glyph('I'), Some(&[0b01110, 0b00100, 0b00100, 0b00100, 0b00100, 0b00100, 0b01110]));
        assert_eq!(glyph('-'), Some(&[0, 0, 0, 0b11111, 0, 0, 0]));
        assert_eq!(glyph('H'), Some(&[0b10001, 0b10001, 0b10001, 0b11111, 0b10001, 0b10001, 0b10001]));
    }

    fn lit(c: char) -> usize {
        glyph(c).unwrap().iter().map(|r| r.count_ones() as usize).sum()
    }

    #[test]
    fn layout_positions() {
        let pts = layout("AB\nC").unwrap();
        assert_eq!(pts.len(), lit('A') + lit('B') + lit('C'));
        // 'A' on the upper line (baseline 9): top row .###. at y = 15.5.
        assert_eq!(&pts[..3], &[[1.5, 15.5], [2.5, 15.5], [3.5, 15.5]]);
        // Its bottom row #...# sits on the baseline.
        assert!(pts.contains(&[0.5, 9.5]) && pts.contains(&[4.5, 9.5]));
        // 'B' advances 6 cells: its left column is at x = 6.5.
        let b = &pts[lit('A')..lit('A') + lit('B')];
        assert_eq!(b[0], [6.5, 15.5]);
        assert!(b.iter().all(|p| p[0] >= 6.5 && p[0] <= 10.5 && p[1] >= 9.5));
        // 'C' on the last line, from the origin: bottom row .###. at y = 0.5.
        let c = &pts[lit('A') + lit('B')..];
        assert_eq!(c[0], [1.5, 6.5]);
        assert_eq!(&c[c.len() - 3..], &[[1.5, 0.5], [2.5, 0.5], [3.5, 0.5]]);
        assert!(c.iter().all(|p| p[0] < 5.0 && p[1] < 7.0));
    }

    #[test]
    fn layout_edge_cases() {
        assert_eq!(layout(""), Ok(vec![]));
        assert_eq!(layout("  \n "), Ok(vec![]));
        assert_eq!(layout("-"), Ok((0..5).map(|c| [c as f64 + 0.5, 3.5]).collect()));
        // A trailing newline adds an empty last line: the text moves up.
        assert_eq!(layout("-\n").unwrap()[0], [0.5, 12.5]);
        let e = layout("HI\tTHERE").unwrap_err();
        assert_eq!(e, UnsupportedChar { ch: '\t', index: 2 });
        assert!(e.to_string().contains("character 3"), "{e}");
        assert_eq!(layout("café").unwrap_err().ch, 'é');
        assert_eq!(layout("a\r\nb").unwrap_err().ch, '\r');
    }
}
