//! The subcommands. Each returns `anyhow::Result` and prints to stdout.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use cdpr_core::planar::Exit;
use cdpr_device::device::{Device, DynKinematics, Family, General, Model, Workspace};
use cdpr_device::input::{CSV_LIMIT, escape, shown};
use nalgebra::DMatrix;
use serde_json::json;

use crate::out::outln;

/// `cdpr solve` found a problem infeasible (exit status 1; the reason is already printed).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Infeasible {
    /// How many of the problems were infeasible.
    pub count: usize,
}

impl std::fmt::Display for Infeasible {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} problem(s) infeasible", self.count)
    }
}

impl std::error::Error for Infeasible {}

pub use cdpr_hil::resolve_device;

/// Loads a device by path or name, for display: its free-text strings have their control
/// characters escaped (a name from a file must not drive the terminal).
pub fn load_device(name: &str) -> Result<Device> {
    let path = resolve_device(name)?;
    let mut d = Device::load(&path)?;
    for s in [
        &mut d.name,
        &mut d.description,
        &mut d.winch.motor,
        &mut d.cable.material,
    ] {
        *s = escape(s).into_owned();
    }
    if let Some(sd) = d.slider_drive.as_mut() {
        sd.motor = escape(&sd.motor).into_owned();
    }
    Ok(d)
}

pub fn device_list(dir: &Path) -> Result<()> {
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
        .with_context(|| format!("cannot list {}", shown(dir)))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    entries.sort();
    for p in entries {
        // Every entry goes through the same reader: a FIFO or a device named `*.toml` is
        // listed as invalid, never opened for reading.
        match Device::load(&p) {
            Ok(d) => outln!(
                "{:<28} {:<7} {} DOF, {} cables  {}",
                shown(&p),
                d.model.family(),
                d.model.dof(),
                d.model.cables(),
                escape(&d.name)
            ),
            Err(e) => outln!("{:<28} INVALID: {e}", shown(&p)),
        }
    }
    Ok(())
}

/// What follows from a device over a grid of its workspace.
struct Derived {
    grid: usize,
    poses: usize,
    failures: usize,
    length_range: Vec<[f64; 2]>,
    min_singular: f64,
    centre: Option<DynKinematics>,
}

fn derive(d: &Device) -> Derived {
    let grid = 21;
    let poses = d.workspace.grid(grid);
    let m = d.model.cables();
    let mut out = Derived {
        grid,
        poses: poses.len(),
        failures: 0,
        length_range: vec![[f64::INFINITY, f64::NEG_INFINITY]; m],
        min_singular: f64::INFINITY,
        centre: d.model.kinematics(&d.workspace.centre()).ok(),
    };
    for q in &poses {
        let Ok(k) = d.model.kinematics(q) else {
            out.failures += 1;
            continue;
        };
        for (r, l) in out.length_range.iter_mut().zip(&k.lengths) {
            r[0] = r[0].min(*l);
            r[1] = r[1].max(*l);
        }
        let w = DMatrix::from_fn(k.structure.len(), m, |i, j| k.structure[i][j]);
        let s = w.singular_values().min();
        out.min_singular = out.min_singular.min(s);
    }
    out
}

/// `[a, b]` with `digits` decimals; magnitudes of 1e9 and beyond in exponent form.
fn fmt_vec(v: &[f64], digits: usize) -> String {
    let parts: Vec<String> = v
        .iter()
        .map(|x| {
            if x.is_finite() && x.abs() >= 1e9 {
                format!("{x:.3e}")
            } else {
                format!("{x:.digits$}")
            }
        })
        .collect();
    format!("[{}]", parts.join(", "))
}

