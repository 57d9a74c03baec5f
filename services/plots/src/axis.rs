//! The axes of a panel: the data range with its margin ([`Bounds`]), the tick positions
//! of a logarithmic axis and the compact tick labels of both kinds of axis.

use crate::error::RangeError;
use std::ops::Range;

/// Relative margin added on each side of the data range.
const MARGIN: f64 = 0.05;
/// Largest number of labelled ticks on a log axis.
const MAX_LOG_LABELS: usize = 8;

/// Running minimum and maximum of finite values.
#[derive(Default)]
pub(crate) struct Bounds {
    /// Smallest and largest value seen so far.
    min_max: Option<(f64, f64)>,
}

impl Bounds {
    /// Includes `v` (which must be finite).
    pub(crate) fn add(&mut self, v: f64) {
        self.min_max = Some(match self.min_max {
            None => (v, v),
            Some((lo, hi)) => (lo.min(v), hi.max(v)),
        });
    }

    /// The range with a 5 % margin on each side; never empty.
    pub(crate) fn linear_range(&self) -> Result<Range<f64>, RangeError> {
        let (lo, hi) = self.min_max.ok_or(RangeError::NoData)?;
        let scale = lo.abs().max(hi.abs()).max(1.0);
        let span = hi - lo;
        let pad = if span > 0.0 {
            (span * MARGIN).max(1e-9 * scale)
        } else if lo != 0.0 {
            // A flat series: show a band of ±5 % of its value around it.
            (lo.abs() * MARGIN).max(1e-9 * scale)
        } else {
            1.0
        };
        let range = (lo - pad)..(hi + pad);
        if !(range.end - range.start).is_finite() {
            return Err(RangeError::TooWide { lo, hi });
        }
        Ok(range)
    }

    /// The range (of positive values) with a 5 % margin on each side in log space.
    pub(crate) fn log_range(&self) -> Result<Range<f64>, RangeError> {
        let (lo, hi) = self.min_max.ok_or(RangeError::NoData)?;
        if lo <= 0.0 {
            return Err(RangeError::NotPositive(lo));
        }
        let (l0, l1) = (lo.log10(), hi.log10());
        let pad = if l1 > l0 {
            ((l1 - l0) * MARGIN).max(1e-9)
        } else {
            // A single x value: one twentieth of a decade on each side.
            MARGIN
        };
        let range = 10f64.powf(l0 - pad)..10f64.powf(l1 + pad);
        if range.start <= 0.0 || !range.end.is_finite() {
            return Err(RangeError::TooWide { lo, hi });
        }
        Ok(range)
    }
}

/// Chooses labelled (bold) and unlabelled (light) tick positions for a log axis over `lo..hi`.
pub(crate) fn log_ticks(lo: f64, hi: f64) -> (Vec<f64>, Vec<f64>) {
    let in_range = |v: f64| v >= lo * (1.0 - 1e-12) && v <= hi * (1.0 + 1e-12);
    let first = lo.log10().floor() as i32;
    let last = hi.log10().ceil() as i32;
    let at = |mantissas: &[f64]| -> Vec<f64> {
        (first..=last)
            .flat_map(|d| mantissas.iter().map(move |m| m * 10f64.powi(d)))
            .filter(|&v| in_range(v))
            .collect()
    };
    let all = at(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0]);
    if all.len() < 2 {
        // Less than a decade between two integer mantissas: fall back to linear ticks.
        return (linear_ticks(lo, hi, 5), Vec::new());
    }
    let bold = if all.len() <= MAX_LOG_LABELS {
        all.clone()
    } else {
        let one_two_five = at(&[1.0, 2.0, 5.0]);
        if one_two_five.len() <= MAX_LOG_LABELS {
            one_two_five
        } else {
            let decades = at(&[1.0]);
            let every = decades.len().div_ceil(MAX_LOG_LABELS);
            decades.into_iter().step_by(every).collect()
        }
    };
    let light = if all.len() <= 200 {
        all.into_iter()
            .filter(|v| !bold.iter().any(|b| (b - v).abs() <= 1e-9 * v))
            .collect()
    } else {
        Vec::new()
    };
    (bold, light)
}

