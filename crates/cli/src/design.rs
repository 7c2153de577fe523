//! The device-designer commands: `cdpr workspace`, `cdpr index`, `cdpr atlas` and
//! `cdpr optimize`. Each prints its figures and, with `--out DIR`, writes a plot (PNG, SVG)
//! with its data (CSV, JSON) into DIR.

use std::io::Write;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::{Context, Result, bail};
use cdpr_device::device::{Device, Model, Workspace};
use cdpr_device::input::{Num, escape, excerpt, shown};
use cdpr_device::sampling::{SampleGrid, ShaoReading};
use cdpr_tension::atlas::{Axis, RunOptions, Status};
use cdpr_tension::design::{
    self, Design, DesignError, Evaluator, FreeParam, Method, OptimiseSettings, Quantity,
    QuantityOptions, Sweep, Tie, WristParam,
};
use cdpr_tension::indices::{self, LafiSign, ShaoEvaluator, WristAxes, WristLever, WristReading};
use clap::{Args, Subcommand, ValueEnum};
use serde_json::json;

use crate::commands::load_device;
use crate::out::{outln, write_file};
use crate::plot::{Heatmap, LineChart};

/// Default ceiling of the designs one `cdpr atlas` or `cdpr optimize` may evaluate
/// (`--max-designs` raises it): about an hour of shoulder designs at 41 × 41 samples on two
/// cores, and, for an atlas, 48 MB of cell data.
pub const MAX_DESIGNS: u64 = 1_000_000;

// ---------------------------------------------------------------------------------------
// Shared options.
// ---------------------------------------------------------------------------------------

/// Reading of Shao's main workspace (see docs/SHAO_WORKSPACE.md).
#[derive(Clone, Copy, Debug, ValueEnum, Default)]
pub enum ReadingArg {
    /// Spherical cap of half-angle 60° about the initial arm direction (the default; it
    /// reproduces the paper's MFI values).
    #[default]
    Cap,
    /// Spherical rectangle bounded by the four great circles at ±60° projection angle.
    ProjectionRectangle,
    /// Box of eq 2's Euler angles α, β ∈ ±60°.
    EulerBox,
}

impl From<ReadingArg> for ShaoReading {
    fn from(r: ReadingArg) -> Self {
        match r {
            ReadingArg::Cap => ShaoReading::Cap,
            ReadingArg::ProjectionRectangle => ShaoReading::ProjectionRectangle,
            ReadingArg::EulerBox => ShaoReading::EulerBox,
        }
    }
}

/// Sign convention of Shao's LAFI (eq 12).
#[derive(Clone, Copy, Debug, ValueEnum, Default)]
pub enum SignArg {
    /// −Σ τ_i s_i·ᴳt: the force pressing the arm toward the shoulder (positive; default).
    #[default]
    Compressive,
    /// Σ τ_i s_i·ᴳt as printed (negative, since s_i points back to the shoulder cuff).
    AsPrinted,
    /// Σ |τ_i s_i·ᴳt|.
    Absolute,
}

impl From<SignArg> for LafiSign {
    fn from(s: SignArg) -> Self {
        match s {
            SignArg::Compressive => LafiSign::Compressive,
            SignArg::AsPrinted => LafiSign::AsPrinted,
            SignArg::Absolute => LafiSign::Absolute,
        }
    }
}

/// Torque axes of the wrist APLTI (eq 20).
#[derive(Clone, Copy, Debug, ValueEnum, Default)]
pub enum AxesArg {
    /// Fixed base-frame x̂, ŷ (default).
    #[default]
    Base,
    /// The universal joint's axes R(y,θy)·x̂ and ŷ.
    Joint,
    /// The moving platform's axes R·x̂, R·ŷ.
    Platform,
}

/// Lever arm of the wrist's unit torques (eq 17).
#[derive(Clone, Copy, Debug, ValueEnum, Default)]
pub enum LeverArg {
    /// From the joint centre B_o, so ‖r‖ = √(Rb² + hb²) as eq 19 says (default).
    #[default]
    JointCentre,
    /// ᵒB_i from the base origin A_o, normalised by its own length.
    BaseOrigin,
    /// ᵒB_i from A_o, normalised by eq 19's √(Rb² + hb²).
    BaseOriginEq19,
}

fn wrist_reading(axes: AxesArg, lever: LeverArg) -> WristReading {
    WristReading {
        axes: match axes {
            AxesArg::Base => WristAxes::Base,
            AxesArg::Joint => WristAxes::Joint,
            AxesArg::Platform => WristAxes::Platform,
        },
        lever: match lever {
            LeverArg::JointCentre => WristLever::JointCentre,
            LeverArg::BaseOrigin => WristLever::BaseOrigin,
            LeverArg::BaseOriginEq19 => WristLever::BaseOriginEq19,
        },
    }
}

/// Options every designer command shares.
#[derive(Args, Debug, Clone)]
pub struct Common {
    /// A device file, or the name of one in devices/ (e.g. `shao-config1`, `sophia4`,
    /// `wrist-cdwp`).
    #[arg(long, short = 'd')]
    pub device: String,
    /// Workspace samples per side: the required workspace is sampled on an N × N grid of
    /// nodes that includes its boundary (Shao: N radii × N azimuths of the cap).
    #[arg(long, short = 'n', default_value_t = 41)]
    pub samples: usize,
    /// Reading of Shao's main workspace (ignored for the other families).
    #[arg(long, value_enum, default_value_t = ReadingArg::Cap)]
    pub reading: ReadingArg,
    /// Write the plot (PNG, SVG) and its data (CSV, JSON) into this directory.
    #[arg(long, short = 'o')]
    pub out: Option<PathBuf>,
}

fn grid_of(d: &Device, c: &Common) -> Result<SampleGrid> {
    if let Some(g) = d.model.general() {
        bail!(
            "`cdpr atlas`, `cdpr optimize` and the indices over a sampled workspace cover the planar, shao and wrist families; {} is a {} device (use `cdpr workspace`, `cdpr index margin -p POSE`, `cdpr solve`)",
            escape(&d.name),
            g.family().name()
        );
    }
    if c.samples < 2 || c.samples > 2001 {
        bail!(
            "--samples = {} is out of range; allowed: 2..=2001",
            c.samples
        );
    }
    Ok(d.workspace.samples(c.samples, c.reading.into()))
}

fn plot_points(grid: &SampleGrid, d: &Device) -> Vec<[f64; 2]> {
    let angles = !matches!(d.workspace, Workspace::Planar { .. });
    grid.samples
        .iter()
        .map(|s| {
            if angles {
                s.plot.map(f64::to_degrees)
            } else {
                s.plot
            }
        })
        .collect()
}

fn heatmap(
    d: &Device,
    grid: &SampleGrid,
    title: String,
    value_label: &str,
    values: Vec<Option<f64>>,
    contours: Vec<f64>,
) -> Heatmap {
    Heatmap {
        title,
        x_label: grid.plot_axes[0].to_string(),
        y_label: grid.plot_axes[1].to_string(),
        value_label: value_label.to_string(),
        na: grid.na,
        nb: grid.nb,
        periodic_b: grid.periodic_b,
        points: plot_points(grid, d),
        values,
        contours,
        range: None,
    }
}

