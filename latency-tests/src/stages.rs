//! From the plant's per-step timing (the stamps carried through Measurement, Estimate and
//! Command, plus the command's arrival at the plant) to a sample of every stage.

use crate::histograms::StageHistograms;
use skyloop_shared_types::config::LatencyStage;
use skyloop_shared_types::timing::StepTiming;

/// Records every stage of every step; returns the steps with a missing or inconsistent
/// stamp (whose stages are recorded where they are sound).
pub fn record_steps(h: &mut StageHistograms, steps: &[StepTiming]) -> u64 {
    let mut incomplete = 0;
    for t in steps {
        let durations = t.stage_durations();
        if durations.iter().any(Option::is_none) {
            incomplete += 1;
        }
        for (stage, d) in LatencyStage::ALL.iter().zip(durations) {
            if let Some(ns) = d {
                h.record(*stage, ns);
            }
        }
    }
    incomplete
}

/// Parses the plant's timing CSV (`skyloop-plant --timing`); errors name the line.
pub fn parse_timing_csv(text: &str) -> Result<Vec<StepTiming>, String> {
    let mut lines = text.lines().enumerate();
    match lines.next() {
        Some((_, h)) if h.trim() == skyloop_shared_types::timing::CSV_HEADER => {}
        _ => return Err("line 1: not a skyloop timing CSV (header differs)".into()),
    }
    lines
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(i, l)| StepTiming::from_csv(l).map_err(|e| format!("line {}: {e}", i + 1)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use skyloop_shared_types::messages::StepStamps;
    use skyloop_shared_types::timing::CSV_HEADER;

    fn step(tick: u64, t0: u64) -> StepTiming {
        StepTiming {
            tick,
            stamps: StepStamps {
                release_ns: t0,
                plant_wake_ns: t0 + 50_000,
                measurement_publish_ns: t0 + 60_000,
                observer_input_ns: t0 + 80_000,
                estimate_publish_ns: t0 + 150_000,
                controller_input_ns: t0 + 170_000,
                command_publish_ns: t0 + 180_000,
            },
            command_arrival_ns: t0 + 200_000,
        }
    }

    #[test]
    fn every_stage_of_a_step_is_its_stamp_difference() {
        let d = step(0, 1_000_000).stage_durations();
        assert_eq!(
            d,
            [50_000, 10_000, 20_000, 70_000, 20_000, 10_000, 20_000, 200_000].map(Some)
        );
        // The hops and computations add up to the end-to-end time.
        let parts: u64 = d[..7].iter().map(|x| x.unwrap()).sum();
        assert_eq!(Some(parts), d[7]);
    }

    #[test]
    fn missing_or_backwards_stamps_are_not_recorded() {
        let mut t = step(3, 5_000_000);
        t.stamps.observer_input_ns = 0; // not stamped
        t.stamps.controller_input_ns = t.stamps.estimate_publish_ns - 1; // backwards
        let d = t.stage_durations();
        assert_eq!(d[2], None);
        assert_eq!(d[3], None);
        assert_eq!(d[4], None);
        assert!(d[7].is_some());
        let mut h = StageHistograms::default();
        assert_eq!(record_steps(&mut h, &[t, step(4, 6_000_000)]), 1);
        assert_eq!(h.summary(LatencyStage::EndToEnd).count, 2);
        assert_eq!(h.summary(LatencyStage::ObserverCompute).count, 1);
    }

    #[test]
    fn the_plants_csv_parses_and_bad_lines_are_named() {
        let text = format!(
            "{CSV_HEADER}\n{}\n{}\n",
            step(0, 1000).to_csv(),
            step(1, 2000).to_csv()
        );
        let steps = parse_timing_csv(&text).unwrap();
        assert_eq!(steps.len(), 2);
        assert_eq!(steps[1], step(1, 2000));
        let err = parse_timing_csv(&format!("{CSV_HEADER}\n1,2\n")).unwrap_err();
        assert!(err.starts_with("line 2:"), "{err}");
        assert!(parse_timing_csv("tick\n").is_err());
    }
}
