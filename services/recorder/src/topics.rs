//! What `--topics` may name: the groups of topics a recording can hold, and
//! [`TopicSelection`], the set chosen. A group is one name on the command line for one or
//! more MCAP topics (`events` is the four event topics, `keyframes` the observer's and the
//! controller's snapshots); the taps that read each group are listed in
//! [`crate::taps::TAPS`].

use crate::error::RecorderError;

/// Every group, in the order `--topics` lists them, with what it records.
pub const GROUPS: [(&str, &str); 7] = [
    (
        "measurement",
        "/measurement: the plant's sensors and true state",
    ),
    ("truth", "/truth: the plant's ride comfort and status"),
    ("estimate", "/estimate: the observer's estimates"),
    ("command", "/command: the controller's commands"),
    (
        "events",
        "/events/plant, /events/observer, /events/controller, /events/laws",
    ),
    ("gaps", "/gaps: the recorder's records of what it missed"),
    (
        "keyframes",
        "/keyframe/observer, /keyframe/controller: the snapshots a replay starts from",
    ),
];

/// The default of `--topics`: every group.
pub const DEFAULT_TOPICS: &str = "measurement,truth,estimate,command,events,gaps,keyframes";

/// The groups chosen (`--topics`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TopicSelection {
    chosen: [bool; GROUPS.len()],
}

impl Default for TopicSelection {
    fn default() -> Self {
        Self {
            chosen: [true; GROUPS.len()],
        }
    }
}

impl TopicSelection {
    /// Parses a comma-separated list of group names (spaces around names allowed);
    /// refuses an unknown name and an empty list.
    pub fn parse(list: &str) -> Result<Self, RecorderError> {
        let mut chosen = [false; GROUPS.len()];
        for name in list.split(',').map(str::trim).filter(|n| !n.is_empty()) {
            let index = GROUPS.iter().position(|(g, _)| *g == name).ok_or_else(|| {
                RecorderError::UnknownTopic {
                    name: name.to_string(),
                    known: known(),
                }
            })?;
            chosen[index] = true;
        }
        if !chosen.contains(&true) {
            return Err(RecorderError::NoTopics { known: known() });
        }
        Ok(Self { chosen })
    }

    /// True when the group `name` is recorded (an unknown name is not).
    pub fn has(&self, name: &str) -> bool {
        GROUPS
            .iter()
            .position(|(g, _)| *g == name)
            .is_some_and(|i| self.chosen[i])
    }

    /// The names chosen, comma-separated, in [`GROUPS`] order.
    pub fn names(&self) -> String {
        GROUPS
            .iter()
            .zip(self.chosen)
            .filter(|(_, c)| *c)
            .map(|((g, _), _)| *g)
            .collect::<Vec<_>>()
            .join(",")
    }
}

fn known() -> String {
    GROUPS
        .iter()
        .map(|(g, _)| *g)
        .collect::<Vec<_>>()
        .join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_is_every_group_and_a_list_chooses_some() {
        let all = TopicSelection::parse(DEFAULT_TOPICS).unwrap();
        assert_eq!(all, TopicSelection::default());
        assert_eq!(all.names(), DEFAULT_TOPICS);
        let some = TopicSelection::parse(" command, measurement ").unwrap();
        assert!(some.has("measurement") && some.has("command"));
        assert!(!some.has("truth") && !some.has("events") && !some.has("gaps"));
        assert_eq!(some.names(), "measurement,command");
    }

    #[test]
    fn an_unknown_name_and_an_empty_list_are_refused_naming_the_known_ones() {
        let e = TopicSelection::parse("measurement,stats").unwrap_err();
        assert!(
            e.to_string().contains("unknown topic `stats`") && e.to_string().contains("keyframes"),
            "{e}"
        );
        assert!(e.is_usage());
        let e = TopicSelection::parse(" , ").unwrap_err();
        assert!(e.to_string().contains("nothing to record"), "{e}");
    }
}
