//! What a recording misses, per topic: the ticks a topic's stream jumped over (the
//! recorder fell behind, or nobody published them: a service was down), the ticks before
//! the recording's first one (a recorder started mid-run), and a stream whose ticks went
//! back (its writer restarted). Tick numbers make this exact without any help from the
//! publishers: every message of the loop carries its tick, one per tick per topic.

/// A span of ticks a topic's recording does not have.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MissingTicks {
    /// First tick missing.
    pub first_tick: u64,
    /// Last tick missing.
    pub last_tick: u64,
    /// Why, as far as the recorder knows.
    pub reason: String,
}

/// Follows one topic's ticks.
#[derive(Debug, Clone, Default)]
pub struct TickFollower {
    next: Option<u64>,
    /// Ticks recorded.
    pub recorded: u64,
    /// Ticks known to be missing.
    pub missing: u64,
}

impl TickFollower {
    /// Takes a message of `tick`; returns what is missing before it, if anything.
    /// `fell_behind` says whether the recorder lost messages of this topic since the
    /// previous one (then that is the reason; else the tick was not published).
    pub fn take(&mut self, tick: u64, fell_behind: bool) -> Option<MissingTicks> {
        self.recorded += 1;
        let gap = match self.next {
            None if tick > 0 => Some(MissingTicks {
                first_tick: 0,
                last_tick: tick - 1,
                reason: "before the recording started (the recorder joined a running loop)".into(),
            }),
            Some(next) if tick > next => Some(MissingTicks {
                first_tick: next,
                last_tick: tick - 1,
                reason: if fell_behind {
                    "lost by the recorder: it fell behind and its buffer overflowed".into()
                } else {
                    "not received: not published (the writer was stopped or restarting)".into()
                },
            }),
            Some(next) if tick < next => Some(MissingTicks {
                first_tick: tick,
                last_tick: next - 1,
                reason: format!(
                    "ticks went back from {} to {tick}: the writer restarted; ticks \
                     {tick}..={} are recorded twice, from two runs",
                    next - 1,
                    next - 1
                ),
            }),
            _ => None,
        };
        if let Some(g) = &gap {
            if tick >= g.first_tick && g.last_tick < tick {
                self.missing += g.last_tick - g.first_tick + 1;
            }
        }
        self.next = Some(tick + 1);
        gap
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_continuous_stream_from_zero_has_no_gap() {
        let mut f = TickFollower::default();
        for k in 0..100 {
            assert_eq!(f.take(k, false), None, "tick {k}");
        }
        assert_eq!((f.recorded, f.missing), (100, 0));
    }

    #[test]
    fn a_jump_is_a_gap_named_by_its_cause() {
        let mut f = TickFollower::default();
        f.take(0, false);
        f.take(1, false);
        let g = f.take(5, true).unwrap();
        assert_eq!((g.first_tick, g.last_tick), (2, 4));
        assert!(g.reason.contains("fell behind"), "{}", g.reason);
        let g = f.take(9, false).unwrap();
        assert_eq!((g.first_tick, g.last_tick), (6, 8));
        assert!(g.reason.contains("not published"), "{}", g.reason);
        assert_eq!(f.missing, 6);
    }

    #[test]
    fn a_late_start_and_a_restart_are_named() {
        let mut f = TickFollower::default();
        let g = f.take(700, false).unwrap();
        assert_eq!((g.first_tick, g.last_tick), (0, 699));
        assert!(g.reason.contains("before the recording started"));
        f.take(701, false);
        let g = f.take(0, false).unwrap();
        assert_eq!((g.first_tick, g.last_tick), (0, 701));
        assert!(g.reason.contains("restarted"), "{}", g.reason);
        assert_eq!(f.missing, 700, "a restart is not missing ticks");
        assert_eq!(
            f.take(1, false),
            None,
            "the new run goes on from its tick 0"
        );
    }
}
