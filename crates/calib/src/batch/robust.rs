//! The robust loss: Huber and Cauchy, their IRLS weights, and the robust
//! sigma (1.4826 x MAD) that scales the residuals.

/// The robust loss `rho(z)`, `z` in robust sigmas.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Loss {
    /// Huber: quadratic to `k`, then linear. Every outlier still pulls with
    /// a constant force, so a long distortion section still drags a weakly
    /// determined direction (on a level drive, `W_zz` against `b_z`).
    Huber,
    /// Cauchy (Lorentzian): `k^2/2 ln(1 + (z/k)^2)`, redescending: a sample
    /// 40 sigmas out pulls 20 times less than Huber's. The default.
    #[default]
    Cauchy,
}

/// Robust re-weighting shared by every method.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Robust {
    /// The loss.
    pub loss: Loss,
    /// Loss scale in robust sigmas (Huber 1.345 and Cauchy 2.385 give 95%
    /// efficiency on clean Gaussian noise; `Robust::default()` sets the
    /// Cauchy one).
    pub huber_k: f64,
    /// Samples beyond this many robust sigmas get zero weight and a flag.
    pub reject_k: f64,
    /// Maximum re-weighting passes.
    pub passes: usize,
    /// Sigma of the weak prior that keeps each entry of `W` near its nominal
    /// value (1 on the diagonal, 0 off it), relative: it only decides what
    /// the data leave free, such as `W_zz` against `b_z` on a level log.
    /// Infinity turns it off.
    pub w_prior_sigma: f64,
}

impl Default for Robust {
    fn default() -> Self {
        Robust {
            loss: Loss::Cauchy,
            huber_k: 2.385,
            reject_k: 6.0,
            passes: 8,
            w_prior_sigma: 0.25,
        }
    }
}

/// 1.4826 x median absolute deviation from the median; 0 for no data.
pub fn robust_sigma(values: &[f64]) -> f64 {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return 0.0;
    }
    let med = median(&mut v);
    let mut dev: Vec<f64> = v.iter().map(|x| (x - med).abs()).collect();
    1.4826 * median(&mut dev)
}

pub(super) fn median(v: &mut [f64]) -> f64 {
    let n = v.len();
    v.sort_by(|a, b| a.total_cmp(b));
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

fn cauchy_rho(z: f64, k: f64) -> f64 {
    0.5 * k * k * (1.0 + (z / k) * (z / k)).ln()
}

impl Robust {
    /// The IRLS weight `rho'(z) / z`.
    pub(super) fn weight(&self, z: f64) -> f64 {
        match self.loss {
            Loss::Huber => huber_weight(z, self.huber_k),
            Loss::Cauchy => 1.0 / (1.0 + (z / self.huber_k) * (z / self.huber_k)),
        }
    }
    pub(super) fn rho(&self, z: f64) -> f64 {
        match self.loss {
            Loss::Huber => huber_rho(z, self.huber_k),
            Loss::Cauchy => cauchy_rho(z, self.huber_k),
        }
    }
}

fn huber_weight(z: f64, k: f64) -> f64 {
    let a = z.abs();
    if a <= k {
        1.0
    } else {
        k / a
    }
}

pub(super) fn huber_rho(z: f64, k: f64) -> f64 {
    let a = z.abs();
    if a <= k {
        0.5 * z * z
    } else {
        k * (a - 0.5 * k)
    }
}
