//! Planar point-mass robots: Sophia-4 (4 fixed exits) and Sophia-3 (2 fixed exits and one
//! exit on a linear guide), after Rosati et al.
//!
//! Frame: x to the patient's right, y away from the patient, both in the table plane; z
//! normal to the table. The table tilts about an x-parallel axis at the patient's edge, so
//! gravity has an in-plane component `−m·g·sin(tilt)` along y (reaching away is uphill).

use nalgebra::{SMatrix, SVector, Vector2, Vector3};

use crate::error::{ModelError, check_param, check_pose};
use crate::math::Real;
use crate::model::{CableRobot, Kinematics, cables};

/// Standard gravity (m/s²).
pub const G0: f64 = 9.80665;
/// Largest table tilt the Sophia-3 structure allows (rad): 60°.
pub const MAX_TILT: f64 = core::f64::consts::FRAC_PI_3;
/// Largest coordinate accepted for an exit (m); keeps the geometry physically sensible.
pub const MAX_COORD: f64 = 100.0;

/// Sophia-4's trapezoidal pulley layout (m; Rosati et al.), cables 1–4
/// (`devices/sophia4.toml`).
pub const SOPHIA4_EXITS: [Exit; 4] = [
    Exit::Fixed { x: -0.20, y: -0.30 },
    Exit::Fixed { x: 0.20, y: -0.30 },
    Exit::Fixed { x: 0.45, y: 0.30 },
    Exit::Fixed { x: -0.45, y: 0.30 },
];

/// Where a cable leaves the frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Exit<T: Real = f64> {
    /// A pulley exit fixed to the frame at `(x, y)` (m).
    Fixed {
        /// x (m).
        x: T,
        /// y (m).
        y: T,
    },
    /// A pulley on a block that runs along the line `y` between `x_min` and `x_max` (m) and
    /// tracks the end effector's x, stopping at the ends of its travel (Sophia-3).
    Slider {
        /// y of the guide (m).
        y: T,
        /// Start of travel (m).
        x_min: T,
        /// End of travel (m).
        x_max: T,
    },
}

impl<T: Real> Exit<T> {
    /// The same exit in another precision (`f32` for a motor board).
    pub fn cast<U: Real>(&self) -> Exit<U> {
        let c = |v: T| U::of(v.to_f64());
        match *self {
            Exit::Fixed { x, y } => Exit::Fixed { x: c(x), y: c(y) },
            Exit::Slider { y, x_min, x_max } => Exit::Slider {
                y: c(y),
                x_min: c(x_min),
                x_max: c(x_max),
            },
        }
    }

    /// Position of this exit when the end effector is at `p`.
    #[inline]
    pub fn position(&self, p: &Vector2<T>) -> Vector2<T> {
        match *self {
            Exit::Fixed { x, y } => Vector2::new(x, y),
            // max/min, not clamp: clamp carries a panic path.
            Exit::Slider { y, x_min, x_max } => Vector2::new(p.x.fmax(x_min).fmin(x_max), y),
        }
    }

    fn validate(&self) -> Result<(), ModelError> {
        match *self {
            Exit::Fixed { x, y } => {
                check_param("exit.x", x, -MAX_COORD, MAX_COORD)?;
                check_param("exit.y", y, -MAX_COORD, MAX_COORD)?;
            }
            Exit::Slider { y, x_min, x_max } => {
                check_param("exit.y", y, -MAX_COORD, MAX_COORD)?;
                check_param("exit.x_min", x_min, -MAX_COORD, MAX_COORD)?;
                check_param("exit.x_max", x_max, x_min.to_f64(), MAX_COORD)?;
            }
        }
        Ok(())
    }
}

/// A planar point-mass robot with `M` cables, all tied to one point of the end effector,
/// computing in `T` (`f64` unless said otherwise).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlanarRobot<const M: usize, T: Real = f64> {
    exits: [Exit<T>; M],
    mass: T,
    tilt: T,
    /// The in-plane gravity force along y (N), `−m g sin(tilt)`: constant, so computed once.
    weight_y: T,
}

/// Sophia-4: four fixed exits at the corners of a trapezoid.
pub type Sophia4 = PlanarRobot<4>;
/// Sophia-3: two fixed upper exits and a lower exit on a linear guide.
pub type Sophia3 = PlanarRobot<3>;

