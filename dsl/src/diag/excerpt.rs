//! Diagnostics, rendering: the few source lines one diagnostic quotes, made safe for a
//! terminal, handed to codespan-reporting in place of the whole file.
//!
//! Three things make a diagnostic's cost and output independent of the file's size and
//! content:
//! - lines are found by binary search in a line-start table computed once per file
//!   ([`LineTable`]), never by a scan from the start;
//! - only the lines the labels touch are copied, and a line longer than [`MAX_SHOWN_CHARS`]
//!   is cut to a window around the labels (`…` marks the cut);
//! - every character that a terminal would act on or not show (controls such as ESC, BEL,
//!   NUL, form feed, DEL and the C1 range, and every zero-width character: combining marks,
//!   zero-width spaces, bidirectional overrides, a byte-order mark) is shown escaped in
//!   Rust's notation, `\u{1b}`, so that a file cannot retitle or clear the terminal and an
//!   offending invisible character gets a visible caret. Carets are computed from the
//!   escaped text, so they stay under what they point at; the `line:column` printed stays
//!   that of the file (characters from the line start), as an editor counts it.

use codespan_reporting::files::{Error as FilesError, Files};
use std::ops::Range;
use unicode_width::UnicodeWidthChar;

/// Longest source line shown whole, in characters; a longer one is cut around the labels.
pub const MAX_SHOWN_CHARS: usize = 160;

/// Byte offsets of every line start of a text (the first is 0).
#[derive(Clone, Debug)]
pub(crate) struct LineTable {
    starts: Vec<usize>,
    len: usize,
}

impl LineTable {
    pub(crate) fn new(text: &str) -> Self {
        let mut starts = vec![0];
        starts.extend(text.match_indices('\n').map(|(i, _)| i + 1));
        LineTable {
            starts,
            len: text.len(),
        }
    }

    /// Whether this table was made for a text of this length (the text is a public field).
    pub(crate) fn fits(&self, text: &str) -> bool {
        self.len == text.len()
    }

    /// 0-based line of a byte offset.
    pub(crate) fn line(&self, offset: usize) -> usize {
        self.starts
            .partition_point(|&s| s <= offset)
            .saturating_sub(1)
    }

    /// Byte range of a 0-based line, without its `\n`.
    pub(crate) fn range(&self, text: &str, line: usize) -> Range<usize> {
        let start = self.starts.get(line).copied().unwrap_or(text.len());
        let end = self
            .starts
            .get(line + 1)
            .map_or(text.len(), |&next| next - 1)
            .max(start);
        start..end
    }
}

/// How a character of the file is shown: itself, or escaped.
pub(crate) fn needs_escape(c: char, next: Option<char>) -> bool {
    match c {
        '\t' | '\n' => false,
        // A line ending `\r\n` is layout; a lone `\r` moves the cursor.
        '\r' => next != Some('\n'),
        _ => c.is_control() || c.width().is_none_or(|w| w == 0),
    }
}

/// `text` with every character that [`needs_escape`] written as `\u{…}`.
pub fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut it = text.chars().peekable();
    while let Some(c) = it.next() {
        if needs_escape(c, it.peek().copied()) {
            out.push_str(&format!("\\u{{{:x}}}", c as u32));
        } else {
            out.push(c);
        }
    }
    out
}

/// One quoted line: where it is in the file and how its shown text maps back.
struct ShownLine {
    number: usize,
    /// Byte range of the shown text in the excerpt.
    range: Range<usize>,
    /// For each shown character: its byte offset in the excerpt, the byte offset of the
    /// file's character it shows, and that character's column (1-based) in its line.
    map: Vec<(usize, usize, usize)>,
    /// The file offset just past the shown part (where a label past the window is clamped).
    file_end: usize,
}

/// The lines one diagnostic quotes, escaped and windowed, as a codespan file.
pub(crate) struct Excerpt<'a> {
    name: &'a str,
    text: String,
    lines: Vec<ShownLine>,
}

impl<'a> Excerpt<'a> {
    /// The excerpt that shows `spans` (byte ranges of `file`, on char boundaries).
    pub(crate) fn new(
        name: &'a str,
        file: &str,
        table: &LineTable,
        spans: &[Range<usize>],
    ) -> Self {
        // Lines to show: those where a label starts or ends, and a short label's lines between.
        let mut wanted: Vec<usize> = Vec::new();
        for s in spans {
            let (a, b) = (table.line(s.start), table.line(s.end));
            if b - a <= 8 {
                wanted.extend(a..=b);
            } else {
                wanted.extend([a, b]);
            }
        }
        wanted.sort_unstable();
        wanted.dedup();
        let mut text = String::new();
        let mut lines = Vec::new();
        for (k, &line) in wanted.iter().enumerate() {
            if k > 0 {
                text.push('\n');
            }
            let range = table.range(file, line);
            let src = &file[range.clone()];
            // The characters of the line, with their offsets and columns.
            let chars: Vec<(usize, char)> = src.char_indices().collect();
            let (from, to) = window(&chars, range.start, spans);
            let start = text.len();
            let mut map = Vec::with_capacity(to - from);
            if from > 0 {
                text.push('…');
            }
            for idx in from..to {
                let (off, c) = chars[idx];
                let next = chars.get(idx + 1).map(|&(_, n)| n);
                map.push((text.len(), range.start + off, idx + 1));
                if needs_escape(c, next) {
                    text.push_str(&format!("\\u{{{:x}}}", c as u32));
                } else {
                    text.push(c);
                }
            }
            let file_end = chars.get(to).map_or(range.end, |&(o, _)| range.start + o);
            let full_line = to == chars.len();
            // The end of the shown part maps to the end of the line (or of the window).
            map.push((text.len(), file_end, to + 1));
            if !full_line {
                text.push('…');
            }
            lines.push(ShownLine {
                number: line + 1,
                range: start..text.len(),
                map,
                file_end,
            });
        }
        Excerpt { name, text, lines }
    }

