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
}

impl Topic {
    fn leaf(self) -> &'static str {
        match self {
            Topic::Measurement => "measurement",
            Topic::Truth => "truth",
            Topic::Estimate => "estimate",
            Topic::Command => "command",
        }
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
