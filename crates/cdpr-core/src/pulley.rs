//! Cable anchors on the frame, with optional swivelling pulleys (Pott's pulley model:
//! A. Pott, "Cable-Driven Parallel Robots: Theory and Application", Springer 2018, ch. 3;
//! A. Pott, "Influence of pulley kinematics on cable-driven parallel robots", ARK 2012).
//!
//! A pulley of radius `r` turns about a swivel axis through the anchor point `A`. The
//! cable arrives from the winch along that axis, travelling in the direction `axis`, and
//! touches the pulley at `A` (the axis is tangent to the pulley there). The pulley plane
//! contains the axis and the platform attachment `B`; in it the cable wraps around the
//! pulley by the angle `β` and leaves it at the tangent point `C`, then runs straight to
//! `B`. With `u` the unit vector from the axis toward `B` (perpendicular to the axis),
//! the pulley centre is `M = A + r u`, and in the plane coordinates `(along u, along axis)`
//! of `B − M`, `(p, h)`, with `d = √(p² + h²)`:
//!
//! * free length `l_f = √(d² − r²)`, wrap angle `β = atan2(p, h) + asin(r / d)` (taken in
//!   [0, 2π)), total length `L = r β + l_f` (measured from `A`);
//! * `C = M + r (−cos β u + sin β axis)`, free-cable direction `t = sin β u + cos β axis`
//!   (from `C` toward `B`).
//!
//! `∂L/∂B = t`: moving `B` within the pulley plane changes `L` as for a straight cable from
//! the fixed tangent point, and moving it across the plane swivels the pulley without
//! changing `L` to first order. So the structure matrix of a robot with pulleys has the
//! unit vectors `(C − B)/‖C − B‖` where a point anchor has `(A − B)/‖A − B‖`, and the
//! virtual-work identity holds with the wrapped lengths. With `r = 0`, `C = A` and
//! `L = ‖B − A‖`: the point anchor.

// `!(x > t)` is deliberate: a NaN must fail every "large enough" test.
#![allow(clippy::neg_cmp_op_on_partial_ord)]
use nalgebra::{RealField, Vector3};

use crate::error::{DesignError, ModelError, check_design};
use crate::math::{Real, cos, sin, sqrt, unit_and_norm};
use crate::model::MIN_CABLE_LENGTH;

/// Largest coordinate accepted for an anchor or an attachment (m).
pub const MAX_COORD: f64 = 100.0;

/// Largest pulley radius (m).
pub const MAX_RADIUS: f64 = 10.0;

/// A swivelling pulley at a cable anchor.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pulley<T: Real = f64> {
    radius: T,
    axis: Vector3<T>,
    /// Two unit vectors completing `axis` to a right-handed orthonormal frame.
    e1: Vector3<T>,
    e2: Vector3<T>,
}

impl<T: Real> Pulley<T> {
    /// A pulley of radius `radius` (m, in [0, 10]) swivelling about `axis` (any non-zero
    /// finite vector: the direction in which the cable runs along the swivel axis as it
    /// arrives at the anchor). `cable` (0-based) is only used to name it in errors.
    pub fn new(cable: usize, radius: T, axis: Vector3<T>) -> Result<Self, DesignError> {
        check_design(Some(cable), "pulley.radius", radius, 0.0, MAX_RADIUS)?;
        for v in axis.iter() {
            check_design(Some(cable), "pulley.axis", *v, -1e6, 1e6)?;
        }
        let Some((axis, _)) = unit_and_norm(&axis, T::of(1e-9)) else {
            return Err(DesignError::Degenerate {
                what: "a pulley's swivel axis is the zero vector",
            });
        };
        // e1: the world axis least aligned with `axis`, made orthogonal to it.
        let ax = axis.map(|v| v.abs());
        let pick = if ax.x <= ax.y && ax.x <= ax.z {
            Vector3::x()
        } else if ax.y <= ax.z {
            Vector3::y()
        } else {
            Vector3::z()
        };
        let e1 = pick - axis * axis.dot(&pick);
        let e1 = e1 / sqrt(e1.dot(&e1));
        let e2 = axis.cross(&e1);
        Ok(Self {
            radius,
            axis,
            e1,
            e2,
        })
    }

