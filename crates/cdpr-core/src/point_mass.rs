//! Spatial point mass (N = 3): every cable is tied to one point, the end effector, whose
//! position `q = (x, y, z)` (m, world frame) is the pose.
//!
//! * W (3 × M): column i is the unit vector `u_i` from the end effector toward cable i's
//!   exit (its anchor, or its pulley's tangent point): `W f` is the force (N, world frame)
//!   the tensions exert. The rate map E is the identity, so `∂L/∂q = −Wᵀ`.
//! * Gravity: the force `m g` (N), with `g` the gravitational acceleration (m/s², world
//!   frame; `[0, 0, −9.80665]` for a frame with z up).

use nalgebra::{SMatrix, SVector, Vector3};

use crate::error::{DesignError, ModelError, check_design, check_pose};
use crate::math::Real;
use crate::model::{CableRobot, Kinematics, MAX_CABLES};
use crate::pulley::{Anchor, collinear, exits};

/// Largest mass (kg) of the new families' moving parts.
pub const MAX_MASS: f64 = 1e4;
/// Largest magnitude of one component of the gravitational acceleration (m/s²).
pub const MAX_GRAVITY: f64 = 100.0;

/// A spatial point mass on `M` cables, computing in `T` (`f64` unless said otherwise).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointMass<const M: usize, T: Real = f64> {
    anchors: [Anchor<T>; M],
    mass: T,
    gravity: Vector3<T>,
    weight: Vector3<T>,
}

impl<const M: usize, T: Real> PointMass<M, T> {
    /// Builds the robot.
    ///
    /// * `anchors`: per cable, the anchor on the frame (m, world frame, coordinates within
    ///   ±100 m) and its optional pulley;
    /// * `mass`: moving mass (kg) in [0, 1e4];
    /// * `gravity`: gravitational acceleration (m/s², world frame), components within ±100.
    ///
    /// Errors when a value is out of range, when M is outside [4, 12], or when all anchors
    /// lie on one line (then W has rank 2 at every pose).
    pub fn new(anchors: [Anchor<T>; M], mass: T, gravity: Vector3<T>) -> Result<Self, DesignError> {
        if !(4..=MAX_CABLES).contains(&M) {
            return Err(DesignError::Degenerate {
                what: "a spatial point mass needs 4 to 12 cables",
            });
        }
        for (i, a) in anchors.iter().enumerate() {
            a.validate(i)?;
        }
        check_design(None, "mass", mass, 0.0, MAX_MASS)?;
        for g in gravity.iter() {
            check_design(None, "gravity", *g, -MAX_GRAVITY, MAX_GRAVITY)?;
        }
        if collinear(&anchors.map(|a| a.point)) {
            return Err(DesignError::Degenerate {
                what: "all cable anchors lie on one line",
            });
        }
        Ok(Self {
            anchors,
            mass,
            gravity,
            weight: gravity * mass,
        })
    }

    /// The same robot in another precision (`f32` for a motor board), validated again.
    pub fn cast<U: Real>(&self) -> Result<PointMass<M, U>, DesignError> {
        let mut anchors = [Anchor::point(Vector3::zeros()); M];
        for (i, (d, s)) in anchors.iter_mut().zip(self.anchors.iter()).enumerate() {
            *d = s.cast(i)?;
        }
        PointMass::new(
            anchors,
            U::of(self.mass.to_f64()),
            self.gravity.map(|v| U::of(v.to_f64())),
        )
    }

    /// The cable anchors.
    pub fn anchors(&self) -> &[Anchor<T>; M] {
        &self.anchors
    }

    /// Moving mass (kg).
    pub fn mass(&self) -> T {
        self.mass
    }

    /// Gravitational acceleration (m/s², world frame).
    pub fn gravity(&self) -> Vector3<T> {
        self.gravity
    }
}

impl<const M: usize, T: Real> CableRobot<3, M, T> for PointMass<M, T> {
    fn kinematics(&self, q: &SVector<T, 3>) -> Result<Kinematics<3, M, T>, ModelError> {
        check_pose(q)?;
        let p = Vector3::new(q.x, q.y, q.z);
        let platform_points = [p; M];
        let (base_points, lengths, directions) = exits(&self.anchors, &platform_points)?;
        let mut structure = SMatrix::<T, 3, M>::zeros();
        for (mut col, d) in structure.column_iter_mut().zip(directions.iter()) {
            col.copy_from(d);
        }
        Ok(Kinematics {
            base_points,
            platform_points,
            lengths,
            directions,
            structure,
        })
    }

    fn gravity_wrench(&self, q: &SVector<T, 3>) -> Result<SVector<T, 3>, ModelError> {
        check_pose(q)?;
        Ok(self.weight)
    }
}
