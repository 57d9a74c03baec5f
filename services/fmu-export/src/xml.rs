//! A minimal XML writer for the modelDescription: elements with attributes, indented two
//! spaces, every attribute value escaped. Enough for a document whose shape is fixed in
//! code; it does not parse.

use std::fmt::Write as _;

/// The text of an XML document being written.
#[derive(Debug, Default)]
pub struct XmlWriter {
    out: String,
    open: Vec<&'static str>,
}

impl XmlWriter {
    /// A document with the UTF-8 XML declaration.
    pub fn new() -> Self {
        Self {
            out: "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n".to_string(),
            open: Vec::new(),
        }
    }

    /// Opens `<name attrs…>`; close it with [`XmlWriter::end`].
    pub fn start(&mut self, name: &'static str, attrs: &[(&str, String)]) {
        self.tag(name, attrs, false);
        self.open.push(name);
    }

    /// Writes the empty element `<name attrs…/>`.
    pub fn empty(&mut self, name: &'static str, attrs: &[(&str, String)]) {
        self.tag(name, attrs, true);
    }

    /// Closes the innermost open element.
    pub fn end(&mut self) {
        let name = self.open.pop().expect("an element is open");
        self.indent();
        let _ = writeln!(self.out, "</{name}>");
    }

    /// The document; every element must be closed.
    pub fn finish(self) -> String {
        assert!(self.open.is_empty(), "unclosed elements: {:?}", self.open);
        self.out
    }

    fn tag(&mut self, name: &str, attrs: &[(&str, String)], empty: bool) {
        self.indent();
        self.out.push('<');
        self.out.push_str(name);
        for (key, value) in attrs {
            let _ = write!(self.out, " {key}=\"{}\"", escape(value));
        }
        self.out.push_str(if empty { "/>\n" } else { ">\n" });
    }

    fn indent(&mut self) {
        for _ in 0..self.open.len() {
            self.out.push_str("  ");
        }
    }
}

/// `text` as an attribute value or character data: `& < > " '` escaped, and control
/// characters (which XML 1.0 forbids, tab and newlines aside) replaced by a space.
pub fn escape(text: &str) -> String {
    let mut s = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => s.push_str("&amp;"),
            '<' => s.push_str("&lt;"),
            '>' => s.push_str("&gt;"),
            '"' => s.push_str("&quot;"),
            '\'' => s.push_str("&apos;"),
            '\t' => s.push_str("&#9;"),
            '\n' => s.push_str("&#10;"),
            '\r' => s.push_str("&#13;"),
            c if (c as u32) < 0x20 => s.push(' '),
            c => s.push(c),
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn attribute_values_are_escaped() {
        assert_eq!(
            escape("a<b & \"c\" 'd'\n\u{1}"),
            "a&lt;b &amp; &quot;c&quot; &apos;d&apos;&#10; "
        );
    }

    #[test]
    fn elements_nest_and_close() {
        let mut w = XmlWriter::new();
        w.start("a", &[("x", "1".into())]);
        w.empty("b", &[]);
        w.end();
        assert_eq!(
            w.finish(),
            "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<a x=\"1\">\n  <b/>\n</a>\n"
        );
    }
}
