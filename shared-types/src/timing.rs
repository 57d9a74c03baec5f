//! The timing of one control step as the plant records it when Command{k} arrives: the
//! stamps carried forward through the messages plus the arrival, and the CSV line format
//! in which `skyloop-plant --timing FILE` writes them and the latency harness reads them.

use crate::messages::StepStamps;

/// One control step's timing, CLOCK_MONOTONIC ns.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct StepTiming {
    /// Tick k.
    pub tick: u64,
    /// Stamps from release to the command's publication.
    pub stamps: StepStamps,
    /// Command{k} arrived at the plant.
    pub command_arrival_ns: u64,
}

/// The CSV header line (without a newline).
pub const CSV_HEADER: &str = "tick,release_ns,plant_wake_ns,measurement_publish_ns,observer_input_ns,estimate_publish_ns,controller_input_ns,command_publish_ns,command_arrival_ns";

impl StepTiming {
    /// The duration of every stage of this step, ns, in
    /// [`crate::config::LatencyStage::ALL`] order; `None` where a stamp is missing (0) or
    /// out of order (a clock cannot run backwards, so such a step is not trusted). A step
    /// seen before it ended (by the observer or the controller) has its later stages
    /// `None`.
    pub fn stage_durations(&self) -> [Option<u64>; 8] {
        let s = &self.stamps;
        let span = |from: u64, to: u64| (from > 0 && to >= from).then(|| to - from);
        [
            span(s.release_ns, s.plant_wake_ns),
            span(s.plant_wake_ns, s.measurement_publish_ns),
            span(s.measurement_publish_ns, s.observer_input_ns),
            span(s.observer_input_ns, s.estimate_publish_ns),
            span(s.estimate_publish_ns, s.controller_input_ns),
            span(s.controller_input_ns, s.command_publish_ns),
            span(s.command_publish_ns, self.command_arrival_ns),
            span(s.release_ns, self.command_arrival_ns),
        ]
    }

    /// The values in [`CSV_HEADER`] order.
    pub fn values(&self) -> [u64; 9] {
        let s = &self.stamps;
        [
            self.tick,
            s.release_ns,
            s.plant_wake_ns,
            s.measurement_publish_ns,
            s.observer_input_ns,
            s.estimate_publish_ns,
            s.controller_input_ns,
            s.command_publish_ns,
            self.command_arrival_ns,
        ]
    }

    /// One CSV line (without a newline).
    pub fn to_csv(&self) -> String {
        self.values()
            .iter()
            .map(u64::to_string)
            .collect::<Vec<_>>()
            .join(",")
    }

    /// Parses one CSV line of [`CSV_HEADER`]'s columns.
    pub fn from_csv(line: &str) -> Result<Self, String> {
        let v: Vec<u64> = line
            .split(',')
            .map(|f| f.trim().parse::<u64>().map_err(|e| format!("`{f}`: {e}")))
            .collect::<Result<_, _>>()?;
        if v.len() != 9 {
            return Err(format!("expected 9 columns, got {}", v.len()));
        }
        Ok(Self {
            tick: v[0],
            stamps: StepStamps {
                release_ns: v[1],
                plant_wake_ns: v[2],
                measurement_publish_ns: v[3],
                observer_input_ns: v[4],
                estimate_publish_ns: v[5],
                controller_input_ns: v[6],
                command_publish_ns: v[7],
            },
            command_arrival_ns: v[8],
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_round_trips_and_rejects_bad_lines() {
        let t = StepTiming {
            tick: 7,
            stamps: StepStamps {
                release_ns: 1,
                plant_wake_ns: 2,
                measurement_publish_ns: 3,
                observer_input_ns: 4,
                estimate_publish_ns: 5,
                controller_input_ns: 6,
                command_publish_ns: 7,
            },
            command_arrival_ns: 8,
        };
        assert_eq!(StepTiming::from_csv(&t.to_csv()), Ok(t));
        assert_eq!(CSV_HEADER.split(',').count(), 9);
        assert!(StepTiming::from_csv("1,2,3").is_err());
        assert!(StepTiming::from_csv("1,2,3,4,5,6,7,8,x").is_err());
    }
}