impl<const M: usize, T: Real> PlanarRobot<M, T> {
    /// Builds a planar robot.
    ///
    /// * `mass`: moving mass (handle plus the patient's hand), kg, in (0, 100];
    /// * `tilt`: table tilt, rad, in [0, π/3].
    ///
    /// Errors when a value is out of range, when fewer than 3 cables are given, or when
    /// all exits lie on one line (the robot could never be force-closed).
    pub fn new(exits: [Exit<T>; M], mass: T, tilt: T) -> Result<Self, ModelError> {
        if M < 3 {
            return Err(ModelError::Degenerate {
                what: "a planar point mass needs at least 3 cables",
            });
        }
        for e in &exits {
            e.validate()?;
        }
        check_param("mass", mass, 1e-6, 100.0)?;
        check_param("tilt", tilt, 0.0, MAX_TILT)?;
        // `+ 0.0` turns the −0.0 of a flat table into +0.0 for tidy output.
        let weight_y = -mass * T::of(G0) * crate::math::sin(tilt) + T::zero();
        let r = Self {
            exits,
            mass,
            tilt,
            weight_y,
        };
        if r.exits_collinear() {
            return Err(ModelError::Degenerate {
                what: "all cable exits lie on one line",
            });
        }
        Ok(r)
    }

    /// The same robot in another precision (`f32` for a motor board), validated again.
    pub fn cast<U: Real>(&self) -> Result<PlanarRobot<M, U>, ModelError> {
        PlanarRobot::new(
            self.exits.map(|e| e.cast()),
            U::of(self.mass.to_f64()),
            U::of(self.tilt.to_f64()),
        )
    }

    /// The cable exits.
    pub fn exits(&self) -> &[Exit<T>; M] {
        &self.exits
    }

    /// Moving mass (kg).
    pub fn mass(&self) -> T {
        self.mass
    }

    /// Table tilt (rad).
    pub fn tilt(&self) -> T {
        self.tilt
    }

    /// Whether the exits (a slider counts as its whole travel segment) lie on one line.
    fn exits_collinear(&self) -> bool {
        let mut pts = [Vector2::zeros(); 8];
        let mut n = 0;
        for e in &self.exits {
            let (a, b) = match *e {
                Exit::Fixed { x, y } => (Vector2::new(x, y), Vector2::new(x, y)),
                Exit::Slider { y, x_min, x_max } => {
                    (Vector2::new(x_min, y), Vector2::new(x_max, y))
                }
            };
            for p in [a, b] {
                if let Some(slot) = pts.get_mut(n) {
                    *slot = p;
                    n += 1;
                }
            }
        }
        let pts = &pts[..n];
        let scale = pts
            .iter()
            .map(|p| p.norm())
            .fold(T::of(1e-3), |a, b| a.fmax(b));
        let Some(a) = pts.first() else { return true };
        let Some(b) = pts.iter().max_by(|p, q| {
            let (dp, dq) = ((*p - a).norm(), (*q - a).norm());
            // Finite (validated) coordinates: the order is total.
            dp.partial_cmp(&dq).unwrap_or(core::cmp::Ordering::Equal)
        }) else {
            return true;
        };
        let ab = b - a;
        // Relative 1e-9 in f64; in f32 the cross products themselves carry ≈ 1e-7.
        let eps = T::of(1e-9).fmax(T::default_epsilon() * T::of(8.0));
        if ab.norm() < eps * scale {
            return true;
        }
        pts.iter()
            .all(|p| (ab.x * (p.y - a.y) - ab.y * (p.x - a.x)).abs() < eps * scale * scale)
    }
}

impl<const M: usize, T: Real> CableRobot<2, M, T> for PlanarRobot<M, T> {
    fn kinematics(&self, q: &SVector<T, 2>) -> Result<Kinematics<2, M, T>, ModelError> {
        check_pose(q)?;
        let p = Vector2::new(q.x, q.y);
        let mut base_points = [Vector3::zeros(); M];
        for (b, e) in base_points.iter_mut().zip(self.exits.iter()) {
            let v = e.position(&p);
            *b = Vector3::new(v.x, v.y, T::zero());
        }
        let platform_points = [Vector3::new(p.x, p.y, T::zero()); M];
        let (lengths, directions) = cables(base_points, platform_points)?;
        let mut structure = SMatrix::<T, 2, M>::zeros();
        for (mut col, d) in structure.column_iter_mut().zip(directions.iter()) {
            col[0] = d.x;
            col[1] = d.y;
        }
        Ok(Kinematics {
            base_points,
            platform_points,
            lengths,
            directions,
            structure,
        })
    }

    fn gravity_wrench(&self, q: &SVector<T, 2>) -> Result<SVector<T, 2>, ModelError> {
        check_pose(q)?;
        Ok(SVector::<T, 2>::new(T::zero(), self.weight_y))
    }
}
