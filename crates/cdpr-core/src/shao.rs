//! The 4-cable upper-arm exoskeleton on a spherical shoulder joint (Shao, Tang, Yi 2014).
//!
//! * Global frame {G}: origin at the shoulder's rotation centre, y horizontal toward the
//!   outside of the body, z vertical up.
//! * Base {B} (shoulder cuff, radius R) is turned by `ᴳR_B = R(Z,φ)·R(Y,θ)` (eq 1). Its exits
//!   lie on the circle of radius R in the y'z' plane, at angles e1 (B1, B4) and e2 (B2, B3)
//!   from +z'.
//! * End effector {P} (arm cuff, radius r) sits at `t = [h, 0, 0]` along the arm; its
//!   attachment points lie in its yz plane at e4 (P1, P4) and e3 (P2, P3) from +z.
//! * Cables 1 and 2 are on the +y side, 3 and 4 their mirror images on the −y side, so no
//!   two cables cross (the paper's requirement).
//! * Pose (α, β, γ): `ᴮR_P = R(X',β)·R(Y',α)·R(x,−β)` (eq 2), followed by the optional
//!   self-rotation γ about the arm axis x.
//!
//! W is the paper's Jacobian (eq 11), `J = [ᴳP_i × s_i]`, in N·m about the joint centre
//! in the global frame, and the gravity torque is `G = ᴳt × g` (eq 9) with `g = [0,0,−load]`.

use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

use crate::error::{ModelError, check_param, check_pose};
use crate::math::{cos, rot_x, rot_y, rot_z, sin};
use crate::model::{CableRobot, Kinematics, cables};

/// Design parameters of the exoskeleton (SI: m, rad, N).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShaoParams {
    /// Shoulder-cuff (base) radius R (m).
    pub base_radius: f64,
    /// Arm-cuff (end-effector) radius r (m).
    pub cuff_radius: f64,
    /// Distance h from the joint centre to the arm cuff along the arm (m).
    pub cuff_distance: f64,
    /// e1: angle of O'B1 and O'B4 from +z' (rad).
    pub e1: f64,
    /// e2: angle of O'B2 and O'B3 from +z' (rad).
    pub e2: f64,
    /// e3: angle of oP2 and oP3 from +z (rad).
    pub e3: f64,
    /// e4: angle of oP1 and oP4 from +z (rad).
    pub e4: f64,
    /// θ of eq 1, rotation of the base about Y (rad). The paper uses 30°.
    pub theta: f64,
    /// φ of eq 1, rotation of the base about Z (rad). The paper uses 30°.
    pub phi: f64,
    /// Magnitude of the gravity force at the cuff centre (N). The paper uses unit gravity.
    pub load: f64,
}

/// The exoskeleton model, built from validated [`ShaoParams`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShaoExo {
    params: ShaoParams,
    rb: Matrix3<f64>,
    /// Exits B_i in the base frame.
    b: [Vector3<f64>; 4],
    /// Attachments P_i in the end-effector frame, relative to its centre o.
    p: [Vector3<f64>; 4],
}

impl ShaoExo {
    /// Validates the parameters and precomputes the fixed geometry.
    ///
    /// Ranges: radii and h in (0, 10] m; e1..e4 in [0, π]; θ, φ in [−π, π]; load in [0, 1e4] N.
    pub fn new(params: ShaoParams) -> Result<Self, ModelError> {
        use core::f64::consts::PI;
        check_param("base_radius", params.base_radius, 1e-6, 10.0)?;
        check_param("cuff_radius", params.cuff_radius, 1e-6, 10.0)?;
        check_param("cuff_distance", params.cuff_distance, 1e-6, 10.0)?;
        check_param("e1", params.e1, 0.0, PI)?;
        check_param("e2", params.e2, 0.0, PI)?;
        check_param("e3", params.e3, 0.0, PI)?;
        check_param("e4", params.e4, 0.0, PI)?;
        check_param("theta", params.theta, -PI, PI)?;
        check_param("phi", params.phi, -PI, PI)?;
        check_param("load", params.load, 0.0, 1e4)?;
        let ring =
            |rad: f64, e: f64, side: f64| Vector3::new(0.0, side * rad * sin(e), rad * cos(e));
        let (rr, r) = (params.base_radius, params.cuff_radius);
        let b = [
            ring(rr, params.e1, 1.0),
            ring(rr, params.e2, 1.0),
            ring(rr, params.e2, -1.0),
            ring(rr, params.e1, -1.0),
        ];
        let p = [
            ring(r, params.e4, 1.0),
            ring(r, params.e3, 1.0),
            ring(r, params.e3, -1.0),
            ring(r, params.e4, -1.0),
        ];
        Ok(Self {
            params,
            rb: base_rotation(params.theta, params.phi),
            b,
            p,
        })
    }