fn write_plot(
    out: &Option<PathBuf>,
    name: &str,
    h: &Heatmap,
    summary: &serde_json::Value,
) -> Result<()> {
    if let Some(dir) = out {
        let files = h.write(&dir.join(name))?;
        let sum = dir.join(format!("{name}-summary.json"));
        write_file(&sum, serde_json::to_string_pretty(summary)?.as_bytes())?;
        for f in files.iter().chain(std::iter::once(&sum)) {
            outln!("wrote {}", shown(f));
        }
    }
    Ok(())
}

fn device_label(d: &Device) -> String {
    d.source.as_ref().and_then(|p| p.file_stem()).map_or_else(
        || escape(&d.name).into_owned(),
        |s| escape(&s.to_string_lossy()).into_owned(),
    )
}

fn deg(v: f64) -> f64 {
    v.to_degrees()
}

// ---------------------------------------------------------------------------------------
// cdpr workspace
// ---------------------------------------------------------------------------------------

/// Arguments of `cdpr workspace`.
#[derive(Args, Debug)]
pub struct WorkspaceArgs {
    #[command(flatten)]
    common: Common,
    /// An extra wrench the cables must exert on top of holding the device's load, in the
    /// device's wrench units (planar `fx,fy` in N; shoulder `tx,ty,tz` in N·m; wrist
    /// `tx,ty` in N·m); repeat for several (the vertices of a required wrench set). Without
    /// it only the load is held.
    #[arg(long, short = 'w', allow_hyphen_values = true)]
    wrench: Vec<String>,
    /// General families (point mass, planar body, spatial body): nodes per axis of the
    /// translation grid over the device's workspace box (x, y, z; a planar body x, y)
    /// [default: 21 for x, y, z (2..=150), 51 for x, y (2..=1000)]. `-n` is not used for
    /// them.
    #[arg(long)]
    grid: Option<usize>,
    /// General families: the fixed orientation of every grid pose, in degrees: `rx,ry,rz`
    /// for a spatial body (the file's convention), `phi` for a planar body; each within
    /// ±180° [default: the centre of the workspace box].
    #[arg(long, allow_hyphen_values = true)]
    orientation: Option<String>,
    /// General families: also the share (0..1) of a set of K orientations that is
    /// wrench-feasible at each position: the centre of the workspace box's orientation
    /// ranges, its corners while they fit, then a Halton sequence (1..=100).
    #[arg(long)]
    orientations: Option<usize>,
    /// General families: also test wrench closure (full-rank W and some f ≥ 1 N with
    /// W f = 0: any wrench can be exerted with large enough tensions).
    #[arg(long)]
    closure: bool,
    /// General families: also compute the capacity margin of gravity at each position
    /// (exact, from the available-wrench zonotope's facets; slower).
    #[arg(long)]
    margin: bool,
    /// General families: the number of z-slices drawn as heat maps [default: 3].
    #[arg(long)]
    slices: Option<usize>,
    /// General families: print the summary as JSON.
    #[arg(long)]
    json: bool,
}

/// `cdpr workspace`.
pub fn workspace(a: &WorkspaceArgs) -> Result<()> {
    let d = load_device(&a.common.device)?;
    if let Some(g) = d.model.general() {
        if !a.wrench.is_empty() {
            bail!(
                "--wrench is not supported for a {} device yet; its workspace holds gravity alone",
                g.family().name()
            );
        }
        return crate::translation::workspace(
            &d,
            g,
            &crate::translation::Request {
                grid: a.grid,
                orientation: a.orientation.as_deref(),
                orientations: a.orientations,
                closure: a.closure,
                margin: a.margin,
                slices: a.slices,
                json: a.json,
                out: a.common.out.as_deref(),
            },
        );
    }
    for (flag, given) in [
        ("--grid", a.grid.is_some()),
        ("--orientation", a.orientation.is_some()),
        ("--orientations", a.orientations.is_some()),
        ("--closure", a.closure),
        ("--margin", a.margin),
        ("--slices", a.slices.is_some()),
        ("--json", a.json),
    ] {
        if given {
            bail!(
                "{flag} applies to the general families (point-mass, planar-body, spatial-body); {} is a {} device (use -n N for its sampling)",
                escape(&d.name),
                d.model.family()
            );
        }
    }
    let grid = grid_of(&d, &a.common)?;
    let (f_min, f_max) = (d.tension.f_min, d.tension.f_max);
    let wrenches: Vec<Vec<f64>> = a
        .wrench
        .iter()
        .map(|w| d.model.parse_wrench(w).map_err(anyhow::Error::from))
        .collect::<Result<_>>()?;
    let map = indices::workspace_map(&d.model, &grid, &wrenches, f_min, f_max)?;
    let (static_ratio, feasible_ratio) = (map.static_ratio, map.feasible_ratio);
    let unit = if matches!(d.model, Model::Planar3(_) | Model::Planar4(_)) {
        "N"
    } else {
        "N·m"
    };
    outln!("device: {} ({})", escape(&d.name), device_label(&d));
    outln!("samples: {} ({} × {})", grid.len(), grid.na, grid.nb);
    outln!(
        "static workspace (load held with f ≥ f_min = {f_min} N, no upper bound): {:.2} % of the required workspace",
        100.0 * static_ratio
    );
    outln!(
        "wrench-feasible workspace (load{} with {f_min} ≤ f ≤ {f_max} N): {:.2} %",
        if wrenches.is_empty() {
            String::new()
        } else {
            format!(" plus {} wrench(es)", wrenches.len())
        },
        100.0 * feasible_ratio
    );
    let finite: Vec<f64> = map.margins.iter().flatten().copied().collect();
    if let Some(min) = finite.iter().copied().reduce(f64::min) {
        outln!("capacity margin of the load: min {min:.4} {unit}");
    }
    let summary = json!({
        "device": d.name, "samples": grid.len(), "static_ratio": static_ratio,
        "wrench_feasible_ratio": feasible_ratio, "f_min": f_min, "f_max": f_max,
        "wrenches": wrenches,
    });
    let h = heatmap(
        &d,
        &grid,
        format!(
            "{}: capacity margin of the load, f ∈ [{f_min}, {f_max}] N (≥ 0: wrench-feasible)",
            d.name
        ),
        &format!("capacity margin ({unit})"),
        map.margins,
        vec![0.0],
    );
    write_plot(&a.common.out, "workspace", &h, &summary)
}

// ---------------------------------------------------------------------------------------
// cdpr index
// ---------------------------------------------------------------------------------------

