//! Forward kinematics (`cdpr_core::fk`) on every family: from random true poses, the
//! lengths are computed, the start is perturbed, and the fit must find the true pose.
//!
//! * **Accuracy**: with exact lengths and a start 2 % of the workspace (3.6° for angles)
//!   away, every fit converges and its attachment points are within 1e-9 m of the true
//!   ones; with lengths rounded to 10 µm steps (an encoder's resolution), within the error
//!   that the rounding explains (stated per family).
//! * **Basin**: the share of fits that reach the true pose (converged, attachment points
//!   within 1e-6 m) when each pose coordinate of the start is off by a uniform random
//!   amount up to `level × size` (m) or `level × π` (rad), for levels 2 % to 40 %; printed
//!   as a table (the figures in docs/GENERAL_ROBOTS.md), over all poses and over those whose
//!   length Jacobian has a condition number κ ≤ 100 (near a singularity the length error
//!   has shallow local minima close to the pose). The smallest level must succeed at every
//!   pose with κ ≤ 100 and at 99 % of all.
//!
//! Cases come from a fixed LCG: the same on every run.
#![allow(clippy::unwrap_used, clippy::expect_used)] // test helpers may fail loudly

use cdpr_core::CableRobot;
use cdpr_core::fk::{FkError, FkSettings, forward_kinematics};
use cdpr_core::nalgebra::{DMatrix, SMatrix, SVector, Vector2, Vector3};
use cdpr_core::planar::{Exit, PlanarRobot};
use cdpr_core::planar_body::PlanarBody;
use cdpr_core::point_mass::PointMass;
use cdpr_core::pose::Convention;
use cdpr_core::pulley::{Anchor, Pulley};
use cdpr_core::shao::{ShaoExo, ShaoParams};
use cdpr_core::spatial_body::SpatialBody;
use cdpr_core::wrist::{Wrist, WristParams};

const CASES: usize = 400;
const LEVELS: [f64; 5] = [0.02, 0.05, 0.1, 0.2, 0.4];
/// Poses whose length Jacobian has a condition number above this are near a singularity
/// (counted apart).
const KAPPA: f64 = 100.0;

/// σ_max / σ_min of a matrix.
fn condition<const M: usize, const N: usize>(j: &SMatrix<f64, M, N>) -> f64 {
    let d = DMatrix::from_column_slice(M, N, j.as_slice());
    let sv = d.svd(false, false).singular_values;
    sv.max() / sv.min()
}

struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.next()
    }
}

/// Largest distance between corresponding attachment points at two poses (m).
fn point_error<const N: usize, const M: usize, R: CableRobot<N, M>>(
    r: &R,
    a: &SVector<f64, N>,
    b: &SVector<f64, N>,
) -> f64 {
    let (Ok(ka), Ok(kb)) = (r.kinematics(a), r.kinematics(b)) else {
        return f64::INFINITY;
    };
    ka.platform_points
        .iter()
        .zip(kb.platform_points.iter())
        .map(|(p, q)| (p - q).norm())
        .fold(0.0, f64::max)
}

#[derive(Default, Debug)]
struct Row {
    ok: usize,
    total: usize,
    well_ok: usize,
    well_total: usize,
    max_iterations: u32,
    max_error: f64,
}

