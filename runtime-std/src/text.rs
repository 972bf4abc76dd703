//! Text helpers every message shares: collapsing a message to the one
//! terminal-safe line the CLI prints, showing a user's string inside a
//! message, and line numbers of byte offsets in a file (in logarithmic
//! time, so a file with a million spans is not scanned a million times).

/// Most characters of one printed message; longer ones end in `…`.
pub const MAX_MESSAGE_CHARS: usize = 600;

/// Most characters of one user string (a name, a line of a file) echoed
/// inside a message by [`shown`].
pub const MAX_SHOWN_CHARS: usize = 64;

/// `s` as one line safe to print on a terminal: every run of whitespace
/// (newlines included) becomes one space, every other control character
/// (ESC, BEL, DEL, C1 controls, ...) is written as a `\u{..}` escape so no
/// escape sequence reaches the terminal, and the result is cut at
/// [`MAX_MESSAGE_CHARS`].
pub fn one_line(s: &str) -> String {
    let mut out = String::with_capacity(s.len().min(4 * MAX_MESSAGE_CHARS));
    let mut chars = 0;
    for word in s.split_whitespace() {
        if chars > 0 {
            out.push(' ');
            chars += 1;
        }
        for c in word.chars() {
            if chars >= MAX_MESSAGE_CHARS {
                out.push('…');
                return out;
            }
            chars += push_printable(&mut out, c);
        }
    }
    out
}

/// A user's string (a vehicle name, a path) as shown inside a message or a
/// report: control characters (whitespace other than the space included)
/// escaped, cut at [`MAX_SHOWN_CHARS`] with `…`.
pub fn shown(s: &str) -> String {
    let mut out = String::new();
    for (n, c) in s.chars().enumerate() {
        if n >= MAX_SHOWN_CHARS {
            out.push('…');
            break;
        }
        if c == ' ' {
            out.push(c);
        } else {
            push_printable(&mut out, c);
        }
    }
    out
}

/// Appends `c`, or its `\u{..}` escape when it is a control character;
/// returns the characters appended.
fn push_printable(out: &mut String, c: char) -> usize {
    if c.is_control() {
        let e = c.escape_unicode().to_string();
        out.push_str(&e);
        e.len()
    } else {
        out.push(c);
        1
    }
}

/// Whether `s` holds a control character (Unicode category Cc: C0, DEL,
/// C1; tabs and newlines included).
pub fn has_control(s: &str) -> bool {
    s.chars().any(char::is_control)
}

/// 1-based line of byte `offset` in `text` (clamped to its end). Scans the
/// text: for many lookups in one text use a [`LineIndex`].
pub fn line_of(text: &str, offset: usize) -> usize {
    text.as_bytes()[..offset.min(text.len())]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}

/// The byte offsets where a text's lines start, built once in linear time;
/// each [`LineIndex::line`] is then a binary search.
#[derive(Clone, Debug)]
pub struct LineIndex {
    /// Offsets just after each `\n`, in order.
    breaks: Vec<usize>,
    len: usize,
}

impl LineIndex {
    /// The line starts of `text`.
    pub fn new(text: &str) -> LineIndex {
        LineIndex {
            breaks: text
                .bytes()
                .enumerate()
                .filter(|&(_, b)| b == b'\n')
                .map(|(i, _)| i + 1)
                .collect(),
            len: text.len(),
        }
    }

    /// 1-based line of byte `offset` (clamped to the text's end), as
    /// [`line_of`] gives it.
    pub fn line(&self, offset: usize) -> usize {
        let offset = offset.min(self.len);
        // Lines that start at or before `offset`, after the first one.
        self.breaks.partition_point(|&b| b <= offset) + 1
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_line_and_line_numbers() {
        assert_eq!(one_line(" a\n b\t\tc \n"), "a b c");
        assert_eq!(line_of("x\ny\nz", 0), 1);
        assert_eq!(line_of("x\ny\nz", 2), 2);
        assert_eq!(line_of("x\ny\nz", 99), 3);
    }

    #[test]
    fn the_index_agrees_with_the_scan_everywhere() {
        for text in ["", "\n", "x\ny\nz", "\n\nab\n", "no newline", "a\r\nb\n\n"] {
            let index = LineIndex::new(text);
            for off in 0..text.len() + 3 {
                assert_eq!(index.line(off), line_of(text, off), "{text:?} at {off}");
            }
        }
    }

    #[test]
    fn escape_sequences_never_reach_the_terminal() {
        let s = "car\u{1b}[2J\u{7}-1\u{9b}31m";
        let line = one_line(s);
        assert!(!has_control(&line), "{line:?}");
        assert_eq!(line, "car\\u{1b}[2J\\u{7}-1\\u{9b}31m");
        assert!(!has_control(&shown(s)));
        assert_eq!(shown("a\tb c"), "a\\u{9}b c");
    }

    #[test]
    fn long_messages_and_strings_are_cut() {
        let long = "x".repeat(50 << 20);
        let line = one_line(&long);
        assert_eq!(line.chars().count(), MAX_MESSAGE_CHARS + 1);
        assert!(line.ends_with('…'));
        let s = shown(&long);
        assert_eq!(s.chars().count(), MAX_SHOWN_CHARS + 1);
        assert_eq!(shown("car-1"), "car-1");
    }
}
