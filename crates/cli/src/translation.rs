//! `cdpr workspace` for the general families (point mass, planar body, spatial body): the
//! wrench-feasible (and, with `--closure`, wrench-closure) workspace over a translation
//! grid of the device's workspace box at a fixed orientation, the capacity margin
//! (`--margin`) and the share of an orientation set that is feasible at each position
//! (`--orientations K`), with heat-map slices.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::{Result, bail};
use cdpr_device::device::{Device, Family, General, Workspace};
use cdpr_device::input::{Num, escape, excerpt, shown};
use cdpr_tension::translation::{
    CLOSURE_F_MIN, GridOptions, GridPoint, TranslationGrid, orientation_set, translation_workspace,
};
use serde_json::json;

use crate::out::{outln, write_file};
use crate::plot::Heatmap;

/// Most grid nodes per axis: a 3-axis grid (point mass, spatial body) and a 2-axis grid
/// (planar body).
pub const MAX_GRID_3: usize = 150;
/// See [`MAX_GRID_3`].
pub const MAX_GRID_2: usize = 1000;
/// Default nodes per axis (3-axis grid; 2-axis grid).
pub const DEFAULT_GRID: (usize, usize) = (21, 51);
/// Most orientations of `--orientations`.
pub const MAX_ORIENTATIONS: usize = 100;
/// Largest magnitude of an angle of `--orientation` (°).
pub const MAX_ANGLE_DEG: f64 = 180.0;
/// Poses to test (positions × orientations) above which a progress bar is shown.
const BAR_FROM: usize = 200_000;

/// What `cdpr workspace` asks of a general device.
pub struct Request<'a> {
    pub grid: Option<usize>,
    pub orientation: Option<&'a str>,
    pub orientations: Option<usize>,
    pub closure: bool,
    pub margin: bool,
    pub slices: Option<usize>,
    pub json: bool,
    pub out: Option<&'a Path>,
}

/// The pose indices of the translation axes and of the orientation coordinates.
fn layout(g: &General) -> (&'static [usize], &'static [usize]) {
    match g.family() {
        Family::PointMass => (&[0, 1, 2], &[]),
        Family::PlanarBody => (&[0, 1], &[2]),
        Family::SpatialBody => (&[0, 1, 2], &[3, 4, 5]),
    }
}

const AXIS_NAMES: [&str; 3] = ["x", "y", "z"];

fn parse_orientation(d: &Device, names: &[&str], s: &str) -> Result<Vec<f64>> {
    let spelled = names.join(",");
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != names.len() {
        bail!(
            "--orientation `{}`: {} value(s); a {} device takes {spelled} (°), {} number(s)",
            excerpt(s, 40),
            parts.len(),
            d.model.family(),
            names.len()
        );
    }
    let mut out = Vec::with_capacity(parts.len());
    for (p, name) in parts.iter().zip(names) {
        let Some(v) = p.parse::<f64>().ok().filter(|v| v.is_finite()) else {
            bail!(
                "--orientation `{}`: {name} = `{}` is not a finite number (degrees)",
                excerpt(s, 40),
                excerpt(p, 20)
            );
        };
        if v.abs() > MAX_ANGLE_DEG {
            bail!(
                "--orientation {name} = {}° is out of range; allowed: [-{MAX_ANGLE_DEG}, {MAX_ANGLE_DEG}]°",
                Num(v)
            );
        }
        out.push(v.to_radians());
    }
    Ok(out)
}

fn bool01(b: bool) -> u8 {
    u8::from(b)
}

