//! The coefficient layout shared by the parser, the build script and the
//! synthesis, so that built-in and loaded models are the same tables.
//!
//! Pairs (n, m) with 1 <= n <= degree and 0 <= m <= n are stored n-major:
//! pair index `n(n+1)/2 - 1 + m`. The layout of degree N is a prefix of the
//! layout of any higher degree, so one table of recursion constants serves
//! every model up to its degree.

/// Values stored per pair and time segment: `[g, h, g_dot, h_dot]`
/// (nT and nT/yr).
pub const VALUES_PER_PAIR: usize = 4;

/// Number of (n, m) pairs with `1 <= n <= degree` and `0 <= m <= n`.
pub const fn pair_count(degree: usize) -> usize {
    degree * (degree + 3) / 2
}

/// Index of pair (n, m) in the n-major layout (n >= 1, m <= n).
pub const fn pair_index(n: usize, m: usize) -> usize {
    n * (n + 1) / 2 - 1 + m
}

/// Recursion constants of the Schmidt semi-normalised associated Legendre
/// functions for pair (n, m), as `[a, b, c]`:
/// - `n > m`: `P(n,m) = a cos(theta) P(n-1,m) - b P(n-2,m)` with
///   `a = (2n-1)/sqrt(n^2-m^2)`, `b = sqrt((n-1)^2-m^2)/sqrt(n^2-m^2)`, and
///   `c = sqrt(n^2-m^2)` for `sin(theta) dP(n,m)/dtheta = n cos(theta) P(n,m) - c P(n-1,m)`;
/// - `n == m`: `a` is the sectoral factor `P(m,m) = a sin(theta) P(m-1,m-1)`
///   (`sqrt((2m-1)/(2m))`, 1 for m = 1), `b = c = 0`.
#[cfg_attr(not(feature = "alloc"), allow(dead_code))]
pub fn legendre_constants(n: usize, m: usize) -> [f64; 3] {
    let nf = n as f64;
    let mf = m as f64;
    if n == m {
        let a = if m <= 1 {
            1.0
        } else {
            crate::math::sqrt((2.0 * mf - 1.0) / (2.0 * mf))
        };
        [a, 0.0, 0.0]
    } else {
        let d = crate::math::sqrt(nf * nf - mf * mf);
        let b = crate::math::sqrt((nf - 1.0) * (nf - 1.0) - mf * mf) / d;
        [(2.0 * nf - 1.0) / d, b, d]
    }
}