pub fn device_show(name: &str, as_json: bool) -> Result<()> {
    let path = resolve_device(name)?;
    let d = Device::load(&path)?;
    let der = derive(&d);
    if as_json {
        let v = json!({
            "file": path.display().to_string(),
            "name": d.name,
            "family": d.model.family(),
            "dof": d.model.dof(),
            "cables": d.model.cables(),
            "tension": d.tension,
            "winch": d.winch,
            "winch_max_tension_n": d.winch.max_tension(),
            "cable_length_per_count_m": d.winch.length_per_count(),
            "cable": d.cable,
            "slider_drive": d.slider_drive,
            "workspace": d.workspace,
            "convention": d.model.general().and_then(General::convention).map(|c| c.name()),
            "grid_poses": der.poses,
            "grid_kinematics_failures": der.failures,
            "cable_length_range_m": der.length_range,
            "min_singular_value_of_w": der.min_singular,
            "at_workspace_centre": der.centre,
        });
        outln!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    outln!(
        "{}  ({}, {} DOF, {} cables)  [{}]",
        escape(&d.name),
        d.model.family(),
        d.model.dof(),
        d.model.cables(),
        shown(&path)
    );
    for line in d.description.lines() {
        outln!("  {}", escape(line));
    }
    outln!("geometry:");
    match &d.model {
        Model::Planar3(r) => print_planar(r.exits(), r.mass(), r.tilt())?,
        Model::Planar4(r) => print_planar(r.exits(), r.mass(), r.tilt())?,
        Model::Shao(s) => {
            let p = s.params();
            outln!(
                "  R = {} m, r = {} m, h = {} m; e1..e4 = {:.1}°, {:.1}°, {:.1}°, {:.1}°",
                p.base_radius,
                p.cuff_radius,
                p.cuff_distance,
                p.e1.to_degrees(),
                p.e2.to_degrees(),
                p.e3.to_degrees(),
                p.e4.to_degrees()
            );
            outln!(
                "  base turned by θ = {:.1}°, φ = {:.1}° (eq 1); gravity {} N at the cuff centre",
                p.theta.to_degrees(),
                p.phi.to_degrees(),
                p.load
            );
        }
        Model::Wrist(w) => {
            let p = w.params();
            outln!(
                "  Ra = {:.5} mm, Rb = {:.3} mm, h = {:.3} mm, hb = {:.3} mm",
                p.ra * 1e3,
                p.rb * 1e3,
                p.h * 1e3,
                p.hb * 1e3
            );
            outln!(
                "  load {} kg at {} mm beyond the joint; gravity along {:?} (base frame)",
                p.load_mass,
                p.load_com * 1e3,
                p.gravity_dir
            );
        }
        Model::General(g) => print_general(g)?,
    }
    outln!(
        "tensions: f_min = {} N, f_max = {} N",
        d.tension.f_min,
        d.tension.f_max
    );
    outln!(
        "winch: {}; {} N·m on a {} mm drum -> {:.1} N at rated torque; {} ppr -> {:.1} µm of cable per count",
        escape(&d.winch.motor),
        d.winch.rated_torque,
        d.winch.drum_radius * 1e3,
        d.winch.max_tension(),
        d.winch.encoder_ppr,
        d.winch.length_per_count() * 1e6
    );
    if let Some(s) = &d.slider_drive {
        outln!(
            "moving block: {}; {} mm lead -> {:.2} m/s at {} rad/s",
            escape(&s.motor),
            s.screw_lead * 1e3,
            s.max_speed * s.screw_lead / (2.0 * std::f64::consts::PI),
            s.max_speed
        );
    }
    outln!(
        "cable: {}, {} mm, E·A = {} N",
        escape(&d.cable.material),
        d.cable.diameter * 1e3,
        d.cable.axial_stiffness
    );
    match &d.workspace {
        Workspace::Planar { x, y } => outln!(
            "workspace: x in {} m, y in {} m",
            fmt_vec(x, 3),
            fmt_vec(y, 3)
        ),
        Workspace::Spherical { horizontal, side } => outln!(
            "workspace: spherical surface, horizontal projection {:.0}°, side projection {:.0}°",
            horizontal.to_degrees(),
            side.to_degrees()
        ),
        Workspace::Wrist { theta_x, theta_y } => outln!(
            "workspace: θx in [{:.0}°, {:.0}°], θy in [{:.0}°, {:.0}°]",
            theta_x[0].to_degrees(),
            theta_x[1].to_degrees(),
            theta_y[0].to_degrees(),
            theta_y[1].to_degrees()
        ),
        Workspace::PoseBox { lower, upper } => {
            let parts: Vec<String> = d
                .model
                .pose_coords()
                .iter()
                .zip(lower.iter().zip(upper))
                .map(|(c, (lo, hi))| {
                    if c.angle {
                        format!(
                            "{} in [{:.1}°, {:.1}°]",
                            c.name,
                            lo.to_degrees(),
                            hi.to_degrees()
                        )
                    } else {
                        format!("{} in [{lo:.3}, {hi:.3}] {}", c.name, c.unit)
                    }
                })
                .collect();
            outln!("workspace: {}", parts.join(", "));
        }
    }
    outln!(
        "over a {g}x{g} grid of the workspace ({} poses, {} without kinematics):",
        der.poses,
        der.failures,
        g = der.grid
    );
    for (i, r) in der.length_range.iter().enumerate() {
        outln!("  cable {}: length {:.4} .. {:.4} m", i + 1, r[0], r[1]);
    }
    outln!("  smallest singular value of W: {:.4}", der.min_singular);
    if let Some(k) = &der.centre {
        outln!(
            "at the workspace centre {}: lengths {} m, gravity wrench {}",
            fmt_vec(&k.pose, 4),
            fmt_vec(&k.lengths, 4),
            fmt_vec(&k.gravity_wrench, 4)
        );
    }
    Ok(())
}

fn print_general(g: &General) -> Result<()> {
    let body = g.family() != Family::PointMass;
    let planar = g.family() == Family::PlanarBody;
    let pt = |v: &nalgebra::Vector3<f64>| {
        if planar {
            format!("({:.4}, {:.4})", v.x, v.y)
        } else {
            format!("({:.4}, {:.4}, {:.4})", v.x, v.y, v.z)
        }
    };
    for (i, (a, b)) in g.anchors().iter().zip(g.attachments()).enumerate() {
        let pulley = match &a.pulley {
            Some(p) => format!(
                "; pulley of radius {} mm swivelling about {}",
                p.radius() * 1e3,
                pt(&p.axis())
            ),
            None => String::new(),
        };
        if body {
            outln!(
                "  cable {}: anchor {} m, attachment {} m (body frame){pulley}",
                i + 1,
                pt(&a.point),
                pt(&b)
            );
        } else {
            outln!("  cable {}: anchor {} m{pulley}", i + 1, pt(&a.point));
        }
    }
    let g0 = g.gravity();
    if body {
        outln!(
            "  moving mass {} kg, centre of mass {} m (body frame), gravity {} m/s²",
            g.mass(),
            pt(&g.com()),
            pt(&g0)
        );
    } else {
        outln!("  moving mass {} kg, gravity {} m/s²", g.mass(), pt(&g0));
    }
    if let Some(c) = g.convention() {
        outln!("  orientation convention: {}", convention_text(c));
    }
    Ok(())
}

/// How a spatial body's three angles give its orientation.
pub fn convention_text(c: cdpr_core::pose::Convention) -> String {
    use cdpr_core::pose::Convention;
    match c {
        Convention::FixedXyz => "fixed-xyz: R = Rz(rz)·Ry(ry)·Rx(rx) (about the fixed world x, then y, then z)".into(),
        Convention::EulerXyz => "euler-xyz (CASPR's SPATIAL_EULER_XYZ): R = Rx(rx)·Ry(ry)·Rz(rz) (about the moving x, y′, z″)".into(),
    }
}

fn print_planar<const M: usize>(exits: &[Exit; M], mass: f64, tilt: f64) -> Result<()> {
    for (i, e) in exits.iter().enumerate() {
        match e {
            Exit::Fixed { x, y } => outln!("  exit {}: fixed at ({x:.3}, {y:.3}) m", i + 1),
            Exit::Slider { y, x_min, x_max } => outln!(
                "  exit {}: moving block on y = {y:.3} m, x in [{x_min:.3}, {x_max:.3}] m, tracking the handle's x",
                i + 1
            ),
        }
    }
    outln!(
        "  moving mass {mass} kg, table tilt {:.1}° (in-plane gravity {:.3} N along −y)",
        tilt.to_degrees(),
        mass * cdpr_core::planar::G0 * tilt.sin()
    );
    Ok(())
}

pub fn kinematics(device: &str, pose: &str, as_json: bool) -> Result<()> {
    let d = load_device(device)?;
    let q = d.model.parse_pose(pose)?;
    let k = d.model.kinematics(&q).with_context(|| {
        format!(
            "no kinematics for {} at pose {}",
            escape(&d.name),
            fmt_vec(&q, 6)
        )
    })?;
    if as_json {
        outln!("{}", serde_json::to_string(&k)?);
        return Ok(());
    }
    let coords = d.model.pose_coords();
    let pose_txt: Vec<String> = coords
        .iter()
        .zip(&k.pose)
        .map(|(c, v)| {
            if c.angle {
                format!("{} = {:.4}° ({v:.6} rad)", c.name, v.to_degrees())
            } else {
                format!("{} = {v:.6} {}", c.name, c.unit)
            }
        })
        .collect();
    outln!("{} at {}", escape(&d.name), pose_txt.join(", "));
    outln!("cable  length [m]   direction (toward frame)");
    for (i, (l, u)) in k.lengths.iter().zip(&k.directions).enumerate() {
        outln!(
            "{:>5}  {l:>10.6}   ({:>8.5}, {:>8.5}, {:>8.5})",
            i + 1,
            u[0],
            u[1],
            u[2]
        );
    }
    let units: Vec<&str> = d.model.wrench_coords().iter().map(|c| c.unit).collect();
    outln!(
        "structure matrix W ({}x{}), W·f = wrench:",
        k.structure.len(),
        k.lengths.len()
    );
    for (row, (c, u)) in k
        .structure
        .iter()
        .zip(d.model.wrench_coords().iter().zip(&units))
    {
        outln!("  {:>3} [{u:>3}/N] {}", c.name, fmt_vec(row, 5));
    }
    outln!(
        "gravity wrench on the end effector: {}",
        fmt_vec(&k.gravity_wrench, 5)
    );
    Ok(())
}

/// Options of `cdpr solve`, already parsed.
pub struct SolveOptions<'a> {
    pub device: &'a str,
    pub pose: Option<&'a str>,
    pub wrench: Option<&'a str>,
    pub poses: Option<&'a Path>,
    pub method: cdpr_tension::dispatch::Method,
    pub scale: bool,
    pub no_upper: bool,
    pub json: bool,
}

