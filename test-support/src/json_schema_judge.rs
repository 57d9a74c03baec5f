//! The judge of the JSON Schemas the recorder writes beside its JSON messages (the schemas
//! Foxglove reads): Python's `jsonschema`, the reference validator of the JSON Schema
//! project, installed by `scripts/install-jsonschema-python.sh` under `target/`. The tests
//! ask it, not a validator of our own and not one compiled into the test binaries (the
//! Rust `jsonschema` crate cost the cold build two minutes of compile units).
//!
//! One Python process judges a whole batch: the schema is checked against its own
//! meta-schema first (a schema that is not one is an error, not a verdict), then every
//! instance gets a verdict, valid or the validator's best error.

use crate::installer::installed_by;
use std::io::Write;
use std::path::PathBuf;
use std::process::{Command, Stdio};

/// Reads the schema (first line) and the instances (one JSON document per line after it)
/// from stdin; prints one verdict per instance: `valid`, or `invalid <path>: <message>`.
/// Exits 3 with the reason when the schema is not a valid JSON Schema.
const JUDGE_PY: &str = r#"
import json, sys
import jsonschema
lines = sys.stdin.read().split("\n")
schema = json.loads(lines[0])
cls = jsonschema.validators.validator_for(schema)
try:
    cls.check_schema(schema)
except jsonschema.exceptions.SchemaError as e:
    print(f"not a JSON Schema ({cls.__name__}): {e.message}", file=sys.stderr)
    sys.exit(3)
validator = cls(schema)
out = []
for line in lines[1:]:
    if not line:
        continue
    error = jsonschema.exceptions.best_match(validator.iter_errors(json.loads(line)))
    if error is None:
        out.append("valid")
    else:
        out.append(("invalid " + error.json_path + ": " + error.message).replace("\n", " "))
print("\n".join(out))
"#;

/// Python's `jsonschema`, ready to judge.
#[derive(Debug, Clone)]
pub struct JsonSchemaJudge {
    python: PathBuf,
}

impl JsonSchemaJudge {
    /// The judge, installed if need be; `Err` says why there is none (the caller's test
    /// then says that it skipped).
    pub fn installed() -> Result<Self, String> {
        installed_by("install-jsonschema-python.sh").map(|python| Self { python })
    }

    /// The judge, or `None` after printing that `what`'s schema checks are skipped and
    /// why (a test without its judge says so rather than passing silently).
    pub fn installed_or_skip(what: &str) -> Option<Self> {
        match Self::installed() {
            Ok(judge) => Some(judge),
            Err(why) => {
                eprintln!(
                    "skipped: {what}'s JSON Schema checks: Python's jsonschema is absent ({why})"
                );
                None
            }
        }
    }

    /// Judges each of `instances` (JSON text, one document each, no line breaks: what
    /// `serde_json::to_string` writes) against `schema` (JSON text). Returns one verdict
    /// per instance: `None` when it validates, else the validator's error. `Err` when the
    /// schema is not a valid JSON Schema or the judge could not run.
    pub fn judge<S: AsRef<str>>(
        &self,
        schema: &str,
        instances: &[S],
    ) -> Result<Vec<Option<String>>, String> {
        let mut input = String::with_capacity(schema.len() + 1);
        for text in std::iter::once(schema).chain(instances.iter().map(AsRef::as_ref)) {
            if text.contains('\n') {
                return Err("a JSON document for the judge spans lines".to_string());
            }
            input.push_str(text);
            input.push('\n');
        }
        let mut child = Command::new(&self.python)
            .arg("-c")
            .arg(JUDGE_PY)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|e| format!("cannot run {}: {e}", self.python.display()))?;
        let mut stdin = child.stdin.take().expect("stdin was piped");
        // Written from a thread: a large batch fills the pipe before Python answers.
        let writer = std::thread::spawn(move || stdin.write_all(input.as_bytes()));
        let out = child
            .wait_with_output()
            .map_err(|e| format!("the judge did not finish: {e}"))?;
        writer
            .join()
            .expect("the writer does not panic")
            .map_err(|e| format!("cannot feed the judge: {e}"))?;
        if !out.status.success() {
            return Err(String::from_utf8_lossy(&out.stderr).trim().to_string());
        }
        let verdicts: Vec<Option<String>> = String::from_utf8_lossy(&out.stdout)
            .lines()
            .map(|line| (line != "valid").then(|| line.to_string()))
            .collect();
        if verdicts.len() != instances.len() {
            return Err(format!(
                "the judge gave {} verdicts for {} documents",
                verdicts.len(),
                instances.len()
            ));
        }
        Ok(verdicts)
    }

    /// Whether `instance` (JSON text) validates against `schema`; panics when the judge
    /// cannot judge (a test's convenience).
    pub fn is_valid(&self, schema: &str, instance: &str) -> bool {
        self.judge(schema, &[instance])
            .unwrap_or_else(|e| panic!("the JSON Schema judge failed: {e}"))[0]
            .is_none()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SCHEMA: &str = r#"{"$schema":"https://json-schema.org/draft/2020-12/schema","type":"object","properties":{"tick":{"type":"integer","minimum":0}},"required":["tick"]}"#;

    #[test]
    fn the_judge_tells_valid_from_invalid_and_names_the_place() {
        let Some(judge) = JsonSchemaJudge::installed_or_skip("the judge") else {
            return;
        };
        let verdicts = judge
            .judge(SCHEMA, &[r#"{"tick":3}"#, r#"{"tick":"3"}"#, r#"{}"#])
            .unwrap();
        assert_eq!(verdicts[0], None);
        let wrong_type = verdicts[1].as_deref().unwrap();
        assert!(wrong_type.contains("$.tick"), "{wrong_type}");
        assert!(verdicts[2].as_deref().unwrap().contains("'tick'"));
    }

    #[test]
    fn a_schema_that_is_not_one_is_an_error_not_a_verdict() {
        let Some(judge) = JsonSchemaJudge::installed_or_skip("the judge") else {
            return;
        };
        let err = judge
            .judge(r#"{"type":"no-such-type"}"#, &["1"])
            .unwrap_err();
        assert!(err.contains("not a JSON Schema"), "{err}");
        let err = judge.judge(SCHEMA, &["{\n}"]).unwrap_err();
        assert!(err.contains("spans lines"), "{err}");
    }
}
