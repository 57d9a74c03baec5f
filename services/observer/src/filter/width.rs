//! The width of the EKF's arithmetic, chosen at run time: the covariance's propagation
//! and the measurement update are written once, as plain loops over independent lanes
//! (`#[inline(always)]` down to the innermost loop), and compiled twice — for the
//! baseline x86-64 target (SSE2, two doubles per instruction) and, behind
//! [`Width::run`], with AVX2 enabled (four doubles per instruction) on the CPUs that have
//! it. The results are the same to the bit on every x86-64 CPU: the wider registers
//! carry more of the same independent lanes, every lane goes through the same IEEE 754
//! operations in the same order (Rust never reassociates floating-point arithmetic), and
//! no multiply-add is contracted — "fma" is never enabled, and Rust does not fuse a
//! multiply and an add by itself.
//!
//! This is the crate's one module with `unsafe` code (the workspace denies it
//! elsewhere): calling a `#[target_feature]` function is `unsafe`, and the one call here
//! is made only with a [`Width`] that detected AVX2 on the running CPU (its field is
//! private, so no other width can be made).

/// Which instructions the EKF's hot loops are compiled for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Width {
    avx2: bool,
}

impl Width {
    /// The baseline target's instructions (x86-64: SSE2).
    pub const BASELINE: Width = Width { avx2: false };

    /// AVX2 if this CPU has it, else `None`.
    pub fn avx2() -> Option<Width> {
        #[cfg(target_arch = "x86_64")]
        if std::is_x86_feature_detected!("avx2") {
            return Some(Width { avx2: true });
        }
        None
    }

    /// The widest this CPU runs: AVX2 if it has it, else the baseline.
    pub fn detected() -> Width {
        Self::avx2().unwrap_or(Self::BASELINE)
    }

    /// Its name (`"avx2"` or `"baseline"`).
    pub fn name(self) -> &'static str {
        if self.avx2 {
            "avx2"
        } else {
            "baseline"
        }
    }

    /// Runs `work` compiled for this width (`work` and what it inlines).
    #[inline(always)]
    pub(crate) fn run<R>(self, work: impl FnOnce() -> R) -> R {
        #[cfg(target_arch = "x86_64")]
        if self.avx2 {
            // SAFETY: `avx2` is true only in a `Width` made by `Width::avx2`, which
            // detected AVX2 on this CPU.
            return unsafe { with_avx2(work) };
        }
        work()
    }
}

/// `work()` with AVX2 enabled for what it inlines (never "fma": see the module doc).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn with_avx2<R>(work: impl FnOnce() -> R) -> R {
    work()
}
