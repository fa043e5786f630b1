#![allow(clippy::needless_range_loop)] // index loops over 3×3 components read best as written
//! Small 3×3 tensor algebra for the coarse-grained fields: cylindrical components, symmetric
//! eigen-decomposition (nalgebra) and the invariants the paper uses.
//!
//! Tensors are `[[f64; 3]; 3]`, row-major. In the analysis every tensor is held in the local
//! cylindrical basis (e_r, e_φ, e_z) of the point it belongs to, so that toroidal averages over
//! an axisymmetric flow are meaningful.

pub type Vec3 = [f64; 3];
pub type Mat3 = [[f64; 3]; 3];

pub const ZERO: Mat3 = [[0.0; 3]; 3];

/// Cylindrical radius, angle and the components of the Cartesian vector `v` in the local basis
/// (e_r, e_φ, e_z) at the point `p`. On the axis (r = 0) e_r is taken along x.
pub fn to_cylindrical(p: Vec3, v: Vec3) -> Vec3 {
    let r = p[0].hypot(p[1]);
    let (c, s) = if r > 0.0 { (p[0] / r, p[1] / r) } else { (1.0, 0.0) };
    [c * v[0] + s * v[1], -s * v[0] + c * v[1], v[2]]
}

pub fn outer(a: Vec3, b: Vec3) -> Mat3 {
    let mut m = ZERO;
    for i in 0..3 {
        for j in 0..3 {
            m[i][j] = a[i] * b[j];
        }
    }
    m
}

pub fn add_scaled(acc: &mut Mat3, m: &Mat3, s: f64) {
    for i in 0..3 {
        for j in 0..3 {
            acc[i][j] += s * m[i][j];
        }
    }
}

pub fn scaled(m: &Mat3, s: f64) -> Mat3 {
    let mut out = ZERO;
    add_scaled(&mut out, m, s);
    out
}

pub fn symmetric_part(m: &Mat3) -> Mat3 {
    let mut s = ZERO;
    for i in 0..3 {
        for j in 0..3 {
            s[i][j] = 0.5 * (m[i][j] + m[j][i]);
        }
    }
    s
}

pub fn trace(m: &Mat3) -> f64 {
    m[0][0] + m[1][1] + m[2][2]
}

pub fn dot(a: Vec3, b: Vec3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Eigenvalues (ascending) and unit eigenvectors (`vectors[k]` belongs to `values[k]`) of a
/// symmetric matrix (nalgebra's `SymmetricEigen`; all NaN for a matrix with a non-finite entry).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Eigen {
    pub values: Vec3,
    pub vectors: [Vec3; 3],
}

pub fn eigen_symmetric(m: &Mat3) -> Eigen {
    let a = symmetric_part(m);
    let nan = Eigen { values: [f64::NAN; 3], vectors: [[f64::NAN; 3]; 3] };
    if !a.iter().flatten().all(|x| x.is_finite()) {
        return nan;
    }
    let Some(e) = nalgebra::SymmetricEigen::try_new(nalgebra::Matrix3::from_fn(|i, j| a[i][j]), f64::EPSILON, 0) else {
        return nan;
    };
    let mut order = [0usize, 1, 2];
    order.sort_by(|&i, &j| e.eigenvalues[i].total_cmp(&e.eigenvalues[j]));
    let values = order.map(|k| e.eigenvalues[k]);
    let vectors = order.map(|k| [e.eigenvectors[(0, k)], e.eigenvectors[(1, k)], e.eigenvectors[(2, k)]]);
    Eigen { values, vectors }
}

/// Volumetric part T_v = (T1 + T2 + T3)/3 (the pressure p for the stress, F_v for the fabric).
pub fn volumetric(values: Vec3) -> f64 {
    (values[0] + values[1] + values[2]) / 3.0
}

fn sum_sq_diff(v: Vec3) -> f64 {
    (v[0] - v[1]).powi(2) + (v[1] - v[2]).powi(2) + (v[2] - v[0]).powi(2)
}

/// Deviatoric magnitude T_dev = sqrt(((T1−T2)² + (T2−T3)² + (T3−T1)²)/6), the convention of the
/// design note: equal to the shear stress τ in simple shear (eigenvalues τ, 0, −τ). The paper
/// prints the formula as sqrt(…)/6, which would be τ/√6 in simple shear; we read that as a
/// typesetting slip (its μ_macro = σ_dev/p is of order 0.3–0.4, as with this convention).
pub fn deviatoric(values: Vec3) -> f64 {
    (sum_sq_diff(values) / 6.0).sqrt()
}

/// Von Mises equivalent sqrt(((T1−T2)² + (T2−T3)² + (T3−T1)²)/2) = √3 · `deviatoric`.
pub fn von_mises(values: Vec3) -> f64 {
    (sum_sq_diff(values) / 2.0).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mul(a: &Mat3, v: Vec3) -> Vec3 {
        [dot(a[0], v), dot(a[1], v), dot(a[2], v)]
    }

    #[test]
    fn eigen_of_simple_shear_is_plus_minus_tau_at_45_degrees() {
        let tau = 3.0;
        let m = [[0.0, tau, 0.0], [tau, 0.0, 0.0], [0.0, 0.0, 0.0]];
        let e = eigen_symmetric(&m);
        assert!((e.values[0] + tau).abs() < 1e-12 && e.values[1].abs() < 1e-12 && (e.values[2] - tau).abs() < 1e-12);
        let s = std::f64::consts::FRAC_1_SQRT_2;
        assert!((e.vectors[0][0].abs() - s).abs() < 1e-12 && (e.vectors[0][0] + e.vectors[0][1]).abs() < 1e-12);
        assert!((e.vectors[2][0] - e.vectors[2][1]).abs() < 1e-12);
        assert!((deviatoric(e.values) - tau).abs() < 1e-12);
        assert!((von_mises(e.values) - 3f64.sqrt() * tau).abs() < 1e-12);
    }

    #[test]
    fn eigen_reconstructs_a_general_symmetric_matrix() {
        let m = [[4.0, -1.2, 0.7], [-1.2, 2.5, 0.3], [0.7, 0.3, -1.0]];
        let e = eigen_symmetric(&m);
        assert!(e.values[0] <= e.values[1] && e.values[1] <= e.values[2]);
        for k in 0..3 {
            let mv = mul(&m, e.vectors[k]);
            for i in 0..3 {
                assert!((mv[i] - e.values[k] * e.vectors[k][i]).abs() < 1e-12, "{k} {i}");
            }
            assert!((dot(e.vectors[k], e.vectors[k]) - 1.0).abs() < 1e-12);
        }
        assert!((volumetric(e.values) - trace(&m) / 3.0).abs() < 1e-12);
    }

    #[test]
    fn cylindrical_components_of_a_tangential_vector() {
        let p = [0.0, 2.0, 1.0];
        assert_eq!(to_cylindrical(p, [-1.0, 0.0, 0.5]), [0.0, 1.0, 0.5]);
        assert_eq!(to_cylindrical(p, [0.0, 3.0, 0.0]), [3.0, 0.0, 0.0]);
    }
}
