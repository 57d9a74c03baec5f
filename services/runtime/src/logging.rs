//! Logging through `tracing`, set up once per process by [`init`]. `RUST_LOG` filters; the
//! default is `info`. Never called from inside a real-time loop body.
//!
//! Where the lines go:
//!
//! - **The journal**, natively, when standard error *is* the journal: systemd then sets
//!   `JOURNAL_STREAM=<dev>:<inode>` and, as sd_journal's documentation asks, that pair
//!   must be the device and inode of fd 2 ([`stream_is_journal`]) — a child that merely
//!   inherited the variable but writes its stderr elsewhere (a pipe of `skyloop run`, a
//!   file) logs text there. Every entry then has its own fields (`Journal`): a real
//!   `PRIORITY` (ERROR → 3 err, WARN → 4 warning, INFO → 6 info, DEBUG and TRACE → 7
//!   debug; INFO is *info*, not *notice*, because our info lines are routine — started,
//!   ready, recording), `SYSLOG_IDENTIFIER` and `SERVICE` (the service's name, e.g.
//!   `skyloop-plant`), `INSTANCE` (the loop instance, once known) and one field per
//!   tracing field, named plainly in upper case (`tick` → `TICK`). Plain text on stderr
//!   gives none of this: journald stores each line as one info-level `MESSAGE`, so
//!   `journalctl -p warning` could not tell a refused SCHED_FIFO from `started`.
//! - **Standard error, as text**, otherwise, and when the journal's socket cannot be
//!   opened (said once, as the first line). Colours only when stderr is a terminal.
//!
//! The instance is known only once the configuration is read, well after logging starts:
//! the first event that carries an `instance` field (every service's `started`, the
//! recorder's `recording`) names it for the rest of the process's life, and every later
//! entry carries `INSTANCE`. Entries before it (the start-up's own refusals, such as the
//! real-time warnings) have `SERVICE` and the journal's trusted `_SYSTEMD_UNIT` only.

use std::ffi::OsStr;
use std::io::IsTerminal;
use std::os::fd::AsFd;
use std::sync::OnceLock;
use tracing::field::{Field, Visit};
use tracing::{Event, Subscriber};
use tracing_journald::{Priority, PriorityMappings};
use tracing_subscriber::layer::{Context, SubscriberExt};
use tracing_subscriber::registry::LookupSpan;
use tracing_subscriber::util::SubscriberInitExt;

/// The variable systemd sets when it connects stdout or stderr to the journal.
pub const JOURNAL_STREAM_ENV: &str = "JOURNAL_STREAM";

/// Installs the subscriber once (the journal when stderr is the journal, stderr text
/// otherwise); later calls are ignored.
pub fn init(service: &str) {
    let journal = stream_is_journal(
        std::env::var_os(JOURNAL_STREAM_ENV).as_deref(),
        std::io::stderr(),
    );
    let refused = if journal {
        match Journal::open(service) {
            Ok(layer) => {
                let _ = tracing_subscriber::registry()
                    .with(filter())
                    .with(layer)
                    .try_init();
                tracing::debug!(service, "logging ready (journal)");
                return;
            }
            Err(e) => Some(e),
        }
    } else {
        None
    };
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter())
        .with_writer(std::io::stderr)
        .with_ansi(std::io::stderr().is_terminal())
        .with_target(false)
        .try_init();
    if let Some(e) = refused {
        tracing::warn!(
            service,
            "stderr is the journal, but its socket cannot be opened ({e}); logging to stderr \
             as text"
        );
    }
    tracing::debug!(service, "logging ready");
}

/// `RUST_LOG`, else `info`.
fn filter() -> tracing_subscriber::EnvFilter {
    tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info"))
}

/// The device and inode that `JOURNAL_STREAM` names (`<dev>:<inode>`, decimal).
pub fn parse_journal_stream(value: &OsStr) -> Option<(u64, u64)> {
    let (dev, ino) = value.to_str()?.split_once(':')?;
    Some((dev.parse().ok()?, ino.parse().ok()?))
}

/// Whether `fd` is the journal stream that `journal_stream` (the value of
/// `JOURNAL_STREAM`, if set) names: its device and inode, from fstat(2), are that pair.
/// Absent, malformed, another file, or an fd that cannot be looked at: not the journal.
pub fn stream_is_journal(journal_stream: Option<&OsStr>, fd: impl AsFd) -> bool {
    let Some((dev, ino)) = journal_stream.and_then(parse_journal_stream) else {
        return false;
    };
    match nix::sys::stat::fstat(fd) {
        Ok(st) => st.st_dev == dev && st.st_ino == ino,
        Err(_) => false,
    }
}