fn report_json(r: &cdpr_tension::dispatch::Report) -> serde_json::Value {
    if r.feasible {
        json!({"feasible": true, "tensions": r.tensions, "method": r.method.name(), "residual": r.residual, "scale": r.scale})
    } else {
        json!({"feasible": false, "reason": r.reason.clone().unwrap_or_default(), "method": r.method.name()})
    }
}

/// `cdpr solve`: `Ok` when every problem is solved, the error [`Infeasible`] when one is
/// not (exit status 1).
pub fn solve(o: &SolveOptions) -> Result<()> {
    use cdpr_core::solve::Scaling;
    let d = load_device(o.device)?;
    let f_max = if o.no_upper {
        f64::INFINITY
    } else {
        d.tension.f_max
    };
    let scaling = if o.scale {
        Scaling::Largest
    } else {
        Scaling::Off
    };
    let mut dispatcher = cdpr_tension::dispatch::Dispatcher::new();
    let mut one = |q: &[f64], w: Option<&[f64]>| -> Result<cdpr_tension::dispatch::Report> {
        Ok(dispatcher.solve_model(&d.model, q, w, d.tension.f_min, f_max, o.method, scaling)?)
    };
    let mut infeasible = 0usize;
    let mut print = |r: &cdpr_tension::dispatch::Report, q: &[f64]| -> Result<()> {
        if !r.feasible {
            infeasible += 1;
        }
        if o.json {
            outln!("{}", report_json(r));
        } else if r.feasible {
            outln!(
                "pose {}: tensions {} N ({}, residual {:.1e}, scale {})",
                fmt_vec(q, 4),
                fmt_vec(&r.tensions, 3),
                r.method.name(),
                r.residual,
                fmt_scale(r.scale)
            );
        } else {
            outln!(
                "pose {}: infeasible: {}",
                fmt_vec(q, 4),
                r.reason.clone().unwrap_or_default()
            );
        }
        Ok(())
    };
    if let Some(file) = o.poses {
        let text = cdpr_device::input::read_text(file, CSV_LIMIT, "a pose file")?;
        let np = d.model.pose_coords().iter().filter(|c| !c.optional).count();
        let nq = d.model.pose_coords().len();
        let nw = d.model.wrench_coords().len();
        let at = |i: usize| format!("{} line {}", shown(file), i + 1);
        for (i, line) in text.lines().enumerate() {
            let line = line.trim();
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            let fields: Vec<&str> = line.split(',').map(str::trim).collect();
            // A line is a pose, optionally followed by a wrench (CLI units).
            let (pose_part, wrench_part) = if fields.len() >= np + nw && fields.len() <= nq + nw {
                fields.split_at(fields.len() - nw)
            } else {
                (&fields[..], &[][..])
            };
            let q = d
                .model
                .parse_pose(&pose_part.join(","))
                .with_context(|| at(i))?;
            let w = if wrench_part.is_empty() {
                None
            } else {
                Some(
                    d.model
                        .parse_wrench(&wrench_part.join(","))
                        .with_context(|| at(i))?,
                )
            };
            // A pose the model rejects is reported on its line; the others go on.
            match one(&q, w.as_deref()) {
                Ok(r) => print(&r, &q)?,
                Err(e) => print(
                    &cdpr_tension::dispatch::Report::infeasible(o.method, format!("{e:#}")),
                    &q,
                )?,
            }
        }
    } else {
        let Some(pose) = o.pose else {
            bail!("give --pose (one pose) or --poses FILE (CSV, one pose per line)");
        };
        let q = d.model.parse_pose(pose)?;
        let w = o.wrench.map(|w| d.model.parse_wrench(w)).transpose()?;
        let r = one(&q, w.as_deref())?;
        print(&r, &q)?;
    }
    if infeasible > 0 {
        return Err(Infeasible { count: infeasible }.into());
    }
    Ok(())
}

