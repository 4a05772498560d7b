//! What the data pinned: each parameter of a [`Fit`] beside its prior, and
//! the entries of `W` its model holds fixed, with the reason in words (the
//! report's table of the observability spectrum).

use super::prepare::{Data, Layout};
use super::{Fit, Model};

/// A posterior sigma below this share of the prior's is pinned by the data
/// (they carry at least three quarters of the information).
const PINNED_RATIO: f64 = 0.5;
/// A parameter without a prior is loosely determined when its sigma exceeds
/// this share of its scale (the mean field for a bias, 1 for `W`, a radian
/// for the dip and the mount's rotation).
const LOOSE_SHARE: f64 = 0.05;
/// An axis whose raw component spreads less than this share of the field
/// barely turns through it (a level drive's vertical axis).
const UNTURNED_SPREAD: f64 = 0.1;

/// How the data determined one parameter.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Determined {
    /// The data pinned it: its sigma is well below the prior's (or, with no
    /// prior, small against its scale).
    Pinned,
    /// Fitted without a prior, but its sigma is large against its scale.
    Loose,
    /// Its sigma is not well below the prior's: the value is the prior's.
    AtPrior,
    /// Not a parameter of the fit: the model holds it at a fixed value.
    Fixed,
}

/// An entry of `W` the fit's model holds fixed.
#[derive(Debug, Clone, PartialEq)]
pub struct Held {
    /// Parameter name, as [`Fit::param_names`] spells it (`w12`).
    pub name: &'static str,
    /// The value it is held at.
    pub value: f64,
    /// Why, in a few words.
    pub why: String,
}

/// One parameter, fitted or held, and how well the data determined it.
#[derive(Debug, Clone, PartialEq)]
pub struct ParamStatus {
    /// Name, as [`Fit::param_names`] spells it.
    pub name: &'static str,
    /// Fitted (or held) value.
    pub value: f64,
    /// Posterior sigma; None where not finite or not fitted.
    pub sigma: Option<f64>,
    /// The prior's sigma; None without a prior.
    pub prior_sigma: Option<f64>,
    /// Pinned, loose, at its prior or fixed.
    pub determined: Determined,
    /// Why, in a few words.
    pub why: String,
}

/// The entries of `W` that `layout`'s model does not fit.
pub(crate) fn held(layout: Layout) -> Vec<Held> {
    let off = ["w12", "w13", "w23"];
    let hold = |names: &[&'static str], value: f64, why: &str| {
        names
            .iter()
            .map(|&name| Held {
                name,
                value,
                why: why.to_string(),
            })
            .collect::<Vec<_>>()
    };
    match layout.model {
        Model::Sym => Vec::new(),
        Model::Diag => hold(&off, 0.0, "diag model: no cross-axis terms"),
        Model::Bias if layout.iso => hold(&off, 0.0, "isotropic model: no cross-axis terms"),
        Model::Bias => {
            let why = "bias model: W is held at the identity, only the centre is fitted";
            let mut h = hold(&["w11", "w22", "w33"], 1.0, why);
            h.extend(hold(&off, 0.0, why));
            h
        }
    }
}

/// The standard deviation of each raw component over the mean reference.
pub(crate) fn axis_spread(data: &Data) -> [f64; 3] {
    let (n, mean) = (data.m.len().max(1) as f64, data.m_mean);
    std::array::from_fn(|k| {
        let var = data.m.iter().map(|m| (m[k] - mean[k]).powi(2)).sum::<f64>() / n;
        var.sqrt() / data.f_mean.max(f64::MIN_POSITIVE)
    })
}

/// The sensor axes a parameter's name refers to (`w12`: x and y; `bz`: z;
/// the isotropic `w`: all three; the dip and the mount's rotation: none).
fn axes(name: &str) -> Vec<usize> {
    match name {
        "w" => vec![0, 1, 2],
        "bx" => vec![0],
        "by" => vec![1],
        "bz" => vec![2],
        _ if name.starts_with('w') => name[1..]
            .bytes()
            .filter_map(|c| c.checked_sub(b'1').map(usize::from))
            .filter(|&k| k < 3)
            .collect(),
        _ => Vec::new(),
    }
}

