//! Text helpers every error message shares: collapsing a message to the one
//! line the CLI prints, and the line number of a byte offset in a file.

/// `s` with every run of whitespace (newlines included) made one space.
pub fn one_line(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// 1-based line of byte `offset` in `text` (clamped to its end).
pub fn line_of(text: &str, offset: usize) -> usize {
    text.as_bytes()[..offset.min(text.len())]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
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
}