/// The indices.
#[derive(Subcommand, Debug)]
pub enum IndexCommand {
    /// Shao's LAFI (eq 12) over the main workspace, with MFI = max LAFI and AFI = the
    /// area-weighted mean (eq 13). LAFI is the force (N per N of gravity, i.e. a ratio)
    /// that the minimum-sum cable tensions (eq 14, f ≥ 0, unit gravity at the cuff) press
    /// along the upper arm.
    Lafi(LafiArgs),
    /// Sophia's isotropic force i_F (N): the largest force available in every direction at
    /// each pose with f_min ≤ f ≤ f_max, exact from the facets of the available-force
    /// polygon.
    #[command(name = "if")]
    IsotropicForce(IfArgs),
    /// Sanjuan's APLTI (eq 20, dimensionless in [0, 1]) over the wrist workspace, and its
    /// mean GAPTI (eq 21).
    Aplti(ApltiArgs),
    /// Capacity margin (N or N·m): distance from the holding wrench to the boundary of the
    /// available-wrench set {W f : f_min ≤ f ≤ f_max}; any device, over the workspace
    /// sampling or, with `-p POSE`, at one pose (the general families: at one pose only).
    Margin(MarginArgs),
}

/// Arguments of `cdpr index lafi`.
#[derive(Args, Debug)]
pub struct LafiArgs {
    #[command(flatten)]
    common: Common,
    /// Sign convention of eq 12 (see docs/REPRODUCTIONS.md).
    #[arg(long, value_enum, default_value_t = SignArg::Compressive)]
    sign: SignArg,
    /// Print `{"mfi", "afi", "samples", "infeasible"}` as JSON (MFI/AFI are null when no
    /// sample is feasible).
    #[arg(long)]
    json: bool,
}

/// Arguments of `cdpr index if`.
#[derive(Args, Debug)]
pub struct IfArgs {
    #[command(flatten)]
    common: Common,
    /// Report the share of the workspace where i_F exceeds this force (N); repeatable. Also
    /// drawn as contour lines.
    #[arg(long, short = 't', value_parser = parse_force)]
    threshold: Vec<f64>,
    /// Print the summary as JSON.
    #[arg(long)]
    json: bool,
}

/// Arguments of `cdpr index aplti`.
#[derive(Args, Debug)]
pub struct ApltiArgs {
    #[command(flatten)]
    common: Common,
    /// Torque axes of eq 20.
    #[arg(long, value_enum, default_value_t = AxesArg::Base)]
    axes: AxesArg,
    /// Lever arm of eq 17.
    #[arg(long, value_enum, default_value_t = LeverArg::JointCentre)]
    lever: LeverArg,
    /// Print the summary as JSON.
    #[arg(long)]
    json: bool,
}

/// Arguments of `cdpr index margin`.
#[derive(Args, Debug)]
pub struct MarginArgs {
    #[command(flatten)]
    common: Common,
    /// The margin at this one pose (m and degrees, the order of `cdpr kinematics -p`)
    /// instead of over the workspace sampling; a general device (point mass, planar or
    /// spatial body) takes its workspace box's centre without it.
    #[arg(long, short = 'p', allow_hyphen_values = true)]
    pose: Option<String>,
    /// Print the summary as JSON.
    #[arg(long)]
    json: bool,
}

/// `cdpr index ...`.
pub fn index(c: &IndexCommand) -> Result<()> {
    match c {
        IndexCommand::Lafi(a) => lafi(a),
        IndexCommand::IsotropicForce(a) => isotropic(a),
        IndexCommand::Aplti(a) => aplti(a),
        IndexCommand::Margin(a) => margin(a),
    }
}

fn num(v: f64) -> serde_json::Value {
    if v.is_finite() {
        json!(v)
    } else {
        serde_json::Value::Null
    }
}

fn lafi(a: &LafiArgs) -> Result<()> {
    let d = load_device(&a.common.device)?;
    let Model::Shao(exo) = &d.model else {
        bail!(
            "`cdpr index lafi` needs a shoulder (family = \"shao\") device; {} is {}",
            d.name,
            d.model.family()
        );
    };
    let grid = grid_of(&d, &a.common)?;
    let ev = ShaoEvaluator::new(&grid, a.sign.into());
    let map = ev.map(exo.params())?;
    if a.json {
        outln!(
            "{}",
            json!({"mfi": num(map.mfi), "afi": num(map.afi), "samples": map.samples, "infeasible": map.infeasible})
        );
    } else {
        outln!("device: {} ({})", d.name, design::shao::label(exo.params()));
        outln!(
            "main workspace: {} reading, {} samples; static workspace covers {:.2} %",
            ShaoReading::from(a.common.reading).name(),
            map.samples,
            100.0 * map.coverage
        );
        outln!(
            "MFI = {:.4}   AFI = {:.4}   (N per N of gravity)",
            map.mfi,
            map.afi
        );
        if let Some(i) = map.argmax {
            let s = &grid.samples[i];
            outln!(
                "MFI at horizontal {:.1}°, side {:.1}° (α = {:.1}°, β = {:.1}°)",
                deg(s.plot[0]),
                deg(s.plot[1]),
                deg(s.pose[0]),
                deg(s.pose[1])
            );
        }
        outln!("infeasible samples: {}", map.infeasible);
    }
    let summary = json!({"device": d.name, "mfi": num(map.mfi), "afi": num(map.afi), "samples": map.samples,
        "infeasible": map.infeasible, "coverage": map.coverage, "reading": ShaoReading::from(a.common.reading).name(),
        "argmax_plot_deg": map.argmax.map(|i| grid.samples[i].plot.map(f64::to_degrees))});
    let h = heatmap(
        &d,
        &grid,
        format!(
            "{}: LAFI, {} (MFI {:.3})",
            d.name,
            design::shao::label(exo.params()),
            map.mfi
        ),
        "LAFI (N per N of gravity)",
        map.values,
        vec![],
    );
    write_plot(&a.common.out, "lafi", &h, &summary)
}

fn isotropic(a: &IfArgs) -> Result<()> {
    let d = load_device(&a.common.device)?;
    let grid = grid_of(&d, &a.common)?;
    let (f_min, f_max) = (d.tension.f_min, d.tension.f_max);
    if !matches!(d.model, Model::Planar3(_) | Model::Planar4(_)) {
        bail!(
            "`cdpr index if` needs a planar device; {} is {}",
            d.name,
            d.model.family()
        );
    }
    let values = indices::isotropic_force_map(&d.model, &grid, f_min, f_max)?;
    let frac = |t: f64| indices::share_above(&grid, &values, t);
    let fin: Vec<f64> = values.iter().flatten().copied().collect();
    let min = fin.iter().copied().fold(f64::INFINITY, f64::min);
    let max = fin.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let fractions: Vec<serde_json::Value> = a
        .threshold
        .iter()
        .map(|t| json!({"threshold_n": t, "fraction": frac(*t)}))
        .collect();
    let summary = json!({"device": d.name, "f_min": f_min, "f_max": f_max, "samples": grid.len(),
        "min_n": num(min), "max_n": num(max), "fractions": fractions});
    if a.json {
        outln!("{summary}");
    } else {
        outln!(
            "device: {}, f_min = {f_min} N, f_max = {f_max} N, {} samples",
            d.name,
            grid.len()
        );
        outln!("i_F: min {min:.2} N, max {max:.2} N");
        for t in &a.threshold {
            outln!(
                "share of the workspace with i_F > {t} N: {:.1} %",
                100.0 * frac(*t)
            );
        }
    }
    let h = heatmap(
        &d,
        &grid,
        format!("{}: isotropic force i_F, f ∈ [{f_min}, {f_max}] N", d.name),
        "i_F (N)",
        values,
        a.threshold.clone(),
    );
    write_plot(&a.common.out, "isotropic-force", &h, &summary)
}

