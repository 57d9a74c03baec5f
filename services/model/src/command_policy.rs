//! What the plant does with the command due at a tick (docs/design.md §2): a fresh command is
//! applied; a missing one holds the last currents; after `miss_limit` consecutive misses
//! the dampers go to the safe current until a fresh command arrives. The plant service and
//! the in-process replay of a run with misses share this code, so a real-time run with
//! misses can be reproduced bit for bit.

use skyloop_shared_types::state::DamperCurrents;

/// The miss policy and its state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CommandPolicy {
    miss_limit: u32,
    safe: DamperCurrents,
    consecutive_misses: u32,
    in_safe_state: bool,
}

/// What to do at this tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Decision {
    /// Apply these (fresh) currents.
    Apply(DamperCurrents),
    /// Keep the currents of the last tick.
    Hold,
    /// Drive the safe current.
    Safe(DamperCurrents),
}

impl CommandPolicy {
    /// Safe state after `miss_limit` (≥ 1) consecutive misses, at `safe_current_a`.
    pub fn new(miss_limit: u32, safe_current_a: f64) -> Self {
        Self {
            miss_limit: miss_limit.max(1),
            safe: DamperCurrents::uniform(safe_current_a),
            consecutive_misses: 0,
            in_safe_state: false,
        }
    }

    /// Decides for one tick, given the fresh command if one arrived in time.
    pub fn on_tick(&mut self, fresh: Option<DamperCurrents>) -> Decision {
        match fresh {
            Some(c) => {
                self.consecutive_misses = 0;
                self.in_safe_state = false;
                Decision::Apply(c)
            }
            None => {
                self.consecutive_misses = self.consecutive_misses.saturating_add(1);
                if self.consecutive_misses >= self.miss_limit {
                    self.in_safe_state = true;
                    Decision::Safe(self.safe)
                } else {
                    Decision::Hold
                }
            }
        }
    }

    /// True while in the safe state.
    pub fn in_safe_state(&self) -> bool {
        self.in_safe_state
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn holds_then_goes_safe_then_recovers() {
        let mut p = CommandPolicy::new(3, 1.0);
        let c = DamperCurrents::uniform(0.5);
        assert_eq!(p.on_tick(Some(c)), Decision::Apply(c));
        assert_eq!(p.on_tick(None), Decision::Hold);
        assert_eq!(p.on_tick(None), Decision::Hold);
        assert_eq!(
            p.on_tick(None),
            Decision::Safe(DamperCurrents::uniform(1.0))
        );
        assert!(p.in_safe_state());
        assert_eq!(
            p.on_tick(None),
            Decision::Safe(DamperCurrents::uniform(1.0))
        );
        assert_eq!(p.on_tick(Some(c)), Decision::Apply(c));
        assert!(!p.in_safe_state());
    }
}
