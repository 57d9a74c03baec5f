//! Which law an installed instance is — its file as the loader was given it, the file's
//! SHA-256 and the parameters it was created with — in fixed buffers, made once off the
//! loop (by [`crate::law_loader`]) so that a keyframe copies it on the loop thread without
//! allocating. Texts too large for their buffer are left empty and flagged: a keyframe
//! then says the law cannot be created again from it.

use skyloop_shared_types::messages::{
    FixedText, LawIdentityStatus, LAW_PARAMS_BYTES, LAW_PARAMS_ORIGIN_BYTES, LAW_SHA256_HEX_BYTES,
    LAW_SPEC_BYTES,
};

/// The identity of an installed law.
#[derive(Debug, Clone, Copy)]
pub struct LawIdentity {
    /// Whether every text fitted.
    pub status: LawIdentityStatus,
    /// The law file as the loader was given it (a plugin name or path, an FMU path).
    pub spec: FixedText<LAW_SPEC_BYTES>,
    /// SHA-256 of the file loaded, lowercase hex.
    pub sha256: FixedText<LAW_SHA256_HEX_BYTES>,
    /// The parameter text (RON; empty: the law's defaults).
    pub params: FixedText<LAW_PARAMS_BYTES>,
    /// Where the parameters came from.
    pub params_origin: FixedText<LAW_PARAMS_ORIGIN_BYTES>,
}

impl LawIdentity {
    /// No identity (the safe law; an instance built outside the loader).
    pub const UNKNOWN: Self = Self {
        status: LawIdentityStatus::Complete,
        spec: FixedText::EMPTY,
        sha256: FixedText::EMPTY,
        params: FixedText::EMPTY,
        params_origin: FixedText::EMPTY,
    };

    /// The identity of the law loaded from `spec` (SHA-256 `sha256_hex`) with
    /// `params_ron` from `params_origin`; a text that does not fit is left empty and
    /// flagged in `status`.
    pub fn new(spec: &str, sha256_hex: &str, params_ron: &str, params_origin: &str) -> Self {
        let mut status = LawIdentityStatus::Complete;
        let spec = FixedText::new(spec, "law spec").unwrap_or_else(|_| {
            status = LawIdentityStatus::SpecTooLong;
            FixedText::EMPTY
        });
        let (params, params_origin) = match (
            FixedText::new(params_ron, "law parameters"),
            FixedText::new(params_origin, "law parameter origin"),
        ) {
            (Ok(p), Ok(o)) => (p, o),
            _ => {
                if status == LawIdentityStatus::Complete {
                    status = LawIdentityStatus::ParamsTooLarge;
                }
                (FixedText::EMPTY, FixedText::EMPTY)
            }
        };
        Self {
            status,
            spec,
            // A SHA-256 in hex is 64 bytes: it always fits.
            sha256: FixedText::new(sha256_hex, "SHA-256").unwrap_or(FixedText::EMPTY),
            params,
            params_origin,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn texts_that_fit_are_kept() {
        let id = LawIdentity::new(
            "skyhook-nonlinear",
            &"ab".repeat(32),
            "(zeta_heave: 0.5)",
            "p.ron",
        );
        assert_eq!(id.status, LawIdentityStatus::Complete);
        assert_eq!(id.spec.as_str(), Ok("skyhook-nonlinear"));
        assert_eq!(id.sha256.as_str().unwrap().len(), 64);
        assert_eq!(id.params.as_str(), Ok("(zeta_heave: 0.5)"));
        assert_eq!(id.params_origin.as_str(), Ok("p.ron"));
    }

    #[test]
    fn texts_too_large_are_flagged_and_left_empty() {
        let big = "x".repeat(LAW_PARAMS_BYTES + 1);
        let id = LawIdentity::new("hybrid", "", &big, "big.ron");
        assert_eq!(id.status, LawIdentityStatus::ParamsTooLarge);
        assert_eq!(id.params.as_str(), Ok(""));
        assert_eq!(id.spec.as_str(), Ok("hybrid"));
        let long = format!("/{}", "d/".repeat(LAW_SPEC_BYTES));
        assert_eq!(
            LawIdentity::new(&long, "", "", "").status,
            LawIdentityStatus::SpecTooLong
        );
    }
}
