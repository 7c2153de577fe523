//! Spatial rigid body (N = 6): pose `q = (x, y, z, α, β, γ)`, the position (m) of the body
//! frame's origin in the world frame and its orientation by three angles (rad) in the
//! robot's [`Convention`] (`R = Rz(γ)Ry(β)Rx(α)` for [`Convention::FixedXyz`], CASPR's
//! `R = Rx(α)Ry(β)Rz(γ)` for [`Convention::EulerXyz`]).
//!
//! * Cable i runs from its exit on the frame to the attachment `b_i` (body frame, m), at
//!   `r + R b_i` in the world frame.
//! * W (6 × M): column i is `[u_i; (R b_i) × u_i]`, with `u_i` the unit vector from the
//!   attachment toward the exit: the force (N) and the moment (N·m) about the body frame's
//!   origin, both in world coordinates. W is dual to the twist `(ṙ, ω)` with ω the angular
//!   velocity in the world frame, so the rate map is `E = diag(I, E_ω(α, β, γ))`
//!   ([`Convention::rate_map`]) and `∂L/∂q = −Wᵀ E`. The high level's generalized forces
//!   `Q` (dual to `q̇`) are `Eᵀ w`.
//! * Gravity: the force `m g` at the centre of mass `c` (body frame): `[m g; (R c) × m g]`.

use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

use crate::error::{DesignError, ModelError, check_design, check_pose};
use crate::math::Real;
use crate::model::{CableRobot, Kinematics, MAX_CABLES};
use crate::point_mass::{MAX_GRAVITY, MAX_MASS};
use crate::pose::Convention;
use crate::pulley::{Anchor, MAX_COORD, collinear, exits};

/// Fewest cables of a spatial rigid body (one redundant cable).
pub const MIN_CABLES: usize = 7;

/// A spatial rigid body on `M` cables, computing in `T` (`f64` unless said otherwise).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpatialBody<const M: usize, T: Real = f64> {
    anchors: [Anchor<T>; M],
    attachments: [Vector3<T>; M],
    mass: T,
    com: Vector3<T>,
    gravity: Vector3<T>,
    convention: Convention,
}

impl<const M: usize, T: Real> SpatialBody<M, T> {
    /// Builds the robot.
    ///
    /// * `anchors`: per cable, the exit on the frame (m, world frame, within ±100 m) and its
    ///   optional pulley;
    /// * `attachments`: per cable, the attachment on the platform (m, body frame);
    /// * `mass` (kg, in [0, 1e4]), `com` (m, body frame), `gravity` (m/s², world frame);
    /// * `convention`: how the three angles of the pose give the orientation.
    ///
    /// Errors when a value is out of range, when M is outside [7, 12], when all anchors lie
    /// on one line or all attachments do (W would have rank 5 or less at every pose).
    pub fn new(
        anchors: [Anchor<T>; M],
        attachments: [Vector3<T>; M],
        mass: T,
        com: Vector3<T>,
        gravity: Vector3<T>,
        convention: Convention,
    ) -> Result<Self, DesignError> {
        if !(MIN_CABLES..=MAX_CABLES).contains(&M) {
            return Err(DesignError::Degenerate {
                what: "a spatial rigid body needs 7 to 12 cables",
            });
        }
        for (i, (a, b)) in anchors.iter().zip(attachments.iter()).enumerate() {
            a.validate(i)?;
            for v in b.iter() {
                check_design(Some(i), "attachment", *v, -MAX_COORD, MAX_COORD)?;
            }
        }
        check_design(None, "mass", mass, 0.0, MAX_MASS)?;
        for v in com.iter() {
            check_design(None, "com", *v, -MAX_COORD, MAX_COORD)?;
        }
        for g in gravity.iter() {
            check_design(None, "gravity", *g, -MAX_GRAVITY, MAX_GRAVITY)?;
        }
        if collinear(&anchors.map(|a| a.point)) {
            return Err(DesignError::Degenerate {
                what: "all cable anchors lie on one line",
            });
        }
        if collinear(&attachments) {
            return Err(DesignError::Degenerate {
                what: "all cable attachments lie on one line",
            });
        }
        Ok(Self {
            anchors,
            attachments,
            mass,
            com,
            gravity,
            convention,
        })
    }

    /// The same robot in another precision, validated again.
    pub fn cast<U: Real>(&self) -> Result<SpatialBody<M, U>, DesignError> {
        let mut anchors = [Anchor::point(Vector3::zeros()); M];
        for (i, (d, s)) in anchors.iter_mut().zip(self.anchors.iter()).enumerate() {
            *d = s.cast(i)?;
        }
        let c = |v: T| U::of(v.to_f64());
        SpatialBody::new(
            anchors,
            self.attachments.map(|b| b.map(c)),
            c(self.mass),
            self.com.map(c),
            self.gravity.map(c),
            self.convention,
        )
    }

    /// The cable anchors.
    pub fn anchors(&self) -> &[Anchor<T>; M] {
        &self.anchors
    }

    /// The attachments (m, body frame).
    pub fn attachments(&self) -> &[Vector3<T>; M] {
        &self.attachments
    }

    /// Moving mass (kg).
    pub fn mass(&self) -> T {
        self.mass
    }

    /// Centre of mass (m, body frame).
    pub fn com(&self) -> Vector3<T> {
        self.com
    }

    /// Gravitational acceleration (m/s², world frame).
    pub fn gravity(&self) -> Vector3<T> {
        self.gravity
    }

    /// The orientation convention of the pose's angles.
    pub fn convention(&self) -> Convention {
        self.convention
    }

    /// The platform's rotation (body to world) at pose `q`.
    pub fn rotation(&self, q: &SVector<T, 6>) -> Matrix3<T> {
        self.convention.rotation(&Vector3::new(q[3], q[4], q[5]))
    }
}

impl<const M: usize, T: Real> CableRobot<6, M, T> for SpatialBody<M, T> {
    fn kinematics(&self, q: &SVector<T, 6>) -> Result<Kinematics<6, M, T>, ModelError> {
        check_pose(q)?;
        let r = self.rotation(q);
        let t = Vector3::new(q[0], q[1], q[2]);
        let levers = self.attachments.map(|b| r * b);
        let platform_points = levers.map(|l| t + l);
        let (base_points, lengths, directions) = exits(&self.anchors, &platform_points)?;
        let mut structure = SMatrix::<T, 6, M>::zeros();
        for ((mut col, l), d) in structure
            .column_iter_mut()
            .zip(levers.iter())
            .zip(directions.iter())
        {
            let m = l.cross(d);
            col[0] = d.x;
            col[1] = d.y;
            col[2] = d.z;
            col[3] = m.x;
            col[4] = m.y;
            col[5] = m.z;
        }
        Ok(Kinematics {
            base_points,
            platform_points,
            lengths,
            directions,
            structure,
        })
    }

    fn gravity_wrench(&self, q: &SVector<T, 6>) -> Result<SVector<T, 6>, ModelError> {
        check_pose(q)?;
        let f = self.gravity * self.mass;
        let c = self.rotation(q) * self.com;
        let m = c.cross(&f);
        Ok(SVector::<T, 6>::new(f.x, f.y, f.z, m.x, m.y, m.z))
    }

    fn rate_map(&self, q: &SVector<T, 6>) -> Result<SMatrix<T, 6, 6>, ModelError> {
        check_pose(q)?;
        let e = self.convention.rate_map(&Vector3::new(q[3], q[4], q[5]));
        let mut out = SMatrix::<T, 6, 6>::identity();
        out.fixed_view_mut::<3, 3>(3, 3).copy_from(&e);
        Ok(out)
    }
}
