//! The 3-D view of a session: `foxglove.FrameTransforms` (`/tf`) and `foxglove.SceneUpdate`
//! (`/scene`) drawn from the plant's truth and the controller's status.
//!
//! Frames: `world` (the device's own frame, SI) → `base` (the device's base: identity, or
//! the shoulder's base rotation) → `body` (the moving body: the planar handle's position,
//! the shoulder's arm or the wrist's platform orientation about the base origin).
//!
//! Entities (stable ids, all in `world` unless said): `frame` (the pulleys or cable exits,
//! and the planar frame's outline), `cables` (exit → attachment, coloured by true tension
//! from blue at f_min to red at f_max, grey when slack), `workspace` (the outline of the
//! required workspace: the end effector's centre along the workspace's boundary),
//! `body` (in `body`: the end effector), `target/<movement>` and `path/<movement>` (the
//! current target and the nominal straight path to it from where the reach started; the
//! previous movement's two are deleted when the target changes).

use cdpr_device::device::{Device, Model};
use nalgebra::{Matrix3, Rotation3, UnitQuaternion};
use serde_json::{Value, json};

use super::msg::{StatusMsg, TruthMsg};

/// Points per side of the workspace sampling grid whose boundary is drawn.
const OUTLINE_GRID: usize = 16;
/// Points of the drawn nominal path.
const PATH_POINTS: usize = 24;

/// Draws the scene of one device.
pub struct Scene {
    device: Device,
    start_ns: u64,
    outline: Vec<[f64; 3]>,
    /// Movement index, where its reach started (pose) and its target (pose).
    movement: Option<(u32, Vec<f64>, Vec<f64>)>,
}

fn p3(v: &[f64; 3]) -> Value {
    json!({"x": v[0], "y": v[1], "z": v[2]})
}

fn colour(r: f64, g: f64, b: f64, a: f64) -> Value {
    json!({"r": r, "g": g, "b": b, "a": a})
}

