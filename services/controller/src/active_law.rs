//! A law as the real-time thread runs it: a loaded plugin instance or the compiled-in safe
//! law, with its generation number (which install it came from) and its name as the
//! commands carry it. [`ActiveLaw::step`] is where every run-time fault is recognised —
//! an error or a panic reported by the plugin boundary, a non-finite or out-of-range
//! current, steps over their budget — so that the caller only decides who takes over.
//!
//! A step's time is the loop thread's CPU time (CLOCK_THREAD_CPUTIME_ID), not the wall
//! clock: being preempted, or the VM stalling, during a 2 µs law step is not the law's
//! overrun. And one slow step is not yet a fault: the law is taken out when
//! `overruns` of its last [`OVERRUN_WINDOW`] steps were over budget (a law that really
//! overruns does so on every step; a single interrupted step on a shared machine must not
//! swap the law). A law that blocks without using CPU is not caught here; its commands
//! arrive late and the plant counts them as misses.

use skyloop_law_abi::{FaultMessage, LawInput, PluginLaw, StepFault};
use skyloop_runtime::clock::thread_cpu_ns;
use skyloop_shared_types::messages::{Command, LAW_NAME_BYTES};

/// Generation of the safe law (laws installed from plugins count from 1).
pub const SAFE_GENERATION: u64 = 0;

/// Name the safe law's commands carry.
pub const SAFE_LAW_NAME: &str = "safe";

/// Steps over which overruns are counted.
pub const OVERRUN_WINDOW: u32 = 16;

/// What a law must respect on every step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepLimits {
    /// Largest admissible current, A (the damper's i_max).
    pub max_current_a: f64,
    /// Longest admissible step, ns (CPU time of the calling thread).
    pub budget_ns: u64,
    /// Steps over budget among the last [`OVERRUN_WINDOW`] that take the law out (1–16).
    pub overruns: u32,
}

/// Why a law was taken out.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LawFault {
    /// A current was NaN or infinite.
    NonFinite {
        /// Damper index (0 right-1, 1 right-7, 2 left-1, 3 left-7).
        damper: u8,
        /// The value.
        value_a: f64,
    },
    /// A current was outside `[0, i_max]`.
    OutOfRange {
        /// Damper index.
        damper: u8,
        /// The value, A.
        value_a: f64,
        /// i_max, A.
        max_a: f64,
    },
    /// The law reported an error.
    Error(FaultMessage),
    /// The law panicked (caught at the plugin boundary).
    Panic(FaultMessage),
    /// Too many steps took longer than the budget.
    Overrun {
        /// How long the last one took, ns of CPU.
        took_ns: u64,
        /// The budget, ns.
        budget_ns: u64,
        /// Steps over budget among the last [`OVERRUN_WINDOW`].
        overruns: u32,
    },
}

impl LawFault {
    /// A short stable name of the fault kind (status and logs).
    pub fn kind(&self) -> &'static str {
        match self {
            LawFault::NonFinite { .. } => "non-finite",
            LawFault::OutOfRange { .. } => "out-of-range",
            LawFault::Error(_) => "error",
            LawFault::Panic(_) => "panic",
            LawFault::Overrun { .. } => "overrun",
        }
    }
}

impl std::fmt::Display for LawFault {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LawFault::NonFinite { damper, value_a } => {
                write!(f, "non-finite current {value_a} A on damper {damper}")
            }
            LawFault::OutOfRange {
                damper,
                value_a,
                max_a,
            } => write!(
                f,
                "current {value_a} A on damper {damper} outside [0, {max_a}] A"
            ),
            LawFault::Error(m) => write!(f, "the law returned an error: {m}"),
            LawFault::Panic(m) => write!(f, "the law panicked: {m}"),
            LawFault::Overrun {
                took_ns,
                budget_ns,
                overruns,
            } => write!(
                f,
                "{overruns} of its last {OVERRUN_WINDOW} steps over the budget of {:.1} µs of \
                 CPU (the last took {:.1} µs)",
                *budget_ns as f64 / 1e3,
                *took_ns as f64 / 1e3
            ),
        }
    }
}

/// What computes the currents. (The plugin variant is the large one; an `ActiveLaw` is
/// boxed as a whole, so boxing the variant would only add an indirection.)
#[allow(clippy::large_enum_variant)]
enum LawBody {
    /// A plugin instance.
    Plugin(PluginLaw),
    /// Every damper at one current; cannot fail.
    Safe { current_a: [f64; 4] },
}

/// A law ready for the real-time thread.
pub struct ActiveLaw {
    generation: u64,
    name: [u8; LAW_NAME_BYTES],
    body: LawBody,
    /// Bit i set: the step i steps ago was over budget.
    overrun_bits: u16,
}

