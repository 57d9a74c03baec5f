//! How a command line names a law: a built-in law (`passive`, `skyhook-linear`,
//! `skyhook-nonlinear`, `hybrid`) or a file — a law library (a plugin: Rust or C, `.so`)
//! or a co-simulation FMU (`.fmu`). One parser for `sim`, `estimate`, `run` and their
//! messages, so that every command accepts the same spellings.

use skyloop_model::LawKind;
use std::path::{Path, PathBuf};

/// A law named on a command line.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum LawSpec {
    /// A law built into skyloop (and shipped as a plugin of the same name).
    Builtin(LawKind),
    /// A law file: a plugin library or an FMU.
    File(PathBuf),
}

/// What kind of file a law file is, by its name.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LawFileKind {
    /// A co-simulation FMU (`.fmu`).
    Fmu,
    /// A plugin library exporting the skyloop law ABI (anything else).
    Plugin,
}

impl LawFileKind {
    /// The kind of `path`: `.fmu` (any case) is an FMU, everything else a plugin.
    pub fn of(path: &Path) -> Self {
        match path.extension().and_then(|e| e.to_str()) {
            Some(ext) if ext.eq_ignore_ascii_case("fmu") => LawFileKind::Fmu,
            _ => LawFileKind::Plugin,
        }
    }
}

impl LawSpec {
    /// The name a summary shows: the built-in's name, or the file as given.
    pub fn label(&self) -> String {
        match self {
            LawSpec::Builtin(kind) => kind.name().to_string(),
            LawSpec::File(path) => path.display().to_string(),
        }
    }

    /// `self` with a relative file made absolute against `cwd` (a service started
    /// elsewhere must find the same file).
    pub fn absolute(&self, cwd: &Path) -> Self {
        match self {
            LawSpec::File(path) if path.is_relative() => LawSpec::File(cwd.join(path)),
            other => other.clone(),
        }
    }
}

impl std::str::FromStr for LawSpec {
    type Err = String;

    /// A built-in law's name; or a file: a value with a `/`, or ending in `.so` or
    /// `.fmu`. The error lists what is accepted.
    fn from_str(text: &str) -> Result<Self, String> {
        if let Some(kind) = LawKind::from_name(text) {
            return Ok(LawSpec::Builtin(kind));
        }
        let lower = text.to_ascii_lowercase();
        if text.contains('/') || lower.ends_with(".so") || lower.ends_with(".fmu") {
            return Ok(LawSpec::File(PathBuf::from(text)));
        }
        let names: Vec<&str> = LawKind::ALL.iter().map(|k| k.name()).collect();
        Err(format!(
            "unknown law `{text}`: give a built-in law ({}), a law library (.so) or a \
             co-simulation FMU (.fmu)",
            names.join(", ")
        ))
    }
}

impl std::fmt::Display for LawSpec {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.label())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_files_and_refusals() {
        assert_eq!(
            "skyhook-nonlinear".parse(),
            Ok(LawSpec::Builtin(LawKind::SkyhookNonlinear))
        );
        assert_eq!(
            "law.fmu".parse(),
            Ok(LawSpec::File(PathBuf::from("law.fmu")))
        );
        assert_eq!(
            "./libmine.so".parse(),
            Ok(LawSpec::File(PathBuf::from("./libmine.so")))
        );
        let e = "skyhok".parse::<LawSpec>().unwrap_err();
        assert!(
            e.contains("skyhok") && e.contains("passive") && e.contains(".fmu"),
            "{e}"
        );
        assert_eq!(LawFileKind::of(Path::new("/a/B.FMU")), LawFileKind::Fmu);
        assert_eq!(LawFileKind::of(Path::new("/a/lib.so")), LawFileKind::Plugin);
        let cwd = Path::new("/work");
        assert_eq!(
            LawSpec::File(PathBuf::from("x/law.fmu")).absolute(cwd),
            LawSpec::File(PathBuf::from("/work/x/law.fmu"))
        );
    }
}