fn identity() -> Value {
    json!({"position": {"x": 0.0, "y": 0.0, "z": 0.0},
        "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}})
}

fn quat(m: &Matrix3<f64>) -> Value {
    let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(*m));
    json!({"x": q.i, "y": q.j, "z": q.k, "w": q.w})
}

/// A `foxglove.SceneEntity` with every primitive list present (empty unless given).
fn entity(stamp: &Value, frame: &str, id: &str, prims: &[(&str, Vec<Value>)]) -> Value {
    let mut e = json!({
        "timestamp": stamp, "frame_id": frame, "id": id,
        "lifetime": {"sec": 0, "nsec": 0}, "frame_locked": frame != "world", "metadata": [],
        "arrows": [], "cubes": [], "spheres": [], "cylinders": [], "lines": [],
        "triangles": [], "texts": [], "models": [],
    });
    for (k, v) in prims {
        e[*k] = Value::Array(v.clone());
    }
    e
}

fn sphere(at: &[f64; 3], d: f64, c: Value) -> Value {
    json!({"pose": {"position": p3(at), "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}},
        "size": {"x": d, "y": d, "z": d}, "color": c})
}

/// A line primitive: `kind` 0 strip, 1 loop, 2 list.
fn line(kind: u8, points: &[[f64; 3]], thickness: f64, c: Value, colors: Vec<Value>) -> Value {
    json!({"type": kind, "pose": identity(), "thickness": thickness, "scale_invariant": false,
        "points": points.iter().map(p3).collect::<Vec<_>>(), "color": c, "colors": colors,
        "indices": []})
}

impl Scene {
    /// The scene of `device` for a session that started at `start_ns` (UTC, ns).
    pub fn new(device: Device, start_ns: u64) -> Self {
        let mut s = Self {
            device,
            start_ns,
            outline: Vec::new(),
            movement: None,
        };
        s.outline = s.workspace_outline();
        s
    }

    /// The end effector's centre (the mean of its attachment points) at `pose`, world.
    fn centre(&self, pose: &[f64]) -> Option<[f64; 3]> {
        let k = self.device.model.kinematics(pose).ok()?;
        let n = k.platform_points.len().max(1) as f64;
        let mut c = [0.0; 3];
        for p in &k.platform_points {
            for (ci, pi) in c.iter_mut().zip(p) {
                *ci += pi / n;
            }
        }
        c.iter().all(|x| x.is_finite()).then_some(c)
    }

    /// The boundary of the workspace's sampling grid, mapped through [`Self::centre`].
    fn workspace_outline(&self) -> Vec<[f64; 3]> {
        let n = OUTLINE_GRID;
        let grid = self.device.workspace.grid(n);
        if grid.len() != n * n {
            return Vec::new();
        }
        let dof = self.device.model.dof();
        let mut ring: Vec<(usize, usize)> = (0..n).map(|j| (0, j)).collect();
        ring.extend((1..n).map(|i| (i, n - 1)));
        ring.extend((0..n - 1).rev().map(|j| (n - 1, j)));
        ring.extend((1..n - 1).rev().map(|i| (i, 0)));
        ring.iter()
            .filter_map(|&(i, j)| {
                let mut q = grid.get(i * n + j)?.clone();
                q.resize(dof, 0.0);
                self.centre(&q)
            })
            .collect()
    }

    /// The base's rotation in the world frame.
    fn base_rotation(&self) -> Matrix3<f64> {
        match &self.device.model {
            Model::Shao(exo) => exo.base_rotation(),
            _ => Matrix3::identity(),
        }
    }

    /// The body's position and rotation in the base frame at `pose`.
    fn body(&self, pose: &[f64]) -> ([f64; 3], Matrix3<f64>) {
        let at = |i: usize| pose.get(i).copied().unwrap_or(0.0);
        match &self.device.model {
            Model::Planar3(_) | Model::Planar4(_) => ([at(0), at(1), 0.0], Matrix3::identity()),
            Model::Shao(_) => ([0.0; 3], cdpr_core::shao::ee_rotation(at(0), at(1), at(2))),
            Model::Wrist(_) => ([0.0; 3], cdpr_core::wrist::Wrist::rotation(at(0), at(1))),
            // No session runs a general family (the simulator has no plant for them).
            Model::General(_) => ([at(0), at(1), at(2)], Matrix3::identity()),
        }
    }

    fn stamp(&self, t_ns: u64) -> Value {
        let ns = self.start_ns.saturating_add(t_ns);
        json!({"sec": ns / 1_000_000_000, "nsec": ns % 1_000_000_000})
    }

    /// The transforms at the truth's time.
    pub fn transforms(&self, truth: &TruthMsg) -> Value {
        let stamp = self.stamp(truth.t_ns);
        let pose: Vec<f64> = truth
            .pose
            .iter()
            .take(truth.dof as usize)
            .copied()
            .collect();
        let (p, r) = self.body(&pose);
        let tf = |parent: &str, child: &str, p: [f64; 3], r: &Matrix3<f64>| {
            json!({"timestamp": stamp, "parent_frame_id": parent, "child_frame_id": child,
                "translation": p3(&p), "rotation": quat(r)})
        };
        json!({"transforms": [
            tf("world", "base", [0.0; 3], &self.base_rotation()),
            tf("base", "body", p, &r),
        ]})
    }

    /// The scene at the truth's time, with the latest status (target and nominal path).
    pub fn update(&mut self, truth: &TruthMsg, status: Option<&StatusMsg>) -> Value {
        let stamp = self.stamp(truth.t_ns);
        let n = truth.cables as usize;
        let base: Vec<[f64; 3]> = truth.base_points.iter().take(n).copied().collect();
        let plat: Vec<[f64; 3]> = truth.platform_points.iter().take(n).copied().collect();
        let mut entities = Vec::new();
        let mut deletions = Vec::new();

        // The frame: pulleys (exits), and the planar frame's outline.
        let mut frame = vec![(
            "spheres",
            base.iter()
                .map(|b| sphere(b, 0.02, colour(0.3, 0.5, 1.0, 1.0)))
                .collect(),
        )];
        if matches!(self.device.model, Model::Planar3(_) | Model::Planar4(_)) {
            frame.push((
                "lines",
                vec![line(1, &base, 0.003, colour(0.6, 0.6, 0.6, 1.0), vec![])],
            ));
        }
        entities.push(entity(&stamp, "world", "frame", &frame));

        // The cables, coloured by true tension.
        let (lo, hi) = (self.device.tension.f_min, self.device.tension.f_max);
        let mut points = Vec::new();
        let mut colors = Vec::new();
        for i in 0..n {
            let (Some(b), Some(p)) = (base.get(i), plat.get(i)) else {
                continue;
            };
            let f = truth.tension.get(i).copied().unwrap_or(0.0);
            let c = if truth.slack.get(i).copied().unwrap_or(false) || !f.is_finite() {
                colour(0.5, 0.5, 0.5, 1.0)
            } else {
                let s = ((f - lo) / (hi - lo).max(1e-9)).clamp(0.0, 1.0);
                colour(s, 0.2, 1.0 - s, 1.0)
            };
            points.extend([*b, *p]);
            colors.extend([c.clone(), c]);
        }
        entities.push(entity(
            &stamp,
            "world",
            "cables",
            &[(
                "lines",
                vec![line(2, &points, 0.004, colour(1.0, 1.0, 1.0, 1.0), colors)],
            )],
        ));

        // The required workspace.
        if !self.outline.is_empty() {
            entities.push(entity(
                &stamp,
                "world",
                "workspace",
                &[(
                    "lines",
                    vec![line(
                        1,
                        &self.outline,
                        0.002,
                        colour(0.2, 0.8, 0.3, 0.8),
                        vec![],
                    )],
                )],
            ));
        }

        // The end effector, in its own frame.
        entities.push(entity(
            &stamp,
            "body",
            "body",
            &[(
                "spheres",
                vec![sphere(&[0.0; 3], 0.03, colour(0.2, 1.0, 0.4, 1.0))],
            )],
        ));

        // The target and the nominal path; the previous ones go when the target changes.
        if let Some(st) = status {
            let dof = st.dof as usize;
            let target: Vec<f64> = st.target.iter().take(dof).copied().collect();
            let desired: Vec<f64> = st.desired.iter().take(dof).copied().collect();
            let changed = self
                .movement
                .as_ref()
                .is_none_or(|(m, _, t)| *m != st.movement || *t != target);
            if changed {
                if let Some((m, _, _)) = &self.movement {
                    for kind in ["target", "path"] {
                        deletions.push(json!({"timestamp": stamp, "type": 0,
                            "id": format!("{kind}/{m}")}));
                    }
                }
                self.movement = Some((st.movement, desired, target));
            }
            if let Some((m, from, to)) = &self.movement {
                let path: Vec<[f64; 3]> = (0..=PATH_POINTS)
                    .filter_map(|k| {
                        let s = k as f64 / PATH_POINTS as f64;
                        let q: Vec<f64> =
                            from.iter().zip(to).map(|(a, b)| a + s * (b - a)).collect();
                        self.centre(&q)
                    })
                    .collect();
                if let Some(t) = self.centre(to) {
                    entities.push(entity(
                        &stamp,
                        "world",
                        &format!("target/{m}"),
                        &[(
                            "spheres",
                            vec![sphere(&t, 0.04, colour(1.0, 0.8, 0.1, 0.9))],
                        )],
                    ));
                }
                entities.push(entity(
                    &stamp,
                    "world",
                    &format!("path/{m}"),
                    &[(
                        "lines",
                        vec![line(0, &path, 0.002, colour(1.0, 0.8, 0.1, 0.7), vec![])],
                    )],
                ));
            }
        }
        json!({"deletions": deletions, "entities": entities})
    }
}
