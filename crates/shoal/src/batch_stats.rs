//! The statistics of a Monte Carlo batch: the success rate with its Wilson score interval
//! (Wilson 1927; the interval to use for a binomial proportion near 0 or 1, where the normal
//! approximation's "±1.96 √(p(1−p)/n)" collapses to zero width) and, per named metric, count,
//! mean, extremes and the 5th, 50th and 95th percentiles (linear interpolation between order
//! statistics, as numpy's default and R's type 7).
//!
//! Pure functions on already-sorted, deterministic inputs: the aggregate depends only on the set
//! of runs, never on the order they finished in.

use std::collections::BTreeMap;

use serde::Serialize;

/// The two-sided 95 % standard normal quantile.
pub const Z_95: f64 = 1.959_963_984_540_054;

/// Wilson score interval for `successes` out of `n` trials at normal quantile `z`; `(0, 1)` when
/// `n = 0` (nothing is known).
#[must_use]
pub fn wilson_interval(successes: u64, n: u64, z: f64) -> (f64, f64) {
    if n == 0 {
        return (0.0, 1.0);
    }
    let n_f = n as f64;
    let p = successes as f64 / n_f;
    let z2 = z * z;
    let denom = 1.0 + z2 / n_f;
    let centre = (p + z2 / (2.0 * n_f)) / denom;
    let half = z / denom * (p * (1.0 - p) / n_f + z2 / (4.0 * n_f * n_f)).sqrt();
    // The exact ends for 0 and n successes (rounding would otherwise leave 1e-17 off them).
    let lo = if successes == 0 {
        0.0
    } else {
        (centre - half).max(0.0)
    };
    let hi = if successes == n {
        1.0
    } else {
        (centre + half).min(1.0)
    };
    (lo, hi)
}

/// The `q`-quantile (0 ≤ q ≤ 1) of ascending `sorted` values, interpolating linearly between
/// order statistics; `None` for no values.
#[must_use]
pub fn quantile(sorted: &[f64], q: f64) -> Option<f64> {
    let n = sorted.len();
    if n == 0 {
        return None;
    }
    let h = (n - 1) as f64 * q.clamp(0.0, 1.0);
    let lo = h.floor() as usize;
    let hi = (lo + 1).min(n - 1);
    Some(sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo]))
}

/// Summary of one metric over the runs that report it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MetricStats {
    pub count: usize,
    pub mean: f64,
    pub min: f64,
    pub p5: f64,
    pub p50: f64,
    pub p95: f64,
    pub max: f64,
}

impl MetricStats {
    /// Stats of finite `values` (non-finite ones are ignored); `None` if none is left.
    #[must_use]
    pub fn of(values: &[f64]) -> Option<Self> {
        let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
        if v.is_empty() {
            return None;
        }
        v.sort_by(f64::total_cmp);
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        Some(Self {
            count: v.len(),
            mean,
            min: v[0],
            p5: quantile(&v, 0.05)?,
            p50: quantile(&v, 0.50)?,
            p95: quantile(&v, 0.95)?,
            max: v[v.len() - 1],
        })
    }
}

/// Stats of every metric name found in `runs` (each run a name → value map), by name.
#[must_use]
pub fn metric_stats<'a>(
    runs: impl IntoIterator<Item = &'a BTreeMap<String, f64>>,
) -> BTreeMap<String, MetricStats> {
    let mut values: BTreeMap<String, Vec<f64>> = BTreeMap::new();
    for m in runs {
        for (k, v) in m {
            values.entry(k.clone()).or_default().push(*v);
        }
    }
    values
        .into_iter()
        .filter_map(|(k, v)| MetricStats::of(&v).map(|s| (k, s)))
        .collect()
}

#[cfg(test)]
#[allow(clippy::float_cmp)] // order statistics are copied, not computed
mod tests {
    use super::*;

    #[test]
    fn wilson_matches_published_values() {
        // Newcombe (1998), Table I: 81/263 → 0.2553–0.3662; 15/148 → 0.0624–0.1605.
        let (lo, hi) = wilson_interval(81, 263, Z_95);
        assert!(
            (lo - 0.2553).abs() < 5e-5 && (hi - 0.3662).abs() < 5e-5,
            "{lo} {hi}"
        );
        let (lo, hi) = wilson_interval(15, 148, Z_95);
        assert!(
            (lo - 0.0624).abs() < 5e-5 && (hi - 0.1605).abs() < 5e-5,
            "{lo} {hi}"
        );
        // All successes: the upper end is 1, the lower end n / (n + z²) (0.963 for 100).
        let (lo, hi) = wilson_interval(100, 100, Z_95);
        assert!((hi - 1.0).abs() < 1e-15);
        assert!((lo - 100.0 / (100.0 + Z_95 * Z_95)).abs() < 1e-12, "{lo}");
        let (lo, hi) = wilson_interval(0, 10, Z_95);
        assert!(lo.abs() < 1e-15 && (hi - 0.2775).abs() < 5e-4, "{hi}");
        assert_eq!(wilson_interval(0, 0, Z_95), (0.0, 1.0));
    }

    #[test]
    fn quantiles_interpolate_between_order_statistics() {
        let v = [1.0, 2.0, 3.0, 4.0, 5.0];
        assert_eq!(quantile(&v, 0.5), Some(3.0));
        assert_eq!(quantile(&v, 0.0), Some(1.0));
        assert_eq!(quantile(&v, 1.0), Some(5.0));
        // numpy.percentile([1, 2, 3, 4, 5], 95) = 4.8
        assert!((quantile(&v, 0.95).unwrap() - 4.8).abs() < 1e-12);
        assert!((quantile(&v, 0.05).unwrap() - 1.2).abs() < 1e-12);
        assert_eq!(quantile(&[7.0], 0.95), Some(7.0));
        assert_eq!(quantile(&[], 0.5), None);
    }

    #[test]
    fn stats_ignore_missing_and_non_finite_values() {
        let mut a = BTreeMap::new();
        a.insert("x".to_string(), 3.0);
        a.insert("y".to_string(), f64::NAN);
        let mut b = BTreeMap::new();
        b.insert("x".to_string(), 1.0);
        let c = BTreeMap::new();
        let s = metric_stats([&a, &b, &c]);
        assert!(!s.contains_key("y"));
        let x = &s["x"];
        assert_eq!(x.count, 2);
        assert!((x.mean - 2.0).abs() < 1e-15 && x.min == 1.0 && x.max == 3.0);
        assert!((x.p50 - 2.0).abs() < 1e-15 && (x.p95 - 2.9).abs() < 1e-12);
    }
}