/// The force-scaling factor: 4 decimals, or 3 significant digits when that would show 0.
fn fmt_scale(s: f64) -> String {
    if s == 0.0 || s.abs() >= 1e-3 {
        format!("{s:.4}")
    } else {
        format!("{s:.3e}")
    }
}

/// `cdpr fk` found no pose that fits the lengths within the tolerance (exit status 1; the
/// fit is already printed).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NotConverged {
    /// The RMS length residual reached (m).
    pub residual: f64,
}

impl std::fmt::Display for NotConverged {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "the forward kinematics did not converge (RMS length residual {:.3e} m)",
            self.residual
        )
    }
}

impl std::error::Error for NotConverged {}

/// Options of `cdpr fk`, already parsed.
pub struct FkOptions<'a> {
    pub device: &'a str,
    pub lengths: &'a str,
    pub start: Option<&'a str>,
    pub max_iterations: u32,
    pub tolerance: f64,
    pub json: bool,
}

/// Cable lengths (m) separated by `,`, `;` or white space: exactly `m` finite
/// non-negative numbers.
fn parse_lengths(input: &str, m: usize) -> Result<Vec<f64>> {
    let shown_input = cdpr_device::input::excerpt(input, 80);
    let tokens: Vec<&str> = if input.contains([',', ';']) {
        input.split([',', ';']).map(str::trim).collect()
    } else {
        input.split_whitespace().collect()
    };
    if tokens.len() != m {
        bail!(
            "lengths `{shown_input}` has {} values; this device has {m} cables: give one length (m) per cable",
            tokens.len()
        );
    }
    tokens
        .iter()
        .enumerate()
        .map(|(i, t)| -> Result<f64> {
            let v: f64 = t.parse().map_err(|_| {
                anyhow::anyhow!(
                    "length {} `{}` is not a number (in lengths `{shown_input}`)",
                    i + 1,
                    cdpr_device::input::excerpt(t, 40)
                )
            })?;
            if !(v.is_finite() && (0.0..=1e3).contains(&v)) {
                bail!(
                    "length of cable {} = {} m is out of range; allowed: [0, 1000] m",
                    i + 1,
                    cdpr_device::input::excerpt(t, 40)
                );
            }
            Ok(v)
        })
        .collect()
}

