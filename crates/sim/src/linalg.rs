//! The few 3-vector and 3x3-matrix operations the simulation needs (the
//! products from [`magtypes::mat3`]).

pub(crate) use magtypes::mat3::{mul_mm, mul_mtv, mul_mv, Mat3, Vec3, IDENTITY};

pub(crate) fn add(a: Vec3, b: Vec3) -> Vec3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

pub(crate) fn scale(a: Vec3, k: f64) -> Vec3 {
    [a[0] * k, a[1] * k, a[2] * k]
}

pub(crate) fn norm(a: Vec3) -> f64 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}

/// The inverse; `None` when the matrix is (numerically) singular: its
/// determinant below 1e-12 of its largest entry cubed.
pub(crate) fn inverse(m: &Mat3) -> Option<Mat3> {
    let size = m.iter().flatten().fold(0.0f64, |a, x| a.max(x.abs()));
    let det = magtypes::mat3::det(m);
    if !det.is_finite() || det.abs() <= 1e-12 * size * size * size {
        return None;
    }
    magtypes::mat3::inverse(m)
}

/// Body-to-NED rotation for the aerospace sequence yaw `psi` about z (down),
/// then pitch `theta` about y, then roll `phi` about x (radians):
/// `C_nb = Rz(psi) Ry(theta) Rx(phi)`.
pub(crate) fn body_to_ned(phi: f64, theta: f64, psi: f64) -> Mat3 {
    let (sf, cf) = libm::sincos(phi);
    let (st, ct) = libm::sincos(theta);
    let (sp, cp) = libm::sincos(psi);
    [
        [ct * cp, sf * st * cp - cf * sp, cf * st * cp + sf * sp],
        [ct * sp, sf * st * sp + cf * cp, cf * st * sp - sf * cp],
        [-st, sf * ct, cf * ct],
    ]
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)] // index loops over the three axes
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    const TOL: f64 = 1e-12;

    #[test]
    fn inverse_times_matrix_is_identity() {
        let m = [[1.1, 0.03, -0.02], [0.03, 0.9, 0.04], [-0.02, 0.04, 1.05]];
        let p = mul_mm(&inverse(&m).unwrap(), &m);
        for i in 0..3 {
            for j in 0..3 {
                assert_relative_eq!(p[i][j], IDENTITY[i][j], epsilon = TOL);
            }
        }
        assert!(inverse(&[[1.0, 2.0, 3.0], [2.0, 4.0, 6.0], [0.0, 0.0, 1.0]]).is_none());
    }

    #[test]
    fn yaw_90_takes_body_forward_to_east() {
        let c = body_to_ned(0.0, 0.0, core::f64::consts::FRAC_PI_2);
        let f = mul_mv(&c, [1.0, 0.0, 0.0]);
        assert_relative_eq!(f[1], 1.0, epsilon = TOL);
        // and back: east seen from the body is forward
        let b = mul_mtv(&c, [0.0, 1.0, 0.0]);
        assert_relative_eq!(b[0], 1.0, epsilon = TOL);
    }

    #[test]
    fn positive_pitch_raises_the_nose() {
        let c = body_to_ned(0.0, 0.1, 0.0);
        let f = mul_mv(&c, [1.0, 0.0, 0.0]);
        assert!(f[2] < 0.0, "nose up means forward has a negative down part");
    }
}