fn aplti(a: &ApltiArgs) -> Result<()> {
    let d = load_device(&a.common.device)?;
    let Model::Wrist(w) = &d.model else {
        bail!(
            "`cdpr index aplti` needs a wrist device; {} is {}",
            d.name,
            d.model.family()
        );
    };
    let grid = grid_of(&d, &a.common)?;
    let reading = wrist_reading(a.axes, a.lever);
    let m = indices::gapti(w, &grid, reading)?;
    let at = |i: usize| grid.samples[i].plot.map(f64::to_degrees);
    let summary = json!({"device": d.name, "gapti": m.gapti, "samples": grid.len(),
        "max": {"aplti": m.max.0, "at_deg": at(m.max.1)}, "min": {"aplti": m.min.0, "at_deg": at(m.min.1)},
        "reading": reading});
    if a.json {
        outln!("{summary}");
    } else {
        outln!("device: {} ({})", d.name, design::wrist::label(w.params()));
        outln!("GAPTI = {:.4} over {} samples", m.gapti, grid.len());
        let (mx, mn) = (at(m.max.1), at(m.min.1));
        outln!(
            "APLTI max {:.4} at (θx, θy) = ({:.2}°, {:.2}°)",
            m.max.0,
            mx[0],
            mx[1]
        );
        outln!(
            "APLTI min {:.4} at (θx, θy) = ({:.2}°, {:.2}°)",
            m.min.0,
            mn[0],
            mn[1]
        );
    }
    let h = heatmap(
        &d,
        &grid,
        format!(
            "{}: APLTI, {} (GAPTI {:.4})",
            d.name,
            design::wrist::label(w.params()),
            m.gapti
        ),
        "APLTI (dimensionless)",
        m.values.into_iter().map(Some).collect(),
        vec![],
    );
    write_plot(&a.common.out, "aplti", &h, &summary)
}

fn margin(a: &MarginArgs) -> Result<()> {
    let d = load_device(&a.common.device)?;
    if a.pose.is_some() || d.model.general().is_some() {
        return margin_at_pose(a, &d);
    }
    let grid = grid_of(&d, &a.common)?;
    let (f_min, f_max) = (d.tension.f_min, d.tension.f_max);
    let values = indices::margin_map(&d.model, &grid, f_min, f_max);
    let fin: Vec<f64> = values.iter().flatten().copied().collect();
    let min = fin.iter().copied().fold(f64::INFINITY, f64::min);
    let unit = if matches!(d.model, Model::Planar3(_) | Model::Planar4(_)) {
        "N"
    } else {
        "N·m"
    };
    let summary = json!({"device": d.name, "samples": grid.len(), "min": num(min), "unit": unit,
        "positive_share": fin.iter().filter(|v| **v > 0.0).count() as f64 / grid.len() as f64});
    if a.json {
        outln!("{summary}");
    } else {
        outln!(
            "device: {}, f ∈ [{f_min}, {f_max}] N, {} samples",
            d.name,
            grid.len()
        );
        outln!("capacity margin of the holding wrench: min {min:.4} {unit}");
    }
    let h = heatmap(
        &d,
        &grid,
        format!(
            "{}: capacity margin of the load, f ∈ [{f_min}, {f_max}] N",
            d.name
        ),
        &format!("capacity margin ({unit})"),
        values,
        vec![0.0],
    );
    write_plot(&a.common.out, "margin", &h, &summary)
}

