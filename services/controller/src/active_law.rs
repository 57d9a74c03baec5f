//! A law as the real-time thread runs it: a loaded plugin instance or the compiled-in safe
//! law, with its generation number (which install it came from) and its name as the
//! commands carry it. [`StepGuard`] is where every fault of a step is recognised, for the
//! loop ([`ActiveLaw::step`]) and the shadow run (`law_loader`) alike, so that the
//! caller only decides who takes over:
//!
//! 1. an error or a panic reported by the plugin boundary;
//! 2. an allocation in the plugin during the step (its own allocator's counter, read
//!    around every step; steps that another thread's calls into the same library
//!    overlapped are not judged — see `skyloop_law_abi::StepSide`);
//! 3. blocking: a voluntary context switch of the stepping thread during the step
//!    (`getrusage(RUSAGE_THREAD).ru_nvcsw`) — a law step makes no system call, so it
//!    slept, waited for a lock or did I/O; preemption and VM stalls are involuntary;
//! 4. a non-finite current or one outside `[0, i_max]`;
//! 5. overruns: `overruns` of its last [`OVERRUN_WINDOW`] steps over the budget;
//! 6. a failed save of its state at a keyframe tick ([`LawFault::StateSave`], judged at
//!    the step of the tick after: see [`crate::keyframe`]).
//!
//! Each is judged on the step it happens in, so the law is taken out at that tick. A
//! step's time is the stepping thread's CPU time (CLOCK_THREAD_CPUTIME_ID), not the wall
//! clock: being preempted, or the VM stalling, during a 2 µs law step is not the law's
//! overrun. And one slow step is not yet a fault (a law that really overruns does so on
//! every step; a single interrupted step on a shared machine must not swap the law).

use crate::law_identity::LawIdentity;
use skyloop_fmi::FmuLaw;
use skyloop_law_abi::host::{thread_allocations, StepProbe};
use skyloop_law_abi::{FaultMessage, LawInput, ObservedStep, PluginLaw, StepFault, StepSide};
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
    /// The plugin allocated on the heap during the step.
    Allocated {
        /// Allocations the plugin's allocator counted during the step.
        allocations: u64,
    },
    /// The step blocked: the stepping thread switched out voluntarily during it.
    Blocked {
        /// Voluntary context switches during the step.
        voluntary_switches: u64,
        /// Wall time of the step, ns.
        wall_ns: u64,
    },
    /// The save of its state at a keyframe tick failed (an error, a panic, an
    /// allocation): the law is taken out at the next step, since a law that cannot say
    /// its state may no longer hold a consistent one.
    StateSave(FaultMessage),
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
            LawFault::Allocated { .. } => "allocation",
            LawFault::Blocked { .. } => "blocked",
            LawFault::Overrun { .. } => "overrun",
            LawFault::StateSave(_) => "state-save",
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
            LawFault::Allocated { allocations } => write!(
                f,
                "the law allocated on the heap in its step ({allocations} allocation{})",
                if *allocations == 1 { "" } else { "s" }
            ),
            LawFault::Blocked {
                voluntary_switches,
                wall_ns,
            } => write!(
                f,
                "the law blocked in its step ({voluntary_switches} voluntary context \
                 switch{}, {:.1} µs of wall time): it slept, waited for a lock or did I/O",
                if *voluntary_switches == 1 { "" } else { "es" },
                *wall_ns as f64 / 1e3
            ),
            LawFault::StateSave(m) => write!(f, "the save of its state at a keyframe failed: {m}"),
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

/// A law instance the guard steps: it reports what each step cost (CPU, voluntary
/// switches, allocations) beside its currents. A plugin's instance, an FMU's.
pub trait ObservedLaw {
    /// One step, observed, made from `side` (the loop or an announced caller).
    fn step_observed(&mut self, input: &LawInput, side: StepSide) -> ObservedStep;
}

impl ObservedLaw for PluginLaw {
    fn step_observed(&mut self, input: &LawInput, side: StepSide) -> ObservedStep {
        PluginLaw::step_observed(self, input, side)
    }
}

/// An FMU's step has no allocation counter of its own: its allocations are the stepping
/// thread's, seen where the process counts them (the controller binary does), unknown
/// elsewhere. The side does not matter: the count is the thread's own.
impl ObservedLaw for FmuLaw {
    fn step_observed(&mut self, input: &LawInput, _side: StepSide) -> ObservedStep {
        let probe = StepProbe::start();
        let before = thread_allocations::count();
        let result = self.step(input);
        let after = thread_allocations::count();
        ObservedStep {
            result,
            usage: probe.finish(),
            allocations: before.zip(after).map(|(b, a)| a.saturating_sub(b)),
        }
    }
}

/// What computes the currents. (The plugin variant is the large one; an `ActiveLaw` is
/// boxed as a whole, so boxing the variant would only add an indirection.)
#[allow(clippy::large_enum_variant)]
pub(crate) enum LawBody {
    /// A plugin instance.
    Plugin(PluginLaw),
    /// An FMU instance.
    Fmu(FmuLaw),
    /// Every damper at one current; cannot fail.
    Safe { current_a: [f64; 4] },
}

/// The checks of every plugin step (the module's list), with the overrun window they
/// keep: one guard per stepped instance and thread (the loop's [`ActiveLaw`], the shadow
/// run's own).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StepGuard {
    side: StepSide,
    /// Bit i set: the step i steps ago was over budget.
    pub(crate) overrun_bits: u16,
}

impl StepGuard {
    /// A guard for steps made from `side` (the loop: [`StepSide::Loop`]; the shadow run:
    /// [`StepSide::Announced`]), with an empty overrun window.
    pub fn new(side: StepSide) -> Self {
        Self {
            side,
            overrun_bits: 0,
        }
    }