/// The priorities of the journal entries (see the module's documentation).
fn priorities() -> PriorityMappings {
    PriorityMappings {
        error: Priority::Error,
        warn: Priority::Warning,
        info: Priority::Informational,
        debug: Priority::Debug,
        trace: Priority::Debug,
    }
}

/// What an event says itself, of the fields the layer adds to every entry.
#[derive(Debug, Default, PartialEq, Eq)]
struct OwnFields {
    /// It has a `service` field.
    service: bool,
    /// Its `instance` field, if it has one.
    instance: Option<String>,
}

impl Visit for OwnFields {
    fn record_str(&mut self, field: &Field, value: &str) {
        match field.name() {
            "service" => self.service = true,
            "instance" => self.instance = Some(value.to_string()),
            _ => {}
        }
    }

    fn record_debug(&mut self, field: &Field, value: &dyn std::fmt::Debug) {
        match field.name() {
            "service" => self.service = true,
            // `%instance` arrives here; its Debug is the Display text.
            "instance" => self.instance = Some(format!("{value:?}")),
            _ => {}
        }
    }
}

impl OwnFields {
    fn of(event: &Event<'_>) -> Self {
        let mut own = Self::default();
        event.record(&mut own);
        own
    }
}

/// The journal layer: tracing-journald's, with the process's `SERVICE` and `INSTANCE`
/// added to every entry that does not carry them itself (so that no entry has a field
/// twice). tracing-journald fixes its extra fields when it is built, so there is one
/// inner layer per combination, each built on first use; the ones with `INSTANCE` only
/// once the instance is known.
struct Journal {
    service: String,
    instance: OnceLock<String>,
    /// No extra field: for events that name their service and instance. It also keeps
    /// the span fields every inner layer reads.
    bare: tracing_journald::Layer,
    /// Indexed by [`Journal::variant`].
    extra: [OnceLock<Option<tracing_journald::Layer>>; 3],
}

impl Journal {
    /// Opens the journal's socket for `service`'s entries.
    fn open(service: &str) -> std::io::Result<Self> {
        Ok(Self {
            service: service.to_string(),
            instance: OnceLock::new(),
            bare: Self::inner(service, std::iter::empty())?,
            extra: Default::default(),
        })
    }

    fn inner<'a>(
        service: &str,
        fields: impl IntoIterator<Item = (&'a str, &'a str)>,
    ) -> std::io::Result<tracing_journald::Layer> {
        Ok(tracing_journald::Layer::new()?
            .with_field_prefix(None)
            .with_syslog_identifier(service.to_string())
            .with_priority_mappings(priorities())
            .with_custom_fields(fields))
    }

    /// Which extra fields an entry needs: `SERVICE` and/or `INSTANCE`, or none (`None`).
    fn variant(add_service: bool, add_instance: bool) -> Option<usize> {
        match (add_service, add_instance) {
            (false, false) => None,
            (true, false) => Some(0),
            (false, true) => Some(1),
            (true, true) => Some(2),
        }
    }

    /// The inner layer for `own`'s event (the bare one if its variant cannot be built).
    fn layer_for(&self, own: &OwnFields) -> &tracing_journald::Layer {
        let instance = self.instance.get().filter(|_| own.instance.is_none());
        let Some(index) = Self::variant(!own.service, instance.is_some()) else {
            return &self.bare;
        };
        self.extra[index]
            .get_or_init(|| {
                let mut fields = Vec::with_capacity(2);
                if !own.service {
                    fields.push(("SERVICE", self.service.as_str()));
                }
                if let Some(instance) = instance {
                    fields.push(("INSTANCE", instance.as_str()));
                }
                Self::inner(&self.service, fields).ok()
            })
            .as_ref()
            .unwrap_or(&self.bare)
    }
}

