//! The 3-cable wrist prosthesis on a universal joint (3SPU-U, Sanjuan et al.).
//!
//! * Base frame at A_o: x toward A_2, z toward the joint centre B_o = [0, 0, h].
//! * Proximal anchors `A_i = [Ra cos α_i, Ra sin α_i, 0]` (eq 1), distal anchors
//!   `ᵇB_i = [Rb cos α_i, Rb sin α_i, hb]` (eq 2), with `α_i = −π/6 + (i−1)·2π/3`.
//! * Pose (θx, θy): `R = R(y,θy)·R(x,θx)`, the order that reproduces eq 7 term by term;
//!   `ᵒB_i = R·ᵇB_i + [0,0,h]` (eq 4), `ŝ_i = (ᵒA_i − ᵒB_i)/L_i` (eq 18).
//! * W rows are the torques about the two joint axes: the θx axis `R(y,θy)·x̂` and the
//!   θy axis `ŷ`, i.e. the generalized forces dual to (θ̇x, θ̇y). Torques are taken about
//!   B_o with lever `r_i = R·ᵇB_i` (so ‖r_i‖ = √(Rb² + hb²), eq 19).
//! * Load: a mass at distance `com` from B_o along the platform normal, with gravity along
//!   a fixed unit direction in the base frame.

use nalgebra::{Matrix3x2, SMatrix, SVector, Vector3};

use crate::error::{ModelError, check_param, check_pose};
use crate::math::{cos, rot_x, rot_y, sin, sqrt};
use crate::model::{CableRobot, Kinematics, cables};
use crate::planar::G0;

/// Design parameters of the wrist (SI: m, kg).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WristParams {
    /// Ra: circumradius of the proximal anchor triangle (m).
    pub ra: f64,
    /// Rb: circumradius of the distal anchor triangle (m).
    pub rb: f64,
    /// h: distance from A_o to the joint centre B_o (m).
    pub h: f64,
    /// hb: distance from the joint centre to the distal anchor plane (m).
    pub hb: f64,
    /// Mass carried by the platform (hand, prosthetic terminal device) (kg).
    pub load_mass: f64,
    /// Distance of that mass from the joint centre along the platform normal (m).
    pub load_com: f64,
    /// Direction of gravity in the base frame (normalised on construction).
    pub gravity_dir: [f64; 3],
}

/// The wrist model, built from validated [`WristParams`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Wrist {
    params: WristParams,
    a: [Vector3<f64>; 3],
    b: [Vector3<f64>; 3],
    gravity: Vector3<f64>,
}

/// Anchor angles α_i of eqs 1 and 2.
pub fn anchor_angle(i: usize) -> f64 {
    -core::f64::consts::FRAC_PI_6 + (i as f64) * 2.0 * core::f64::consts::FRAC_PI_3
}

impl Wrist {
    /// Validates the parameters: lengths in (0, 1] m, mass in [0, 20] kg, com in [0, 1] m,
    /// gravity direction finite and non-zero.
    pub fn new(params: WristParams) -> Result<Self, ModelError> {
        check_param("ra", params.ra, 1e-6, 1.0)?;
        check_param("rb", params.rb, 1e-6, 1.0)?;
        check_param("h", params.h, 1e-6, 1.0)?;
        check_param("hb", params.hb, 0.0, 1.0)?;
        check_param("load_mass", params.load_mass, 0.0, 20.0)?;
        check_param("load_com", params.load_com, 0.0, 1.0)?;
        for v in params.gravity_dir {
            check_param("gravity_dir", v, -1e6, 1e6)?;
        }
        let g = Vector3::from(params.gravity_dir);
        let n = sqrt(g.dot(&g));
        if n < 1e-12 {
            return Err(ModelError::Degenerate {
                what: "gravity direction is the zero vector",
            });
        }
        let a = [0, 1, 2].map(|i| {
            let al = anchor_angle(i);
            Vector3::new(params.ra * cos(al), params.ra * sin(al), 0.0)
        });
        let b = [0, 1, 2].map(|i| {
            let al = anchor_angle(i);
            Vector3::new(params.rb * cos(al), params.rb * sin(al), params.hb)
        });
        Ok(Self {
            params,
            a,
            b,
            gravity: g / n,
        })
    }

    /// The validated parameters.
    pub fn params(&self) -> &WristParams {
        &self.params
    }

    /// Platform rotation `R(y,θy)·R(x,θx)`.
    pub fn rotation(theta_x: f64, theta_y: f64) -> nalgebra::Matrix3<f64> {
        rot_y(theta_y) * rot_x(theta_x)
    }

    /// The two joint axes in the base frame at pose q: columns (θx axis, θy axis).
    fn axes(q: &SVector<f64, 2>) -> Matrix3x2<f64> {
        Matrix3x2::from_columns(&[rot_y(q[1]) * Vector3::x(), Vector3::y()])
    }

    /// Unit joint torques `r_i × ŝ_i / ‖r_i‖` of eq 17 (3-D, base frame), per cable.
    pub fn unit_torques(&self, q: &SVector<f64, 2>) -> Result<[Vector3<f64>; 3], ModelError> {
        let k = self.kinematics(q)?;
        let r = Self::rotation(q[0], q[1]);
        let mut out = [Vector3::zeros(); 3];
        for ((o, b), s) in out.iter_mut().zip(self.b.iter()).zip(k.directions.iter()) {
            let lever = r * b;
            let n = sqrt(lever.dot(&lever));
            *o = if n > 0.0 {
                lever.cross(s) / n
            } else {
                Vector3::zeros()
            };
        }
        Ok(out)
    }
}

impl CableRobot<2, 3> for Wrist {
    fn kinematics(&self, q: &SVector<f64, 2>) -> Result<Kinematics<2, 3>, ModelError> {
        check_pose(q)?;
        let r = Self::rotation(q[0], q[1]);
        let h = Vector3::new(0.0, 0.0, self.params.h);
        let base_points = self.a;
        let levers = self.b.map(|b| r * b);
        let platform_points = levers.map(|l| l + h);
        let (lengths, directions) = cables(base_points, platform_points)?;
        let axes = Self::axes(q);
        let mut structure = SMatrix::<f64, 2, 3>::zeros();
        for ((mut col, l), s) in structure
            .column_iter_mut()
            .zip(levers.iter())
            .zip(directions.iter())
        {
            col.copy_from(&(axes.transpose() * l.cross(s)));
        }
        Ok(Kinematics {
            base_points,
            platform_points,
            lengths,
            directions,
            structure,
        })
    }

    fn gravity_wrench(&self, q: &SVector<f64, 2>) -> Result<SVector<f64, 2>, ModelError> {
        check_pose(q)?;
        let r = Self::rotation(q[0], q[1]);
        let c = r * Vector3::new(0.0, 0.0, self.params.load_com);
        let torque = c.cross(&(self.gravity * (self.params.load_mass * G0)));
        Ok(Self::axes(q).transpose() * torque)
    }
}