/// About `count` evenly spaced round values (steps of 1, 2 or 5 × 10^k) within `lo..hi`.
fn linear_ticks(lo: f64, hi: f64, count: usize) -> Vec<f64> {
    let span = hi - lo;
    if span.is_nan() || span <= 0.0 {
        return vec![lo];
    }
    let raw = span / count.max(1) as f64;
    let magnitude = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * magnitude)
        .find(|&s| span / s <= count as f64)
        .unwrap_or(10.0 * magnitude);
    let start = (lo / step).ceil() as i64;
    let end = (hi / step).floor() as i64;
    (start..=end).map(|k| k as f64 * step).collect()
}

/// Formats a tick value on a linear axis spanning `span`, compactly.
pub(crate) fn format_linear(v: f64, span: f64) -> String {
    if v.abs() <= span.abs() * 1e-9 {
        // Rounding noise around zero (e.g. 1e-17) is shown as zero.
        return "0".to_owned();
    }
    // Enough decimals to tell neighbouring ticks apart, at least three.
    let decimals = (-(span / 10.0).log10()).ceil().clamp(3.0, 9.0) as usize;
    format_number(v, decimals)
}

/// Formats a tick value on a log axis compactly.
pub(crate) fn format_log(v: f64) -> String {
    format_number(v, 6)
}

/// `v` with at most `decimals` decimals and no trailing zeros, or in scientific
/// notation when `|v|` is below 1e-3 or at least 1e5.
fn format_number(v: f64, decimals: usize) -> String {
    if !v.is_finite() {
        return String::new();
    }
    if v == 0.0 {
        return "0".to_owned();
    }
    let a = v.abs();
    if !(1e-3..1e5).contains(&a) {
        let s = format!("{v:.3e}");
        return match s.split_once('e') {
            Some((mantissa, exponent)) => format!("{}e{exponent}", trim_zeros(mantissa)),
            None => s,
        };
    }
    let s = trim_zeros(&format!("{v:.decimals$}")).to_owned();
    if s == "-0" {
        "0".to_owned()
    } else {
        s
    }
}

/// Removes trailing zeros after a decimal point, and the point if nothing follows it.
fn trim_zeros(s: &str) -> &str {
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.')
    } else {
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn range_has_five_percent_margin() {
        let mut b = Bounds::default();
        for v in [2.0, -8.0, 12.0] {
            b.add(v);
        }
        let r = b.linear_range().expect("range");
        assert!((r.start - -9.0).abs() < 1e-12, "{r:?}");
        assert!((r.end - 13.0).abs() < 1e-12, "{r:?}");
    }

    #[test]
    fn numbers_are_compact() {
        assert_eq!(format_number(0.0, 3), "0");
        assert_eq!(format_number(1.5, 3), "1.5");
        assert_eq!(format_number(2.0, 3), "2");
        assert_eq!(format_number(-0.25, 3), "-0.25");
        assert_eq!(format_number(0.0001, 3), "1e-4");
        assert_eq!(format_number(1.5e-7, 3), "1.5e-7");
        assert_eq!(format_number(250000.0, 3), "2.5e5");
        assert_eq!(format_number(12345.678, 3), "12345.678");
        assert_eq!(format_linear(1e-17, 1.0), "0");
        assert_eq!(format_linear(0.30000000000000004, 1.0), "0.3");
        // Narrow ranges keep enough decimals to tell ticks apart.
        assert_eq!(format_linear(1.0002, 0.001), "1.0002");
        assert_eq!(format_log(0.002), "0.002");
    }

    #[test]
    fn log_ticks_cover_narrow_and_wide_ranges() {
        let (bold, light) = log_ticks(0.08, 1200.0);
        assert_eq!(bold, vec![0.1, 1.0, 10.0, 100.0, 1000.0]);
        assert!(light.iter().any(|v| (v - 20.0).abs() < 1e-9));
        let (bold, _) = log_ticks(2.1, 2.9);
        assert!(bold.len() >= 2, "{bold:?}");
        assert!(bold.iter().all(|v| (2.1..=2.9).contains(v)));
        let (bold, _) = log_ticks(1e-100, 1e100);
        assert!(bold.len() >= 2 && bold.len() <= MAX_LOG_LABELS, "{bold:?}");
    }
}
