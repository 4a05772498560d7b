//! The few 3-vector and 3x3-matrix operations the simulation needs.

pub(crate) type Vec3 = [f64; 3];
pub(crate) type Mat3 = [[f64; 3]; 3];

pub(crate) const IDENTITY: Mat3 = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

pub(crate) fn mul_mv(m: &Mat3, v: Vec3) -> Vec3 {
    [
        m[0][0] * v[0] + m[0][1] * v[1] + m[0][2] * v[2],
        m[1][0] * v[0] + m[1][1] * v[1] + m[1][2] * v[2],
        m[2][0] * v[0] + m[2][1] * v[1] + m[2][2] * v[2],
    ]
}

/// `m^T v`: with `m` the body-to-NED matrix, takes an NED vector to the body.
pub(crate) fn mul_mtv(m: &Mat3, v: Vec3) -> Vec3 {
    [
        m[0][0] * v[0] + m[1][0] * v[1] + m[2][0] * v[2],
        m[0][1] * v[0] + m[1][1] * v[1] + m[2][1] * v[2],
        m[0][2] * v[0] + m[1][2] * v[1] + m[2][2] * v[2],
    ]
}

pub(crate) fn mul_mm(a: &Mat3, b: &Mat3) -> Mat3 {
    let mut c = [[0.0; 3]; 3];
    for (i, row) in c.iter_mut().enumerate() {
        for (j, cell) in row.iter_mut().enumerate() {
            *cell = (0..3).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    c
}

pub(crate) fn add(a: Vec3, b: Vec3) -> Vec3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

pub(crate) fn scale(a: Vec3, k: f64) -> Vec3 {
    [a[0] * k, a[1] * k, a[2] * k]
}

pub(crate) fn norm(a: Vec3) -> f64 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}

/// Inverse by the adjugate; `None` when the matrix is (numerically) singular.
pub(crate) fn inverse(m: &Mat3) -> Option<Mat3> {
    let c = |i: usize, j: usize| {
        let (r0, r1) = ((i + 1) % 3, (i + 2) % 3);
        let (c0, c1) = ((j + 1) % 3, (j + 2) % 3);
        m[r0][c0] * m[r1][c1] - m[r0][c1] * m[r1][c0]
    };
    let det = m[0][0] * c(0, 0) + m[0][1] * c(0, 1) + m[0][2] * c(0, 2);
    let size = m.iter().flatten().fold(0.0f64, |a, x| a.max(x.abs()));
    if !det.is_finite() || det.abs() <= 1e-12 * size * size * size {
        return None;
    }
    let mut inv = [[0.0; 3]; 3];
    for (i, row) in inv.iter_mut().enumerate() {
        for (j, cell) in row.iter_mut().enumerate() {
            *cell = c(j, i) / det; // transpose of the cofactors
        }
    }
    Some(inv)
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