    /// The same pulley in another precision.
    pub fn cast<U: Real>(&self, cable: usize) -> Result<Pulley<U>, DesignError> {
        Pulley::new(
            cable,
            U::of(self.radius.to_f64()),
            self.axis.map(|v| U::of(v.to_f64())),
        )
    }

    /// Radius (m).
    pub fn radius(&self) -> T {
        self.radius
    }

    /// Unit swivel axis (the direction of the arriving cable).
    pub fn axis(&self) -> Vector3<T> {
        self.axis
    }

    /// Where the cable from `anchor` to the attachment `b` leaves the pulley, its length and
    /// direction (module docs). `cable` names it in errors.
    pub fn exit(
        &self,
        cable: usize,
        anchor: &Vector3<T>,
        b: &Vector3<T>,
    ) -> Result<CableExit<T>, ModelError> {
        let r = self.radius;
        let v = b - anchor;
        if r <= T::zero() {
            return point_exit(cable, anchor, b);
        }
        let (vx, vy, h) = (v.dot(&self.e1), v.dot(&self.e2), v.dot(&self.axis));
        let rho = sqrt(vx * vx + vy * vy);
        let eps = T::of(MIN_CABLE_LENGTH);
        if !(rho > eps) {
            return Err(pulley_geometry(cable));
        }
        let u = (self.e1 * vx + self.e2 * vy) / rho;
        let p = rho - r;
        let d2 = p * p + h * h;
        let free2 = d2 - r * r;
        if !(free2 > eps * eps) || !free2.is_finite() {
            return Err(pulley_geometry(cable));
        }
        let free = sqrt(free2);
        let mut wrap = RealField::atan2(p, h) + RealField::atan2(r, free);
        if wrap < T::zero() {
            wrap += T::two_pi();
        }
        let (sb, cb) = (sin(wrap), cos(wrap));
        let centre = anchor + u * r;
        let point = centre + (self.axis * sb - u * cb) * r;
        let t = u * sb + self.axis * cb;
        Ok(CableExit {
            point,
            length: r * wrap + free,
            direction: -t,
            wrap,
        })
    }
}

/// Where a cable leaves the frame at one pose.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CableExit<T: Real = f64> {
    /// The exit point: the pulley's tangent point `C`, or the anchor itself (m, world).
    pub point: Vector3<T>,
    /// Cable length from the anchor to the attachment, the wrapped arc included (m).
    pub length: T,
    /// Unit direction of the free cable from the attachment toward the exit: the direction
    /// in which a positive tension pulls the platform.
    pub direction: Vector3<T>,
    /// Wrap angle `β` on the pulley (rad; 0 without a pulley).
    pub wrap: T,
}

/// The error of a cable whose attachment is on its pulley's swivel axis (the pulley plane
/// is undefined) or inside the pulley's circle (the cable cannot leave it), naming the
/// cable (a [`ModelError::Degenerate`], whose text is static).
fn pulley_geometry(cable: usize) -> ModelError {
    const WHAT: [&str; 12] = [
        "at this pose the attachment of cable 1 is on its pulley's swivel axis or inside the pulley",
        "at this pose the attachment of cable 2 is on its pulley's swivel axis or inside the pulley",
        "at this pose the attachment of cable 3 is on its pulley's swivel axis or inside the pulley",
        "at this pose the attachment of cable 4 is on its pulley's swivel axis or inside the pulley",
        "at this pose the attachment of cable 5 is on its pulley's swivel axis or inside the pulley",
        "at this pose the attachment of cable 6 is on its pulley's swivel axis or inside the pulley",
        "at this pose the attachment of cable 7 is on its pulley's swivel axis or inside the pulley",
        "at this pose the attachment of cable 8 is on its pulley's swivel axis or inside the pulley",
        "at this pose the attachment of cable 9 is on its pulley's swivel axis or inside the pulley",
        "at this pose the attachment of cable 10 is on its pulley's swivel axis or inside the pulley",
        "at this pose the attachment of cable 11 is on its pulley's swivel axis or inside the pulley",
        "at this pose the attachment of cable 12 is on its pulley's swivel axis or inside the pulley",
    ];
    ModelError::Degenerate {
        what: WHAT.get(cable).copied().unwrap_or(
            "at this pose a cable's attachment is on its pulley's swivel axis or inside the pulley",
        ),
    }
}

