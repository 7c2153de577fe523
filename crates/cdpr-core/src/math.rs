//! Small math helpers that work without `std` (through `libm`).

use nalgebra::{Matrix3, Vector3};

/// Sine (libm, so identical on host and motor board up to libm's own accuracy).
#[inline]
pub fn sin(x: f64) -> f64 {
    libm::sin(x)
}

/// Cosine.
#[inline]
pub fn cos(x: f64) -> f64 {
    libm::cos(x)
}

/// Square root.
#[inline]
pub fn sqrt(x: f64) -> f64 {
    libm::sqrt(x)
}

/// Elementary rotation about the x axis by `a` rad.
pub fn rot_x(a: f64) -> Matrix3<f64> {
    let (s, c) = (sin(a), cos(a));
    Matrix3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c)
}

/// Elementary rotation about the y axis by `a` rad.
pub fn rot_y(a: f64) -> Matrix3<f64> {
    let (s, c) = (sin(a), cos(a));
    Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c)
}

/// Elementary rotation about the z axis by `a` rad.
pub fn rot_z(a: f64) -> Matrix3<f64> {
    let (s, c) = (sin(a), cos(a));
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}

/// Unit vector along `v` and its length; `None` when the length is below `eps`.
#[inline]
pub fn unit_and_norm(v: &Vector3<f64>, eps: f64) -> Option<(Vector3<f64>, f64)> {
    let n = sqrt(v.dot(v));
    if n > eps && n.is_finite() {
        Some((v / n, n))
    } else {
        None
    }
}
