//! The paper's Table III metrics on the signed magnitude error
//! `e_i = ||m_cal_i|| - F_i`: RMSE, STD and MEAN, over all rows and per section.
//!
//! STD is the *population* standard deviation (divide by n, not n - 1), so
//! that `rmse^2 = mean^2 + std^2` holds exactly. Accumulation is streaming
//! (Welford), so 10 million rows need constant memory.

use std::collections::BTreeMap;

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// RMSE, STD (population) and MEAN of the signed error, in the data's unit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ErrorStats {
    /// `sqrt(mean(e^2))`.
    pub rmse: f64,
    /// Population standard deviation of `e` (divides by `n`).
    pub std: f64,
    /// Mean of `e`.
    pub mean: f64,
    /// Number of finite errors counted.
    pub n: usize,
    /// Number of non-finite errors left out (0 on healthy data).
    pub skipped: usize,
}

/// The signed magnitude error `||m_cal|| - f_ref` of one sample.
///
/// ```
/// assert_eq!(calib::metrics::signed_error([3.0, 4.0, 0.0], 4.5), 0.5);
/// ```
pub fn signed_error(m_cal: [f64; 3], f_ref: f64) -> f64 {
    Vector3::from(m_cal).norm() - f_ref
}

/// Streaming accumulator of [`ErrorStats`].
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StatsAccumulator {
    n: usize,
    skipped: usize,
    mean: f64,
    m2: f64,
}

impl StatsAccumulator {
    /// Adds one signed error; a non-finite one is counted in `skipped` only.
    pub fn push(&mut self, e: f64) {
        if !e.is_finite() {
            self.skipped += 1;
            return;
        }
        self.n += 1;
        let delta = e - self.mean;
        self.mean += delta / self.n as f64;
        self.m2 += delta * (e - self.mean);
    }

    /// The statistics so far; `None` before the first finite error.
    pub fn stats(&self) -> Option<ErrorStats> {
        if self.n == 0 {
            return None;
        }
        let var = (self.m2 / self.n as f64).max(0.0);
        Some(ErrorStats {
            rmse: (self.mean * self.mean + var).sqrt(),
            std: var.sqrt(),
            mean: self.mean,
            n: self.n,
            skipped: self.skipped,
        })
    }
}

/// [`ErrorStats`] of a slice of signed errors; `None` when none is finite.
///
/// ```
/// let s = calib::metrics::error_stats(&[1.0, -1.0, 1.0, -1.0]).unwrap();
/// assert_eq!((s.rmse, s.std, s.mean, s.n), (1.0, 1.0, 0.0, 4));
/// ```
pub fn error_stats(errors: &[f64]) -> Option<ErrorStats> {
    let mut acc = StatsAccumulator::default();
    errors.iter().for_each(|&e| acc.push(e));
    acc.stats()
}

/// Streaming statistics over all rows and per section label. Labels are
/// small integers (the CLI maps `"1"`, `"tunnel"`, ... to 1, 2, ...);
/// 0 means "no section" and only counts in the overall figure.
///
/// ```
/// let mut acc = calib::metrics::SectionStats::default();
/// for (e, label) in [(0.01, 0), (0.02, 1), (-0.02, 1)] {
///     acc.push(e, label);
/// }
/// assert_eq!(acc.overall().unwrap().n, 3);
/// assert!((acc.sections()[&1].rmse - 0.02).abs() < 1e-15);
/// ```
#[derive(Debug, Clone, Default)]
pub struct SectionStats {
    all: StatsAccumulator,
    sections: Vec<StatsAccumulator>,
}

impl SectionStats {
    /// Adds one sample's signed error under `label`.
    pub fn push(&mut self, e: f64, label: u16) {
        self.all.push(e);
        if label == 0 {
            return;
        }
        let k = usize::from(label);
        if self.sections.len() < k {
            self.sections.resize(k, StatsAccumulator::default());
        }
        self.sections[k - 1].push(e);
    }

    /// Over all rows.
    pub fn overall(&self) -> Option<ErrorStats> {
        self.all.stats()
    }

    /// Per label (1, 2, ...), only labels seen with at least one finite error.
    pub fn sections(&self) -> BTreeMap<u16, ErrorStats> {
        self.sections
            .iter()
            .enumerate()
            .filter_map(|(k, acc)| Some((k as u16 + 1, acc.stats()?)))
            .collect()
    }
}

/// Overall and per-section statistics of whole slices (see [`SectionStats`]).
/// `labels` may be empty (no sections); otherwise one per error.
///
/// ```
/// let (all, per) = calib::metrics::stats_by_section(&[0.1, 0.3, -0.1], &[0, 1, 1]);
/// assert_eq!(all.unwrap().n, 3);
/// assert!((per[&1].mean - 0.1).abs() < 1e-15);
/// ```
pub fn stats_by_section(
    errors: &[f64],
    labels: &[u16],
) -> (Option<ErrorStats>, BTreeMap<u16, ErrorStats>) {
    let mut acc = SectionStats::default();
    for (i, &e) in errors.iter().enumerate() {
        acc.push(e, labels.get(i).copied().unwrap_or(0));
    }
    (acc.overall(), acc.sections())
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const TOL: f64 = 1e-12;

    #[test]
    fn known_numbers() {
        // e = 1, 2, 3, 6: mean 3, population var (4+1+0+9)/4 = 3.5, rms sqrt(50/4).
        let s = error_stats(&[1.0, 2.0, 3.0, 6.0]).unwrap();
        assert!((s.mean - 3.0).abs() < TOL);
        assert!((s.std - 3.5f64.sqrt()).abs() < TOL);
        assert!((s.rmse - 12.5f64.sqrt()).abs() < TOL);
    }

    #[test]
    fn non_finite_are_skipped_and_counted() {
        let s = error_stats(&[1.0, f64::NAN, 1.0]).unwrap();
        assert_eq!((s.n, s.skipped), (2, 1));
        assert!(error_stats(&[f64::NAN]).is_none());
    }

    #[test]
    fn sections_split() {
        let (all, per) = stats_by_section(&[1.0, 2.0, 3.0, 4.0], &[0, 2, 2, 0]);
        assert_eq!(all.unwrap().n, 4);
        assert_eq!(per.len(), 1);
        assert!((per[&2].mean - 2.5).abs() < TOL);
    }

    proptest! {
        #[test]
        fn rmse_squared_is_mean_squared_plus_var(e in proptest::collection::vec(-1e3f64..1e3, 1..200)) {
            let s = error_stats(&e).unwrap();
            let direct = (e.iter().map(|x| x * x).sum::<f64>() / e.len() as f64).sqrt();
            prop_assert!((s.rmse - direct).abs() <= 1e-9 * (1.0 + direct));
            prop_assert!(s.std <= s.rmse * (1.0 + 1e-12) + 1e-12);
        }
    }
}
