//! The trait shared by every device family.

use nalgebra::{SMatrix, SVector, Vector3};

use crate::error::ModelError;
use crate::math::Real;

/// Shortest cable that still has a well-defined direction (m).
pub const MIN_CABLE_LENGTH: f64 = 1e-9;

/// Most cables of the general families ([`crate::point_mass`], [`crate::planar_body`],
/// [`crate::spatial_body`]): the range over which the general tension solver
/// ([`crate::solve::general`]) is tested.
pub const MAX_CABLES: usize = 12;

/// Everything the kinematics gives at one pose. All points are in the world (base) frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Kinematics<const N: usize, const M: usize, T: Real = f64> {
    /// Cable exits on the frame (pulley exits, anchor points), world frame (m).
    /// For Sophia-3 the lower exit is where the moving block is at this pose.
    pub base_points: [Vector3<T>; M],
    /// Cable attachment points on the end effector, world frame (m).
    pub platform_points: [Vector3<T>; M],
    /// Cable lengths between the two points (m): the inverse kinematics.
    pub lengths: SVector<T, M>,
    /// Unit cable directions, from the end effector toward the frame: the direction in
    /// which a positive tension pulls the end effector.
    pub directions: [Vector3<T>; M],
    /// Structure matrix W (N × M): `W · f` is the wrench (planar: force in N; spherical: torque
    /// in N·m about the joint centre; wrist: torques about the two joint axes) that the
    /// tensions `f` (N) exert on the end effector.
    pub structure: SMatrix<T, N, M>,
}

/// A cable-driven device with `N` degrees of freedom and `M` cables, computing in `T`
/// (`f64` unless said otherwise).
///
/// The pose `q` is the vector of generalized coordinates (planar: x, y in m; spherical:
/// α, β, γ in rad; wrist: θx, θy in rad). The static equilibrium is
/// `W(q) · f + g(q) = 0`, with `g` from [`CableRobot::gravity_wrench`].
///
/// The virtual-work identity links W to the cable lengths: `∂L/∂q = −Wᵀ · E(q)`, where
/// `E` is [`CableRobot::rate_map`] (identity unless W is expressed in a frame other than
/// the pose rates).
///
/// Every device model implements it; code written against the trait works for all of
/// them. The static equilibrium at a pose, for Sophia-4:
///
/// ```
/// use cdpr_core::nalgebra::Vector2;
/// use cdpr_core::planar::{Exit, Sophia4};
/// use cdpr_core::{CableRobot, ModelError};
///
/// /// Cable lengths and the wrench the cables must hold, for any `N`-DOF, `M`-cable device.
/// fn describe<R: CableRobot<N, M>, const N: usize, const M: usize>(
///     robot: &R,
///     q: &cdpr_core::nalgebra::SVector<f64, N>,
/// ) -> Result<(f64, f64), ModelError> {
///     let k = robot.kinematics(q)?;
///     let hold = robot.holding_wrench(q)?;
///     Ok((k.lengths.sum(), hold.norm()))
/// }
///
/// # fn main() -> Result<(), ModelError> {
/// let exits = [
///     Exit::Fixed { x: -0.20, y: -0.30 },
///     Exit::Fixed { x: 0.20, y: -0.30 },
///     Exit::Fixed { x: 0.45, y: 0.30 },
///     Exit::Fixed { x: -0.45, y: 0.30 },
/// ];
/// let robot = Sophia4::new(exits, 0.8, 0.0)?; // 0.8 kg on a level table
///
/// let q = Vector2::new(0.0, 0.0);
/// let k = robot.kinematics(&q)?;
/// // Each length is the distance from the exit to the handle.
/// assert!((k.lengths[0] - (0.20f64.powi(2) + 0.30f64.powi(2)).sqrt()).abs() < 1e-12);
/// // Directions are unit vectors from the handle toward the frame.
/// assert!(k.directions.iter().all(|u| (u.norm() - 1.0).abs() < 1e-12));
/// // A level table: gravity has no in-plane component to hold.
/// let (_, hold) = describe(&robot, &q)?;
/// assert_eq!(hold, 0.0);
///
/// // A pose the model cannot take is an error, not a panic.
/// assert!(robot.kinematics(&Vector2::new(f64::NAN, 0.0)).is_err());
/// # Ok(())
/// # }
/// ```
pub trait CableRobot<const N: usize, const M: usize, T: Real = f64> {
    /// Inverse kinematics, directions and structure matrix at pose `q`.
    fn kinematics(&self, q: &SVector<T, N>) -> Result<Kinematics<N, M, T>, ModelError>;