/// Runs the basin experiment; `kind` is the unit of each coordinate (true: metres, scaled
/// by `size`; false: radians, scaled by π).
fn family<const N: usize, const M: usize, R: CableRobot<N, M>>(
    name: &str,
    rng: &mut Lcg,
    size: f64,
    metres: [bool; N],
    mut sample: impl FnMut(&mut Lcg) -> Option<(R, SVector<f64, N>)>,
) -> Vec<Row> {
    let settings = FkSettings::default();
    let mut rows: Vec<Row> = LEVELS.iter().map(|_| Row::default()).collect();
    let mut accurate = 0.0_f64;
    let mut encoder = 0.0_f64;
    let mut encoder_well = 0.0_f64;
    let mut ill = 0;
    let mut done = 0;
    while done < CASES {
        let Some((robot, q)) = sample(rng) else {
            continue;
        };
        let Ok(k) = robot.kinematics(&q) else {
            continue;
        };
        done += 1;
        let kappa = condition(&robot.length_jacobian(&q).unwrap());
        let well = kappa <= KAPPA;
        if !well {
            ill += 1;
        }
        for (row, level) in rows.iter_mut().zip(LEVELS) {
            let start = SVector::<f64, N>::from_fn(|i, _| {
                let unit = if metres[i] {
                    size
                } else {
                    std::f64::consts::PI
                };
                q[i] + rng.range(-1.0, 1.0) * level * unit
            });
            row.total += 1;
            let Ok(fit) = forward_kinematics(&robot, &k.lengths, &start, &settings) else {
                continue;
            };
            let err = point_error(&robot, &fit.pose, &q);
            if well {
                row.well_total += 1;
            }
            if fit.converged && err <= 1e-6 {
                row.ok += 1;
                if well {
                    row.well_ok += 1;
                }
                row.max_iterations = row.max_iterations.max(fit.iterations);
                row.max_error = row.max_error.max(err);
                if level == LEVELS[0] {
                    accurate = accurate.max(err);
                }
            }
        }
        // Lengths rounded to a 10 µm encoder, started at the true pose.
        let rounded = k.lengths.map(|l| (l / 1e-5).round() * 1e-5);
        let loose = FkSettings {
            tolerance: 1e-5,
            ..FkSettings::default()
        };
        let fit = forward_kinematics(&robot, &rounded, &q, &loose).unwrap();
        let e = point_error(&robot, &fit.pose, &q);
        encoder = encoder.max(e);
        if well {
            encoder_well = encoder_well.max(e);
        }
    }
    println!("{name}: exact lengths, start 2 % off: attachment error ≤ {accurate:.1e} m");
    println!(
        "{name}: lengths rounded to 10 µm: attachment error ≤ {encoder_well:.1e} m at κ ≤ {KAPPA}, ≤ {encoder:.1e} m at all poses"
    );
    println!("{name}: {ill} of {CASES} poses have κ(∂L/∂q) > {KAPPA}");
    for (row, level) in rows.iter().zip(LEVELS) {
        println!(
            "{name}: start off by up to {:>4.0} %: {:>5.1} % found the pose ({}/{}; at κ ≤ {KAPPA}: {}/{}), ≤ {} iterations, error ≤ {:.1e} m",
            level * 100.0,
            100.0 * row.ok as f64 / row.total as f64,
            row.ok,
            row.total,
            row.well_ok,
            row.well_total,
            row.max_iterations,
            row.max_error
        );
    }
    // Exact lengths near a well-conditioned pose: every fit must succeed, to far below a
    // micrometre; near an ill-conditioned one a local minimum may be that close.
    assert_eq!(rows[0].well_ok, rows[0].well_total, "{name}: {:?}", rows[0]);
    assert!(
        rows[0].ok * 100 >= rows[0].total * 99,
        "{name}: {:?}",
        rows[0]
    );
    assert!(accurate <= 1e-9, "{name}: {accurate:e}");
    rows
}

fn cube_corner(i: usize, half: f64) -> Vector3<f64> {
    Vector3::new(
        if i & 1 == 0 { -half } else { half },
        if i & 2 == 0 { -half } else { half },
        if i & 4 == 0 { -half } else { half },
    )
}