/// `cdpr workspace` on a general device.
pub fn workspace(d: &Device, g: &General, r: &Request<'_>) -> Result<()> {
    let Workspace::PoseBox { lower, upper } = &d.workspace else {
        bail!("{}: a general device without a pose box", escape(&d.name));
    };
    let (axes, orient) = layout(g);
    let names: Vec<&str> = d.model.pose_coords().iter().map(|c| c.name).collect();
    let orient_names: Vec<&str> = orient
        .iter()
        .filter_map(|i| names.get(*i).copied())
        .collect();
    let (max, default) = if axes.len() == 3 {
        (MAX_GRID_3, DEFAULT_GRID.0)
    } else {
        (MAX_GRID_2, DEFAULT_GRID.1)
    };
    let n = r.grid.unwrap_or(default);
    if !(2..=max).contains(&n) {
        bail!(
            "--grid = {n} is out of range; allowed: 2..={max} nodes per axis for a {}-axis grid ({} device)",
            axes.len(),
            d.model.family()
        );
    }
    if orient.is_empty() && (r.orientation.is_some() || r.orientations.is_some()) {
        bail!(
            "--orientation and --orientations do not apply to a {} device (it has no orientation)",
            d.model.family()
        );
    }
    let mut base = d.workspace.centre();
    if let Some(s) = r.orientation {
        let o = parse_orientation(d, &orient_names, s)?;
        for (i, v) in orient.iter().zip(o) {
            base[*i] = v;
        }
    }
    let set = match r.orientations {
        None => Vec::new(),
        Some(k) if (1..=MAX_ORIENTATIONS).contains(&k) => {
            let lo: Vec<f64> = orient.iter().map(|i| lower[*i]).collect();
            let hi: Vec<f64> = orient.iter().map(|i| upper[*i]).collect();
            orientation_set(&lo, &hi, k)
                .into_iter()
                .map(|o| {
                    let mut q = base.clone();
                    for (i, v) in orient.iter().zip(o) {
                        q[*i] = v;
                    }
                    q
                })
                .collect()
        }
        Some(k) => bail!("--orientations = {k} is out of range; allowed: 1..={MAX_ORIENTATIONS}"),
    };
    let nz = if axes.len() == 3 { n } else { 1 };
    let slices = r.slices.unwrap_or(3.min(nz));
    if !(1..=nz).contains(&slices) {
        bail!("--slices = {slices} is out of range; allowed: 1..={nz} (the grid's z nodes)");
    }
    let grid = TranslationGrid {
        axes: axes.to_vec(),
        values: axes
            .iter()
            .map(|a| {
                (0..n)
                    .map(|i| cdpr_device::sampling::lin(lower[*a], upper[*a], n, i))
                    .collect()
            })
            .collect(),
        base: base.clone(),
    };
    let total = grid.len();
    let opts = GridOptions {
        closure: r.closure,
        margin: r.margin,
        orientations: set.clone(),
    };
    let (f_min, f_max) = (d.tension.f_min, d.tension.f_max);
    let poses = total.saturating_mul(1 + set.len());
    let bar = if poses > BAR_FROM {
        indicatif::ProgressBar::new(total as u64)
    } else {
        indicatif::ProgressBar::hidden()
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:40} {pos}/{len} positions  {elapsed} (eta {eta})",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let progress = |k: usize| bar.set_position(k as u64);
    let started = std::time::Instant::now();
    let result = translation_workspace(g, f_min, f_max, &grid, &opts, Some(&progress))?;
    let secs = started.elapsed().as_secs_f64();
    bar.finish_and_clear();
    let pts = &result.points;
    let feasible = pts.iter().filter(|p| p.feasible).count();
    let closure = pts.iter().filter(|p| p.closure == Some(true)).count();
    let margins: Vec<f64> = pts.iter().filter_map(|p| p.margin).collect();
    let m_min = margins.iter().copied().reduce(f64::min);
    let m_max = margins.iter().copied().reduce(f64::max);
    let shares: Vec<f64> = pts.iter().filter_map(|p| p.share).collect();
    let all_feasible = shares.iter().filter(|s| **s >= 1.0).count();
    let mean_share = if shares.is_empty() {
        None
    } else {
        Some(shares.iter().sum::<f64>() / shares.len() as f64)
    };
    let threads = rayon_threads();
    let deg = |v: &[f64]| v.iter().map(|x| x.to_degrees()).collect::<Vec<f64>>();
    let orientation_deg: Vec<f64> = orient.iter().map(|i| base[*i].to_degrees()).collect();
    let unit = if g.family() == Family::PointMass {
        "N"
    } else {
        "N and N·m (W's rows)"
    };
    let axis_json: Vec<serde_json::Value> = axes
        .iter()
        .enumerate()
        .map(|(k, a)| json!({"name": AXIS_NAMES[k], "unit": "m", "lo": lower[*a], "hi": upper[*a], "nodes": n}))
        .collect();
    let summary = json!({
        "device": d.name,
        "family": d.model.family(),
        "axes": axis_json,
        "positions": total,
        "orientation_deg": orientation_deg,
        "orientation_names": orient_names,
        "f_min": f_min, "f_max": f_max,
        "wrench_feasible": feasible,
        "wrench_feasible_share": feasible as f64 / total as f64,
        "wrench_closure": if r.closure { json!(closure) } else { serde_json::Value::Null },
        "closure_f_min": CLOSURE_F_MIN,
        "margin_min": m_min, "margin_max": m_max, "margin_unit": unit,
        "orientations": set.len(),
        "orientation_set_deg": set.iter().map(|q| deg(&orient.iter().map(|i| q[*i]).collect::<Vec<_>>())).collect::<Vec<_>>(),
        "all_orientations_feasible": if set.is_empty() { serde_json::Value::Null } else { json!(all_feasible) },
        "mean_orientation_share": mean_share,
        "solver_failures": result.solver_failures,
        "seconds": secs,
        "threads": threads,
    });
    let dims: Vec<String> = axes.iter().map(|_| n.to_string()).collect();
    if r.json {
        outln!("{summary}");
    } else {
        outln!("device: {} ({})", escape(&d.name), d.model.family());
        let ranges: Vec<String> = axes
            .iter()
            .enumerate()
            .map(|(k, a)| {
                format!(
                    "{} in [{}, {}] m",
                    AXIS_NAMES[k],
                    Num(lower[*a]),
                    Num(upper[*a])
                )
            })
            .collect();
        outln!(
            "grid: {} = {total} positions ({})",
            dims.join(" × "),
            ranges.join(", ")
        );
        if !orient.is_empty() {
            let o: Vec<String> = orient_names
                .iter()
                .zip(&orientation_deg)
                .map(|(k, v)| format!("{k} = {}°", Num(*v)))
                .collect();
            outln!("orientation: {}", o.join(", "));
        }
        outln!(
            "wrench-feasible (gravity held with {f_min} ≤ f ≤ {f_max} N): {feasible} / {total} ({:.2} %)",
            100.0 * feasible as f64 / total as f64
        );
        if r.closure {
            outln!(
                "wrench-closure (full-rank W, W f = 0 with f ≥ {CLOSURE_F_MIN} N): {closure} / {total} ({:.2} %)",
                100.0 * closure as f64 / total as f64
            );
        }
        if let (Some(lo), Some(hi)) = (m_min, m_max) {
            outln!("capacity margin of gravity: min {lo:.4}, max {hi:.4} ({unit})");
        }
        if let Some(mean) = mean_share {
            outln!(
                "orientation set of {} (centre, corners, Halton): all feasible at {all_feasible} / {total} positions; mean share {:.2} %",
                set.len(),
                100.0 * mean
            );
        }
        if result.solver_failures > 0 {
            outln!(
                "solver failures (counted infeasible): {}",
                result.solver_failures
            );
        }
        outln!(
            "time: {secs:.3} s for {} poses on {threads} thread(s)",
            poses
        );
    }
    if let Some(dir) = r.out {
        let files = write_outputs(
            dir,
            d,
            &grid,
            pts,
            &summary,
            &Slices {
                count: slices,
                nz,
                orient: &orient_names,
                orientation_deg: &orientation_deg,
                unit,
            },
            r,
        )?;
        if !r.json {
            for f in files {
                outln!("wrote {}", shown(&f));
            }
        }
    }
    Ok(())
}

