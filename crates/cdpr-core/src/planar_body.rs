//! Planar rigid body (N = 3): a platform moving in the plane z = 0, pose
//! `q = (x, y, φ)`: the position (m) of the body frame's origin and its rotation φ (rad,
//! counter-clockwise about z) in the world frame.
//!
//! * Cable i runs from its exit on the frame to the attachment `b_i` (body frame, m); its
//!   world position is `r + R(φ) b_i`.
//! * W (3 × M): column i is `[u_i; (R b_i) × u_i]`, with `u_i` the unit vector from the
//!   attachment toward the exit: the force (N, world frame) and the moment (N·m, about z)
//!   about the body frame's origin. The rate map E is the identity (φ̇ is the angular
//!   velocity), so `∂L/∂q = −Wᵀ`.
//! * Gravity: the force `m g` at the centre of mass `c` (body frame), with `g` the
//!   in-plane gravitational acceleration (m/s²; zero for a horizontal table, `[0, −9.81]`
//!   for a vertical frame with y up): `[m g; (R c) × m g]`.
//! * Pulleys ([`crate::pulley`]) lie in the plane: their swivel axes are in the plane, so
//!   the pulley plane is the plane of motion.

use nalgebra::{Matrix2, SMatrix, SVector, Vector2, Vector3};

use crate::error::{DesignError, ModelError, check_design, check_pose};
use crate::math::{Real, cos, sin};
use crate::model::{CableRobot, Kinematics, MAX_CABLES};
use crate::point_mass::{MAX_GRAVITY, MAX_MASS};
use crate::pulley::{Anchor, MAX_COORD, coincident, exits};

/// A planar rigid body on `M` cables, computing in `T` (`f64` unless said otherwise).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlanarBody<const M: usize, T: Real = f64> {
    anchors: [Anchor<T>; M],
    attachments: [Vector2<T>; M],
    mass: T,
    com: Vector2<T>,
    gravity: Vector2<T>,
}

/// `R(φ)`.
pub fn rotation<T: Real>(phi: T) -> Matrix2<T> {
    let (s, c) = (sin(phi), cos(phi));
    Matrix2::new(c, -s, s, c)
}

/// `a × b` of two plane vectors (the z component).
#[inline]
fn cross2<T: Real>(a: &Vector2<T>, b: &Vector2<T>) -> T {
    a.x * b.y - a.y * b.x
}

impl<const M: usize, T: Real> PlanarBody<M, T> {
    /// Builds the robot.
    ///
    /// * `anchors`: per cable, the exit on the frame (m, z = 0, coordinates within ±100 m)
    ///   and its optional pulley (swivel axis in the plane);
    /// * `attachments`: per cable, the attachment on the platform (m, body frame);
    /// * `mass` (kg, in [0, 1e4]), `com` (m, body frame), `gravity` (m/s², in-plane).
    ///
    /// Errors when a value is out of range, when M is outside [4, 12], when all anchors
    /// coincide or all attachments coincide (W would have rank 2 at every pose).
    pub fn new(
        anchors: [Anchor<T>; M],
        attachments: [Vector2<T>; M],
        mass: T,
        com: Vector2<T>,
        gravity: Vector2<T>,
    ) -> Result<Self, DesignError> {
        if !(4..=MAX_CABLES).contains(&M) {
            return Err(DesignError::Degenerate {
                what: "a planar rigid body needs 4 to 12 cables",
            });
        }
        for (i, (a, b)) in anchors.iter().zip(attachments.iter()).enumerate() {
            a.validate(i)?;
            check_design(Some(i), "anchor.z", a.point.z, 0.0, 0.0)?;
            if let Some(p) = &a.pulley {
                check_design(Some(i), "pulley.axis.z", p.axis().z, 0.0, 0.0)?;
            }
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
        if coincident(&anchors.map(|a| a.point)) {
            return Err(DesignError::Degenerate {
                what: "all cable anchors coincide",
            });
        }
        if coincident(&attachments.map(|b| Vector3::new(b.x, b.y, T::zero()))) {
            return Err(DesignError::Degenerate {
                what: "all cable attachments coincide (a point mass, not a rigid body)",
            });
        }
        Ok(Self {
            anchors,
            attachments,
            mass,
            com,
            gravity,
        })
    }

    /// The same robot in another precision, validated again.
    pub fn cast<U: Real>(&self) -> Result<PlanarBody<M, U>, DesignError> {
        let mut anchors = [Anchor::point(Vector3::zeros()); M];
        for (i, (d, s)) in anchors.iter_mut().zip(self.anchors.iter()).enumerate() {
            *d = s.cast(i)?;
        }
        let c = |v: T| U::of(v.to_f64());
        PlanarBody::new(
            anchors,
            self.attachments.map(|b| b.map(c)),
            c(self.mass),
            self.com.map(c),
            self.gravity.map(c),
        )
    }

    /// The cable anchors.
    pub fn anchors(&self) -> &[Anchor<T>; M] {
        &self.anchors
    }

    /// The attachments (m, body frame).
    pub fn attachments(&self) -> &[Vector2<T>; M] {
        &self.attachments
    }

    /// Moving mass (kg).
    pub fn mass(&self) -> T {
        self.mass
    }

    /// Centre of mass (m, body frame).
    pub fn com(&self) -> Vector2<T> {
        self.com
    }

    /// In-plane gravitational acceleration (m/s²).
    pub fn gravity(&self) -> Vector2<T> {
        self.gravity
    }
}

impl<const M: usize, T: Real> CableRobot<3, M, T> for PlanarBody<M, T> {
    fn kinematics(&self, q: &SVector<T, 3>) -> Result<Kinematics<3, M, T>, ModelError> {
        check_pose(q)?;
        let r = rotation(q.z);
        let levers = self.attachments.map(|b| r * b);
        let platform_points = levers.map(|l| Vector3::new(q.x + l.x, q.y + l.y, T::zero()));
        let (base_points, lengths, directions) = exits(&self.anchors, &platform_points)?;
        let mut structure = SMatrix::<T, 3, M>::zeros();
        for ((mut col, l), d) in structure
            .column_iter_mut()
            .zip(levers.iter())
            .zip(directions.iter())
        {
            let u = Vector2::new(d.x, d.y);
            col[0] = u.x;
            col[1] = u.y;
            col[2] = cross2(l, &u);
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
        let f = self.gravity * self.mass;
        let c = rotation(q.z) * self.com;
        Ok(SVector::<T, 3>::new(f.x, f.y, cross2(&c, &f)))
    }
}
