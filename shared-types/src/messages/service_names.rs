//! Service names of the loop, under an instance namespace, so that two loops (or parallel
//! tests) never collide. The names live here and nowhere else.

/// The default instance.
pub const DEFAULT_INSTANCE: &str = "skyloop";

/// The topics of the loop; each has a publish-subscribe service and a paired event
/// service (a WaitSet or Listener can only wait on events).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Topic {
    /// Plant → observer.
    Measurement,
    /// Plant → evaluators.
    Truth,
    /// Observer → controller.
    Estimate,
    /// Controller → plant.
    Command,
    /// A service's events ([`super::ServiceEvent`]): starts, law take-overs, refusals,
    /// faults. Written off the loop thread; its services keep a short history.
    Events(EventSource),
    /// A service's [`super::Stats`], once a second, written by its supervision thread.
    /// Its services keep a short history: a late reader gets the latest at once.
    Stats(super::StatsSource),
}

/// The writer of an event topic (one writer per topic: the controller's start and its law
/// manager's law events come from two threads, so they are two topics).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum EventSource {
    /// The plant's start.
    Plant,
    /// The observer's start.
    Observer,
    /// The controller's start.
    Controller,
    /// The controller's law manager: take-overs, refused swaps, faults.
    Laws,
}

impl EventSource {
    /// Every source, in a fixed order.
    pub const ALL: [EventSource; 4] = [
        EventSource::Plant,
        EventSource::Observer,
        EventSource::Controller,
        EventSource::Laws,
    ];

    /// Its name (`plant`, `observer`, `controller`, `laws`).
    pub fn name(self) -> &'static str {
        match self {
            EventSource::Plant => "plant",
            EventSource::Observer => "observer",
            EventSource::Controller => "controller",
            EventSource::Laws => "laws",
        }
    }
}

impl Topic {
    fn leaf(self) -> &'static str {
        match self {
            Topic::Measurement => "measurement",
            Topic::Truth => "truth",
            Topic::Estimate => "estimate",
            Topic::Command => "command",
            Topic::Events(EventSource::Plant) => "events/plant",
            Topic::Events(EventSource::Observer) => "events/observer",
            Topic::Events(EventSource::Controller) => "events/controller",
            Topic::Events(EventSource::Laws) => "events/laws",
            Topic::Stats(super::StatsSource::Plant) => "stats/plant",
            Topic::Stats(super::StatsSource::Observer) => "stats/observer",
            Topic::Stats(super::StatsSource::Controller) => "stats/controller",
        }
    }

    /// The topic's name under an instance (`measurement`, `events/laws`, …).
    pub fn name(self) -> &'static str {
        self.leaf()
    }

    /// True for an event or stats topic (a short history for late readers, small
    /// buffers), false for the loop's data topics (no history: a tick's message is stale
    /// at once).
    pub fn is_event_log(self) -> bool {
        matches!(self, Topic::Events(_) | Topic::Stats(_))
    }
}

/// Names of one instance's services.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ServiceNames {
    instance: String,
}

impl ServiceNames {
    /// The names for `instance`; instance names are `[A-Za-z0-9_-]{1,64}`.
    pub fn new(instance: &str) -> Result<Self, String> {
        let ok = !instance.is_empty()
            && instance.len() <= 64
            && instance
                .bytes()
                .all(|b| b.is_ascii_alphanumeric() || b == b'_' || b == b'-');
        if !ok {
            return Err(format!(
                "invalid instance name `{}`: use 1–64 characters of A–Z, a–z, 0–9, '_' or '-'",
                crate::config::cut_long_runs(instance)
            ));
        }
        Ok(Self {
            instance: instance.to_string(),
        })
    }

    /// The instance name.
    pub fn instance(&self) -> &str {
        &self.instance
    }

    /// The publish-subscribe service of `topic`.
    pub fn data(&self, topic: Topic) -> String {
        format!("{}/{}", self.instance, topic.leaf())
    }

    /// The event service paired with `topic`.
    pub fn event(&self, topic: Topic) -> String {
        format!("{}/{}/event", self.instance, topic.leaf())
    }

    /// The request-response service of the controller's law manager (`skyloop law`).
    pub fn law_control(&self) -> String {
        format!("{}/law-control", self.instance)
    }

    /// The iceoryx2 file prefix of the instance: every shared-memory and lock file of one
    /// instance carries it, so instances are isolated and can be cleaned up by prefix.
    pub fn iceoryx_prefix(&self) -> String {
        format!("skyloop_{}_", self.instance)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_namespaced_by_instance() {
        let a = ServiceNames::new("a").unwrap();
        let b = ServiceNames::new("b").unwrap();
        assert_ne!(a.data(Topic::Command), b.data(Topic::Command));
        assert_ne!(a.iceoryx_prefix(), b.iceoryx_prefix());
        assert_eq!(a.event(Topic::Estimate), "a/estimate/event");
    }

    #[test]
    fn bad_instance_names_are_refused() {
        for bad in ["", "a/b", "x y", &"z".repeat(65)] {
            assert!(ServiceNames::new(bad).is_err(), "{bad}");
        }
        // A huge name is not echoed whole.
        let e = ServiceNames::new(&"z".repeat(1_000_000)).unwrap_err();
        assert!(e.len() < 300, "{} bytes", e.len());
    }
}