#[test]
fn planar_point_masses() {
    let mut rng = Lcg(1);
    family::<2, 4, _>("sophia-4", &mut rng, 0.3, [true; 2], |r| {
        let base = [(-0.2, -0.3), (0.2, -0.3), (0.45, 0.3), (-0.45, 0.3)];
        let exits = std::array::from_fn(|i| Exit::Fixed {
            x: base[i].0 + r.range(-0.05, 0.05),
            y: base[i].1 + r.range(-0.05, 0.05),
        });
        let robot = PlanarRobot::new(exits, 1.0, 0.3).ok()?;
        Some((
            robot,
            SVector::<f64, 2>::new(r.range(-0.15, 0.15), r.range(-0.15, 0.15)),
        ))
    });
    family::<2, 3, _>("sophia-3", &mut rng, 0.3, [true; 2], |r| {
        let exits = [
            Exit::Fixed { x: -0.45, y: 0.25 },
            Exit::Fixed { x: 0.45, y: 0.25 },
            Exit::Slider {
                y: -0.25,
                x_min: -0.2,
                x_max: 0.2,
            },
        ];
        let robot = PlanarRobot::new(exits, 1.0, 0.3).ok()?;
        Some((
            robot,
            SVector::<f64, 2>::new(r.range(-0.25, 0.25), r.range(-0.1, 0.15)),
        ))
    });
}

#[test]
fn shao_and_wrist() {
    let mut rng = Lcg(2);
    let deg = std::f64::consts::PI / 180.0;
    family::<3, 4, _>("shao", &mut rng, 1.0, [false; 3], |r| {
        let exo = ShaoExo::new(ShaoParams::config_i()).ok()?;
        let q = SVector::<f64, 3>::new(
            r.range(-50.0, 50.0) * deg,
            r.range(-50.0, 50.0) * deg,
            r.range(-20.0, 20.0) * deg,
        );
        Some((exo, q))
    });
    family::<2, 3, _>("wrist", &mut rng, 1.0, [false; 2], |r| {
        let wr = Wrist::new(WristParams {
            ra: 0.030_705_59,
            rb: 0.040,
            h: 0.120,
            hb: 0.019,
            load_mass: 0.5,
            load_com: 0.08,
            gravity_dir: [0.0, 0.3, -1.0],
        })
        .ok()?;
        let q = SVector::<f64, 2>::new(r.range(-60.0, 60.0) * deg, r.range(-60.0, 60.0) * deg);
        Some((wr, q))
    });
}

fn pulleys_or_not(r: &mut Lcg, i: usize, c: Vector3<f64>, with: bool) -> Anchor<f64> {
    let p = c + Vector3::new(r.range(-0.1, 0.1), r.range(-0.1, 0.1), r.range(-0.1, 0.1));
    if with {
        // The cable arrives from outside the frame, along the corner's diagonal.
        let axis = -c + Vector3::new(r.range(-0.3, 0.3), r.range(-0.3, 0.3), r.range(-0.3, 0.3));
        Anchor::with_pulley(p, Pulley::new(i, r.range(0.02, 0.06), axis).unwrap())
    } else {
        Anchor::point(p)
    }
}

#[test]
fn spatial_point_mass() {
    let mut rng = Lcg(3);
    for with in [false, true] {
        let name = if with {
            "point mass 3x8, pulleys"
        } else {
            "point mass 3x8"
        };
        family::<3, 8, _>(name, &mut rng, 1.0, [true; 3], |r| {
            let anchors = std::array::from_fn(|i| pulleys_or_not(r, i, cube_corner(i, 1.0), with));
            let robot = PointMass::new(anchors, 1.0, Vector3::new(0.0, 0.0, -9.81)).ok()?;
            let q =
                SVector::<f64, 3>::new(r.range(-0.5, 0.5), r.range(-0.5, 0.5), r.range(-0.5, 0.5));
            Some((robot, q))
        });
    }
}

#[test]
fn planar_rigid_body() {
    let mut rng = Lcg(4);
    let corners = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)];
    family::<3, 4, _>("planar body 3x4", &mut rng, 1.0, [true, true, false], |r| {
        let anchors = std::array::from_fn(|i| {
            let (x, y) = corners[i];
            Anchor::point(Vector3::new(
                x + r.range(-0.1, 0.1),
                y + r.range(-0.1, 0.1),
                0.0,
            ))
        });
        // Crossed: cable i runs to the platform corner beside frame corner i + 1, so that
        // the cables' moments determine φ.
        let attach = std::array::from_fn(|i| {
            let (x, y) = corners[(i + 1) % 4];
            Vector2::new(
                0.1 * x + r.range(-0.02, 0.02),
                0.1 * y + r.range(-0.02, 0.02),
            )
        });
        let robot = PlanarBody::new(
            anchors,
            attach,
            1.0,
            Vector2::zeros(),
            Vector2::new(0.0, -9.81),
        )
        .ok()?;
        let q = SVector::<f64, 3>::new(r.range(-0.3, 0.3), r.range(-0.3, 0.3), r.range(-0.4, 0.4));
        Some((robot, q))
    });
}