impl<S> tracing_subscriber::Layer<S> for Journal
where
    S: Subscriber + for<'span> LookupSpan<'span>,
{
    fn on_new_span(
        &self,
        attrs: &tracing::span::Attributes<'_>,
        id: &tracing::span::Id,
        ctx: Context<'_, S>,
    ) {
        // One copy of the span's fields: every inner layer reads the same extension.
        self.bare.on_new_span(attrs, id, ctx);
    }

    fn on_record(
        &self,
        id: &tracing::span::Id,
        values: &tracing::span::Record<'_>,
        ctx: Context<'_, S>,
    ) {
        self.bare.on_record(id, values, ctx);
    }

    fn on_event(&self, event: &Event<'_>, ctx: Context<'_, S>) {
        let own = OwnFields::of(event);
        if let Some(instance) = &own.instance {
            let _ = self.instance.set(instance.clone());
        }
        self.layer_for(&own).on_event(event, ctx);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::os::unix::fs::MetadataExt;

    /// A file of its own (its device and inode), already unlinked.
    fn scratch(name: &str) -> std::fs::File {
        let path =
            std::env::temp_dir().join(format!("skyloop-logging-{}-{name}", std::process::id()));
        let file = std::fs::File::create(&path).unwrap();
        std::fs::remove_file(&path).unwrap();
        file
    }

    fn stream_of(file: &std::fs::File) -> String {
        let m = file.metadata().unwrap();
        format!("{}:{}", m.dev(), m.ino())
    }

    #[test]
    fn the_journal_stream_is_the_fd_whose_device_and_inode_it_names() {
        let journal = scratch("journal");
        let value = stream_of(&journal);
        assert!(stream_is_journal(Some(OsStr::new(&value)), &journal));
    }

    #[test]
    fn an_inherited_journal_stream_with_another_stderr_is_not_the_journal() {
        let journal = scratch("journal-inherited");
        let other = scratch("pipe-instead");
        let value = stream_of(&journal);
        assert!(!stream_is_journal(Some(OsStr::new(&value)), &other));
        // Same device, the inode one off.
        let m = journal.metadata().unwrap();
        let near = format!("{}:{}", m.dev(), m.ino() + 1);
        assert!(!stream_is_journal(Some(OsStr::new(&near)), &journal));
    }

    #[test]
    fn an_absent_or_malformed_journal_stream_is_not_the_journal() {
        let file = scratch("garbage");
        let (dev, ino) = {
            let m = file.metadata().unwrap();
            (m.dev(), m.ino())
        };
        assert!(!stream_is_journal(None, &file));
        for garbage in [
            String::new(),
            ":".into(),
            format!("{dev}"),
            format!("{dev}:"),
            format!(":{ino}"),
            format!("{dev};{ino}"),
            format!("{dev}:{ino}:0"),
            format!("0x{dev:x}:{ino}"),
            format!("{dev}:{ino} "),
            format!("-{dev}:{ino}"),
        ] {
            assert!(
                !stream_is_journal(Some(OsStr::new(&garbage)), &file),
                "{garbage:?}"
            );
        }
        assert_eq!(
            parse_journal_stream(OsStr::new(&format!("{dev}:{ino}"))),
            Some((dev, ino))
        );
    }

    /// Records what [`OwnFields`] makes of each event.
    struct Seen(std::sync::Arc<std::sync::Mutex<Vec<OwnFields>>>);

    impl<S: Subscriber> tracing_subscriber::Layer<S> for Seen {
        fn on_event(&self, event: &Event<'_>, _: Context<'_, S>) {
            self.0.lock().unwrap().push(OwnFields::of(event));
        }
    }

    #[test]
    fn the_fields_an_event_names_itself_are_seen_however_they_are_written() {
        let seen = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
        let subscriber = tracing_subscriber::registry().with(Seen(seen.clone()));
        tracing::subscriber::with_default(subscriber, || {
            let instance = String::from("t1");
            tracing::info!(service = "skyloop-plant", instance = %instance, "started");
            tracing::info!(instance = instance.as_str(), "recording");
            tracing::warn!(tick = 5u64, "fallback");
        });
        let seen = seen.lock().unwrap();
        assert_eq!(
            *seen,
            vec![
                OwnFields {
                    service: true,
                    instance: Some("t1".into())
                },
                OwnFields {
                    service: false,
                    instance: Some("t1".into())
                },
                OwnFields::default(),
            ]
        );
    }

    #[test]
    fn warnings_and_errors_are_above_the_info_lines() {
        let p = priorities();
        assert_eq!(
            [p.error, p.warn, p.info, p.debug, p.trace].map(|p| p as u8 - b'0'),
            [3, 4, 6, 7, 7]
        );
    }
}
