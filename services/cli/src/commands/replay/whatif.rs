//! `skyloop replay --law L` / `--observer K`: what another law or observer would have
//! computed from the same recorded measurements, written beside the recorded channels
//! (`/whatif/estimate`, `/whatif/command`) in a new recording, so that one Foxglove plot
//! shows both. It is open loop: the plant in the recording reacted to the recorded
//! commands, not to these.

use super::engine::{LawSpec, Replayer};
use super::load::Recorded;
use crate::output::say;
use crate::recording_args::ReplayArgs;
use anyhow::{anyhow, Context, Result};
use skyloop_recording::{Gap, Recordable, Recording, RecordingWriter};
use skyloop_shared_types::messages::{Command, Estimate, Measurement, ServiceEvent, Truth};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Topic of the what-if estimates.
pub const WHATIF_ESTIMATE: &str = "/whatif/estimate";
/// Topic of the what-if commands.
pub const WHATIF_COMMAND: &str = "/whatif/command";

/// Runs the what-if replay and writes its recording.
pub fn run(args: &ReplayArgs, rec: &Recording, recorded: &Recorded) -> Result<()> {
    let Some((first, last)) = recorded.span else {
        return Err(anyhow!(
            "nothing to replay: {}",
            recorded.not_replayable.join("; ")
        ));
    };
    let law = match &args.law {
        None => None,
        Some(name) => {
            let (params_ron, params_origin) = match &args.law_params {
                None => (String::new(), String::new()),
                Some(p) => (
                    std::fs::read_to_string(p)
                        .with_context(|| format!("cannot read --law-params {}", p.display()))?,
                    p.display().to_string(),
                ),
            };
            Some(LawSpec {
                name: name.clone(),
                sha256: None,
                params_ron,
                params_origin,
            })
        }
    };
    let exe = std::env::current_exe().context("cannot find this executable")?;
    let exe_dir = exe.parent().unwrap_or(Path::new("."));
    let setup = recorded.setup()?;
    let mut replayer = Replayer::new(&setup, exe_dir, args.observer, law.as_ref())?;
    let out = args.out.clone().unwrap_or_else(|| whatif_path(&args.file));
    if out == args.file {
        return Err(anyhow!("--out {} is the recording itself", out.display()));
    }
    let mut writer = RecordingWriter::create(&out, "skyloop")
        .with_context(|| format!("cannot create {}", out.display()))?;
    copy_recording(rec, &mut writer)?;
    let mut differing = 0u64;
    let mut sums = ([0.0f64; 4], [0.0f64; 4]);
    for tick in first..=last {
        // With the recorded law, its swaps and timing faults happen as recorded; another
        // law runs alone from tick 0.
        let forced = match law {
            None => recorded.enact_at(&mut replayer, tick)?.1,
            Some(_) => None,
        };
        let m = &recorded.measurements[&tick];
        let (mut estimate, mut command) = replayer.step(m, forced);
        // Stamped with the measurement's publish time, so that a plot lines them up.
        estimate.header.publish_ns = m.header.publish_ns;
        command.header.publish_ns = m.header.publish_ns;
        writer.write_on(WHATIF_ESTIMATE, &estimate, m.header.publish_ns)?;
        writer.write_on(WHATIF_COMMAND, &command, m.header.publish_ns)?;
        if let Some(r) = recorded.commands.get(&tick) {
            if r.current_a != command.current_a {
                differing += 1;
            }
            for i in 0..4 {
                sums.0[i] += r.current_a[i];
                sums.1[i] += command.current_a[i];
            }
        }
    }
    let ticks = last - first + 1;
    let mut meta = BTreeMap::new();
    meta.insert("source".into(), args.file.display().to_string());
    meta.insert(
        "law".into(),
        law.as_ref()
            .map_or("as recorded".into(), |l| l.name.clone()),
    );
    meta.insert(
        "observer".into(),
        args.observer
            .map_or("as recorded".into(), |k| k.name().to_string()),
    );
    meta.insert("ticks".into(), format!("{first}..={last}"));
    meta.insert(
        "note".into(),
        "open loop: the recorded plant reacted to the recorded commands".into(),
    );
    writer.write_metadata("whatif", &meta)?;
    let bytes = writer.finish()?;
    say!(
        "what-if over {ticks} ticks ({first}..={last}): {differing} command(s) differ from the \
         recorded ones; mean current recorded {} A, what-if {} A (right-1, right-7, left-1, \
         left-7)",
        mean(&sums.0, ticks),
        mean(&sums.1, ticks)
    )?;
    say!(
        "wrote {} ({:.1} MB): the recording with {WHATIF_ESTIMATE} and {WHATIF_COMMAND} beside it",
        out.display(),
        bytes as f64 / 1e6
    )?;
    for n in &recorded.not_replayable {
        say!("not replayed: {n}")?;
    }
    Ok(())
}

fn mean(sum: &[f64; 4], n: u64) -> String {
    let v: Vec<String> = sum
        .iter()
        .map(|s| format!("{:.3}", s / n.max(1) as f64))
        .collect();
    format!("[{}]", v.join(", "))
}

/// `drive.mcap` → `drive.whatif.mcap`.
pub fn whatif_path(file: &Path) -> PathBuf {
    let stem = file
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "recording".into());
    file.with_file_name(format!("{stem}.whatif.mcap"))
}

/// Every message and metadata record of `rec`, written again into `writer`.
fn copy_recording(rec: &Recording, writer: &mut RecordingWriter) -> Result<()> {
    for (name, entries) in &rec.metadata {
        writer.write_metadata(name, entries)?;
    }
    for msg in &rec.messages {
        let t = msg.log_time_ns;
        match msg.topic.as_str() {
            topic if topic == Measurement::TOPIC => {
                writer.write(&msg.decode::<Measurement>()?, t)?
            }
            topic if topic == Truth::TOPIC => writer.write(&msg.decode::<Truth>()?, t)?,
            topic if topic == Estimate::TOPIC || topic == WHATIF_ESTIMATE => {
                writer.write_on(topic, &msg.decode::<Estimate>()?, t)?
            }
            topic if topic == Command::TOPIC || topic == WHATIF_COMMAND => {
                writer.write_on(topic, &msg.decode::<Command>()?, t)?
            }
            topic if topic.starts_with("/events/") => {
                writer.write_on(topic, &msg.decode::<ServiceEvent>()?, t)?
            }
            "/gaps" => {
                let gap: Gap = serde_json::from_slice(&msg.data)
                    .with_context(|| format!("unreadable gap record at log time {t}"))?;
                writer.write_gap(&gap, t)?
            }
            other => {
                return Err(anyhow!(
                    "topic `{other}` of {} is not one skyloop writes: cannot copy it",
                    rec.path.display()
                ))
            }
        }
    }
    Ok(())
}
