//! Orientation conventions of the spatial rigid body: three angles (rad) to a rotation
//! matrix, the rate map from the angle rates to the angular velocity, and back.
//!
//! Two conventions, so that a pose means the same here as in the tool it comes from:
//!
//! * [`Convention::FixedXyz`] (the toolkit's own, `x,y,z,rx,ry,rz` on the command line):
//!   roll, pitch, yaw about the *fixed* world axes, first x by `rx`, then y by `ry`, then z
//!   by `rz`: `R = Rz(rz)·Ry(ry)·Rx(rx)`.
//! * [`Convention::EulerXyz`] (CASPR's `SPATIAL_EULER_XYZ`): Euler angles about the *moving*
//!   axes x, y′, z″: `R = Rx(a)·Ry(b)·Rz(g)`.
//!
//! `R` maps body-frame coordinates to world coordinates (`p_world = r + R p_body`). Both
//! are singular (gimbal lock) where the middle angle is ±π/2: there the rate map loses
//! rank and [`Convention::angles`] returns the branch with the first angle zero.

use nalgebra::{Matrix3, RealField, Vector3};

use crate::math::{Real, cos, rot_x, rot_y, rot_z, sin, sqrt};

/// How three angles give a rotation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum Convention {
    /// `R = Rz(γ)·Ry(β)·Rx(α)` for angles `(α, β, γ)`: rotations about the fixed world x,
    /// y, z axes in that order (roll, pitch, yaw).
    #[default]
    FixedXyz,
    /// `R = Rx(α)·Ry(β)·Rz(γ)`: rotations about the moving x, y′, z″ axes (CASPR's
    /// `SPATIAL_EULER_XYZ`).
    EulerXyz,
}

impl Convention {
    /// A short lowercase name (for device files and logs).
    pub fn name(self) -> &'static str {
        match self {
            Convention::FixedXyz => "fixed-xyz",
            Convention::EulerXyz => "euler-xyz",
        }
    }

    /// The convention with this [`Convention::name`].
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "fixed-xyz" => Some(Convention::FixedXyz),
            "euler-xyz" => Some(Convention::EulerXyz),
            _ => None,
        }
    }

    /// The rotation (body to world) of the angles `a = (α, β, γ)` (rad).
    pub fn rotation<T: Real>(self, a: &Vector3<T>) -> Matrix3<T> {
        match self {
            Convention::FixedXyz => rot_z(a.z) * rot_y(a.y) * rot_x(a.x),
            Convention::EulerXyz => rot_x(a.x) * rot_y(a.y) * rot_z(a.z),
        }
    }

    /// `E(a)`: the angular velocity in the world frame is `ω = E(a) · ȧ`.
    pub fn rate_map<T: Real>(self, a: &Vector3<T>) -> Matrix3<T> {
        let (o, l) = (T::zero(), T::one());
        match self {
            // ω = γ̇ ẑ + β̇ Rz(γ) ŷ + α̇ Rz(γ) Ry(β) x̂.
            Convention::FixedXyz => {
                let (sb, cb, sg, cg) = (sin(a.y), cos(a.y), sin(a.z), cos(a.z));
                Matrix3::new(cg * cb, -sg, o, sg * cb, cg, o, -sb, o, l)
            }
            // ω = α̇ x̂ + β̇ Rx(α) ŷ + γ̇ Rx(α) Ry(β) ẑ.
            Convention::EulerXyz => {
                let (sa, ca, sb, cb) = (sin(a.x), cos(a.x), sin(a.y), cos(a.y));
                Matrix3::new(l, o, sb, o, ca, -sa * cb, o, sa, ca * cb)
            }
        }
    }

    /// The angles of a rotation matrix (the inverse of [`Convention::rotation`]), with the
    /// middle angle in [−π/2, π/2] and the others in (−π, π]. At gimbal lock (middle angle
    /// ±π/2) the first angle is set to zero.
    pub fn angles<T: Real>(self, r: &Matrix3<T>) -> Vector3<T> {
        // Below this the middle angle is ±π/2 to rounding (cos β ≈ 1e-12 in f64).
        let lock = T::default_epsilon() * T::of(1e4);
        match self {
            // R20 = −sβ, R21 = cβ sα, R22 = cβ cα, R10 = sγ cβ, R00 = cγ cβ.
            Convention::FixedXyz => {
                let cb = sqrt(r[(0, 0)] * r[(0, 0)] + r[(1, 0)] * r[(1, 0)]);
                let b = RealField::atan2(-r[(2, 0)], cb);
                if cb > lock {
                    Vector3::new(
                        RealField::atan2(r[(2, 1)], r[(2, 2)]),
                        b,
                        RealField::atan2(r[(1, 0)], r[(0, 0)]),
                    )
                } else {
                    // α = 0: R01 = −sγ, R11 = cγ.
                    Vector3::new(T::zero(), b, RealField::atan2(-r[(0, 1)], r[(1, 1)]))
                }
            }
            // R02 = sβ, R12 = −sα cβ, R22 = cα cβ, R01 = −cβ sγ, R00 = cβ cγ.
            Convention::EulerXyz => {
                let cb = sqrt(r[(0, 0)] * r[(0, 0)] + r[(0, 1)] * r[(0, 1)]);
                let b = RealField::atan2(r[(0, 2)], cb);
                if cb > lock {
                    Vector3::new(
                        RealField::atan2(-r[(1, 2)], r[(2, 2)]),
                        b,
                        RealField::atan2(-r[(0, 1)], r[(0, 0)]),
                    )
                } else {
                    // α = 0: R10 = sγ, R11 = cγ.
                    Vector3::new(T::zero(), b, RealField::atan2(r[(1, 0)], r[(1, 1)]))
                }
            }
        }
    }

    /// The same orientation in another convention.
    pub fn convert<T: Real>(self, a: &Vector3<T>, to: Convention) -> Vector3<T> {
        if self == to {
            *a
        } else {
            to.angles(&self.rotation(a))
        }
    }
}
