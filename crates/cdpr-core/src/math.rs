//! The scalar type of the models and solvers, and small math helpers that work without
//! `std` (through `libm`).
//!
//! Everything in this crate is generic over [`Real`] (`f64` by default): `f64` on the host,
//! `f32` on a motor board whose FPU is single precision (a Cortex-M4F does `f32` in hardware
//! and `f64` in software, about 100× slower).

use nalgebra::{Matrix3, RealField, Vector3};

/// A floating-point scalar: `f64` or `f32`.
///
/// On top of nalgebra's [`RealField`] it pins `sin`, `cos` and `sqrt` to `libm` (simba's
/// `RealField::sin` is the platform's on a `std` host and libm's on a bare-metal target, so
/// host and board would differ), and carries the solvers' tolerances, which depend on the
/// precision. The `f64` values are the crate's historical constants ([`crate::solve::FEAS_TOL`]
/// and the others); the `f32` ones are chosen from the rounding error of single precision
/// (ε = 1.2e-7), each with its reason.
pub trait Real: RealField + Copy {
    /// Relative tolerance for accepting a bound as satisfied ([`crate::solve::FEAS_TOL`]).
    const FEAS_TOL: Self;
    /// Smallest accepted ratio of W's singular values ([`crate::solve::RANK_TOL`]).
    const RANK_TOL: Self;
    /// Kernel components (of a unit kernel vector) below this are zero
    /// ([`crate::solve::line::ZERO_KERNEL`]).
    const ZERO_KERNEL: Self;
    /// `Σ h` (or `|Nᵀ1|`) below this makes the minimum-sum objective flat
    /// ([`crate::solve::line::ZERO_SUM`]).
    const ZERO_SUM: Self;
    /// Unit normals with a smaller cross product are parallel
    /// ([`crate::solve::polygon::PARALLEL`]).
    const PARALLEL: Self;
    /// Relative tolerance on KKT multipliers (of the minimum-sum vertex search).
    const MULTIPLIER_TOL: Self;
    /// Gauss–Newton stops when its step is below this (m or rad): far below any encoder's
    /// resolution, and above the rounding noise of the step itself.
    const STEP_TOL: Self;
    /// Relative slack of the controller's last check on the commanded tensions.
    const DEFENCE_TOL: Self;
    /// +∞.
    const INFINITY: Self;
    /// −∞.
    const NEG_INFINITY: Self;
    /// Not a number.
    const NAN: Self;
    /// Smallest positive normal number.
    const MIN_POSITIVE: Self;

    /// The nearest value of this type (exact for `f64`).
    fn of(x: f64) -> Self;
    /// The nearest value of this type to an integer (as Rust's `as`, correctly rounded).
    fn of_int(x: i64) -> Self;
    /// The value as `f64` (exact).
    fn to_f64(self) -> f64;
    /// Whether this is NaN.
    fn is_nan_value(self) -> bool;
    /// libm's sine.
    fn libm_sin(self) -> Self;
    /// libm's cosine.
    fn libm_cos(self) -> Self;
    /// libm's square root (correctly rounded).
    fn libm_sqrt(self) -> Self;
    /// The larger of two numbers, ignoring a NaN (`RealField::max` for f64; for f32 two
    /// comparisons, which a Cortex-M4F does in hardware where `RealField::max` calls libm's
    /// software `fmaxf`). The same on host and board.
    fn fmax(self, other: Self) -> Self;
    /// The smaller of two numbers, ignoring a NaN (see [`Real::fmax`]).
    fn fmin(self, other: Self) -> Self;
}

impl Real for f64 {
    const FEAS_TOL: f64 = crate::solve::FEAS_TOL;
    const RANK_TOL: f64 = crate::solve::RANK_TOL;
    const ZERO_KERNEL: f64 = crate::solve::line::ZERO_KERNEL;
    const ZERO_SUM: f64 = crate::solve::line::ZERO_SUM;
    const PARALLEL: f64 = crate::solve::polygon::PARALLEL;
    const MULTIPLIER_TOL: f64 = 1e-12;
    const STEP_TOL: f64 = 1e-9;
    const DEFENCE_TOL: f64 = 1e-9;
    const INFINITY: f64 = f64::INFINITY;
    const NEG_INFINITY: f64 = f64::NEG_INFINITY;
    const NAN: f64 = f64::NAN;
    const MIN_POSITIVE: f64 = f64::MIN_POSITIVE;

    #[inline(always)]
    fn of(x: f64) -> f64 {
        x
    }
    #[inline(always)]
    fn of_int(x: i64) -> f64 {
        x as f64
    }
    #[inline(always)]
    fn to_f64(self) -> f64 {
        self
    }
    #[inline(always)]
    fn is_nan_value(self) -> bool {
        self.is_nan()
    }
    #[inline]
    fn libm_sin(self) -> f64 {
        libm::sin(self)
    }
    #[inline]
    fn libm_cos(self) -> f64 {
        libm::cos(self)
    }
    #[inline]
    fn libm_sqrt(self) -> f64 {
        libm::sqrt(self)
    }
    #[inline(always)]
    fn fmax(self, other: f64) -> f64 {
        RealField::max(self, other)
    }
    #[inline(always)]
    fn fmin(self, other: f64) -> f64 {
        RealField::min(self, other)
    }
}

