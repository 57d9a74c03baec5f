//! The `file://` URI of a local directory, as FMI 2.0's `fmuResourceLocation` wants it:
//! RFC 3986, every byte outside the unreserved set and `/` percent-encoded (so a space or
//! a non-ASCII name survives any importer's decoding), and a trailing slash (FMI 2.0.1+
//! recommends it; FMUs append file names to it).

use std::os::unix::ffi::OsStrExt;
use std::path::Path;

/// `file:///abs/path/` for the absolute path `dir`.
pub fn file_uri(dir: &Path) -> String {
    let mut uri = String::from("file://");
    for &b in dir.as_os_str().as_bytes() {
        if b.is_ascii_alphanumeric() || matches!(b, b'-' | b'.' | b'_' | b'~' | b'/') {
            uri.push(b as char);
        } else {
            uri.push_str(&format!("%{b:02X}"));
        }
    }
    if !uri.ends_with('/') {
        uri.push('/');
    }
    uri
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::ffi::OsStr;

    #[test]
    fn a_path_becomes_an_encoded_uri_with_a_trailing_slash() {
        assert_eq!(
            file_uri(Path::new("/run/user/1000/skyloop-fmu-Ab3/resources")),
            "file:///run/user/1000/skyloop-fmu-Ab3/resources/"
        );
        assert_eq!(
            file_uri(Path::new("/tmp/a b/%x/")),
            "file:///tmp/a%20b/%25x/"
        );
        assert_eq!(file_uri(Path::new("/tmp/é")), "file:///tmp/%C3%A9/");
        let raw = Path::new(OsStr::from_bytes(b"/tmp/\xff"));
        assert_eq!(file_uri(raw), "file:///tmp/%FF/");
    }
}