fn rayon_threads() -> usize {
    cdpr_tension::translation::threads()
}

/// One heat map of a slice: file name, title, value label, values, colour range, contours.
type SliceMap = (
    String,
    String,
    String,
    Vec<Option<f64>>,
    Option<[f64; 2]>,
    Vec<f64>,
);

struct Slices<'a> {
    count: usize,
    nz: usize,
    orient: &'a [&'a str],
    orientation_deg: &'a [f64],
    unit: &'a str,
}

fn write_outputs(
    dir: &Path,
    d: &Device,
    grid: &TranslationGrid,
    pts: &[GridPoint],
    summary: &serde_json::Value,
    s: &Slices<'_>,
    r: &Request<'_>,
) -> Result<Vec<std::path::PathBuf>> {
    crate::out::output_dir(dir)?;
    let mut files = Vec::new();
    let three = grid.axes.len() == 3;
    let mut csv = String::with_capacity(pts.len() * 40);
    csv.push_str(if three { "x_m,y_m,z_m" } else { "x_m,y_m" });
    csv.push_str(",feasible");
    if r.closure {
        csv.push_str(",closure");
    }
    if r.margin {
        csv.push_str(",margin");
    }
    if r.orientations.is_some() {
        csv.push_str(",orientation_share");
    }
    csv.push('\n');
    for (i, p) in pts.iter().enumerate() {
        let idx = grid.indices(i);
        for (k, j) in idx.iter().enumerate() {
            if k > 0 {
                csv.push(',');
            }
            let v = grid.values[k][*j];
            let _ = write!(csv, "{v}");
        }
        let _ = write!(csv, ",{}", bool01(p.feasible));
        if r.closure {
            let _ = write!(csv, ",{}", bool01(p.closure == Some(true)));
        }
        if r.margin {
            match p.margin {
                Some(m) => {
                    let _ = write!(csv, ",{m}");
                }
                None => csv.push_str(",NaN"),
            }
        }
        if let Some(sh) = p.share {
            let _ = write!(csv, ",{sh}");
        }
        csv.push('\n');
    }
    let path = dir.join("workspace.csv");
    write_file(&path, csv.as_bytes())?;
    files.push(path);
    let path = dir.join("workspace-summary.json");
    write_file(&path, serde_json::to_string_pretty(summary)?.as_bytes())?;
    files.push(path);
    // Heat-map slices: z-slices at `count` heights (a planar body: the x-y plane).
    let (nx, ny) = (grid.values[0].len(), grid.values[1].len());
    let iz_of: Vec<usize> = if s.count == 1 || s.nz == 1 {
        vec![s.nz / 2]
    } else {
        let mut v: Vec<usize> = (0..s.count)
            .map(|k| ((k * (s.nz - 1)) as f64 / (s.count - 1) as f64).round() as usize)
            .collect();
        v.dedup();
        v
    };
    let orient: String = s
        .orient
        .iter()
        .zip(s.orientation_deg)
        .map(|(k, v)| format!("{k} = {}°", Num(*v)))
        .collect::<Vec<_>>()
        .join(", ");
    // The file's name is shorter than the device's name: titles fit the plot.
    let short = d.source.as_ref().and_then(|p| p.file_stem()).map_or_else(
        || d.name.clone(),
        |s| escape(&s.to_string_lossy()).into_owned(),
    );
    let points: Vec<[f64; 2]> = (0..nx)
        .flat_map(|ix| (0..ny).map(move |iy| (ix, iy)))
        .map(|(ix, iy)| [grid.values[0][ix], grid.values[1][iy]])
        .collect();
    for iz in iz_of {
        let at = |ix: usize, iy: usize| {
            if three {
                (ix * ny + iy) * s.nz + iz
            } else {
                ix * ny + iy
            }
        };
        let pick = |f: &dyn Fn(&GridPoint) -> Option<f64>| -> Vec<Option<f64>> {
            (0..nx)
                .flat_map(|ix| (0..ny).map(move |iy| (ix, iy)))
                .map(|(ix, iy)| pts.get(at(ix, iy)).and_then(f))
                .collect()
        };
        let (tag, where_) = if three {
            let z = grid.values[2][iz];
            (format!("-z{iz:03}"), format!("z = {z:.3} m"))
        } else {
            (String::new(), "x-y plane".to_string())
        };
        let label = |what: &str| {
            if orient.is_empty() {
                format!("{short}: {what}, {where_}")
            } else {
                format!("{short}: {what}, {where_}, {orient}")
            }
        };
        let mut maps: Vec<SliceMap> = vec![(
            format!("workspace-feasible{tag}"),
            label("wrench-feasible (1) or not (0)"),
            "wrench-feasible (0/1)".into(),
            pick(&|p| Some(f64::from(u8::from(p.feasible)))),
            Some([0.0, 1.0]),
            vec![0.5],
        )];
        if r.closure {
            maps.push((
                format!("workspace-closure{tag}"),
                label("wrench-closure (1) or not (0)"),
                "wrench-closure (0/1)".into(),
                pick(&|p| p.closure.map(|c| f64::from(u8::from(c)))),
                Some([0.0, 1.0]),
                vec![0.5],
            ));
        }
        if r.margin {
            maps.push((
                format!("workspace-margin{tag}"),
                label("capacity margin of gravity"),
                format!("capacity margin ({})", s.unit),
                pick(&|p| p.margin),
                None,
                vec![0.0],
            ));
        }
        if r.orientations.is_some() {
            maps.push((
                format!("workspace-orientations{tag}"),
                label("share of the orientation set that is wrench-feasible"),
                "feasible share of orientations (0..1)".into(),
                pick(&|p| p.share),
                Some([0.0, 1.0]),
                vec![],
            ));
        }
        for (name, title, value_label, values, range, contours) in maps {
            let h = Heatmap {
                title,
                x_label: "x (m)".into(),
                y_label: "y (m)".into(),
                value_label,
                na: nx,
                nb: ny,
                periodic_b: false,
                points: points.clone(),
                values,
                contours,
                range,
            };
            files.extend(h.write(&dir.join(name))?);
        }
    }
    Ok(files)
}