/// Single precision. The solvers' arithmetic has errors of a few dozen ε (≈ 1e-6 relative)
/// on a well-conditioned W, growing with W's condition number κ as κ² ε; the tolerances sit
/// one to two orders above that.
impl Real for f32 {
    /// 1e-4 relative (8.7 mN at an 87 N bound): ≈ 800 ε, room for κ ≈ 30.
    const FEAS_TOL: f32 = 1e-4;
    /// κ(W) > 1000 is refused: κ² ε would exceed 10 % there.
    const RANK_TOL: f32 = 1e-3;
    /// ≈ 8 ε of a unit vector.
    const ZERO_KERNEL: f32 = 1e-6;
    /// ≈ 80 ε of a unit vector.
    const ZERO_SUM: f32 = 1e-5;
    /// ≈ 8 ε of the cross product of unit normals.
    const PARALLEL: f32 = 1e-6;
    /// ≈ 80 ε.
    const MULTIPLIER_TOL: f32 = 1e-5;
    /// 1 µm (or µrad): 4 % of a 25 µm encoder count, and ≈ 30× the step's own rounding
    /// noise at 0.3 m (ε · 0.3 m ≈ 0.04 µm); Gauss–Newton converges quadratically, so the
    /// step it skips is below 1e-11 m.
    const STEP_TOL: f32 = 1e-6;
    /// 1e-6 relative: ≈ 8 ε.
    const DEFENCE_TOL: f32 = 1e-6;
    const INFINITY: f32 = f32::INFINITY;
    const NEG_INFINITY: f32 = f32::NEG_INFINITY;
    const NAN: f32 = f32::NAN;
    const MIN_POSITIVE: f32 = f32::MIN_POSITIVE;

    #[inline(always)]
    fn of(x: f64) -> f32 {
        x as f32
    }
    #[inline(always)]
    fn of_int(x: i64) -> f32 {
        x as f32
    }
    #[inline(always)]
    fn to_f64(self) -> f64 {
        f64::from(self)
    }
    #[inline(always)]
    fn is_nan_value(self) -> bool {
        self.is_nan()
    }
    #[inline]
    fn libm_sin(self) -> f32 {
        libm::sinf(self)
    }
    #[inline]
    fn libm_cos(self) -> f32 {
        libm::cosf(self)
    }
    #[inline]
    fn libm_sqrt(self) -> f32 {
        libm::sqrtf(self)
    }
    // libm's `fmaxf`/`fminf` logic (IEEE 754-2008 maxNum/minNum), inlined.
    #[inline(always)]
    fn fmax(self, other: f32) -> f32 {
        if self.is_nan() || self < other {
            other
        } else {
            self
        }
    }
    #[inline(always)]
    fn fmin(self, other: f32) -> f32 {
        if other.is_nan() || self < other {
            self
        } else {
            other
        }
    }
}

/// `x` is neither infinite nor NaN, as one comparison (RealField's `is_finite` takes the
/// bits apart in integer registers, several instructions on the solvers' hot path).
#[inline(always)]
pub(crate) fn finite<T: Real>(x: T) -> bool {
    x.abs() < T::INFINITY
}

/// `Σ` of the items, left to right from −0 (exactly as `Iterator::sum` of f64 and f32).
#[inline]
pub(crate) fn fsum<T: Real>(items: impl Iterator<Item = T>) -> T {
    items.fold(-T::zero(), |a, b| a + b)
}

/// Sine (libm, so identical on host and motor board up to libm's own accuracy).
#[inline]
pub fn sin<T: Real>(x: T) -> T {
    x.libm_sin()
}

/// Cosine.
#[inline]
pub fn cos<T: Real>(x: T) -> T {
    x.libm_cos()
}

/// Square root.
#[inline]
pub fn sqrt<T: Real>(x: T) -> T {
    x.libm_sqrt()
}

/// Elementary rotation about the x axis by `a` rad.
pub fn rot_x<T: Real>(a: T) -> Matrix3<T> {
    let (s, c) = (sin(a), cos(a));
    let (o, l) = (T::zero(), T::one());
    Matrix3::new(l, o, o, o, c, -s, o, s, c)
}

/// Elementary rotation about the y axis by `a` rad.
pub fn rot_y<T: Real>(a: T) -> Matrix3<T> {
    let (s, c) = (sin(a), cos(a));
    let (o, l) = (T::zero(), T::one());
    Matrix3::new(c, o, s, o, l, o, -s, o, c)
}

/// Elementary rotation about the z axis by `a` rad.
pub fn rot_z<T: Real>(a: T) -> Matrix3<T> {
    let (s, c) = (sin(a), cos(a));
    let (o, l) = (T::zero(), T::one());
    Matrix3::new(c, -s, o, s, c, o, o, o, l)
}

/// Unit vector along `v` and its length; `None` when the length is below `eps`.
#[inline]
pub fn unit_and_norm<T: Real>(v: &Vector3<T>, eps: T) -> Option<(Vector3<T>, T)> {
    let n = sqrt(v.dot(v));
    if n > eps && n.is_finite() {
        Some((v / n, n))
    } else {
        None
    }
}
