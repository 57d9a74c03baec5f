//! The data of latency.svg: latency against 1/(1 − percentile), every stage and
//! cyclictest; one panel up to p99.9 (where a linear axis still shows the hundreds of
//! microseconds) and one over the whole range (the stalls). The caller draws it (a log
//! x axis) with its plotting code.

use crate::histograms::StageHistograms;
use hdrhistogram::Histogram;
use skyloop_shared_types::config::LatencyStage;

/// The figure's title.
pub const FIGURE_TITLE: &str = "skyloop latency by stage";
/// The x axis of both panels.
pub const X_LABEL: &str = "1/(1 − percentile): 10 = p90, 100 = p99, 1000 = p99.9";
/// The y axis of both panels.
pub const Y_LABEL: &str = "latency [µs]";

/// One curve: 1/(1 − percentile) and the latency there, µs.
#[derive(Debug, Clone, PartialEq)]
pub struct PercentileCurve {
    /// The stage's name, or `cyclictest (baseline)`.
    pub label: String,
    /// 1/(1 − percentile).
    pub inverse_tail: Vec<f64>,
    /// Latency, µs.
    pub latency_us: Vec<f64>,
}

/// One panel of the figure.
#[derive(Debug, Clone, PartialEq)]
pub struct PercentilePanel {
    /// Its title.
    pub title: String,
    /// Its curves (empty when no stage recorded anything).
    pub curves: Vec<PercentileCurve>,
}

/// The curve of `hist` (ns) up to `max_inverse_tail`.
fn curve(label: &str, hist: &Histogram<u64>, max_inverse_tail: f64) -> PercentileCurve {
    let (mut x, mut y) = (Vec::new(), Vec::new());
    for v in hist.iter_quantiles(5) {
        let q = v.quantile_iterated_to();
        if q < 1.0 && 1.0 / (1.0 - q) <= max_inverse_tail {
            x.push(1.0 / (1.0 - q));
            y.push(v.value_iterated_to() as f64 * 1e-3);
        }
    }
    PercentileCurve {
        label: label.to_string(),
        inverse_tail: x,
        latency_us: y,
    }
}

/// The two panels, or none when no stage recorded anything (then no figure is drawn).
pub(crate) fn panels(
    h: &StageHistograms,
    cyclictest_ns: Option<&Histogram<u64>>,
) -> Vec<PercentilePanel> {
    let panel = |title: &str, max_x: f64| {
        let mut curves: Vec<PercentileCurve> = LatencyStage::ALL
            .iter()
            .filter(|s| !h.get(**s).is_empty())
            .map(|s| curve(s.name(), h.get(*s), max_x))
            .collect();
        if let Some(c) = cyclictest_ns {
            curves.push(curve("cyclictest (baseline)", c, max_x));
        }
        PercentilePanel {
            title: title.into(),
            curves,
        }
    };
    let panels = vec![
        panel("up to p99.9", 1000.0),
        panel("the whole distribution", f64::INFINITY),
    ];
    if panels[0].curves.is_empty() {
        return Vec::new();
    }
    panels
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn no_recorded_stage_is_no_figure() {
        assert!(panels(&StageHistograms::default(), None).is_empty());
    }

    #[test]
    fn the_first_panel_stops_at_p99_9_and_the_second_goes_on() {
        let mut h = StageHistograms::default();
        for ns in 1..=100_000u64 {
            h.record(LatencyStage::EndToEnd, ns * 10);
        }
        let p = panels(&h, None);
        assert_eq!(p.len(), 2);
        let (short, whole) = (&p[0].curves[0], &p[1].curves[0]);
        assert_eq!(short.label, LatencyStage::EndToEnd.name());
        assert!(short.inverse_tail.iter().all(|&x| x <= 1000.0));
        assert!(whole.inverse_tail.iter().any(|&x| x > 1000.0));
        assert!(whole.latency_us.windows(2).all(|w| w[0] <= w[1]));
    }
}
