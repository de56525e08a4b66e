//! Bounded quotes of the input in messages: an expression of 100 MB or a line of 200 000
//! characters is quoted as at most [`QUOTE_CHARS`] characters around the place of the error,
//! with `…` where it was cut and which characters are shown; any message and key is cut at
//! [`MESSAGE_CHARS`] and [`KEY_CHARS`] (names from the file appear in both).

/// The most characters of an input quoted around an error.
pub const QUOTE_CHARS: usize = 160;
/// The most characters of a message (after its `file:line: key:` prefix).
pub const MESSAGE_CHARS: usize = 1000;
/// The most characters of a key (which may hold a surface's name).
pub const KEY_CHARS: usize = 200;

/// `text` between double quotes, or, when longer than [`QUOTE_CHARS`] characters, the
/// [`QUOTE_CHARS`] characters around character `at` (0-based), marked `…` where cut and followed
/// by `(characters a to b of n)` (1-based, inclusive).
pub fn quoted(text: &str, at: usize) -> String {
    let n = text.chars().count();
    if n <= QUOTE_CHARS {
        return format!("\"{text}\"");
    }
    let start = at.saturating_sub(QUOTE_CHARS / 2).min(n - QUOTE_CHARS);
    let end = start + QUOTE_CHARS;
    let window: String = text.chars().skip(start).take(QUOTE_CHARS).collect();
    format!(
        "\"{}{window}{}\" (characters {} to {end} of {n})",
        if start > 0 { "…" } else { "" },
        if end < n { "…" } else { "" },
        start + 1,
    )
}

/// `text` whole when at most `limit` characters, else its first `limit` characters, `…` and how
/// many were left out.
pub fn clip(text: &str, limit: usize) -> std::borrow::Cow<'_, str> {
    match text.char_indices().nth(limit) {
        None => text.into(),
        Some((cut, _)) => {
            let left = text[cut..].chars().count();
            format!("{}… ({left} more characters)", &text[..cut]).into()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn short_text_is_quoted_whole() {
        assert_eq!(quoted("sin(x", 5), "\"sin(x\"");
        assert_eq!(clip("abc", 3), "abc");
    }

    #[test]
    fn long_text_is_quoted_around_the_place_of_the_error() {
        // 10 000 'a', a '#', 10 000 'b': the window holds the '#' and is bounded
        let text = format!("{}#{}", "a".repeat(10_000), "ä".repeat(10_000));
        let q = quoted(&text, 10_000);
        assert!(q.chars().count() < QUOTE_CHARS + 60, "{q}");
        assert!(q.contains('#') && q.contains('a') && q.contains('ä'), "{q}");
        assert!(q.contains("…") && q.contains("of 20001)"), "{q}");
        // at the ends, the window does not run past the text
        let q = quoted(&text, 0);
        assert!(
            q.starts_with("\"aaa") && q.contains("(characters 1 to 160 of"),
            "{q}"
        );
        let q = quoted(&text, 20_000);
        assert!(
            q.contains("ää\" (characters 19842 to 20001 of 20001)"),
            "{q}"
        );
        // a position past the end (an error at the end of the input) is the last window
        assert_eq!(quoted(&text, 99_999), q);
        let c = clip(&text, 10);
        assert_eq!(c, "aaaaaaaaaa… (19991 more characters)");
    }
}
