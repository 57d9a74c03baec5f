//! How wide the model's arithmetic runs, chosen once at run time: the equations of
//! motion (and the smooth signs they batch, [`crate::smooth::smooth_signs`]) are written
//! once, as loops over independent lanes, and compiled twice — for the baseline x86-64
//! target (SSE2, two doubles an instruction) and, inside [`Width::run`], with AVX2
//! enabled (four doubles an instruction) where the CPU has it.
//!
//! Every width gives the same bits: a lane goes through the same IEEE 754 operations in
//! the same order whatever register carries it (Rust never reassociates floating-point
//! arithmetic), "fma" is never enabled (so no multiply and add is ever fused), and the
//! exponential is our own ([`crate::deterministic_exp`]), not libm's CPU-dependent one.
//!
//! The crate's one module with `unsafe` code (the workspace denies it elsewhere): calling
//! a `#[target_feature]` function is `unsafe`; the one call is made only with
//! [`Width::Avx2`] confirmed on the running CPU ([`Width::runs_here`]), and any other
//! width falls back to the baseline code.

/// The instructions the model's hot loops run with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Width {
    /// The baseline target's (x86-64: SSE2).
    Baseline,
    /// AVX2's four doubles a register, where the CPU has it.
    Avx2,
}

impl Width {
    /// The widest this CPU runs (AVX2 if it has it, else the baseline).
    pub fn detected() -> Width {
        if Width::Avx2.runs_here() {
            Width::Avx2
        } else {
            Width::Baseline
        }
    }

    /// Whether this CPU has this width's instructions (std caches the CPU's answer).
    pub fn runs_here(self) -> bool {
        match self {
            Width::Baseline => true,
            #[cfg(target_arch = "x86_64")]
            Width::Avx2 => std::is_x86_feature_detected!("avx2"),
            #[cfg(not(target_arch = "x86_64"))]
            Width::Avx2 => false,
        }
    }

    /// `"baseline"` or `"avx2"`.
    pub fn name(self) -> &'static str {
        match self {
            Width::Baseline => "baseline",
            Width::Avx2 => "avx2",
        }
    }

    /// `work()` compiled for this width (`work` and all it inlines, also from another
    /// crate: the observer's EKF runs its propagation and update through it), or for the
    /// baseline when this CPU lacks the width's instructions.
    #[inline(always)]
    pub fn run<R>(self, work: impl FnOnce() -> R) -> R {
        match self {
            // SAFETY: the CPU has AVX2: `runs_here` just asked it.
            #[cfg(target_arch = "x86_64")]
            Width::Avx2 if self.runs_here() => unsafe { inlined_for_avx2(work) },
            _ => work(),
        }
    }
}

/// `work()` with AVX2 enabled for all it inlines (never "fma": see the module doc).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn inlined_for_avx2<R>(work: impl FnOnce() -> R) -> R {
    work()
}
