//! What a figure is made of: [`Panel`]s of [`Series`] on a linear or logarithmic x
//! axis, and the decimation ([`min_max_buckets`]) that keeps a long time series drawable
//! without losing its peaks.

/// One line on a panel.
#[derive(Debug, Clone)]
pub struct Series {
    /// Name shown in the panel's legend.
    pub label: String,
    /// X coordinates; must have the same length as `y`.
    pub x: Vec<f64>,
    /// Y coordinates; must have the same length as `x`.
    pub y: Vec<f64>,
}

/// Most points drawn per time series: longer series are decimated by
/// [`min_max_buckets`].
pub const MAX_POINTS: usize = 5000;

impl Series {
    /// The series `label` over (`x`, `y`), decimated to at most [`MAX_POINTS`] points by
    /// [`min_max_buckets`], so that every peak is still drawn.
    pub fn decimated(label: impl Into<String>, x: &[f64], y: &[f64]) -> Self {
        let kept = min_max_buckets(y, MAX_POINTS);
        Self {
            label: label.into(),
            x: kept.iter().map(|&i| x[i]).collect(),
            y: kept.iter().map(|&i| y[i]).collect(),
        }
    }
}

/// The indices of `y` to draw when at most `max_points` (≥ 2) may be: all of them if
/// they fit, else `y` cut into `max_points / 2` buckets of equal length and each
/// bucket's smallest and largest value, in time order (once if they are the same
/// sample). A spike of a single sample therefore survives, whatever its bucket. NaN is
/// neither a bucket's smallest nor its largest value; a bucket of NaN only keeps its
/// first sample (the line breaks there, as it would undecimated).
pub fn min_max_buckets(y: &[f64], max_points: usize) -> Vec<usize> {
    if y.len() <= max_points {
        return (0..y.len()).collect();
    }
    let size = y.len().div_ceil((max_points / 2).max(1));
    let mut kept = Vec::with_capacity(max_points);
    for start in (0..y.len()).step_by(size) {
        let bucket = &y[start..(start + size).min(y.len())];
        let (mut lo, mut hi) = (0, 0);
        for (i, &v) in bucket.iter().enumerate() {
            if !v.is_nan() && (bucket[lo].is_nan() || v < bucket[lo]) {
                lo = i;
            }
            if !v.is_nan() && (bucket[hi].is_nan() || v > bucket[hi]) {
                hi = i;
            }
        }
        kept.push(start + lo.min(hi));
        if lo != hi {
            kept.push(start + lo.max(hi));
        }
    }
    kept
}

/// Axis scaling.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scale {
    /// Evenly spaced values.
    Linear,
    /// Base-10 logarithmic; only positive values can be shown.
    Log,
}

/// One chart: a title, axis labels (with units, e.g. `time [s]`), and its series.
#[derive(Debug, Clone)]
pub struct Panel {
    /// Caption drawn above the chart.
    pub title: String,
    /// Label of the x axis, with units.
    pub x_label: String,
    /// Label of the y axis, with units.
    pub y_label: String,
    /// Scaling of the x axis (the y axis is always linear).
    pub x_scale: Scale,
    /// The lines to draw; at least one.
    pub series: Vec<Series>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decimation_keeps_a_one_sample_spike_and_bounds_the_length() {
        for n in [10_001, 60_000, 123_457] {
            let mut y: Vec<f64> = (0..n).map(|i| (i as f64 * 0.01).sin()).collect();
            for spike in [0, 1, n / 3 + 7, n - 1] {
                let saved = y[spike];
                y[spike] = 50.0;
                let x: Vec<f64> = (0..n).map(|i| i as f64 * 1e-3).collect();
                let s = Series::decimated("s", &x, &y);
                assert!(s.y.len() <= MAX_POINTS, "{n}: {} points", s.y.len());
                assert!(s.y.len() > MAX_POINTS / 3, "{n}: {} points", s.y.len());
                assert!(s.y.contains(&50.0), "spike at {spike} of {n} lost");
                assert!(s.x.contains(&x[spike]), "spike at {spike} of {n} misplaced");
                assert!(s.x.windows(2).all(|w| w[0] < w[1]), "not in time order");
                // The trough of every bucket survives too.
                y[spike] = -50.0;
                assert!(Series::decimated("s", &x, &y).y.contains(&-50.0));
                y[spike] = saved;
            }
        }
    }

    #[test]
    fn decimation_keeps_short_series_whole_and_skips_nan() {
        let y = [1.0, f64::NAN, 3.0];
        assert_eq!(min_max_buckets(&y, 4), vec![0, 1, 2]);
        // Two buckets of three: [NaN, 1, 5] keeps 1 and 5, [NaN, NaN, NaN] its first.
        let y = [f64::NAN, 1.0, 5.0, f64::NAN, f64::NAN, f64::NAN];
        assert_eq!(min_max_buckets(&y, 4), vec![1, 2, 3]);
    }
}