/// `cdpr index margin -p POSE`: the capacity margin of the holding wrench at one pose.
fn margin_at_pose(a: &MarginArgs, d: &Device) -> Result<()> {
    let q = match &a.pose {
        Some(p) => d
            .model
            .parse_pose(p)
            .with_context(|| format!("--pose {}", excerpt(p, 80)))?,
        None => d.workspace.centre(),
    };
    let (f_min, f_max) = (d.tension.f_min, d.tension.f_max);
    let m = indices::margin_at(&d.model, &q, f_min, f_max)
        .with_context(|| format!("capacity margin of {}", escape(&d.name)))?;
    let unit = match d.model.family() {
        "planar" | "point-mass" => "N",
        "planar-body" | "spatial-body" => "N and N·m (W's rows)",
        _ => "N·m",
    };
    let shown_pose: Vec<f64> = d
        .model
        .pose_coords()
        .iter()
        .zip(&q)
        .map(|(c, v)| if c.angle { v.to_degrees() } else { *v })
        .collect();
    if a.json {
        outln!(
            "{}",
            json!({"device": d.name, "pose": q, "margin": num(m), "unit": unit,
                "f_min": f_min, "f_max": f_max, "wrench_feasible": m > 0.0})
        );
    } else {
        let names: Vec<String> = d
            .model
            .pose_coords()
            .iter()
            .zip(&shown_pose)
            .map(|(c, v)| {
                format!(
                    "{} = {}{}",
                    c.name,
                    Num(*v),
                    if c.angle { "°" } else { " m" }
                )
            })
            .collect();
        outln!(
            "device: {}, f ∈ [{f_min}, {f_max}] N, pose {}",
            escape(&d.name),
            names.join(", ")
        );
        outln!(
            "capacity margin of the holding wrench: {m:.4} {unit} ({})",
            if m > 0.0 {
                "inside the available-wrench set: wrench-feasible"
            } else {
                "not inside: not wrench-feasible"
            }
        );
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------
// Design parameters.
// ---------------------------------------------------------------------------------------

/// The device's design, with the device's name on an error.
fn design_of(d: &Device) -> Result<Design> {
    Design::of(&d.model).with_context(|| d.name.clone())
}

/// Resolves `r`'s name to a parameter of `base` and checks that LO and HI lie in its range.
fn sweep_of(base: &Design, flag: &str, r: &Range) -> Result<Sweep> {
    let param = base
        .param(&r.name)
        .with_context(|| format!("{flag} {}", r.name))?;
    let (lo, hi) = param.range();
    if r.lo < lo || r.hi > hi {
        bail!(
            "{flag} {}:{}:{}: {} is out of range; allowed: [{lo}, {hi}] {}",
            r.name,
            Num(r.lo),
            Num(r.hi),
            r.name,
            param.unit()
        );
    }
    Ok(Sweep {
        param,
        lo: r.lo,
        hi: r.hi,
        step: r.step,
    })
}

/// `NAME:LO:HI[:STEP]`.
#[derive(Clone, Debug)]
pub struct Range {
    name: String,
    lo: f64,
    hi: f64,
    step: Option<f64>,
}

fn parse_range(s: &str) -> Result<Range, String> {
    let parts: Vec<&str> = s.split(':').collect();
    let bad = || {
        format!(
            "`{}`: expected NAME:LO:HI or NAME:LO:HI:STEP with finite numbers, STEP > 0 (angles in °, lengths in m)",
            excerpt(s, 80)
        )
    };
    if parts.len() < 3 || parts.len() > 4 {
        return Err(bad());
    }
    let f = |t: &str| {
        t.trim()
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(bad)
    };
    let lo = f(parts[1])?;
    let hi = f(parts[2])?;
    let step = match parts.get(3) {
        Some(t) => Some(f(t)?).filter(|v| *v > 0.0).map(Some).ok_or_else(bad)?,
        None => None,
    };
    if lo > hi {
        return Err(format!("`{}`: LO must not exceed HI", excerpt(s, 80)));
    }
    Ok(Range {
        name: parts[0].trim().to_string(),
        lo,
        hi,
        step,
    })
}

fn parse_assign(s: &str) -> Result<(String, String), String> {
    s.split_once('=')
        .map(|(a, b)| (a.trim().to_string(), b.trim().to_string()))
        .ok_or_else(|| {
            format!(
                "`{}`: expected NAME=VALUE (or NAME=OTHER for --tie)",
                excerpt(s, 80)
            )
        })
}

/// A finite number (a contour level).
fn parse_finite(s: &str) -> Result<f64, String> {
    s.trim()
        .parse::<f64>()
        .ok()
        .filter(|v| v.is_finite())
        .ok_or_else(|| format!("`{}` is not a finite number", excerpt(s, 40)))
}

/// A force threshold in N: finite and ≥ 0.
fn parse_force(s: &str) -> Result<f64, String> {
    let v = parse_finite(s)?;
    if v >= 0.0 {
        Ok(v)
    } else {
        Err(format!(
            "threshold {} N is out of range; allowed: a force ≥ 0 N",
            Num(v)
        ))
    }
}

/// A ceiling of designs: at least 1.
fn parse_ceiling(s: &str) -> Result<u64, String> {
    s.trim()
        .replace('_', "")
        .parse::<u64>()
        .ok()
        .filter(|v| *v >= 1)
        .ok_or_else(|| format!("`{}` is not a whole number ≥ 1", excerpt(s, 40)))
}

/// Refuses work beyond `max` designs before it starts, with the size it would take.
fn within_ceiling(what: &str, designs: f64, detail: &str, max: u64) -> Result<()> {
    if designs.is_finite() && designs <= max as f64 {
        return Ok(());
    }
    bail!(
        "{what} would evaluate {} designs ({detail}); the ceiling is {max} designs (give --max-designs N to raise it, or coarser steps)",
        if designs < 1e15 {
            format!("{designs:.0}")
        } else {
            Num(designs).to_string()
        }
    )
}

/// Options for varying a design.
#[derive(Args, Debug, Clone)]
pub struct DesignOpts {
    /// Fix a parameter: `NAME=VALUE` (shoulder: e1..e4, theta, phi in °; R, r, h in m;
    /// wrist: ra, rb, h, hb in m; planar: the `_m` lengths in m, tilt_deg in °). Repeatable.
    /// Applied before the grid values.
    #[arg(long, value_parser = parse_assign)]
    set: Vec<(String, String)>,
    /// Tie a parameter to another after each change: `e3=e4` (configuration I). Repeatable.
    #[arg(long, value_parser = parse_assign)]
    tie: Vec<(String, String)>,
}

impl DesignOpts {
    /// Checks the names before any work and returns the ties: every `--set` and `--tie` name
    /// is a parameter of the design; none is set or tied twice; nothing is tied to itself;
    /// and no parameter that is varied (`varied`: the flag and the name) is also fixed or
    /// tied, since the fixed value or the tie would silently overwrite the varied one.
    fn check(&self, base: &Design, varied: &[(&str, &str)]) -> Result<Vec<Tie>> {
        let mut seen: Vec<(&str, String)> = Vec::new();
        for (k, _) in &self.set {
            base.param(k).with_context(|| format!("--set {k}"))?;
            if let Some((flag, _)) = seen.iter().find(|(_, n)| n == k) {
                bail!("`{k}` is given twice ({flag} and --set); give each parameter once");
            }
            seen.push(("--set", k.clone()));
        }
        let mut ties = Vec::with_capacity(self.tie.len());
        for (a, b) in &self.tie {
            let to = base.param(a).with_context(|| format!("--tie {a}={b}"))?;
            let from = base.param(b).with_context(|| format!("--tie {a}={b}"))?;
            if a == b {
                bail!("--tie {a}={b} ties `{a}` to itself");
            }
            if let Some((flag, _)) = seen.iter().find(|(_, n)| n == a) {
                bail!(
                    "`{a}` is given twice ({flag} and --tie {a}={b}); the tie would overwrite it"
                );
            }
            seen.push(("--tie", a.clone()));
            ties.push(Tie { to, from });
        }
        for (flag, name) in varied {
            if let Some((other, _)) = seen.iter().find(|(_, n)| n.as_str() == *name) {
                bail!(
                    "`{name}` is varied by {flag} and also fixed by {other}; the fixed value would overwrite the varied one"
                );
            }
        }
        Ok(ties)
    }

    /// Applies the `--set` values to `base`, each checked against its parameter's range.
    fn apply(&self, base: &mut Design) -> Result<()> {
        for (k, v) in &self.set {
            let x: f64 = v
                .parse()
                .ok()
                .filter(|x: &f64| x.is_finite())
                .with_context(|| format!("--set {k}={}: not a finite number", excerpt(v, 40)))?;
            let param = base
                .param(k)
                .with_context(|| format!("--set {k}={}", Num(x)))?;
            let (lo, hi) = param.range();
            if !(x >= lo && x <= hi) {
                bail!(
                    "--set {k}={}: {k} is out of range; allowed: [{lo}, {hi}] {}",
                    Num(x),
                    param.unit()
                );
            }
            base.set(param, x)
                .with_context(|| format!("--set {k}={}", Num(x)))?;
        }
        Ok(())
    }
}

/// What an atlas or an optimisation evaluates.
#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub enum QuantityArg {
    /// Shoulder: ratio (0..1) of the main workspace inside the static workspace (figs 8, 9).
    Coverage,
    /// Shoulder: MFI (N per N of gravity); NaN unless the whole main workspace is static.
    Mfi,
    /// Shoulder: AFI (N per N of gravity); NaN unless the whole main workspace is static.
    Afi,
    /// Shoulder: the minimum MFI over the `--inner` (e1, e4) designs with full coverage
    /// (figs 11, 13); 0 when none has full coverage, as in the paper.
    MinMfi,
    /// Shoulder: the mean AFI over the `--inner` designs with full coverage (figs 10, 12);
    /// 0 when none.
    MeanAfi,
    /// Wrist: GAPTI (eq 21), dimensionless.
    Gapti,
    /// Planar: area share (0..1) of the workspace with i_F ≥ `--threshold` N.
    IfShare,
    /// Planar: area-weighted mean i_F over the workspace (N).
    IfMean,
    /// Planar: smallest i_F over the workspace (N).
    IfMin,
    /// Planar: area share (0..1) of the workspace that is wrench-feasible for the load plus
    /// every `--wrench` (f_min ≤ f ≤ f_max).
    WrenchCoverage,
}

impl From<QuantityArg> for Quantity {
    fn from(q: QuantityArg) -> Self {
        match q {
            QuantityArg::Coverage => Quantity::Coverage,
            QuantityArg::Mfi => Quantity::Mfi,
            QuantityArg::Afi => Quantity::Afi,
            QuantityArg::MinMfi => Quantity::MinMfi,
            QuantityArg::MeanAfi => Quantity::MeanAfi,
            QuantityArg::Gapti => Quantity::Gapti,
            QuantityArg::IfShare => Quantity::IfShare,
            QuantityArg::IfMean => Quantity::IfMean,
            QuantityArg::IfMin => Quantity::IfMin,
            QuantityArg::WrenchCoverage => Quantity::WrenchCoverage,
        }
    }
}

/// Options of the planar quantities.
#[derive(Args, Debug, Clone)]
pub struct PlanarOpts {
    /// if-share: the i_F threshold (N).
    #[arg(long, value_parser = parse_force)]
    threshold: Option<f64>,
    /// wrench-coverage: an extra wrench `fx,fy` (N) the cables must exert on top of holding
    /// the load; repeat for the vertices of a required wrench set. Without it, the load alone.
    #[arg(long, short = 'w', allow_hyphen_values = true)]
    wrench: Vec<String>,
}

/// The error of a design computation, in the command line's words where it names an option.
fn flagged(e: DesignError) -> anyhow::Error {
    match e {
        DesignError::MissingThreshold(_) => {
            anyhow::anyhow!("-q if-share needs --threshold N (in N)")
        }
        DesignError::Threshold(t) => anyhow::anyhow!(
            "--threshold {} is out of range; allowed: a force ≥ 0 N",
            Num(t)
        ),
        DesignError::PlanarOptions => {
            anyhow::anyhow!("--threshold and --wrench apply to the planar quantities only")
        }
        e => e.into(),
    }
}

/// The evaluator of `quantity` for the designs of `d`, over the workspace sampling that `c`
/// asks for.
fn evaluator(d: &Device, c: &Common, quantity: Quantity, po: &PlanarOpts) -> Result<Evaluator> {
    let grid = grid_of(d, c)?;
    Evaluator::check(d, quantity, po.threshold, !po.wrench.is_empty()).map_err(flagged)?;
    let wrenches: Vec<[f64; 2]> = if quantity.planar() {
        po.wrench
            .iter()
            .map(|w| match d.model.parse_wrench(w)?.as_slice() {
                [fx, fy] => Ok([*fx, *fy]),
                v => bail!(
                    "--wrench {}: {} values; a planar wrench is fx,fy (N)",
                    excerpt(w, 40),
                    v.len()
                ),
            })
            .collect::<Result<_>>()?
    } else {
        Vec::new()
    };
    let options = QuantityOptions {
        threshold: po.threshold,
        wrenches,
    };
    Evaluator::new(d, grid, quantity, &options, WristReading::default()).map_err(flagged)
}

// ---------------------------------------------------------------------------------------
// cdpr atlas
// ---------------------------------------------------------------------------------------

/// Arguments of `cdpr atlas`.
#[derive(Args, Debug)]
pub struct AtlasArgs {
    #[command(flatten)]
    common: Common,
    /// What to map.
    #[arg(long, short = 'q', value_enum)]
    quantity: QuantityArg,
    /// First design parameter: `NAME:LO:HI:STEP` (angles in °, lengths in m), e.g.
    /// `e1:0:120:1`. Planar: Sophia-4 lower_m, upper_m, height_m, tilt_deg; Sophia-3
    /// upper_m, upper_y_m, guide_y_m, travel_m, tilt_deg (docs/DESIGNER.md).
    #[arg(long, short = 'x', value_parser = parse_range)]
    x: Range,
    /// Second design parameter (omit for a 1-D atlas), e.g. `e4:0:180:1`.
    #[arg(long, short = 'y', value_parser = parse_range)]
    y: Option<Range>,
    /// For min-mfi / mean-afi: the inner design range scanned at each atlas cell,
    /// `NAME:LO:HI:STEP`; repeatable (e.g. `--inner e1:100:120:5 --inner e4:20:120:5`).
    #[arg(long, value_parser = parse_range)]
    inner: Vec<Range>,
    #[command(flatten)]
    design: DesignOpts,
    /// Contour levels drawn on the map (e.g. `--contour 0.999` for full coverage).
    #[arg(long, allow_hyphen_values = true, value_parser = parse_finite)]
    contour: Vec<f64>,
    #[command(flatten)]
    planar: PlanarOpts,
    /// Refuse to start an atlas of more designs than this (cells, times the `--inner`
    /// designs of each cell).
    #[arg(long, default_value_t = MAX_DESIGNS, value_parser = parse_ceiling)]
    max_designs: u64,
}

/// Ctrl-C during an atlas: the first press stops starting new cells; a second press quits
/// at once while cells are still being evaluated (nothing has been written then) and is
/// ignored once the outputs are being written, so that they are complete.
struct Cancel {
    /// Raised by the first Ctrl-C.
    cancel: Arc<AtomicBool>,
    /// Raised when the outputs are being written.
    writing: Arc<AtomicBool>,
}

fn cancel_flag() -> Cancel {
    let flag = Arc::new(AtomicBool::new(false));
    let writing = Arc::new(AtomicBool::new(false));
    let (f, w) = (Arc::clone(&flag), Arc::clone(&writing));
    // A second handler cannot be installed in the same process; that only happens in tests.
    let _ = ctrlc::set_handler(move || {
        if w.load(Ordering::SeqCst) {
            let _ = writeln!(
                std::io::stderr(),
                "\nwriting the outputs: Ctrl-C is ignored until they are complete"
            );
            return;
        }
        if f.swap(true, Ordering::SeqCst) {
            std::process::exit(130);
        }
        let _ = writeln!(
            std::io::stderr(),
            "\ncancelling: finishing the cells in progress, then writing what is done (Ctrl-C again to quit now, writing nothing)"
        );
    });
    Cancel {
        cancel: flag,
        writing,
    }
}

/// `cdpr atlas`.
pub fn atlas(a: &AtlasArgs) -> Result<()> {
    let d = load_device(&a.common.device)?;
    let mut base = design_of(&d)?;
    a.design.apply(&mut base)?;
    let quantity = Quantity::from(a.quantity);
    let ev = evaluator(&d, &a.common, quantity, &a.planar)?;
    let qlabel = ev.label();
    let x = sweep_of(&base, "--x", &a.x)?;
    let y = match &a.y {
        Some(y) => {
            let s = sweep_of(&base, "--y", y)?;
            if y.name == a.x.name {
                bail!(
                    "-x and -y both vary `{}`; give two different parameters (or omit -y for a 1-D atlas)",
                    y.name
                );
            }
            Some(s)
        }
        None => None,
    };
    if !a.inner.is_empty() && !quantity.uses_inner() {
        bail!(
            "--inner applies to -q min-mfi and mean-afi only, not {:?}",
            quantity
        );
    }
    let mut varied: Vec<(&str, &str)> = vec![("-x", a.x.name.as_str())];
    if let Some(y) = &a.y {
        varied.push(("-y", y.name.as_str()));
    }
    let mut inner_designs = 1.0f64;
    let mut inner = Vec::with_capacity(a.inner.len());
    for r in &a.inner {
        inner.push(sweep_of(&base, "--inner", r)?);
        let Some(step) = r.step else {
            bail!("--inner {}: give a STEP (NAME:LO:HI:STEP)", r.name);
        };
        if let Some((flag, _)) = varied.iter().find(|(_, n)| *n == r.name) {
            bail!(
                "`{}` is varied by {flag} and by --inner; give each parameter once",
                r.name
            );
        }
        varied.push(("--inner", r.name.as_str()));
        inner_designs *= Axis::stepped_len(r.lo, r.hi, step);
    }
    let ties = a.design.check(&base, &varied)?;
    let ev = ev.with_inner(inner).with_ties(ties);
    let need_step = |r: &Range| {
        r.step
            .ok_or_else(|| anyhow::anyhow!("--x/--y {}: give a STEP (NAME:LO:HI:STEP)", r.name))
    };
    // The size is known before anything is allocated: refuse what cannot fit.
    let nx = Axis::stepped_len(a.x.lo, a.x.hi, need_step(&a.x)?);
    let ny = match &a.y {
        Some(y) => Axis::stepped_len(y.lo, y.hi, need_step(y)?),
        None => 1.0,
    };
    let cells = nx * ny;
    within_ceiling(
        "the atlas",
        cells * inner_designs,
        &format!(
            "{} × {} cells{}, at least {} of cell data",
            Num(nx),
            Num(ny),
            if a.inner.is_empty() {
                String::new()
            } else {
                format!(" × {} inner designs each", Num(inner_designs))
            },
            cdpr_device::input::bytes((cells * 48.0).min(u64::MAX as f64) as u64)
        ),
        a.max_designs,
    )?;
    let xs = Axis::stepped(
        format!("{} ({})", a.x.name, x.param.unit()),
        a.x.lo,
        a.x.hi,
        need_step(&a.x)?,
    );
    let ys = match (&a.y, &y) {
        (Some(r), Some(s)) => Some((
            s.param,
            Axis::stepped(
                format!("{} ({})", r.name, s.param.unit()),
                r.lo,
                r.hi,
                need_step(r)?,
            ),
        )),
        _ => None,
    };
    let cells = xs.values.len() * ys.as_ref().map_or(1, |(_, a)| a.values.len());
    let bar = indicatif::ProgressBar::new(cells as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:40} {pos}/{len} designs  {elapsed} (eta {eta})",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let cancel = cancel_flag();
    let progress = |n: usize| bar.set_position(n as u64);
    let started = std::time::Instant::now();
    let result = design::atlas(
        &ev,
        &base,
        x.param,
        xs,
        ys,
        RunOptions {
            cancel: Some(&cancel.cancel),
            progress: Some(&progress),
        },
    );
    bar.finish_and_clear();
    cancel.writing.store(true, Ordering::SeqCst);
    let secs = started.elapsed().as_secs_f64();
    outln!(
        "{} designs of {} evaluated in {secs:.2} s ({}); {} samples per design",
        result.done(),
        cells,
        match result.status {
            Status::Complete => "complete",
            Status::Cancelled => "cancelled: the finished cells are kept",
        },
        a.common.samples * a.common.samples
    );
    let fin: Vec<f64> = result
        .values
        .iter()
        .flatten()
        .copied()
        .filter(|v| v.is_finite())
        .collect();
    if let (Some(lo), Some(hi)) = (
        fin.iter().copied().reduce(f64::min),
        fin.iter().copied().reduce(f64::max),
    ) {
        outln!("{qlabel}: min {lo:.4}, max {hi:.4}");
    }
    if quantity == Quantity::Coverage {
        let full = result
            .values
            .iter()
            .flatten()
            .filter(|v| **v >= 1.0 - 1e-9)
            .count();
        outln!("designs with full coverage: {full}");
    }
    let label = base.label();
    let fixed: String = a
        .design
        .set
        .iter()
        .map(|(k, v)| format!("{k}={v}"))
        .chain(a.design.tie.iter().map(|(k, v)| format!("{k}={v}")))
        .collect::<Vec<_>>()
        .join(" ");
    let (na, nb) = (result.x.values.len(), result.y.values.len());
    let mut points = Vec::with_capacity(cells);
    for x in &result.x.values {
        for y in &result.y.values {
            points.push([*x, *y]);
        }
    }
    let h = Heatmap {
        title: format!(
            "{}: {}{}",
            d.name,
            qlabel,
            if fixed.is_empty() {
                String::new()
            } else {
                format!(" ({fixed})")
            }
        ),
        x_label: result.x.name.clone(),
        y_label: result.y.name.clone(),
        value_label: qlabel.clone(),
        na,
        nb: nb.max(1),
        periodic_b: false,
        points,
        values: result.values.clone(),
        contours: a.contour.clone(),
        range: None,
    };
    let summary = json!({"device": d.name, "quantity": qlabel, "status": result.status,
        "base_design": label, "seconds": secs, "samples_per_design": a.common.samples * a.common.samples, "atlas": result});
    if nb < 2 {
        // 1-D atlas: a line chart.
        if let Some(dir) = &a.common.out {
            let lc = LineChart {
                title: h.title.clone(),
                x_label: h.x_label.clone(),
                y_label: h.value_label.clone(),
                points: h
                    .points
                    .iter()
                    .zip(h.values.iter())
                    .map(|(p, v)| [p[0], v.unwrap_or(f64::NAN)])
                    .collect(),
            };
            for f in lc.write(&dir.join("atlas"))? {
                outln!("wrote {}", shown(&f));
            }
            let sum = dir.join("atlas-summary.json");
            write_file(&sum, serde_json::to_string_pretty(&summary)?.as_bytes())?;
            outln!("wrote {}", shown(&sum));
        }
        return Ok(());
    }
    write_plot(&a.common.out, "atlas", &h, &summary)
}

// ---------------------------------------------------------------------------------------
// cdpr optimize
// ---------------------------------------------------------------------------------------

/// Optimisation method.
#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub enum MethodArg {
    /// Exhaustive grid (`--steps` values per parameter).
    Grid,
    /// Genetic algorithm (seeded, reproducible).
    Ga,
    /// Nelder–Mead from the device's current design.
    NelderMead,
    /// GA, then Nelder–Mead from the GA's best design.
    GaNm,
}