fn point_exit<T: Real>(
    cable: usize,
    anchor: &Vector3<T>,
    b: &Vector3<T>,
) -> Result<CableExit<T>, ModelError> {
    let (u, n) = unit_and_norm(&(anchor - b), T::of(MIN_CABLE_LENGTH))
        .ok_or(ModelError::ZeroLengthCable { cable })?;
    Ok(CableExit {
        point: *anchor,
        length: n,
        direction: u,
        wrap: T::zero(),
    })
}

/// A cable anchor on the frame: a point (m, world frame) and an optional pulley there.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Anchor<T: Real = f64> {
    /// The anchor point `A` (the pulley's contact point with the swivel axis, if any).
    pub point: Vector3<T>,
    /// The pulley, if the cable runs over one.
    pub pulley: Option<Pulley<T>>,
}

impl<T: Real> Anchor<T> {
    /// A point anchor (an eyelet: the cable leaves exactly there).
    pub fn point(point: Vector3<T>) -> Self {
        Self {
            point,
            pulley: None,
        }
    }

    /// An anchor with a pulley.
    pub fn with_pulley(point: Vector3<T>, pulley: Pulley<T>) -> Self {
        Self {
            point,
            pulley: Some(pulley),
        }
    }

    /// The same anchor in another precision.
    pub fn cast<U: Real>(&self, cable: usize) -> Result<Anchor<U>, DesignError> {
        Ok(Anchor {
            point: self.point.map(|v| U::of(v.to_f64())),
            pulley: match &self.pulley {
                Some(p) => Some(p.cast(cable)?),
                None => None,
            },
        })
    }

    /// Where the cable to the attachment `b` leaves the frame.
    #[inline]
    pub fn exit(&self, cable: usize, b: &Vector3<T>) -> Result<CableExit<T>, ModelError> {
        match &self.pulley {
            Some(p) => p.exit(cable, &self.point, b),
            None => point_exit(cable, &self.point, b),
        }
    }

    pub(crate) fn validate(&self, cable: usize) -> Result<(), DesignError> {
        for v in self.point.iter() {
            check_design(Some(cable), "anchor", *v, -MAX_COORD, MAX_COORD)?;
        }
        Ok(())
    }
}

/// Exit points, lengths and directions of every cable, attachments `b` in the world frame.
#[allow(clippy::type_complexity)]
pub(crate) fn exits<T: Real, const M: usize>(
    anchors: &[Anchor<T>; M],
    b: &[Vector3<T>; M],
) -> Result<([Vector3<T>; M], nalgebra::SVector<T, M>, [Vector3<T>; M]), ModelError> {
    let mut points = [Vector3::zeros(); M];
    let mut lengths = nalgebra::SVector::<T, M>::zeros();
    let mut directions = [Vector3::zeros(); M];
    for (i, ((a, bi), ((p, l), d))) in anchors
        .iter()
        .zip(b.iter())
        .zip(
            points
                .iter_mut()
                .zip(lengths.iter_mut())
                .zip(directions.iter_mut()),
        )
        .enumerate()
    {
        let e = a.exit(i, bi)?;
        *p = e.point;
        *l = e.length;
        *d = e.direction;
    }
    Ok((points, lengths, directions))
}

/// Whether the points all lie within `eps·scale` of one line (one point counts as a line).
pub(crate) fn collinear<T: Real>(points: &[Vector3<T>]) -> bool {
    let Some(a) = points.first() else {
        return true;
    };
    let scale = points.iter().fold(T::of(1e-3), |m, p| m.fmax(p.norm()));
    let eps = T::of(1e-9).fmax(T::default_epsilon() * T::of(8.0)) * scale;
    let mut far = *a;
    let mut best = -T::one();
    for p in points {
        let d = (p - a).norm();
        if d > best {
            best = d;
            far = *p;
        }
    }
    if !(best > eps) {
        return true;
    }
    let dir = (far - a) / best;
    points.iter().all(|p| (p - a).cross(&dir).norm() <= eps)
}

/// Whether the points all lie within `eps·scale` of one point.
pub(crate) fn coincident<T: Real>(points: &[Vector3<T>]) -> bool {
    let Some(a) = points.first() else {
        return true;
    };
    let scale = points.iter().fold(T::of(1e-3), |m, p| m.fmax(p.norm()));
    let eps = T::of(1e-9).fmax(T::default_epsilon() * T::of(8.0)) * scale;
    points.iter().all(|p| (p - a).norm() <= eps)
}
