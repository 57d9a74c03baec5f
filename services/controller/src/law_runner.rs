//! The real-time side of the control law, and the hot-swap hand-over: [`LawRunner::step`]
//! runs the current law on each estimate and, at the tick boundary, takes a validated law
//! the manager offered through [`crate::swap_channels`] and installs it (`install`); it
//! keeps the previous law warm (it is stepped on the same estimates, so that it can take
//! over with its state current), and on a fault of the running law hands the very same
//! tick to the previous law — or to the compiled-in safe law — so that no command is
//! lost. For `slew_ticks` ticks after any change of law, each damper's current moves by at
//! most `slew_limit_a_per_tick` per tick from the last command: the hand-over is
//! bumpless.
//!
//! Nothing here allocates, locks, logs or loops without bound: instances leave through the
//! retired ring to be destroyed by the manager, events through the event ring.

use crate::active_law::{ActiveLaw, LawFault, StepLimits};
use crate::swap_channels::{LawEvent, RealtimeEnd, TakeOverCause};
use skyloop_law_abi::LawInput;
use skyloop_shared_types::config::{LawFallback, SwapConfig};
use skyloop_shared_types::messages::{CommandStatus, SlewSnapshot, LAW_NAME_BYTES};
use std::mem;

/// Limits the change of each current per tick for a number of ticks after a change of law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlewLimiter {
    limit_a_per_tick: f64,
    ticks: u32,
    remaining: u32,
    last_a: Option<[f64; 4]>,
}

impl SlewLimiter {
    /// `limit_a_per_tick` over `ticks` ticks after each [`SlewLimiter::start`].
    pub fn new(limit_a_per_tick: f64, ticks: u32) -> Self {
        Self {
            limit_a_per_tick,
            ticks,
            remaining: 0,
            last_a: None,
        }
    }

    /// A new law takes over: limit the next ticks.
    pub fn start(&mut self) {
        self.remaining = self.ticks;
    }

    /// The limiter's state, for a keyframe.
    pub fn snapshot(&self) -> SlewSnapshot {
        SlewSnapshot {
            remaining_ticks: self.remaining,
            has_last: u32::from(self.last_a.is_some()),
            last_a: self.last_a.unwrap_or([0.0; 4]),
        }
    }

    /// Takes the state a keyframe recorded (its limit and length stay this limiter's:
    /// they come from the configuration).
    pub fn restore(&mut self, snapshot: &SlewSnapshot) {
        self.remaining = snapshot.remaining_ticks.min(self.ticks);
        self.last_a = (snapshot.has_last != 0).then_some(snapshot.last_a);
    }

    /// The currents to command; true if the limit changed any of them.
    pub fn apply(&mut self, mut currents_a: [f64; 4]) -> ([f64; 4], bool) {
        let mut limited = false;
        if self.remaining > 0 {
            self.remaining -= 1;
            if let Some(last) = self.last_a {
                for (c, l) in currents_a.iter_mut().zip(last) {
                    let bounded = c.clamp(l - self.limit_a_per_tick, l + self.limit_a_per_tick);
                    limited |= bounded != *c;
                    *c = bounded;
                }
            }
        }
        self.last_a = Some(currents_a);
        (currents_a, limited)
    }
}

/// A fault to judge a law by at one tick ([`LawRunner::step_with`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ForcedFault {
    /// Generation of the law judged faulty.
    pub generation: u64,
    /// The fault.
    pub fault: LawFault,
}

/// One tick's result.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LawStep {
    /// The currents to command, A.
    pub current_a: [f64; 4],
    /// `CommandStatus` flags for the command.
    pub flags: u32,
    /// Name of the law that produced the currents.
    pub law_name: [u8; LAW_NAME_BYTES],
}

/// The current law, the warm previous one and the safe law, on the real-time thread.
pub struct LawRunner {
    end: RealtimeEnd,
    current: Box<ActiveLaw>,
    previous: Option<Box<ActiveLaw>>,
    safe_spare: Option<Box<ActiveLaw>>,
    safe_current_a: f64,
    fallback: LawFallback,
    limits: StepLimits,
    slew: SlewLimiter,
    /// Laws installed by swaps.
    pub swaps: u64,
    /// Faults (of the running or the warm law).
    pub faults: u64,
}

