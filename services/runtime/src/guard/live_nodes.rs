//! Who keeps an instance in use when no claim is held: the live iceoryx2 nodes of its
//! prefix (a `skyloop record`, a bridge, a `skyloop top` …), named by process — PID,
//! command line (from /proc, else the executable iceoryx2 recorded) and node names — so
//! that `skyloop cleanup`'s refusal says which processes to stop.

use iceoryx2::node::NodeDetails;
use std::collections::BTreeMap;

/// A process's command line as `ps` shows it (arguments joined by spaces), cut to 120
/// characters; `None` when /proc does not give it (the process is gone, or hidden).
/// `pid` is a number or `self`.
pub fn command_line(pid: &str) -> Option<String> {
    let raw = std::fs::read(format!("/proc/{pid}/cmdline")).ok()?;
    let command = raw
        .split(|b| *b == 0)
        .filter(|a| !a.is_empty())
        .map(|a| String::from_utf8_lossy(a).into_owned())
        .collect::<Vec<_>>()
        .join(" ");
    (!command.is_empty()).then(|| cut(&command, 120))
}

/// `text` cut to at most `max` characters (an ellipsis marks the cut).
pub fn cut(text: &str, max: usize) -> String {
    match text.char_indices().nth(max) {
        Some((at, _)) => format!("{}…", &text[..at]),
        None => text.to_string(),
    }
}

/// The live nodes by process: `PID 4242 `skyloop record --instance i …` (node
/// `skyloop-recorder`); PID 4250 …`; nodes whose details this process cannot read are
/// counted at the end. `details` holds one entry per live node.
pub fn describe(details: &[Option<NodeDetails>]) -> String {
    let mut by_pid: BTreeMap<i32, (String, Vec<String>)> = BTreeMap::new();
    let mut unreadable = 0usize;
    for node in details {
        let Some(node) = node else {
            unreadable += 1;
            continue;
        };
        let pid = node.process_id().value();
        let entry = by_pid.entry(pid).or_insert_with(|| {
            let command =
                command_line(&pid.to_string()).unwrap_or_else(|| node.executable().to_string());
            (command, Vec::new())
        });
        entry.1.push(format!("`{}`", node.name().as_str()));
    }
    let mut parts: Vec<String> = by_pid
        .into_iter()
        .map(|(pid, (command, names))| {
            let noun = if names.len() == 1 { "node" } else { "nodes" };
            format!("PID {pid} `{command}` ({noun} {})", names.join(", "))
        })
        .collect();
    if unreadable > 0 {
        parts.push(format!("{unreadable} whose process this user cannot see"));
    }
    parts.join("; ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn this_process_has_a_command_line() {
        let own = command_line("self").unwrap();
        let exe = std::env::current_exe().unwrap();
        let name = exe.file_name().unwrap().to_string_lossy();
        assert!(own.contains(&*name), "{own}");
        assert_eq!(command_line("0"), None, "PID 0 has no /proc entry");
    }

    #[test]
    fn long_texts_are_cut_with_an_ellipsis() {
        assert_eq!(cut("abcdef", 3), "abc…");
        assert_eq!(cut("abc", 3), "abc");
    }

    #[test]
    fn nodes_without_details_are_counted() {
        assert_eq!(
            describe(&[None, None]),
            "2 whose process this user cannot see"
        );
    }
}