impl ActiveLaw {
    /// A plugin instance installed as `generation` (≥ 1).
    pub fn plugin(law: PluginLaw, generation: u64) -> Self {
        Self {
            generation,
            name: Command::encode_law_name(law.name()),
            body: LawBody::Plugin(law),
            overrun_bits: 0,
        }
    }

    /// The safe law at `current_a` on every damper.
    pub fn safe(current_a: f64) -> Self {
        Self {
            generation: SAFE_GENERATION,
            name: Command::encode_law_name(SAFE_LAW_NAME),
            body: LawBody::Safe {
                current_a: [current_a; 4],
            },
            overrun_bits: 0,
        }
    }

    /// Which install this is ([`SAFE_GENERATION`] for the safe law).
    pub fn generation(&self) -> u64 {
        self.generation
    }

    /// True for the safe law.
    pub fn is_safe(&self) -> bool {
        matches!(self.body, LawBody::Safe { .. })
    }

    /// The name as commands carry it.
    pub fn encoded_name(&self) -> &[u8; LAW_NAME_BYTES] {
        &self.name
    }

    /// The plugin instance, if this is one.
    pub fn as_plugin(&self) -> Option<&PluginLaw> {
        match &self.body {
            LawBody::Plugin(p) => Some(p),
            LawBody::Safe { .. } => None,
        }
    }

    /// One step: the currents, or the fault that takes this law out. Allocates nothing.
    // The fault carries its message inline (≈ 260 bytes): boxing it would allocate on the
    // real-time thread.
    #[allow(clippy::result_large_err)]
    pub fn step(&mut self, input: &LawInput, limits: &StepLimits) -> Result<[f64; 4], LawFault> {
        let law = match &mut self.body {
            LawBody::Safe { current_a } => return Ok(*current_a),
            LawBody::Plugin(law) => law,
        };
        let start_ns = thread_cpu_ns();
        let result = law.step(input);
        let took_ns = thread_cpu_ns().saturating_sub(start_ns);
        let currents = result.map_err(|fault| match fault {
            StepFault::Error(m) => LawFault::Error(m),
            StepFault::Panic(m) => LawFault::Panic(m),
        })?;
        check_currents(&currents, limits.max_current_a)?;
        self.overrun_bits = (self.overrun_bits << 1) | u16::from(took_ns > limits.budget_ns);
        let overruns = self.overrun_bits.count_ones();
        if overruns >= limits.overruns.max(1) {
            return Err(LawFault::Overrun {
                took_ns,
                budget_ns: limits.budget_ns,
                overruns,
            });
        }
        Ok(currents)
    }
}

/// Every current finite and within `[0, max_a]`.
#[allow(clippy::result_large_err)] // As `ActiveLaw::step`: no allocation for a fault.
pub fn check_currents(currents: &[f64; 4], max_a: f64) -> Result<(), LawFault> {
    for (d, &value_a) in currents.iter().enumerate() {
        let damper = d as u8;
        if !value_a.is_finite() {
            return Err(LawFault::NonFinite { damper, value_a });
        }
        if !(0.0..=max_a).contains(&value_a) {
            return Err(LawFault::OutOfRange {
                damper,
                value_a,
                max_a,
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn currents_are_checked_for_finiteness_then_range() {
        assert_eq!(check_currents(&[0.0, 1.0, 2.0, 0.5], 2.0), Ok(()));
        assert!(matches!(
            check_currents(&[0.0, f64::NAN, 9.0, 0.5], 2.0),
            Err(LawFault::NonFinite { damper: 1, .. })
        ));
        assert!(matches!(
            check_currents(&[0.0, 0.0, f64::INFINITY, 0.5], 2.0),
            Err(LawFault::NonFinite { damper: 2, .. })
        ));
        assert!(matches!(
            check_currents(&[0.0, 0.0, 0.0, 2.01], 2.0),
            Err(LawFault::OutOfRange { damper: 3, .. })
        ));
        assert!(matches!(
            check_currents(&[-0.01, 0.0, 0.0, 0.0], 2.0),
            Err(LawFault::OutOfRange { damper: 0, .. })
        ));
    }

    #[test]
    fn the_safe_law_cannot_fault() {
        let mut safe = ActiveLaw::safe(1.0);
        let limits = StepLimits {
            max_current_a: 2.0,
            budget_ns: 1,
            overruns: 1,
        };
        let input = LawInput::new(0, 0.0, &skyloop_shared_types::VehicleState::AT_REST);
        assert_eq!(safe.step(&input, &limits), Ok([1.0; 4]));
        assert!(safe.is_safe());
        assert_eq!(safe.generation(), SAFE_GENERATION);
    }
}