    /// The generalized force that gravity (or the device's nominal external load) exerts on
    /// the end effector at `q`, in the same units and frame as the rows of W.
    fn gravity_wrench(&self, q: &SVector<T, N>) -> Result<SVector<T, N>, ModelError>;

    /// `E(q)`: maps pose rates `q̇` to the twist that W is dual to (`ω = E q̇`).
    fn rate_map(&self, q: &SVector<T, N>) -> Result<SMatrix<T, N, N>, ModelError> {
        crate::error::check_pose(q)?;
        Ok(SMatrix::identity())
    }

    /// The wrench the cables must produce to hold the device's own load: `−g(q)`.
    fn holding_wrench(&self, q: &SVector<T, N>) -> Result<SVector<T, N>, ModelError> {
        self.gravity_wrench(q).map(|g| -g)
    }

    /// The pose reached from `q` by the motion `delta`, a twist in the frame that W is dual
    /// to (to first order `delta = E(q) Δq`): the chart in which the controller moves its
    /// estimate and measures its errors. Exact for every family and free of coordinate
    /// singularities: where E is singular (Shao at α = 0) the twist still is not.
    ///
    /// The default, `q + delta`, is exact wherever E is the identity (the planar robots,
    /// the wrist's universal joint, whose two axes are always orthogonal); a family whose E
    /// is not the identity overrides this and [`CableRobot::difference`] together.
    fn retract(
        &self,
        q: &SVector<T, N>,
        delta: &SVector<T, N>,
    ) -> Result<SVector<T, N>, ModelError> {
        crate::error::check_pose(q)?;
        crate::error::check_pose(delta)?;
        Ok(q + delta)
    }

    /// The twist that takes `from` to `to` (in W's dual frame): `retract(from, d) = to` for
    /// `d = difference(from, to)`, the geodesic difference. The default is `to − from`.
    fn difference(
        &self,
        from: &SVector<T, N>,
        to: &SVector<T, N>,
    ) -> Result<SVector<T, N>, ModelError> {
        crate::error::check_pose(from)?;
        crate::error::check_pose(to)?;
        Ok(to - from)
    }

    /// The row `c` (one entry per cable) for which `c · f` is the force that tensions `f`
    /// press along the limb at `q` (Shao's LAFI, eq 12, positive compressive); `None` for
    /// devices without such an index (the default, which costs nothing where it is used).
    fn axial_force_coefficients(&self, _q: &SVector<T, N>) -> Option<SVector<T, M>> {
        None
    }

    /// Analytic `∂L/∂q` (M × N) from the virtual-work identity.
    fn length_jacobian(&self, q: &SVector<T, N>) -> Result<SMatrix<T, M, N>, ModelError> {
        let k = self.kinematics(q)?;
        let e = self.rate_map(q)?;
        Ok(-(k.structure.transpose() * e))
    }
}

/// Builds the per-cable part of [`Kinematics`] from the two point sets.
pub(crate) fn cables<T: Real, const M: usize>(
    base_points: [Vector3<T>; M],
    platform_points: [Vector3<T>; M],
) -> Result<(SVector<T, M>, [Vector3<T>; M]), ModelError> {
    let mut lengths = SVector::<T, M>::zeros();
    let mut directions = [Vector3::zeros(); M];
    for (i, ((b, p), (l, d))) in base_points
        .iter()
        .zip(platform_points.iter())
        .zip(lengths.iter_mut().zip(directions.iter_mut()))
        .enumerate()
    {
        let (u, n) = crate::math::unit_and_norm(&(b - p), T::of(MIN_CABLE_LENGTH))
            .ok_or(ModelError::ZeroLengthCable { cable: i })?;
        *l = n;
        *d = u;
    }
    Ok((lengths, directions))
}