/// `cdpr fk`: the pose whose cable lengths fit the given ones.
pub fn fk(o: &FkOptions) -> Result<()> {
    let d = load_device(o.device)?;
    let lengths = parse_lengths(o.lengths, d.model.cables())?;
    let start = match o.start {
        Some(p) => d.model.parse_pose(p)?,
        None => d.workspace.centre(),
    };
    if !(1..=cdpr_core::fk::MAX_ITERATIONS).contains(&o.max_iterations) {
        bail!(
            "--max-iterations {} is out of range; allowed: [1, {}]",
            o.max_iterations,
            cdpr_core::fk::MAX_ITERATIONS
        );
    }
    if !(o.tolerance.is_finite() && o.tolerance > 0.0 && o.tolerance <= 1.0) {
        bail!(
            "--tolerance {} m is out of range; allowed: (0, 1] m",
            cdpr_device::input::Num(o.tolerance)
        );
    }
    let settings = cdpr_core::fk::FkSettings {
        max_iterations: o.max_iterations,
        tolerance: o.tolerance,
    };
    let sol = d
        .model
        .forward_kinematics(&lengths, &start, &settings)
        .with_context(|| format!("no forward kinematics for {}", escape(&d.name)))?;
    if o.json {
        outln!("{}", serde_json::to_string(&sol)?);
    } else {
        let coords = d.model.pose_coords();
        let pose_txt: Vec<String> = coords
            .iter()
            .zip(&sol.pose)
            .map(|(c, v)| {
                if c.angle {
                    format!("{} = {:.4}° ({v:.6} rad)", c.name, v.to_degrees())
                } else {
                    format!("{} = {v:.6} {}", c.name, c.unit)
                }
            })
            .collect();
        outln!("{}: pose {}", escape(&d.name), pose_txt.join(", "));
        outln!(
            "RMS length residual {:.3e} m after {} iterations: {}",
            sol.residual,
            sol.iterations,
            if sol.converged {
                "converged"
            } else {
                "NOT converged"
            }
        );
    }
    if !sol.converged {
        return Err(NotConverged {
            residual: sol.residual,
        }
        .into());
    }
    Ok(())
}

