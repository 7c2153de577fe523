//! Static stability of a device held by constant tensions (no feedback).
//!
//! With the tensions `t` held fixed, the generalized force on the end effector near a pose
//! `q` is `f(q ⊕ ξ) = W(q ⊕ ξ) t + g(q ⊕ ξ)` (cables and the device's own load, in the frame
//! W is dual to). Its derivative `K = ∂f/∂ξ` is the stiffness of the open hold: where `f(q) = 0`
//! the equilibrium is statically stable when every small displacement meets a restoring force,
//! `ξᵀ K ξ < 0` for every `ξ ≠ 0`, that is when `−(K + Kᵀ)/2` is positive definite. (At an
//! equilibrium of a conservative load K is symmetric; its symmetric part is taken so that a
//! pose slightly off the equilibrium, or a frame that makes K slightly asymmetric, decides
//! by the same test.)
//!
//! K is found by forward differences through [`CableRobot::retract`], `N + 1` kinematics
//! evaluations, with no allocation.

use nalgebra::{SMatrix, SVector};

use crate::error::ModelError;
use crate::math::Real;
use crate::model::CableRobot;

/// The displacement of the differences (m or rad): small beside every device's
/// geometry, large beside rounding in `f32`.
const STEP: f64 = 1e-4;

/// `K = ∂(W t + g)/∂ξ` at `q` for the constant tensions `t` (see the module docs).
pub fn open_hold_stiffness<R, T, const N: usize, const M: usize>(
    robot: &R,
    q: &SVector<T, N>,
    t: &SVector<T, M>,
) -> Result<SMatrix<T, N, N>, ModelError>
where
    R: CableRobot<N, M, T> + ?Sized,
    T: Real,
{
    let h = T::of(STEP);
    let force = |p: &SVector<T, N>| -> Result<SVector<T, N>, ModelError> {
        Ok(robot.kinematics(p)?.structure * t + robot.gravity_wrench(p)?)
    };
    let at = force(q)?;
    let mut k = SMatrix::<T, N, N>::zeros();
    for j in 0..N {
        let mut d = SVector::<T, N>::zeros();
        d[j] = h;
        k.set_column(j, &((force(&robot.retract(q, &d)?)? - at) / h));
    }
    Ok(k)
}

/// Whether constant tensions `t` hold the device near `q` without feedback: the symmetric
/// part of [`open_hold_stiffness`] is negative definite (a Cholesky factorisation of its
/// negative exists).
pub fn holds_without_feedback<R, T, const N: usize, const M: usize>(
    robot: &R,
    q: &SVector<T, N>,
    t: &SVector<T, M>,
) -> Result<bool, ModelError>
where
    R: CableRobot<N, M, T> + ?Sized,
    T: Real,
{
    let k = open_hold_stiffness(robot, q, t)?;
    let restoring = -(k + k.transpose()) * T::of(0.5);
    Ok(restoring.iter().all(|v| v.is_finite()) && restoring.cholesky().is_some())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planar::{SOPHIA4_EXITS, Sophia4};
    use nalgebra::{Matrix2, Vector2, Vector4};

    fn sophia4(tilt: f64) -> Sophia4 {
        let exits = SOPHIA4_EXITS;
        Sophia4::new(exits, 0.8, tilt).unwrap()
    }

    /// A point mass on a level table: each cable of tension t and length l pulls back
    /// across itself with the stiffness t/l, `K = −Σ tᵢ/lᵢ (I − dᵢ dᵢᵀ)`.
    #[test]
    fn a_point_mass_has_the_cables_lateral_stiffness() {
        let robot = sophia4(0.0);
        let q = Vector2::new(0.03, -0.02);
        let t = Vector4::new(1.0, 2.0, 3.0, 4.0);
        let k = open_hold_stiffness(&robot, &q, &t).unwrap();
        let kin = robot.kinematics(&q).unwrap();
        let mut expected = Matrix2::zeros();
        for i in 0..4 {
            let d = Vector2::new(kin.directions[i].x, kin.directions[i].y);
            expected -= (Matrix2::identity() - d * d.transpose()) * (t[i] / kin.lengths[i]);
        }
        // Forward differences: an error of order STEP / l (l ≈ 0.4 m here).
        assert!(
            (k - expected).norm() < 1e-3 * expected.norm(),
            "{k} vs {expected}"
        );
        assert!(holds_without_feedback(&robot, &q, &t).unwrap());
    }

    /// No tension, no stiffness: nothing holds the handle where it is.
    #[test]
    fn slack_cables_hold_nothing() {
        let robot = sophia4(0.0);
        let q = Vector2::new(0.0, 0.0);
        assert!(!holds_without_feedback(&robot, &q, &Vector4::zeros()).unwrap());
    }

    /// A pose the model cannot take is an error.
    #[test]
    fn a_bad_pose_is_an_error() {
        let robot = sophia4(0.0);
        let t = Vector4::repeat(1.0);
        assert!(holds_without_feedback(&robot, &Vector2::new(f64::NAN, 0.0), &t).is_err());
    }
}
