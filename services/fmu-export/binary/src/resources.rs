//! Where an instance finds its baked configuration: FMI 2.0 names the FMU's `resources/`
//! directory by a `file:` URI (`fmuResourceLocation`, percent-escaped), FMI 3.0 by a plain
//! directory path (`resourcePath`). Either way the instance reads
//! `resources/skyloop-fmu.ron` and checks it ([`BakedConfig::from_ron`]).

use skyloop_fmu_export::{BakedConfig, BakedError, RESOURCE_FILE};
use std::ffi::OsString;
use std::os::unix::ffi::OsStringExt;
use std::path::{Path, PathBuf};

/// Why the baked configuration could not be had.
#[derive(Debug, thiserror::Error)]
pub enum ResourceError {
    /// The importer gave no resource location.
    #[error("no resource location was given (the FMU's resources/ directory is needed)")]
    Missing,
    /// The location is not a local `file:` URI.
    #[error("fmuResourceLocation `{0}` is not a local file: URI")]
    NotFileUri(String),
    /// A `%` escape that is not two hexadecimal digits.
    #[error("fmuResourceLocation `{0}` has a malformed %-escape")]
    BadEscape(String),
    /// The file cannot be read.
    #[error("cannot read {}: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The file's content is refused.
    #[error(transparent)]
    Baked(#[from] BakedError),
}

/// The directory a FMI 2.0 `fmuResourceLocation` names: `file:///dir`,
/// `file://localhost/dir` or `file:/dir`, percent-escapes decoded.
pub fn directory_of_uri(uri: &str) -> Result<PathBuf, ResourceError> {
    let not_file = || ResourceError::NotFileUri(uri.to_string());
    let rest = uri
        .strip_prefix("file:")
        .or_else(|| uri.strip_prefix("FILE:"))
        .ok_or_else(not_file)?;
    let path = if let Some(authority_and_path) = rest.strip_prefix("//") {
        // `file://host/path`: only an empty host or `localhost` is this machine.
        let slash = authority_and_path.find('/').ok_or_else(not_file)?;
        let host = &authority_and_path[..slash];
        if !(host.is_empty() || host.eq_ignore_ascii_case("localhost")) {
            return Err(not_file());
        }
        &authority_and_path[slash..]
    } else if rest.starts_with('/') {
        rest
    } else {
        return Err(not_file());
    };
    let bytes = percent_decode(path).ok_or_else(|| ResourceError::BadEscape(uri.to_string()))?;
    Ok(PathBuf::from(OsString::from_vec(bytes)))
}

/// `text` with every `%XX` replaced by its byte; `None` for a malformed escape.
fn percent_decode(text: &str) -> Option<Vec<u8>> {
    let bytes = text.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' {
            let hex = bytes.get(i + 1..i + 3)?;
            let hex = std::str::from_utf8(hex).ok()?;
            out.push(u8::from_str_radix(hex, 16).ok()?);
            i += 3;
        } else {
            out.push(bytes[i]);
            i += 1;
        }
    }
    Some(out)
}

/// Reads and checks `dir/skyloop-fmu.ron`.
pub fn read_baked(dir: &Path) -> Result<BakedConfig, ResourceError> {
    let path = dir.join(RESOURCE_FILE);
    let text = std::fs::read_to_string(&path).map_err(|source| ResourceError::Read {
        path: path.clone(),
        source,
    })?;
    Ok(BakedConfig::from_ron(&text, &path.display().to_string())?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_three_forms_of_a_local_file_uri_name_the_same_directory() {
        for uri in [
            "file:///tmp/fmu%20x/resources",
            "file://localhost/tmp/fmu%20x/resources",
            "file:/tmp/fmu%20x/resources",
        ] {
            assert_eq!(
                directory_of_uri(uri).unwrap(),
                PathBuf::from("/tmp/fmu x/resources"),
                "{uri}"
            );
        }
        assert_eq!(
            directory_of_uri("file:///t/%C3%A9t%C3%A9/").unwrap(),
            PathBuf::from("/t/été/")
        );
    }

    #[test]
    fn remote_and_malformed_uris_are_refused() {
        for uri in [
            "http://x/y",
            "file://server/share",
            "file:relative",
            "/plain/path",
        ] {
            assert!(
                matches!(directory_of_uri(uri), Err(ResourceError::NotFileUri(_))),
                "{uri}"
            );
        }
        assert!(matches!(
            directory_of_uri("file:///a%2"),
            Err(ResourceError::BadEscape(_))
        ));
        assert!(matches!(
            directory_of_uri("file:///a%zz"),
            Err(ResourceError::BadEscape(_))
        ));
    }
}
