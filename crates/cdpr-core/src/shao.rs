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
//!
//! (α, β, γ) is polar-like: at α = 0 (the home pose, "the upper arm in the middle of the
//! main workspace") β is undefined and the rate map E is singular. The controller therefore
//! never works in these coordinates: [`CableRobot::retract`] and [`CableRobot::difference`]
//! move and compare poses through their rotations (`exp` and `log` of SO(3), twists in the
//! global frame, the frame W is dual to), and the coordinates are only a label of the
//! rotation, re-read on the branch nearest the previous one ([`pose_from_rotation`]).

use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

use crate::error::{ModelError, check_param, check_pose};
use crate::math::{cos, rot_x, rot_y, rot_z, sin, sqrt};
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

impl ShaoParams {
    /// Shao, Tang and Yi (2014), optimal configuration I (reported MFI 1.527): R = 1, r = 0.3,
    /// h = 1 (the paper's normalised lengths, here in metres), e = (100°, 0°, 90°, 90°), the
    /// base turned by θ = φ = 30°, unit load (`devices/shao-config1.toml`).
    pub fn config_i() -> Self {
        Self::normalised([100.0, 0.0, 90.0, 90.0])
    }

    /// Shao, Tang and Yi (2014), optimal configuration II (reported MFI 1.168):
    /// e = (120°, 25°, 0°, 180°), otherwise as [`ShaoParams::config_i`]
    /// (`devices/shao-config2.toml`).
    pub fn config_ii() -> Self {
        Self::normalised([120.0, 25.0, 0.0, 180.0])
    }