impl Fit {
    /// Every parameter of the fit, then every entry of `W` its model holds,
    /// each with its sigma, its prior's and how the data determined it.
    ///
    /// ```
    /// use calib::batch::{fit_batch, BatchOptions, Determined, Model};
    /// // A level drive: the field turns in the sensor's x-y plane only, with
    /// // a little noise (without it, the data would pin everything).
    /// let noise = |k: f64| 0.002 * ((k * 12.9898).sin() * 43758.5453).fract();
    /// let (mut mag, mut t) = (vec![], vec![]);
    /// for i in 0..600 {
    ///     let (a, k) = (i as f64 * 0.05, i as f64 * 3.0);
    ///     mag.push([0.2 * a.cos() + 0.1 + noise(k), 0.2 * a.sin() - 0.05 + noise(k + 1.0), 0.52 + noise(k + 2.0)]);
    ///     t.push(i as f64 * 0.1);
    /// }
    /// let f = vec![(0.2f64.powi(2) + 0.25).sqrt(); 600];
    /// let inputs = calib::Inputs { mag: &mag, f_ref: &f, field_ned: None, accel: None,
    ///     course_deg: None, speed_mps: None, t_s: &t };
    /// let fit = fit_batch(&inputs, &BatchOptions { model: Model::Diag, ..Default::default() })?;
    /// let spectrum = fit.observability();
    /// let of = |name: &str| spectrum.iter().find(|p| p.name == name).unwrap();
    /// assert_eq!(of("w11").determined, Determined::Pinned);
    /// assert_eq!(of("w33").determined, Determined::AtPrior);
    /// assert!(of("w33").why.contains("level drive"), "{}", of("w33").why);
    /// assert_eq!(of("w12").determined, Determined::Fixed);
    /// # Ok::<(), calib::CalibError>(())
    /// ```
    pub fn observability(&self) -> Vec<ParamStatus> {
        let unturned = |name: &str| {
            axes(name)
                .into_iter()
                .min_by(|&a, &b| self.axis_spread[a].total_cmp(&self.axis_spread[b]))
                .filter(|&k| self.axis_spread[k] < UNTURNED_SPREAD)
        };
        let axis = |k: usize| ["x", "y", "z"][k];
        let mut out: Vec<ParamStatus> = self
            .param_names
            .iter()
            .enumerate()
            .map(|(j, &name)| {
                let sigma = self.param_sigma.get(j).copied().filter(|s| s.is_finite());
                let prior = self
                    .param_prior_sigma
                    .get(j)
                    .copied()
                    .filter(|s| s.is_finite());
                let (determined, why) = match (sigma, prior) {
                    (Some(s), Some(p)) if s < PINNED_RATIO * p => (
                        Determined::Pinned,
                        format!("σ is {:.1}% of the prior's", 100.0 * s / p),
                    ),
                    (s, Some(p)) => (
                        Determined::AtPrior,
                        match unturned(name) {
                            Some(k) => format!(
                                "the sensor's {} axis barely turns through the field (its component spreads {:.1}% of F, as on a level drive): the data do not excite {name}",
                                axis(k),
                                100.0 * self.axis_spread[k]
                            ),
                            None => format!(
                                "σ is {} of the prior's: the data add little to it",
                                s.map_or("not below".to_string(), |s| format!("{:.0}%", 100.0 * s / p))
                            ),
                        },
                    ),
                    (s, None) => {
                        let scale = if name.starts_with('b') {
                            self.mean_f_ref
                        } else {
                            1.0
                        };
                        match s {
                            Some(s) if s < LOOSE_SHARE * scale => (
                                Determined::Pinned,
                                match name.strip_prefix("rot_") {
                                    Some(a) => format!("no prior: the data alone (the mount's last turn about the sensor's {a} axis; the mount table holds the whole)"),
                                    None => "no prior: the data alone".to_string(),
                                },
                            ),
                            _ => (
                                Determined::Loose,
                                format!(
                                    "no prior, and σ is {} of {}{}",
                                    s.map_or("unbounded".to_string(), |s| format!(
                                        "{:.0}%",
                                        100.0 * s / scale
                                    )),
                                    match name.as_bytes()[0] {
                                        b'b' => "F",
                                        b'w' => "1",
                                        _ => "a radian",
                                    },
                                    match unturned(name) {
                                        Some(k) => format!(
                                            ": the sensor's {} axis barely turns through the field, so the centre along it is hardly seen",
                                            axis(k)
                                        ),
                                        None => String::new(),
                                    }
                                ),
                            ),
                        }
                    }
                };
                ParamStatus {
                    name,
                    value: self.params[j],
                    sigma,
                    prior_sigma: prior,
                    determined,
                    why,
                }
            })
            .collect();
        out.extend(self.held.iter().map(|h| ParamStatus {
            name: h.name,
            value: h.value,
            sigma: None,
            prior_sigma: None,
            determined: Determined::Fixed,
            why: h.why.clone(),
        }));
        out
    }
}

#[cfg(test)]
mod tests {
    use super::axes;

    #[test]
    fn names_map_to_their_axes() {
        assert_eq!(axes("w13"), [0, 2]);
        assert_eq!(axes("w22"), [1, 1]);
        assert_eq!(axes("bz"), [2]);
        assert_eq!(axes("w"), [0, 1, 2]);
        assert!(axes("rot_x").is_empty() && axes("dip").is_empty());
    }
}