/// Options of `cdpr import caspr`.
pub struct ImportOptions<'a> {
    pub bodies: &'a Path,
    pub cables: &'a Path,
    pub cable_set: Option<&'a str>,
    pub out: &'a Path,
    pub name: Option<&'a str>,
    pub force: bool,
}

/// `cdpr import caspr`: reads CASPR's two model files, converts them into a device file,
/// validates it, and writes it whole (nothing is written on any error).
pub fn import_caspr(o: &ImportOptions<'_>) -> Result<()> {
    if !o.force && o.out.exists() {
        bail!("{} exists; give --force to replace it", shown(o.out));
    }
    let model = cdpr_device::caspr::load(o.bodies, o.cables, o.cable_set)?;
    let bodies = shown(o.bodies);
    let cables = shown(o.cables);
    let source = cdpr_device::import::Source {
        bodies: &bodies,
        cables: &cables,
        name: o.name,
    };
    let c = cdpr_device::import::caspr_device(&model, &source, o.out)?;
    cdpr_device::output::write_file(o.out, c.toml.as_bytes())?;
    outln!(
        "wrote {}: {} ({}, {} DOF, {} cables) from CASPR's body {:?} ({}), cable set {:?}",
        shown(o.out),
        c.device.name,
        c.device.model.family(),
        c.device.model.dof(),
        c.device.model.cables(),
        model.body,
        model.joint.name(),
        model.cable_set
    );
    for n in &c.notes {
        outln!("note: {n}");
    }
    outln!(
        "chosen, not in CASPR's files: the workspace box, the winch and the cable (see the file's header); check it with `cdpr device show {}`",
        shown(o.out)
    );
    Ok(())
}
