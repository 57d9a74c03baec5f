//! The harness's stall witness ([`crate::stall_witness`]): started before the loop,
//! stopped after it, and its spikes set against the loop's missed ticks, so the report says
//! how many misses fell in a stall the machine also showed — the machine's misses apart
//! from the loop's own.

use crate::stall_witness::{self, Witness, WitnessResult, WitnessRun};
use serde_json::{json, Value};
use skyloop_shared_types::timing::StepTiming;
use std::io::{self, Write};

/// Starts the witness on the loop's CPUs (`None` when switched off or unavailable; the
/// reason then goes into the report); says what it does on `out`.
pub fn start(
    out: &mut dyn Write,
    enabled: bool,
    cpus: &[usize],
    fifo: Option<u8>,
    duration_s: f64,
    trigger_us: u64,
) -> io::Result<(Option<Witness>, Value)> {
    if !enabled {
        return Ok((
            None,
            json!({"available": false, "reason": "--no-stall-witness"}),
        ));
    }
    let run = WitnessRun::new(cpus, fifo, duration_s, trigger_us);
    writeln!(
        out,
        "latency: stall witness (cyclictest beside the loop) on CPU(s) {:?}, {}, wake-ups later than {} µs",
        run.cpus,
        run.priority
            .map_or("SCHED_OTHER".to_owned(), |p| format!("SCHED_FIFO {p}")),
        run.trigger_us
    )?;
    match Witness::start(run) {
        Ok(w) => Ok((Some(w), Value::Null)),
        Err(e) => {
            writeln!(out, "latency: stall witness unavailable: {e}")?;
            Ok((None, json!({"available": false, "reason": e.to_string()})))
        }
    }
}

/// Stops the witness and attributes the misses; the report's `stall_witness` object.
pub fn finish(
    out: &mut dyn Write,
    witness: Option<Witness>,
    unavailable: Value,
    steps: &[StepTiming],
    ticks: u64,
    end_to_end_p50_us: f64,
) -> io::Result<Value> {
    let Some(witness) = witness else {
        return Ok(unavailable);
    };
    let seen = match witness.finish() {
        Ok(seen) => seen,
        Err(e) => {
            writeln!(out, "latency: stall witness failed: {e}")?;
            return Ok(json!({"available": false, "reason": e.to_string()}));
        }
    };
    let Some((t0_ns, period_ns)) = schedule_of(steps) else {
        return Ok(json!({
            "available": true,
            "witness": summary(&seen),
            "attribution": Value::Null,
            "reason": "fewer than two applied steps: the tick schedule is unknown",
        }));
    };
    let missed = stall_witness::missed_ticks(ticks, steps.iter().map(|s| s.tick));
    let slack_us = period_ns as f64 / 1000.0 - end_to_end_p50_us;
    let a = stall_witness::attribute(&missed, t0_ns, period_ns, &seen, slack_us);
    writeln!(
        out,
        "stall witness: {} of {} missed ticks fell in a stall it saw ({:.0} %); {} wake-ups later than the loop's slack of {:.0} µs, {} later than {} µs, longest {} µs{}",
        a.explained,
        a.misses,
        100.0 * a.explained_ratio,
        a.samples_over_slack,
        a.slack_us,
        a.samples_over_trigger,
        seen.trigger_us,
        a.longest_us,
        if a.unexplained_ticks.is_empty() {
            String::new()
        } else {
            format!("; unexplained ticks {:?}", a.unexplained_ticks)
        }
    )?;
    Ok(json!({
        "available": true,
        "witness": summary(&seen),
        "attribution": a,
    }))
}

/// t_0 and the period (ns) from the applied steps' scheduled releases.
fn schedule_of(steps: &[StepTiming]) -> Option<(u64, u64)> {
    let first = steps.iter().find(|s| s.stamps.release_ns > 0)?;
    let last = steps.iter().rev().find(|s| s.stamps.release_ns > 0)?;
    let ticks = last.tick.checked_sub(first.tick).filter(|&d| d > 0)?;
    let period_ns = (last
        .stamps
        .release_ns
        .checked_sub(first.stamps.release_ns)?)
        / ticks;
    let t0_ns = first
        .stamps
        .release_ns
        .checked_sub(first.tick.checked_mul(period_ns)?)?;
    Some((t0_ns, period_ns))
}

fn summary(seen: &WitnessResult) -> Value {
    json!({
        "cpus": seen.cpus,
        "priority": seen.priority,
        "trigger_us": seen.trigger_us,
        "samples": seen.samples,
        "max_us": seen.max_us,
        "spikes": seen.spikes_counted,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use skyloop_shared_types::messages::StepStamps;

    fn step(tick: u64, release_ns: u64) -> StepTiming {
        StepTiming {
            tick,
            stamps: StepStamps {
                release_ns,
                ..StepStamps::default()
            },
            command_arrival_ns: 0,
        }
    }

    #[test]
    fn the_schedule_comes_from_the_first_and_last_applied_release() {
        let steps = [step(3, 7_003_000), step(4, 7_004_000), step(10, 7_010_000)];
        assert_eq!(schedule_of(&steps), Some((7_000_000, 1000)));
        assert_eq!(schedule_of(&steps[..1]), None);
        assert_eq!(schedule_of(&[]), None);
    }
}