    /// The validated parameters.
    pub fn params(&self) -> &ShaoParams {
        &self.params
    }

    /// `ᴳR_B` of eq 1.
    pub fn base_rotation(&self) -> Matrix3<f64> {
        self.rb
    }

    /// Arm-cuff centre `ᴳt` (eq 5) at pose `q = (α, β, γ)`.
    pub fn cuff_centre(&self, q: &SVector<f64, 3>) -> Result<Vector3<f64>, ModelError> {
        check_pose(q)?;
        Ok(self.rb
            * ee_rotation(q[0], q[1], q[2])
            * Vector3::new(self.params.cuff_distance, 0.0, 0.0))
    }
}

/// `ᴳR_B = R(Z,φ)·R(Y,θ)` (eq 1).
pub fn base_rotation(theta: f64, phi: f64) -> Matrix3<f64> {
    rot_z(phi) * rot_y(theta)
}

/// `ᴮR_P = R(X',β)·R(Y',α)·R(x,−β)` (eq 2), then self-rotation γ about the arm axis x.
pub fn ee_rotation(alpha: f64, beta: f64, gamma: f64) -> Matrix3<f64> {
    rot_x(beta) * rot_y(alpha) * rot_x(gamma - beta)
}

/// The closed form of eq 2 as printed in the paper (γ = 0).
pub fn ee_rotation_eq2(alpha: f64, beta: f64) -> Matrix3<f64> {
    let (ca, sa, cb, sb) = (cos(alpha), sin(alpha), cos(beta), sin(beta));
    Matrix3::new(
        ca,
        -sa * sb,
        sa * cb,
        sb * sa,
        cb * cb + sb * sb * ca,
        cb * sb * (1.0 - ca),
        -cb * sa,
        sb * cb * (1.0 - ca),
        sb * sb + cb * cb * ca,
    )
}

impl CableRobot<3, 4> for ShaoExo {
    fn kinematics(&self, q: &SVector<f64, 3>) -> Result<Kinematics<3, 4>, ModelError> {
        check_pose(q)?;
        let rg = self.rb * ee_rotation(q[0], q[1], q[2]);
        let t = Vector3::new(self.params.cuff_distance, 0.0, 0.0);
        let base_points = self.b.map(|b| self.rb * b);
        let platform_points = self.p.map(|p| rg * (t + p));
        let (lengths, directions) = cables(base_points, platform_points)?;
        let mut structure = SMatrix::<f64, 3, 4>::zeros();
        for ((mut col, p), s) in structure
            .column_iter_mut()
            .zip(platform_points.iter())
            .zip(directions.iter())
        {
            col.copy_from(&p.cross(s));
        }
        Ok(Kinematics {
            base_points,
            platform_points,
            lengths,
            directions,
            structure,
        })
    }

    fn gravity_wrench(&self, q: &SVector<f64, 3>) -> Result<SVector<f64, 3>, ModelError> {
        let t = self.cuff_centre(q)?;
        Ok(t.cross(&Vector3::new(0.0, 0.0, -self.params.load)))
    }

    fn rate_map(&self, q: &SVector<f64, 3>) -> Result<SMatrix<f64, 3, 3>, ModelError> {
        check_pose(q)?;
        let (alpha, beta) = (q[0], q[1]);
        let rxb = rot_x(beta);
        let arm = rxb * rot_y(alpha) * Vector3::x();
        let d_alpha = self.rb * (rxb * Vector3::y());
        let d_beta = self.rb * (Vector3::x() - arm);
        let d_gamma = self.rb * arm;
        Ok(Matrix3::from_columns(&[d_alpha, d_beta, d_gamma]))
    }
}
