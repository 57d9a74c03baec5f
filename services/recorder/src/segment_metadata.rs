//! The metadata every segment opens with, so that each file can be replayed on its own
//! (the first segment has the events themselves; a later one only this):
//! - `skyloop`: the recorder's own ([`base_metadata`]): instance, version, host, kernel,
//!   clock, the offset to Unix time, its PID, the segment number, and what its caller
//!   adds (command line, git revision, duration).
//! - `started/<service>` (`plant`, `observer`, `controller`, `laws`), one per service
//!   whose start event was seen: `pid`, `service`, `version`, `config.<name>` (RON),
//!   `option.<name>`, and `event`: the whole start event as its JSON record, exactly as
//!   on `/events/<service>` (schema `skyloop.ServiceEvent`), which decodes with
//!   `Recordable::from_record` like a message of that topic.
//! - `law_in_force`: the last take-over seen on `/events/laws` (the law the controller
//!   runs when the segment starts): `tick`, `law`, `from_law`, `generation`, and
//!   `event` (its JSON record, as on `/events/laws`).

use skyloop_recording::Recordable;
use skyloop_shared_types::messages::{ServiceEvent, StartedInfo};
use std::collections::BTreeMap;

/// Name of the metadata record of the law in force.
pub const LAW_IN_FORCE: &str = "law_in_force";

/// The recorder's own metadata (`skyloop`), with `extra` (the caller's) over it.
pub fn base_metadata(instance: &str, extra: &BTreeMap<String, String>) -> BTreeMap<String, String> {
    let mut m = BTreeMap::new();
    m.insert("instance".into(), instance.to_string());
    m.insert("skyloop_version".into(), env!("CARGO_PKG_VERSION").into());
    let uname = nix::sys::utsname::uname().ok();
    let text = |f: fn(&nix::sys::utsname::UtsName) -> &std::ffi::OsStr| {
        uname
            .as_ref()
            .map(|u| f(u).to_string_lossy().into_owned())
            .unwrap_or_default()
    };
    m.insert("host".into(), text(|u| u.nodename()));
    m.insert(
        "kernel".into(),
        format!(
            "{} {} {}",
            text(|u| u.sysname()),
            text(|u| u.release()),
            text(|u| u.machine())
        ),
    );
    m.insert(
        "clock".into(),
        "log_time and publish_time: CLOCK_MONOTONIC, ns".into(),
    );
    let mono = skyloop_runtime::clock::now_ns();
    let unix = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos() as u64)
        .unwrap_or(0);
    m.insert(
        "monotonic_to_unix_offset_ns".into(),
        (unix as i128 - mono as i128).to_string(),
    );
    m.insert("recorder_pid".into(), std::process::id().to_string());
    m.extend(extra.iter().map(|(k, v)| (k.clone(), v.clone())));
    m
}

/// The event as its JSON record (as written on its topic).
fn event_json(e: &ServiceEvent) -> String {
    serde_json::to_string(&e.to_record()).unwrap_or_default()
}

/// A start event as metadata (`started/<service>`).
pub fn started_metadata(e: &ServiceEvent) -> BTreeMap<String, String> {
    let mut out = BTreeMap::new();
    out.insert("pid".into(), e.pid.to_string());
    out.insert("event".into(), event_json(e));
    let text = e.text.as_str().unwrap_or("");
    match serde_json::from_str::<StartedInfo>(text) {
        Ok(info) => {
            out.insert("service".into(), info.service);
            out.insert("version".into(), info.version);
            for (k, v) in info.configs {
                out.insert(format!("config.{k}"), v);
            }
            for (k, v) in info.options {
                out.insert(format!("option.{k}"), v);
            }
        }
        Err(err) => {
            out.insert("unreadable".into(), format!("{err}"));
        }
    }
    out
}

/// A law's take-over as metadata ([`LAW_IN_FORCE`]).
pub fn law_in_force_metadata(e: &ServiceEvent) -> BTreeMap<String, String> {
    let mut out = BTreeMap::new();
    out.insert("tick".into(), e.tick.to_string());
    out.insert("law".into(), e.law.as_str().unwrap_or("").to_string());
    out.insert(
        "from_law".into(),
        e.from_law.as_str().unwrap_or("").to_string(),
    );
    out.insert("generation".into(), e.generation.to_string());
    out.insert("event".into(), event_json(e));
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use skyloop_shared_types::messages::ServiceEventKind;

    #[test]
    fn the_metadata_carries_the_whole_event_which_decodes_back_to_it() {
        let mut e = ServiceEvent::new(ServiceEventKind::LawTookOver);
        e.pid = 42;
        e.tick = 1234;
        e.generation = 3;
        let m = law_in_force_metadata(&e);
        assert_eq!(m["tick"], "1234");
        let record: <ServiceEvent as Recordable>::Record =
            serde_json::from_str(&m["event"]).unwrap();
        let back = ServiceEvent::from_record(record).unwrap();
        assert_eq!(
            (back.kind, back.pid, back.tick, back.generation),
            (e.kind, e.pid, e.tick, e.generation)
        );
        let s = started_metadata(&ServiceEvent::new(ServiceEventKind::Started));
        assert!(
            s.contains_key("event") && s.contains_key("unreadable"),
            "{s:?}"
        );
    }
}