    /// Where a file offset is shown in the excerpt (clamped to the shown window).
    pub(crate) fn map(&self, table: &LineTable, offset: usize) -> usize {
        let number = table.line(offset) + 1;
        let i = self
            .lines
            .partition_point(|l| l.number <= number)
            .saturating_sub(1);
        let Some(line) = self.lines.get(i) else {
            return 0;
        };
        if line.number != number {
            // A line between the shown ones (a long label): its end is the nearest shown.
            return line.range.end;
        }
        let off = offset.min(line.file_end);
        match line.map.partition_point(|m| m.1 <= off) {
            0 => line.map.first().map_or(line.range.start, |m| m.0),
            k => line.map[k - 1].0,
        }
    }

    fn line_of(&self, byte: usize) -> usize {
        self.lines
            .partition_point(|l| l.range.start <= byte)
            .saturating_sub(1)
    }
}

/// The characters `from..to` of a line (of `chars`) to show: all of a short line, else a
/// window of [`MAX_SHOWN_CHARS`] that starts a little before the first label on the line.
fn window(chars: &[(usize, char)], line_start: usize, spans: &[Range<usize>]) -> (usize, usize) {
    if chars.len() <= MAX_SHOWN_CHARS {
        return (0, chars.len());
    }
    let line_end = line_start + chars.last().map_or(0, |&(o, c)| o + c.len_utf8());
    let first = spans
        .iter()
        .flat_map(|s| [s.start, s.end])
        .filter(|&o| o >= line_start && o <= line_end)
        .min()
        .unwrap_or(line_start);
    let at = chars.partition_point(|&(o, _)| line_start + o < first);
    let from = at.saturating_sub(MAX_SHOWN_CHARS / 4);
    let to = (from + MAX_SHOWN_CHARS).min(chars.len());
    (to.saturating_sub(MAX_SHOWN_CHARS), to)
}

impl<'a> Files<'a> for Excerpt<'a> {
    type FileId = ();
    type Name = &'a str;
    type Source = &'a str;

    fn name(&'a self, (): ()) -> Result<&'a str, FilesError> {
        Ok(self.name)
    }

    fn source(&'a self, (): ()) -> Result<&'a str, FilesError> {
        Ok(&self.text)
    }

    fn line_index(&'a self, (): (), byte_index: usize) -> Result<usize, FilesError> {
        Ok(self.line_of(byte_index))
    }

    fn line_number(&'a self, (): (), line_index: usize) -> Result<usize, FilesError> {
        // Past the last shown line (codespan asks for a following line): no such line.
        self.lines
            .get(line_index)
            .map(|l| l.number)
            .ok_or(FilesError::LineTooLarge {
                given: line_index,
                max: self.lines.len().saturating_sub(1),
            })
    }

    fn column_number(
        &'a self,
        (): (),
        line_index: usize,
        byte_index: usize,
    ) -> Result<usize, FilesError> {
        let Some(line) = self.lines.get(line_index) else {
            return Ok(1);
        };
        let k = line.map.partition_point(|m| m.0 <= byte_index);
        Ok(if k == 0 { 1 } else { line.map[k - 1].2 })
    }

    fn line_range(&'a self, (): (), line_index: usize) -> Result<Range<usize>, FilesError> {
        self.lines
            .get(line_index)
            .map(|l| l.range.clone())
            .ok_or(FilesError::LineTooLarge {
                given: line_index,
                max: self.lines.len().saturating_sub(1),
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn escapes_what_a_terminal_would_act_on() {
        assert_eq!(
            escape("a\u{1b}]0;t\u{7}\u{0}\u{c}\u{7f}\u{9b}e\u{301}\u{200b}\u{202e}é\tz\r\n"),
            "a\\u{1b}]0;t\\u{7}\\u{0}\\u{c}\\u{7f}\\u{9b}e\\u{301}\\u{200b}\\u{202e}é\tz\r\n"
        );
        assert_eq!(escape("x\ry"), "x\\u{d}y");
    }

    #[test]
    fn line_table_finds_lines_by_offset() {
        let t = "ab\ncd\n\nef";
        let lt = LineTable::new(t);
        assert_eq!(
            (0..t.len()).map(|o| lt.line(o)).collect::<Vec<_>>(),
            vec![0, 0, 0, 1, 1, 1, 2, 3, 3]
        );
        assert_eq!(lt.range(t, 1), 3..5);
        assert_eq!(lt.range(t, 2), 6..6);
        assert_eq!(lt.range(t, 3), 7..9);
    }
}
