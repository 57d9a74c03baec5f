//! Keeping what an error message echoes short.
//!
//! A configuration error echoes what it found: ron's messages quote identifiers and
//! strings, an unknown scenario repeats its name, every error names its file. A 50 MB
//! single-token file would otherwise come back whole on stderr. Every [`super::ConfigError`]
//! message passes its echoed parts through [`cut_long_runs`]; numbers are written by
//! [`short_number`] (1e308 as `1e308`, not as 309 digits).

use std::borrow::Cow;

/// Longest run of non-whitespace characters a message keeps whole.
pub const MAX_RUN_CHARS: usize = 80;

/// Characters kept from the start of a run that is cut.
const KEPT_CHARS: usize = 60;

/// `text` with every run of more than [`MAX_RUN_CHARS`] non-whitespace characters cut to
/// its first 60 characters, `…` and its length in bytes: `abc…(52428800 bytes)`, at most
/// 80 characters for any run shorter than 10¹⁸ bytes. Borrowed when nothing is cut.
/// Linear in the length of `text`.
pub fn cut_long_runs(text: &str) -> Cow<'_, str> {
    if !has_long_run(text) {
        return Cow::Borrowed(text);
    }
    let mut out = String::with_capacity(text.len().min(4 * MAX_RUN_CHARS));
    let mut rest = text;
    while !rest.is_empty() {
        let run_end = rest.find(char::is_whitespace).unwrap_or(rest.len());
        let (run, after) = rest.split_at(run_end);
        push_run(&mut out, run);
        let space_end = after
            .find(|c: char| !c.is_whitespace())
            .unwrap_or(after.len());
        out.push_str(&after[..space_end]);
        rest = &after[space_end..];
    }
    Cow::Owned(out)
}

/// `value` as a message shows it: plain between 1e-6 and 1e9 in magnitude (`13600`,
/// `0.001`), in exponent form outside (`1e308`, `2.5e-9`).
pub fn short_number(value: f64) -> String {
    let magnitude = value.abs();
    if value == 0.0 || !value.is_finite() || (1e-6..1e9).contains(&magnitude) {
        format!("{value}")
    } else {
        format!("{value:e}")
    }
}

fn has_long_run(text: &str) -> bool {
    let mut run = 0usize;
    for c in text.chars() {
        if c.is_whitespace() {
            run = 0;
        } else {
            run += 1;
            if run > MAX_RUN_CHARS {
                return true;
            }
        }
    }
    false
}

fn push_run(out: &mut String, run: &str) {
    match run.char_indices().nth(MAX_RUN_CHARS) {
        None => out.push_str(run),
        Some(_) => {
            let kept_end = run
                .char_indices()
                .nth(KEPT_CHARS)
                .map_or(run.len(), |(i, _)| i);
            out.push_str(&run[..kept_end]);
            out.push_str(&format!("…({} bytes)", run.len()));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn short_text_is_borrowed_unchanged() {
        let text = "file.ron:3: field `x`: must be positive, got -1";
        assert!(matches!(cut_long_runs(text), Cow::Borrowed(t) if t == text));
    }

    #[test]
    fn a_long_run_is_cut_to_at_most_eighty_characters() {
        let token = "é".repeat(5000);
        let text = format!("unexpected `{token}` here");
        let cut = cut_long_runs(&text);
        assert!(
            cut.split_whitespace()
                .all(|run| run.chars().count() <= MAX_RUN_CHARS),
            "{cut}"
        );
        let kept: String = "é".repeat(59);
        assert_eq!(cut, format!("unexpected `{kept}…(10002 bytes) here"));
    }

    #[test]
    fn a_run_of_exactly_eighty_characters_is_kept() {
        let token = "a".repeat(MAX_RUN_CHARS);
        assert_eq!(cut_long_runs(&token), token.as_str());
        let longer = "a".repeat(MAX_RUN_CHARS + 1);
        assert_eq!(
            cut_long_runs(&longer),
            format!("{}…(81 bytes)", &longer[..60])
        );
    }

    #[test]
    fn numbers_are_short() {
        assert_eq!(short_number(1e308), "1e308");
        assert_eq!(short_number(-2.5e-9), "-2.5e-9");
        assert_eq!(short_number(13600.0), "13600");
        assert_eq!(short_number(0.001), "0.001");
        assert_eq!(short_number(0.0), "0");
        assert_eq!(short_number(f64::NAN), "NaN");
    }

    #[test]
    fn whitespace_between_runs_is_kept() {
        let long = "b".repeat(100);
        let text = format!("a\n\t{long}  c");
        assert_eq!(
            cut_long_runs(&text),
            format!("a\n\t{}…(100 bytes)  c", &long[..60])
        );
    }
}