/// Arguments of `cdpr optimize`.
#[derive(Args, Debug)]
pub struct OptimizeArgs {
    #[command(flatten)]
    common: Common,
    /// What to optimise: gapti (wrist, maximised) or mfi (shoulder, minimised among
    /// designs whose static workspace covers the main workspace).
    #[arg(long, short = 'q', value_enum)]
    quantity: QuantityArg,
    /// A free parameter with its bounds, `NAME:LO:HI` (angles in °, lengths in m);
    /// repeatable. Wrist default: Sanjuan's Table 1 bounds (ra 0.022..0.042, rb 0.019..0.040,
    /// h 0.050..0.120, hb 0.013..0.022 m).
    #[arg(long, short = 'p', value_parser = parse_range)]
    param: Vec<Range>,
    /// Method.
    #[arg(long, short = 'm', value_enum, default_value_t = MethodArg::Ga)]
    method: MethodArg,
    /// GA (ga, ga-nm): random seed [default: 1].
    #[arg(long)]
    seed: Option<u64>,
    /// GA (ga, ga-nm): population [default: 40].
    #[arg(long)]
    population: Option<usize>,
    /// GA (ga, ga-nm): generations [default: 100].
    #[arg(long)]
    generations: Option<usize>,
    /// Grid search (grid): values per parameter [default: 11].
    #[arg(long)]
    steps: Option<usize>,
    /// Nelder–Mead (nelder-mead, ga-nm): largest number of evaluations [default: 400].
    #[arg(long)]
    max_evals: Option<usize>,
    /// Refuse to start an optimisation of more designs than this (grid: the product of
    /// the steps; GA: population × (generations + 1); Nelder–Mead: --max-evals).
    #[arg(long, default_value_t = MAX_DESIGNS, value_parser = parse_ceiling)]
    max_designs: u64,
    /// Print the result as JSON.
    #[arg(long)]
    json: bool,
    #[command(flatten)]
    design: DesignOpts,
    #[command(flatten)]
    planar: PlanarOpts,
}

