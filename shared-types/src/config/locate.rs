//! Finding a field in RON source text, for error messages.
//!
//! The search masks comments and string literals, then walks a dotted field path: each
//! component is looked for as `name:` after the position where the previous one was found.
//! This is exact for the project's schemas, whose field names do not repeat between
//! siblings at the same depth before the wanted field.

/// 1-based line of the field at `path` (e.g. `["body", "sprung_mass_kg"]`). A component
/// `list[i]` names element i of a list of structs: the next component is then looked for
/// as its (i+1)-th occurrence after `list:`. When the last component is absent, the line of
/// the deepest component that was found.
pub fn locate_field(source: &str, path: &[&str]) -> Option<usize> {
    let masked = mask_comments_and_strings(source);
    let mut from = 0usize;
    let mut found_any = None;
    let mut skip = 0usize;
    for component in path {
        let (name, index) = match component.split_once('[') {
            Some((name, rest)) => (name, rest.trim_end_matches(']').parse().unwrap_or(0)),
            None => (*component, 0),
        };
        let mut at = None;
        for _ in 0..=skip {
            match find_key(&masked, name, from) {
                Some(found) => {
                    from = found + name.len();
                    at = Some(found);
                }
                None => {
                    at = None;
                    break;
                }
            }
        }
        match at {
            Some(found) => found_any = Some(found),
            None => break,
        }
        skip = index;
    }
    found_any.map(|at| line_of(source, at))
}

/// The field name that begins the key–value pair containing `line:column`, if the text
/// there reads `name: …`.
pub fn field_before(source: &str, line: usize, column: usize) -> Option<String> {
    let masked = mask_comments_and_strings(source);
    let offset = offset_of(source, line, column)?;
    let head = &masked[..offset.min(masked.len())];
    // Walk back to the nearest `ident:` (not `::`).
    let bytes = head.as_bytes();
    let mut i = bytes.len();
    while i > 0 {
        i -= 1;
        if bytes[i] == b':' && (i + 1 >= bytes.len() || bytes[i + 1] != b':') {
            let mut end = i;
            while end > 0 && bytes[end - 1].is_ascii_whitespace() {
                end -= 1;
            }
            let mut start = end;
            while start > 0
                && (bytes[start - 1].is_ascii_alphanumeric() || bytes[start - 1] == b'_')
            {
                start -= 1;
            }
            if start < end {
                return Some(head[start..end].to_string());
            }
        }
    }
    None
}

fn find_key(masked: &str, name: &str, from: usize) -> Option<usize> {
    let bytes = masked.as_bytes();
    let mut search = from;
    while let Some(rel) = masked.get(search..)?.find(name) {
        let at = search + rel;
        let before_ok = at == 0 || !is_ident(bytes[at - 1]);
        let mut after = at + name.len();
        let after_ident = after < bytes.len() && is_ident(bytes[after]);
        while after < bytes.len() && bytes[after].is_ascii_whitespace() {
            after += 1;
        }
        let colon = after < bytes.len()
            && bytes[after] == b':'
            && !(after + 1 < bytes.len() && bytes[after + 1] == b':');
        if before_ok && !after_ident && colon {
            return Some(at);
        }
        search = at + name.len();
    }
    None
}

fn is_ident(b: u8) -> bool {
    b.is_ascii_alphanumeric() || b == b'_'
}

fn line_of(source: &str, offset: usize) -> usize {
    source[..offset.min(source.len())].matches('\n').count() + 1
}

fn offset_of(source: &str, line: usize, column: usize) -> Option<usize> {
    let mut offset = 0;
    for (n, text) in source.split_inclusive('\n').enumerate() {
        if n + 1 == line {
            let col_bytes: usize = text
                .chars()
                .take(column.saturating_sub(1))
                .map(char::len_utf8)
                .sum();
            return Some(offset + col_bytes);
        }
        offset += text.len();
    }
    Some(source.len())
}

/// Replaces comments and the contents of string literals with spaces, keeping newlines
/// and byte offsets, so that a key inside a comment is never matched.
fn mask_comments_and_strings(source: &str) -> String {
    let bytes = source.as_bytes();
    let mut out = bytes.to_vec();
    let mut i = 0;
    let blank = |out: &mut Vec<u8>, k: usize| {
        if out[k] != b'\n' {
            out[k] = b' ';
        }
    };
    while i < bytes.len() {
        match bytes[i] {
            b'/' if bytes.get(i + 1) == Some(&b'/') => {
                while i < bytes.len() && bytes[i] != b'\n' {
                    blank(&mut out, i);
                    i += 1;
                }
            }
            b'/' if bytes.get(i + 1) == Some(&b'*') => {
                while i < bytes.len() && !(bytes[i] == b'*' && bytes.get(i + 1) == Some(&b'/')) {
                    blank(&mut out, i);
                    i += 1;
                }
                if i < bytes.len() {
                    blank(&mut out, i);
                    blank(&mut out, i + 1);
                    i += 2;
                }
            }
            b'"' => {
                i += 1;
                while i < bytes.len() && bytes[i] != b'"' {
                    if bytes[i] == b'\\' && i + 1 < bytes.len() {
                        blank(&mut out, i);
                        i += 1;
                    }
                    blank(&mut out, i);
                    i += 1;
                }
                i += 1;
            }
            _ => i += 1,
        }
    }
    // Only ASCII bytes were replaced by ASCII spaces; multi-byte characters inside
    // comments or strings were blanked byte by byte, which is still valid UTF-8.
    String::from_utf8(out).unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    const SRC: &str = "A(\n  // body: not here\n  body: (\n    mass_kg: 1.0,\n  ),\n  wheel: (\n    mass_kg: 2.0,\n  ),\n)\n";

    #[test]
    fn nested_field_is_found_after_its_parent() {
        assert_eq!(locate_field(SRC, &["body", "mass_kg"]), Some(4));
        assert_eq!(locate_field(SRC, &["wheel", "mass_kg"]), Some(7));
    }

    #[test]
    fn missing_leaf_falls_back_to_parent_line() {
        assert_eq!(locate_field(SRC, &["wheel", "absent"]), Some(6));
    }

    #[test]
    fn field_before_position_is_the_key_of_the_pair() {
        assert_eq!(field_before(SRC, 7, 14).as_deref(), Some("mass_kg"));
    }
}