impl LawRunner {
    /// Runs `initial` (generation ≥ 1) with the given rules; the safe law runs at
    /// `safe_current_a`.
    pub fn new(
        end: RealtimeEnd,
        initial: Box<ActiveLaw>,
        safe_current_a: f64,
        fallback: LawFallback,
        limits: StepLimits,
        swap: &SwapConfig,
    ) -> Self {
        Self {
            end,
            current: initial,
            previous: None,
            safe_spare: Some(Box::new(ActiveLaw::safe(safe_current_a))),
            safe_current_a,
            fallback,
            limits,
            slew: SlewLimiter::new(swap.slew_limit_a_per_tick, swap.slew_ticks),
            swaps: 0,
            faults: 0,
        }
    }

    /// Generation of the running law.
    pub fn current_generation(&self) -> u64 {
        self.current.generation()
    }

    /// The running law and the warm previous one, with the slew limiter: what a
    /// keyframe saves ([`crate::keyframe::capture`]).
    pub(crate) fn parts_mut(&mut self) -> (&mut ActiveLaw, Option<&mut ActiveLaw>, &SlewLimiter) {
        (&mut self.current, self.previous.as_deref_mut(), &self.slew)
    }

    /// Puts the runner in the state of a keyframe ([`crate::keyframe::restore_into`]):
    /// `current` runs, `previous` is warm, the slew limiter and the counters continue
    /// from theirs. The laws replaced are dropped here (off the loop). Keeps the one safe
    /// instance in the spare slot unless a slot holds it.
    pub(crate) fn replace_parts(
        &mut self,
        current: Box<ActiveLaw>,
        previous: Option<Box<ActiveLaw>>,
        slew: &SlewSnapshot,
        swaps: u64,
        faults: u64,
    ) {
        let holds_safe = current.is_safe() || previous.as_ref().is_some_and(|p| p.is_safe());
        self.current = current;
        self.previous = previous;
        self.safe_spare = if holds_safe {
            None
        } else {
            Some(Box::new(ActiveLaw::safe(self.safe_current_a)))
        };
        self.slew.restore(slew);
        self.swaps = swaps;
        self.faults = faults;
    }

    /// The safe law's current, A (what a restored safe slot runs at).
    pub fn safe_current_a(&self) -> f64 {
        self.safe_current_a
    }

    /// The currents for `input` (the estimate of tick `input.tick`).
    pub fn step(&mut self, input: &LawInput) -> LawStep {
        self.step_with(input, None)
    }

    /// [`LawRunner::step`], with the law of generation `forced.generation` (the running
    /// or the warm one) judged faulty at this tick whatever its step returns: `skyloop
    /// replay` re-enacts a recorded fault that depended on timing (an overrun, a blocked
    /// step), which a replay cannot reproduce by computing.
    #[allow(clippy::result_large_err)] // Faults by value: see `ActiveLaw::step`.
    pub fn step_with(&mut self, input: &LawInput, forced: Option<ForcedFault>) -> LawStep {
        let tick = input.tick;
        let mut flags = 0;
        if let Some(new) = self.end.slot.take() {
            self.install(new, tick);
            flags |= CommandStatus::LAW_SWAPPED;
        }
        let judge = |law: &mut ActiveLaw, limits: &StepLimits| {
            let result = law.step(input, limits);
            match forced {
                Some(f) if f.generation == law.generation() => Err(f.fault),
                _ => result,
            }
        };
        let result = judge(&mut self.current, &self.limits);
        // The warm law sees every estimate the running one sees.
        let mut warm = self.previous.as_mut().map(|p| judge(p, &self.limits));
        if let Some(Err(fault)) = warm {
            self.report_fault(tick, self.previous_generation(), fault);
            if let Some(p) = self.previous.take() {
                self.retire(p, tick);
            }
            warm = None;
        }
        let currents = match result {
            Ok(c) => c,
            Err(fault) => {
                flags |= CommandStatus::LAW_FAULT;
                self.report_fault(tick, self.current.generation(), fault);
                let (replacement, c) = match (self.previous.take(), warm) {
                    (Some(p), Some(Ok(c))) => (p, c),
                    (p, _) => {
                        if let Some(p) = p {
                            self.retire(p, tick);
                        }
                        (self.take_safe(), [self.safe_current_a; 4])
                    }
                };
                let faulty = mem::replace(&mut self.current, replacement);
                self.retire(faulty, tick);
                self.slew.start();
                self.report_arrangement(tick, TakeOverCause::Fallback);
                c
            }
        };
        if self.current.is_safe() {
            flags |= CommandStatus::SAFE_LAW;
        }
        let (current_a, limited) = self.slew.apply(currents);
        if limited {
            flags |= CommandStatus::SLEW_LIMITED;
        }
        // A full history ring means the manager is behind; it catches up with newer ones.
        let _ = self.end.history.push(*input);
        LawStep {
            current_a,
            flags,
            law_name: *self.current.encoded_name(),
        }
    }