impl From<MethodArg> for Method {
    fn from(m: MethodArg) -> Self {
        match m {
            MethodArg::Grid => Method::Grid,
            MethodArg::Ga => Method::Ga,
            MethodArg::NelderMead => Method::NelderMead,
            MethodArg::GaNm => Method::GaNm,
        }
    }
}

/// `cdpr optimize`.
pub fn optimize(a: &OptimizeArgs) -> Result<()> {
    let d = load_device(&a.common.device)?;
    let mut base = design_of(&d)?;
    a.design.apply(&mut base)?;
    let params: Vec<Range> = if a.param.is_empty() {
        match base {
            Design::Wrist(_) => WristParam::TABLE_1
                .iter()
                .map(|(p, lo, hi)| Range {
                    name: p.name().to_string(),
                    lo: *lo,
                    hi: *hi,
                    step: None,
                })
                .collect(),
            Design::Shao(_) | Design::Planar(_) => bail!(
                "give the free parameters with --param NAME:LO:HI; allowed: {}",
                base.allowed()
            ),
        }
    } else {
        a.param.clone()
    };
    let mut varied: Vec<(&str, &str)> = Vec::new();
    let mut free = Vec::with_capacity(params.len());
    for p in &params {
        let s = sweep_of(&base, "--param", p)?;
        if p.step.is_some() {
            bail!(
                "--param {}: optimize takes NAME:LO:HI (no STEP); for a grid search give -m grid --steps N",
                p.name
            );
        }
        if varied.iter().any(|(_, n)| *n == p.name) {
            bail!(
                "--param {} is given twice; give each parameter once",
                p.name
            );
        }
        varied.push(("--param", p.name.as_str()));
        free.push(FreeParam {
            param: s.param,
            lo: s.lo,
            hi: s.hi,
        });
    }
    let ties = a.design.check(&base, &varied)?;
    // An option of another method would be silently ignored: an error instead.
    let method = clap::ValueEnum::to_possible_value(&a.method)
        .map_or_else(|| format!("{:?}", a.method), |v| v.get_name().to_string());
    let ga = [MethodArg::Ga, MethodArg::GaNm];
    let nm = [MethodArg::NelderMead, MethodArg::GaNm];
    for (flag, given, methods) in [
        ("--seed", a.seed.is_some(), &ga[..]),
        ("--population", a.population.is_some(), &ga[..]),
        ("--generations", a.generations.is_some(), &ga[..]),
        ("--steps", a.steps.is_some(), &[MethodArg::Grid][..]),
        ("--max-evals", a.max_evals.is_some(), &nm[..]),
    ] {
        if given && !methods.contains(&a.method) {
            let names: Vec<String> = methods
                .iter()
                .filter_map(clap::ValueEnum::to_possible_value)
                .map(|v| v.get_name().to_string())
                .collect();
            bail!(
                "{flag} does not apply to -m {method}; it is for -m {}",
                names.join(" or -m ")
            );
        }
    }
    let defaults = OptimiseSettings::default();
    let settings = OptimiseSettings {
        seed: a.seed.unwrap_or(defaults.seed),
        population: a.population.unwrap_or(defaults.population),
        generations: a.generations.unwrap_or(defaults.generations),
        steps: a.steps.unwrap_or(defaults.steps),
        max_evals: a.max_evals.unwrap_or(defaults.max_evals),
    };
    let OptimiseSettings {
        seed,
        population,
        generations,
        steps,
        max_evals,
    } = settings;
    // The size is known before anything runs: refuse what cannot fit.
    let detail = match a.method {
        MethodArg::Grid => format!("{} steps over {} parameter(s)", steps, params.len()),
        MethodArg::Ga => format!(
            "population {} × {} generations",
            population,
            generations + 1
        ),
        MethodArg::NelderMead => format!("--max-evals {}", max_evals),
        MethodArg::GaNm => format!(
            "population {} × {} generations, then --max-evals {}",
            population,
            generations + 1,
            max_evals
        ),
    };
    let designs = Method::from(a.method).designs(&settings, params.len());
    within_ceiling("the optimisation", designs, &detail, a.max_designs)?;
    let quantity = Quantity::from(a.quantity);
    let ev = evaluator(&d, &a.common, quantity, &a.planar)?.with_ties(ties);
    let qlabel = ev.label();
    let started = std::time::Instant::now();
    let best = design::optimise(&ev, &base, &free, a.method.into(), &settings)?;
    let secs = started.elapsed().as_secs_f64();
    let value = best.value;
    let named: serde_json::Map<String, serde_json::Value> = params
        .iter()
        .zip(best.x.iter())
        .map(|(p, v)| (p.name.clone(), json!(v)))
        .collect();
    let summary = json!({"device": d.name, "quantity": qlabel, "method": format!("{:?}", a.method),
        "seed": seed, "value": num(value), "parameters": named, "evaluations": best.evaluations,
        "seconds": secs, "history": best.history.iter().map(|v| num(*v)).collect::<Vec<_>>()});
    if a.json {
        outln!("{summary}");
    } else {
        outln!(
            "device: {}; {:?} over {} parameter(s), {} evaluations in {secs:.2} s",
            d.name,
            a.method,
            params.len(),
            best.evaluations
        );
        outln!("best {qlabel} = {value:.6}");
        for (p, v) in free.iter().zip(best.x.iter()) {
            outln!("  {} = {v:.6} {}", p.param.name(), p.param.unit());
        }
    }
    if let Some(dir) = &a.common.out {
        crate::out::output_dir(dir)?;
        let sum = dir.join("optimize-summary.json");
        write_file(&sum, serde_json::to_string_pretty(&summary)?.as_bytes())?;
        outln!("wrote {}", shown(&sum));
        if !best.history.is_empty() {
            let lc = LineChart {
                title: format!(
                    "{}: GA best {} per generation (seed {}, population {})",
                    d.name, qlabel, seed, population
                ),
                x_label: "generation".into(),
                y_label: qlabel.clone(),
                points: best
                    .history
                    .iter()
                    .enumerate()
                    .map(|(i, v)| [i as f64, *v])
                    .collect(),
            };
            for f in lc.write(&dir.join("optimize-history"))? {
                outln!("wrote {}", shown(&f));
            }
        }
    }
    Ok(())
}