    fn normalised(e_deg: [f64; 4]) -> Self {
        let d = |x: f64| x * (core::f64::consts::PI / 180.0);
        Self {
            base_radius: 1.0,
            cuff_radius: 0.3,
            cuff_distance: 1.0,
            e1: d(e_deg[0]),
            e2: d(e_deg[1]),
            e3: d(e_deg[2]),
            e4: d(e_deg[3]),
            theta: d(30.0),
            phi: d(30.0),
            load: 1.0,
        }
    }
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

/// Below this |sin α| the pose is treated as the singular α = 0 (or π) of the
/// parametrisation, where only γ (resp. γ − 2β) is defined and β keeps its previous value.
pub const SINGULAR_SIN_ALPHA: f64 = 1e-12;

/// `a + 2πk` nearest to `hint`.
fn wrap_near(a: f64, hint: f64) -> f64 {
    let k = libm::round((hint - a) / core::f64::consts::TAU);
    a + k * core::f64::consts::TAU
}

/// `a` wrapped into (−π, π].
fn wrap_pi(a: f64) -> f64 {
    let w = wrap_near(a, 0.0);
    if w <= -core::f64::consts::PI {
        w + core::f64::consts::TAU
    } else {
        w
    }
}

/// The pose (α, β, γ) with `ee_rotation(α, β, γ) = r_bp` (the arm's rotation relative to
/// the base, `ᴮR_P`) that is nearest to `hint` (angles may differ from `hint` by any multiple
/// of 2π; of the two solutions ±α the nearer is taken).
///
/// `ee_rotation = R(x,β)·R(y,α)·R(x,γ−β)` is an x-y-x Euler sequence, so
/// `cos α = R₀₀`, `β = atan2(±R₁₀, ∓R₂₀)` and `γ − β = atan2(±R₀₁, ±R₀₂)`.
pub fn pose_from_rotation(r_bp: &Matrix3<f64>, hint: &[f64; 3]) -> [f64; 3] {
    let r = r_bp;
    let sq = |x: f64| x * x;
    let sa = sqrt(0.5 * (sq(r[(0, 1)]) + sq(r[(0, 2)]) + sq(r[(1, 0)]) + sq(r[(2, 0)])));
    if sa < SINGULAR_SIN_ALPHA {
        let beta = hint[1];
        if r[(0, 0)] > 0.0 {
            // R = R(x, γ)
            let gamma = wrap_near(libm::atan2(r[(2, 1)], r[(1, 1)]), hint[2]);
            return [wrap_near(0.0, hint[0]), beta, gamma];
        }
        // R = R(y, π)·R(x, γ − 2β)
        let phi = libm::atan2(-r[(2, 1)], r[(1, 1)]);
        let gamma = wrap_near(phi + 2.0 * beta, hint[2]);
        return [wrap_near(core::f64::consts::PI, hint[0]), beta, gamma];
    }
    let mut best = [0.0; 3];
    let mut best_d = f64::INFINITY;
    for s in [1.0, -1.0] {
        let alpha = wrap_near(libm::atan2(s * sa, r[(0, 0)]), hint[0]);
        let a = libm::atan2(s * r[(1, 0)], -s * r[(2, 0)]);
        let c = libm::atan2(s * r[(0, 1)], s * r[(0, 2)]);
        let beta = wrap_near(a, hint[1]);
        let gamma = wrap_near(a + c, hint[2]);
        let q = [alpha, beta, gamma];
        let d: f64 = q
            .iter()
            .zip(hint.iter())
            .map(|(x, h)| (x - h) * (x - h))
            .sum();
        if d < best_d {
            best_d = d;
            best = q;
        }
    }
    best
}

/// The skew-symmetric matrix `[v]×`.
fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// The rotation by `|v|` about `v / |v|` (the exponential map of SO(3), Rodrigues).
pub fn exp_rotation(v: &Vector3<f64>) -> Matrix3<f64> {
    let th2 = v.dot(v);
    let (a, b) = if th2 < 1e-8 {
        // sin θ / θ and (1 − cos θ) / θ² by their series (error below θ⁴/120 = 1e-18).
        (1.0 - th2 / 6.0, 0.5 - th2 / 24.0)
    } else {
        let th = sqrt(th2);
        (sin(th) / th, (1.0 - cos(th)) / th2)
    };
    let k = skew(v);
    Matrix3::identity() + k * a + k * k * b
}

/// The rotation vector (axis · angle, rad, angle in [0, π]) of a rotation matrix: the
/// logarithm map of SO(3), the inverse of [`exp_rotation`].
// max/min rather than clamp (clamp carries a panic path); `!(n > ε)` is true for NaN too.
#[allow(clippy::manual_clamp, clippy::neg_cmp_op_on_partial_ord)]
pub fn rotation_vector(r: &Matrix3<f64>) -> Vector3<f64> {
    let w = Vector3::new(
        r[(2, 1)] - r[(1, 2)],
        r[(0, 2)] - r[(2, 0)],
        r[(1, 0)] - r[(0, 1)],
    );
    let c = (0.5 * (r.trace() - 1.0)).max(-1.0).min(1.0);
    let s = 0.5 * sqrt(w.dot(&w));
    let angle = libm::atan2(s, c);
    if angle < 1e-8 {
        return 0.5 * w;
    }
    if c > -0.9 {
        return w * (angle / (2.0 * s));
    }
    // Near π: the axis from the symmetric part, R + Rᵀ = 2 cos θ I + 2 (1 − cos θ) n nᵀ.
    let b = (r + r.transpose()) * 0.5 - Matrix3::identity() * c;
    let k = (0..3).fold(0, |k, i| if b[(i, i)] > b[(k, k)] { i } else { k });
    let col = b.column(k).into_owned();
    let n = sqrt(col.dot(&col));
    if !(n > 1e-300) {
        return Vector3::zeros();
    }
    let mut axis = col / n;
    if axis.dot(&w) < 0.0 {
        axis = -axis;
    }
    axis * angle
}

/// The geodesic angle (rad) between the arm rotations of two poses: `|log(R_b R_aᵀ)|`.
pub fn geodesic_angle(a: &SVector<f64, 3>, b: &SVector<f64, 3>) -> f64 {
    let ra = ee_rotation(a[0], a[1], a[2]);
    let rb = ee_rotation(b[0], b[1], b[2]);
    rotation_vector(&(rb * ra.transpose())).norm()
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

    /// `exp(δ) · ᴳR(q)`, with δ the twist in the global frame, re-read as (α, β, γ) on the
    /// branch nearest `q`, each angle wrapped into (−π, π].
    fn retract(
        &self,
        q: &SVector<f64, 3>,
        delta: &SVector<f64, 3>,
    ) -> Result<SVector<f64, 3>, ModelError> {
        check_pose(q)?;
        check_pose(delta)?;
        let r_bp = ee_rotation(q[0], q[1], q[2]);
        // ᴳR = R_B ᴮR_P, so exp(δ) ᴳR = R_B exp(R_Bᵀ δ) ᴮR_P.
        let d_b = self.rb.transpose() * Vector3::new(delta[0], delta[1], delta[2]);
        let p = pose_from_rotation(&(exp_rotation(&d_b) * r_bp), &[q[0], q[1], q[2]]);
        Ok(SVector::<f64, 3>::new(
            wrap_pi(p[0]),
            wrap_pi(p[1]),
            wrap_pi(p[2]),
        ))
    }

    /// `log(ᴳR(to) ᴳR(from)ᵀ)`: the rotation vector in the global frame (rad).
    fn difference(
        &self,
        from: &SVector<f64, 3>,
        to: &SVector<f64, 3>,
    ) -> Result<SVector<f64, 3>, ModelError> {
        check_pose(from)?;
        check_pose(to)?;
        let ra = ee_rotation(from[0], from[1], from[2]);
        let rb = ee_rotation(to[0], to[1], to[2]);
        Ok(self.rb * rotation_vector(&(rb * ra.transpose())))
    }

    /// LAFI's row (eq 12, compressive): `c_i = −s_i · t̂`, with t̂ the arm's axis.
    fn axial_force_coefficients(&self, q: &SVector<f64, 3>) -> Option<SVector<f64, 4>> {
        let k = self.kinematics(q).ok()?;
        let axis = self.rb * ee_rotation(q[0], q[1], q[2]) * Vector3::x();
        let mut c = SVector::<f64, 4>::zeros();
        for (ci, s) in c.iter_mut().zip(k.directions.iter()) {
            *ci = -s.dot(&axis);
        }
        c.iter().all(|v| v.is_finite()).then_some(c)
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