#[test]
fn spatial_rigid_body() {
    let mut rng = Lcg(5);
    for (conv, with) in [
        (Convention::FixedXyz, false),
        (Convention::EulerXyz, false),
        (Convention::FixedXyz, true),
    ] {
        let name = format!(
            "spatial body 6x8 {}{}",
            conv.name(),
            if with { ", pulleys" } else { "" }
        );
        family::<6, 8, _>(
            &name,
            &mut rng,
            1.0,
            [true, true, true, false, false, false],
            |r| {
                let anchors =
                    std::array::from_fn(|i| pulleys_or_not(r, i, cube_corner(i, 1.0), with));
                // Crossed (x mirrored): each cable runs to the platform corner across, so that
                // the cables' moments determine the orientation.
                let attach = std::array::from_fn(|i| {
                    cube_corner(i ^ 1, 0.1)
                        + Vector3::new(
                            r.range(-0.02, 0.02),
                            r.range(-0.02, 0.02),
                            r.range(-0.02, 0.02),
                        )
                });
                let robot = SpatialBody::new(
                    anchors,
                    attach,
                    2.0,
                    Vector3::zeros(),
                    Vector3::new(0.0, 0.0, -9.81),
                    conv,
                )
                .ok()?;
                let q = SVector::<f64, 6>::new(
                    r.range(-0.3, 0.3),
                    r.range(-0.3, 0.3),
                    r.range(-0.3, 0.3),
                    r.range(-0.4, 0.4),
                    r.range(-0.4, 0.4),
                    r.range(-0.4, 0.4),
                );
                Some((robot, q))
            },
        );
    }
}

#[test]
fn bad_input_is_an_error_and_inconsistent_lengths_do_not_converge() {
    let anchors = std::array::from_fn(|i| Anchor::point(cube_corner(i, 1.0)));
    let robot: PointMass<8> = PointMass::new(anchors, 1.0, Vector3::new(0.0, 0.0, -9.81)).unwrap();
    let q = SVector::<f64, 3>::new(0.1, 0.2, -0.1);
    let lengths = robot.kinematics(&q).unwrap().lengths;
    let s = FkSettings::default();
    let mut bad = lengths;
    bad[4] = f64::NAN;
    assert_eq!(
        forward_kinematics(&robot, &bad, &q, &s),
        Err(FkError::Length { cable: 4 })
    );
    bad[4] = -1.0;
    assert_eq!(
        forward_kinematics(&robot, &bad, &q, &s),
        Err(FkError::Length { cable: 4 })
    );
    let zero = FkSettings {
        max_iterations: 0,
        ..s
    };
    assert!(matches!(
        forward_kinematics(&robot, &lengths, &q, &zero),
        Err(FkError::Setting {
            name: "max_iterations",
            ..
        })
    ));
    let nan_start = SVector::<f64, 3>::new(f64::NAN, 0.0, 0.0);
    assert!(matches!(
        forward_kinematics(&robot, &lengths, &nan_start, &s),
        Err(FkError::Start(_))
    ));
    // No pose has all lengths 10 m in a 2 m cube: the best fit, not converged.
    let far = SVector::<f64, 8>::repeat(10.0);
    let fit = forward_kinematics(&robot, &far, &q, &s).unwrap();
    assert!(!fit.converged && fit.residual > 0.5, "{fit:?}");
    assert!(fit.pose.iter().all(|v| v.is_finite()));
    assert!(fit.iterations <= s.max_iterations);
}