    /// Steps `law` once and judges the step: the currents, or the fault that takes the
    /// law out at this step. Allocates nothing.
    // The fault carries its message inline (≈ 260 bytes): boxing it would allocate on the
    // real-time thread.
    #[allow(clippy::result_large_err)]
    pub fn step(
        &mut self,
        law: &mut dyn ObservedLaw,
        input: &LawInput,
        limits: &StepLimits,
    ) -> Result<[f64; 4], LawFault> {
        let observed = law.step_observed(input, self.side);
        let currents = observed.result.map_err(|fault| match fault {
            StepFault::Error(m) => LawFault::Error(m),
            StepFault::Panic(m) => LawFault::Panic(m),
        })?;
        if let Some(allocations) = observed.allocations.filter(|&n| n > 0) {
            return Err(LawFault::Allocated { allocations });
        }
        let usage = observed.usage;
        if usage.voluntary_switches > 0 {
            return Err(LawFault::Blocked {
                voluntary_switches: usage.voluntary_switches,
                wall_ns: usage.wall_ns,
            });
        }
        check_currents(&currents, limits.max_current_a)?;
        self.overrun_bits = (self.overrun_bits << 1) | u16::from(usage.cpu_ns > limits.budget_ns);
        let overruns = self.overrun_bits.count_ones();
        if overruns >= limits.overruns.max(1) {
            return Err(LawFault::Overrun {
                took_ns: usage.cpu_ns,
                budget_ns: limits.budget_ns,
                overruns,
            });
        }
        Ok(currents)
    }
}

/// A law ready for the real-time thread.
pub struct ActiveLaw {
    generation: u64,
    name: [u8; LAW_NAME_BYTES],
    pub(crate) body: LawBody,
    pub(crate) guard: StepGuard,
    /// Which file and parameters made it (what a keyframe names).
    pub(crate) identity: LawIdentity,
    /// A fault judged outside a step (a failed state save), reported by the next step.
    pub(crate) pending_fault: Option<LawFault>,
}

impl ActiveLaw {
    /// A plugin instance installed as `generation` (≥ 1).
    pub fn plugin(law: PluginLaw, generation: u64) -> Self {
        Self {
            generation,
            name: Command::encode_law_name(law.name()),
            body: LawBody::Plugin(law),
            guard: StepGuard::new(StepSide::Loop),
            identity: LawIdentity::UNKNOWN,
            pending_fault: None,
        }
    }

    /// An FMU instance installed as `generation` (≥ 1).
    pub fn fmu(law: FmuLaw, generation: u64) -> Self {
        Self {
            generation,
            name: Command::encode_law_name(law.name()),
            body: LawBody::Fmu(law),
            guard: StepGuard::new(StepSide::Loop),
            identity: LawIdentity::UNKNOWN,
            pending_fault: None,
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
            guard: StepGuard::new(StepSide::Loop),
            identity: LawIdentity::UNKNOWN,
            pending_fault: None,
        }
    }

    /// This law, named by `identity` (the loader sets it; a keyframe records it).
    pub fn with_identity(mut self, identity: LawIdentity) -> Self {
        self.identity = identity;
        self
    }

    /// Which file and parameters made this law.
    pub fn identity(&self) -> &LawIdentity {
        &self.identity
    }

    /// Which install this is ([`SAFE_GENERATION`] for the safe law).
    pub fn generation(&self) -> u64 {
        self.generation
    }

    /// What a keyframe slot holding this law says it is.
    pub fn slot_kind(&self) -> skyloop_shared_types::messages::LawSlotKind {
        use skyloop_shared_types::messages::LawSlotKind;
        match self.body {
            LawBody::Plugin(_) => LawSlotKind::Plugin,
            LawBody::Fmu(_) => LawSlotKind::Fmu,
            LawBody::Safe { .. } => LawSlotKind::Safe,
        }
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
            LawBody::Fmu(_) | LawBody::Safe { .. } => None,
        }
    }

    /// Hands what an FMU law logged to `f` and empties its log (off the loop: the manager
    /// calls it when the instance retires); how many messages, and how many were lost.
    pub fn drain_log(&self, mut f: impl FnMut(&skyloop_fmi::FmuMessage)) -> (usize, u64) {
        match &self.body {
            LawBody::Fmu(law) => (law.drain_messages(&mut f), law.lost_messages()),
            LawBody::Plugin(_) | LawBody::Safe { .. } => (0, 0),
        }
    }

    /// One step on the loop thread: the currents, or the fault that takes this law out
    /// at this tick ([`StepGuard::step`]). Allocates nothing.
    #[allow(clippy::result_large_err)] // As `StepGuard::step`: no allocation for a fault.
    pub fn step(&mut self, input: &LawInput, limits: &StepLimits) -> Result<[f64; 4], LawFault> {
        if let Some(fault) = self.pending_fault.take() {
            return Err(fault);
        }
        match &mut self.body {
            LawBody::Safe { current_a } => Ok(*current_a),
            LawBody::Plugin(law) => self.guard.step(law, input, limits),
            LawBody::Fmu(law) => self.guard.step(law, input, limits),
        }
    }
}

impl ActiveLaw {
    /// The law's own step, without the guard's probes or checks: what a benchmark
    /// compares to [`ActiveLaw::step`] (never the loop's path).
    #[allow(clippy::result_large_err)] // As `ActiveLaw::step`: no allocation for a fault.
    pub fn step_unguarded(&mut self, input: &LawInput) -> Result<[f64; 4], StepFault> {
        match &mut self.body {
            LawBody::Safe { current_a } => Ok(*current_a),
            LawBody::Plugin(law) => law.step(input),
            LawBody::Fmu(law) => law.step(input),
        }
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
