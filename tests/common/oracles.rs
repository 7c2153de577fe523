//! Independent oracles for the design indices, written from the papers' definitions and
//! sharing no code with `cdpr_tension::indices` (nor with `cdpr_core`'s kinematics): plain
//! `f64` arithmetic on the geometry's numbers.
//!
//! * Sophia's isotropic force i_F (Rosati et al.) by brute force: the available-force set
//!   `{W f : f_min ≤ f ≤ f_max}` is the convex hull of the images of the 2^M corners of the
//!   tension box; i_F is the distance from the holding force to the nearest edge of that
//!   hull (0 when the holding force is not inside). The library computes it from the
//!   zonotope's facet normals instead.
//! * Sanjuan et al.'s APLTI of the wrist (eqs 1, 2, 7, 10, 11, 13, 17–20) evaluated
//!   directly at a pose, and GAPTI (eq 21) as the plain mean over a grid.

#![allow(dead_code)]

/// Standard gravity (m/s²).
const G0: f64 = 9.80665;

/// A cable exit of a planar robot: fixed at `(x, y)`, or a block on the line `y` that
/// follows the hand's x between `x_min` and `x_max` (Sophia-3).
#[derive(Clone, Copy, Debug)]
pub enum PlanarExit {
    /// A fixed pulley (m).
    Fixed(f64, f64),
    /// A moving block (m).
    Slider {
        /// Line of the guide.
        y: f64,
        /// Start of travel.
        x_min: f64,
        /// End of travel.
        x_max: f64,
    },
}

impl PlanarExit {
    /// Where the cable leaves the frame when the hand is at `p`.
    pub fn at(&self, p: [f64; 2]) -> [f64; 2] {
        match *self {
            PlanarExit::Fixed(x, y) => [x, y],
            PlanarExit::Slider { y, x_min, x_max } => [p[0].max(x_min).min(x_max), y],
        }
    }
}

/// A planar point-mass robot as plain numbers.
#[derive(Clone, Debug)]
pub struct Planar {
    /// The exits.
    pub exits: Vec<PlanarExit>,
    /// Moving mass (kg).
    pub mass: f64,
    /// Table tilt (rad): gravity pulls along −y with m g sin(tilt).
    pub tilt: f64,
}

/// Unit vectors from the hand at `p` toward each exit (the columns of the structure matrix,
/// Rosati et al. eq 1). `None` when the hand sits on an exit.
pub fn planar_directions(r: &Planar, p: [f64; 2]) -> Option<Vec<[f64; 2]>> {
    r.exits
        .iter()
        .map(|e| {
            let b = e.at(p);
            let (dx, dy) = (b[0] - p[0], b[1] - p[1]);
            let l = (dx * dx + dy * dy).sqrt();
            (l > 0.0).then(|| [dx / l, dy / l])
        })
        .collect()
}

fn cross(o: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
}

/// Convex hull, counter-clockwise (Andrew's monotone chain); collinear points dropped.
fn hull(mut pts: Vec<[f64; 2]>) -> Vec<[f64; 2]> {
    pts.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    pts.dedup();
    if pts.len() < 3 {
        return pts;
    }
    let mut lower: Vec<[f64; 2]> = Vec::new();
    for p in &pts {
        while lower.len() >= 2 && cross(lower[lower.len() - 2], lower[lower.len() - 1], *p) <= 0.0 {
            lower.pop();
        }
        lower.push(*p);
    }
    let mut upper: Vec<[f64; 2]> = Vec::new();
    for p in pts.iter().rev() {
        while upper.len() >= 2 && cross(upper[upper.len() - 2], upper[upper.len() - 1], *p) <= 0.0 {
            upper.pop();
        }
        upper.push(*p);
    }
    lower.pop();
    upper.pop();
    lower.extend(upper);
    lower
}

/// The signed distance from the holding force to the boundary of the available-force
/// polygon at `p` (N; positive inside), by enumerating every corner of the tension box.
pub fn planar_margin(r: &Planar, p: [f64; 2], f_min: f64, f_max: f64) -> f64 {
    let Some(dirs) = planar_directions(r, p) else {
        return f64::NEG_INFINITY;
    };
    let m = dirs.len();
    let corners: Vec<[f64; 2]> = (0..1u32 << m)
        .map(|mask| {
            let mut f = [0.0; 2];
            for (i, d) in dirs.iter().enumerate() {
                let t = if mask >> i & 1 == 1 { f_max } else { f_min };
                f[0] += t * d[0];
                f[1] += t * d[1];
            }
            f
        })
        .collect();
    let h = hull(corners);
    // The cables must hold the hand's weight on the tilted table: the force left for the
    // patient is measured from the holding force.
    let c = [0.0, r.mass * G0 * r.tilt.sin()];
    if h.len() < 3 {
        return f64::NEG_INFINITY;
    }
    (0..h.len())
        .map(|k| {
            let (a, b) = (h[k], h[(k + 1) % h.len()]);
            let len = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
            cross(a, b, c) / len
        })
        .fold(f64::INFINITY, f64::min)
}