    fn install(&mut self, new: Box<ActiveLaw>, tick: u64) {
        let old = mem::replace(&mut self.current, new);
        match self.fallback {
            LawFallback::Previous => {
                if let Some(p) = self.previous.replace(old) {
                    self.retire(p, tick);
                }
            }
            LawFallback::Safe => self.retire(old, tick),
        }
        self.swaps += 1;
        self.slew.start();
        self.report_arrangement(tick, TakeOverCause::Swap);
    }

    fn previous_generation(&self) -> u64 {
        self.previous.as_ref().map_or(0, |p| p.generation())
    }

    fn take_safe(&mut self) -> Box<ActiveLaw> {
        // Exactly one safe instance exists: in the spare slot unless it is the current or
        // the previous law, and a law that just faulted is neither. The allocation below
        // is therefore unreachable; it is there so that a broken invariant degrades to an
        // allocation, not to a panic on the real-time thread.
        self.safe_spare
            .take()
            .unwrap_or_else(|| Box::new(ActiveLaw::safe(self.safe_current_a)))
    }

    fn retire(&mut self, law: Box<ActiveLaw>, tick: u64) {
        if law.is_safe() {
            self.safe_spare = Some(law);
            return;
        }
        if let Err(rtrb::PushError::Full(law)) = self.end.retired.push(law) {
            let generation = law.generation();
            drop(law);
            self.end
                .emit(LawEvent::DestroyedInLoop { tick, generation });
        }
    }

    fn report_fault(&mut self, tick: u64, generation: u64, fault: LawFault) {
        self.faults += 1;
        self.end.emit(LawEvent::Fault {
            tick,
            generation,
            fault,
        });
    }

    fn report_arrangement(&mut self, tick: u64, cause: TakeOverCause) {
        let current = self.current.generation();
        let previous = self.previous.as_ref().map(|p| p.generation());
        self.end.emit(LawEvent::Arrangement {
            tick,
            current,
            previous,
            cause,
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_slew_limit_applies_only_after_a_start_and_only_for_its_ticks() {
        let mut s = SlewLimiter::new(0.1, 3);
        assert_eq!(s.apply([0.0; 4]), ([0.0; 4], false));
        assert_eq!(s.apply([1.0; 4]), ([1.0; 4], false), "no change of law yet");
        s.start();
        let (c, limited) = s.apply([0.0, 1.0, 1.5, 2.0]);
        assert!(limited);
        assert_eq!(c, [0.9, 1.0, 1.1, 1.1]);
        assert_eq!(s.apply([0.0; 4]).0, [0.8, 0.9, 1.0, 1.0]);
        let (c, _) = s.apply([0.0; 4]);
        assert!((c[0] - 0.7).abs() < 1e-12);
        assert_eq!(s.apply([0.0; 4]), ([0.0; 4], false), "three ticks only");
    }
}