/// i_F (N) at `p`: the largest force the cables can exert in every direction.
pub fn isotropic_force(r: &Planar, p: [f64; 2], f_min: f64, f_max: f64) -> f64 {
    planar_margin(r, p, f_min, f_max).max(0.0)
}

/// An `n × n` grid of nodes over `[x0, x1] × [y0, y1]`, boundary included, with the
/// trapezoid rule's weights (normalised to a sum of 1): `(pose, weight)`.
pub fn trapezoid_grid(x: [f64; 2], y: [f64; 2], n: usize) -> Vec<([f64; 2], f64)> {
    let w1 = |i: usize| if i == 0 || i == n - 1 { 0.5 } else { 1.0 };
    let total = (n as f64 - 1.0).powi(2);
    let mut out = Vec::with_capacity(n * n);
    for i in 0..n {
        for j in 0..n {
            let a = x[0] + (x[1] - x[0]) * i as f64 / (n - 1) as f64;
            let b = y[0] + (y[1] - y[0]) * j as f64 / (n - 1) as f64;
            out.push(([a, b], w1(i) * w1(j) / total));
        }
    }
    out
}

/// Area share of the nodes where `pred(i_F)` holds, and the weight of the nodes within
/// `tie` N of `threshold` (where two correct computations may round to different sides).
pub fn share_above(
    values: &[f64],
    grid: &[([f64; 2], f64)],
    threshold: f64,
    strict: bool,
    tie: f64,
) -> (f64, f64) {
    let mut share = 0.0;
    let mut ties = 0.0;
    for (v, (_, w)) in values.iter().zip(grid) {
        if if strict {
            *v > threshold
        } else {
            *v >= threshold
        } {
            share += w;
        }
        if (v - threshold).abs() <= tie {
            ties += w;
        }
    }
    (share, ties)
}

// ---------------------------------------------------------------------------------------
// Sanjuan et al.: the wrist's APLTI.

/// The wrist's dimensions of Table 1 (m).
#[derive(Clone, Copy, Debug)]
pub struct WristDims {
    /// Base anchor radius Ra.
    pub ra: f64,
    /// Platform anchor radius Rb.
    pub rb: f64,
    /// Height h of the universal joint above the base.
    pub h: f64,
    /// Distance hb of the platform anchors' plane from the joint.
    pub hb: f64,
}

/// `α_i = −π/6 + (i − 1)·2π/3` (eqs 1, 2), i = 1, 2, 3.
fn alpha(i: usize) -> f64 {
    -std::f64::consts::FRAC_PI_6 + i as f64 * 2.0 * std::f64::consts::FRAC_PI_3
}

fn cross3(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// `T↑` (eq 10, `up`) or `T↓` (eq 11) of the projections `p_i`: the norm of their positive
/// (negative) parts, capped at 1, and 0 when there is no projection of the opposite sign.
fn eq10_11(p: &[f64], up: bool) -> f64 {
    let pos = p.iter().map(|v| v.max(0.0).powi(2)).sum::<f64>().sqrt();
    let neg = p.iter().map(|v| v.min(0.0).powi(2)).sum::<f64>().sqrt();
    let (this, other) = if up { (pos, neg) } else { (neg, pos) };
    if other == 0.0 {
        0.0
    } else if this >= 1.0 {
        1.0
    } else {
        this
    }
}

/// APLTI (eq 20) at `(θx, θy)` (rad): `min(Ψx̂, Ψŷ)` with `Ψ = (τ↑ + τ↓)/2` (eq 13), the
/// unit torques `τ_i = r_i × ŝ_i / ‖r_i‖` (eq 17) with the lever from the joint centre
/// (`‖r_i‖ = √(Rb² + hb²)`, eq 19), `ŝ_i = (ᵒA_i − ᵒB_i)/L_i` (eq 18) and `ᵒA_i − ᵒB_i`
/// the components ΔL of eq 7, about the base axes x̂ and ŷ.
pub fn wrist_aplti(d: WristDims, tx: f64, ty: f64) -> f64 {
    let (sx, cx, sy, cy) = (tx.sin(), tx.cos(), ty.sin(), ty.cos());
    let lever = (d.rb * d.rb + d.hb * d.hb).sqrt();
    let mut tau = [[0.0; 3]; 3];
    for (i, t) in tau.iter_mut().enumerate() {
        let (sa, ca) = (alpha(i).sin(), alpha(i).cos());
        // Eq 7.
        let dx = d.ra * ca - d.rb * ca * cy - d.hb * cx * sy - d.rb * sa * sx * sy;
        let dy = d.ra * sa + d.hb * sx - d.rb * sa * cx;
        let dz = d.rb * ca * sy - d.h - d.hb * cx * cy - d.rb * sa * cy * sx;
        let l = (dx * dx + dy * dy + dz * dz).sqrt();
        let s = [dx / l, dy / l, dz / l];
        // ᵒB_i = ᵒA_i − ΔL_i (eq 3), A_i of eq 1; the lever runs from the joint at h ẑ.
        let b = [d.ra * ca - dx, d.ra * sa - dy, -dz];
        let r = [b[0], b[1], b[2] - d.h];
        let c = cross3(r, s);
        *t = [c[0] / lever, c[1] / lever, c[2] / lever];
    }
    let psi = |k: usize| {
        let p: Vec<f64> = tau.iter().map(|t| t[k]).collect();
        0.5 * (eq10_11(&p, true) + eq10_11(&p, false))
    };
    psi(0).min(psi(1))
}

/// APLTI at the nodes of an `n × n` grid over `[lo, hi]²` (rad, boundary included), in the
/// order θx-major, and GAPTI (eq 21: their plain mean).
pub fn wrist_gapti(d: WristDims, lo: f64, hi: f64, n: usize) -> (Vec<f64>, f64) {
    let at = |i: usize| lo + (hi - lo) * i as f64 / (n - 1) as f64;
    let mut v = Vec::with_capacity(n * n);
    for i in 0..n {
        for j in 0..n {
            v.push(wrist_aplti(d, at(i), at(j)));
        }
    }
    let mean = v.iter().sum::<f64>() / v.len() as f64;
    (v, mean)
}

// ---------------------------------------------------------------------------------------
// The numbers of a device file (only read here; nothing computed by the library is used).

/// The planar robot of a Sophia device file.
pub fn planar_of(d: &cdpr_device::device::Device) -> Planar {
    planar_of_model(&d.model)
}

/// The planar robot of a device model (its exits, mass and tilt).
pub fn planar_of_model(m: &cdpr_device::device::Model) -> Planar {
    use cdpr_core::planar::Exit;
    use cdpr_device::device::Model;
    let convert = |e: &Exit| match *e {
        Exit::Fixed { x, y } => PlanarExit::Fixed(x, y),
        Exit::Slider { y, x_min, x_max } => PlanarExit::Slider { y, x_min, x_max },
    };
    let (exits, mass, tilt): (Vec<PlanarExit>, f64, f64) = match m {
        Model::Planar3(r) => (r.exits().iter().map(convert).collect(), r.mass(), r.tilt()),
        Model::Planar4(r) => (r.exits().iter().map(convert).collect(), r.mass(), r.tilt()),
        _ => panic!("not a planar model"),
    };
    Planar { exits, mass, tilt }
}

/// The box `[x0, x1] × [y0, y1]` of a planar or wrist device file's workspace (m or rad).
pub fn box_of(d: &cdpr_device::device::Device) -> ([f64; 2], [f64; 2]) {
    use cdpr_device::device::Workspace;
    match d.workspace {
        Workspace::Planar { x, y } => (x, y),
        Workspace::Wrist { theta_x, theta_y } => (theta_x, theta_y),
        Workspace::Spherical { .. } | Workspace::PoseBox { .. } => {
            panic!("{} has no two-coordinate box workspace", d.name)
        }
    }
}

/// The wrist's dimensions of a wrist device file.
pub fn wrist_of(d: &cdpr_device::device::Device) -> WristDims {
    let cdpr_device::device::Model::Wrist(w) = &d.model else {
        panic!("{} is not a wrist device", d.name)
    };
    let p = w.params();
    WristDims {
        ra: p.ra,
        rb: p.rb,
        h: p.h,
        hb: p.hb,
    }
}
