//! `cdpr wall`: the Sophia paper's virtual-wall test (figs 6 to 8) on the simulated Sophia-4,
//! under three saturation policies, drawn as the paper draws it (cable tensions and the
//! exerted force against the handle's position): the default (`scale-assistance`: f_max in
//! the distribution, the assistance scaled only when no distribution within the bounds can
//! exert it), the paper's force scaling (`scale-all`: the distribution without f_max, the
//! whole tension vector scaled until its most loaded cable is at f_max; fig. 8) and the
//! paper's no-scaling baseline (`clamp`: the same distribution, each cable clamped at f_max;
//! fig. 7). One figure per policy, and one with the three overlaid.

use std::path::{Path, PathBuf};

use anyhow::{Result, anyhow};
use cdpr_controller::low::Saturation;
use cdpr_device::input::shown;
use cdpr_hil::rig::{WallTrace, wall_trace};
use plotters::coord::Shift;
use plotters::prelude::*;

use crate::out::{outln, write_file, write_with};

/// Draws tensions (top) and forces (bottom) against y for one run.
fn draw<DB: DrawingBackend>(t: &WallTrace, root: DrawingArea<DB, Shift>, f_max: f64) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("plot: {e:?}");
    root.fill(&WHITE).map_err(err)?;
    let title = match t.saturation {
        "scale-all" => "Sophia-4 wall test, the paper's force scaling (fig. 8)",
        "clamp" => "Sophia-4 wall test, each cable clamped at f_max (paper fig. 7)",
        _ => "Sophia-4 wall test, default saturation (scale-assistance)",
    };
    let (top, bottom) = root.split_vertically(330);
    let ys: Vec<f64> = t.samples.iter().map(|s| s.pos[1] * 1e3).collect();
    let (y0, y1) = ys.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |a, v| {
        (a.0.min(*v), a.1.max(*v))
    });
    let colours = [RED, BLUE, GREEN, MAGENTA];
    let mut c = ChartBuilder::on(&top)
        .caption(title, ("sans-serif", 18))
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(60)
        .build_cartesian_2d(y0..y1, 0.0..f_max * 1.1)
        .map_err(err)?;
    c.configure_mesh()
        .x_desc("handle y (mm); wall at 150 mm")
        .y_desc("cable tension (N)")
        .draw()
        .map_err(err)?;
    for (i, col) in colours.iter().enumerate() {
        c.draw_series(LineSeries::new(
            t.samples.iter().map(|s| (s.pos[1] * 1e3, s.tension[i])),
            col.stroke_width(2),
        ))
        .map_err(err)?
        .label(format!("f{}", i + 1))
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], col.stroke_width(2)));
    }
    c.configure_series_labels()
        .border_style(BLACK)
        .background_style(WHITE.mix(0.8))
        .draw()
        .map_err(err)?;
    let fmin = t
        .samples
        .iter()
        .flat_map(|s| [s.exerted[0], s.exerted[1], s.requested[1]])
        .fold(0.0, f64::min);
    let fmax = t
        .samples
        .iter()
        .flat_map(|s| [s.exerted[0], s.exerted[1]])
        .fold(0.0, f64::max);
    let mut c = ChartBuilder::on(&bottom)
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(60)
        .build_cartesian_2d(y0..y1, (fmin * 1.1 - 1.0)..(fmax * 1.1 + 5.0))
        .map_err(err)?;
    c.configure_mesh()
        .x_desc("handle y (mm)")
        .y_desc("force on the handle (N)")
        .draw()
        .map_err(err)?;
    type Pick = fn(&cdpr_hil::rig::WallSample) -> f64;
    let series: [(&str, RGBColor, Pick); 3] = [
        ("requested Fy", BLACK, |s| s.requested[1]),
        ("exerted Fy", BLUE, |s| s.exerted[1]),
        ("exerted Fx (unwanted)", RED, |s| s.exerted[0]),
    ];
    for (name, col, f) in series {
        c.draw_series(LineSeries::new(
            t.samples.iter().map(|s| (s.pos[1] * 1e3, f(s))),
            col.stroke_width(2),
        ))
        .map_err(err)?
        .label(name)
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], col.stroke_width(2)));
    }
    c.configure_series_labels()
        .border_style(BLACK)
        .background_style(WHITE.mix(0.8))
        .draw()
        .map_err(err)?;
    root.present().map_err(err)?;
    Ok(())
}

/// The three policies, in the order of the figures: the default, the paper's scaling and
/// the paper's no-scaling baseline, with their line styles in the overlaid figure.
const POLICIES: [(Saturation, &str); 3] = [
    (Saturation::ScaleAssistance, "default (scale-assistance)"),
    (Saturation::ScaleAll, "paper's scaling (scale-all)"),
    (Saturation::Clamp, "no scaling (clamp)"),
];

/// One series in `style` (0 solid, 1 long dashes, 2 short dashes).
fn series<DB: DrawingBackend, I>(
    c: &mut ChartContext<
        '_,
        DB,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
    points: I,
    colour: RGBColor,
    style: usize,
    label: Option<String>,
) -> Result<()>
where
    DB::ErrorType: 'static,
    I: Iterator<Item = (f64, f64)> + Clone,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("plot: {e:?}");
    let stroke = colour.stroke_width(2);
    let anno = match style {
        0 => c
            .draw_series(LineSeries::new(points, stroke))
            .map_err(err)?,
        1 => c
            .draw_series(DashedLineSeries::new(points, 10, 6, stroke))
            .map_err(err)?,
        _ => c
            .draw_series(DashedLineSeries::new(points, 3, 4, stroke))
            .map_err(err)?,
    };
    if let Some(l) = label {
        anno.label(l).legend(move |(x, y)| {
            PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(2))
        });
    }
    Ok(())
}

/// The three policies overlaid: tensions (top, the paper's figs 7–8 upper plots) and the
/// exerted force (bottom), colour by cable or component, line style by policy.
fn draw_compare<DB: DrawingBackend>(
    traces: &[WallTrace],
    root: DrawingArea<DB, Shift>,
    f_max: f64,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("plot: {e:?}");
    root.fill(&WHITE).map_err(err)?;
    let (top, bottom) = root.split_vertically(400);
    let (y0, y1) = traces
        .iter()
        .flat_map(|t| t.samples.iter().map(|s| s.pos[1] * 1e3))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |a, v| {
            (a.0.min(v), a.1.max(v))
        });
    let colours = [RED, BLUE, GREEN, MAGENTA];
    let mut c = ChartBuilder::on(&top)
        .caption(
            "Sophia-4 wall test (paper figs 7-8): solid default, long dashes the paper's scaling, short dashes no scaling",
            ("sans-serif", 15),
        )
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(60)
        .build_cartesian_2d(y0..y1, 0.0..f_max * 1.1)
        .map_err(err)?;
    c.configure_mesh()
        .x_desc("handle y (mm); wall at 150 mm")
        .y_desc("cable tension (N)")
        .draw()
        .map_err(err)?;
    for (k, t) in traces.iter().enumerate() {
        for (i, col) in colours.iter().enumerate() {
            let pts: Vec<(f64, f64)> = t
                .samples
                .iter()
                .map(|s| (s.pos[1] * 1e3, s.tension[i]))
                .collect();
            let label = (k == 0).then(|| format!("f{}", i + 1));
            series(&mut c, pts.into_iter(), *col, k, label)?;
        }
    }
    c.configure_series_labels()
        .border_style(BLACK)
        .background_style(WHITE.mix(0.8))
        .position(SeriesLabelPosition::UpperLeft)
        .draw()
        .map_err(err)?;
    let (fmin, fmax) = traces
        .iter()
        .flat_map(|t| {
            t.samples
                .iter()
                .flat_map(|s| [s.exerted[0], s.exerted[1], s.requested[1]])
        })
        .fold((0.0f64, 0.0f64), |a, v| (a.0.min(v), a.1.max(v)));
    let mut c = ChartBuilder::on(&bottom)
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(60)
        .build_cartesian_2d(y0..y1, (fmin * 1.1 - 1.0)..(fmax * 1.1 + 5.0))
        .map_err(err)?;
    c.configure_mesh()
        .x_desc("handle y (mm)")
        .y_desc("force on the handle (N)")
        .draw()
        .map_err(err)?;
    for (k, t) in traces.iter().enumerate() {
        let name = POLICIES.get(k).map_or("", |p| p.1);
        let pts = |f: fn(&cdpr_hil::rig::WallSample) -> f64| -> Vec<(f64, f64)> {
            t.samples.iter().map(|s| (s.pos[1] * 1e3, f(s))).collect()
        };
        series(
            &mut c,
            pts(|s| s.exerted[1]).into_iter(),
            BLUE,
            k,
            Some(format!("exerted Fy, {name}")),
        )?;
        series(
            &mut c,
            pts(|s| s.exerted[0]).into_iter(),
            RED,
            k,
            Some(format!("exerted Fx (unwanted), {name}")),
        )?;
        if k == 0 {
            series(
                &mut c,
                pts(|s| s.requested[1]).into_iter(),
                BLACK,
                0,
                Some("requested Fy".into()),
            )?;
        }
    }
    c.configure_series_labels()
        .border_style(BLACK)
        .background_style(WHITE.mix(0.8))
        .position(SeriesLabelPosition::LowerLeft)
        .draw()
        .map_err(err)?;
    root.present().map_err(err)?;
    Ok(())
}

/// Runs the three policies, prints their figures and writes
/// `<out>/wall_{scale-assistance,scale-all,clamp}.{csv,json,png,svg}` and
/// `<out>/wall_compare.{png,svg}`.
pub fn run(scenario: &str, out: &Path) -> Result<()> {
    let path = crate::session::resolve_scenario(scenario)?;
    let s = cdpr_device::scenario::Scenario::load(&path)?;
    crate::out::output_dir(out)?;
    crate::plot::register_font()?;
    let mut written: Vec<PathBuf> = Vec::new();
    let f_max = s.device.tension.f_max;
    let mut traces = Vec::new();
    for (policy, name) in POLICIES {
        let t = wall_trace(&s, policy).map_err(|e| anyhow!(e))?;
        outln!(
            "{name:<28}: saturation from y = {}; {} periods with a cable at f_max; worst direction error {:.3}°; largest unwanted |Fx| {:.2} N; smallest tension {:.2} N",
            t.saturation_starts_y
                .map_or("never".to_string(), |y| format!("{:.1} mm", y * 1e3)),
            t.saturated_periods,
            t.worst_direction_error_deg,
            t.max_unwanted_fx,
            t.min_commanded
        );
        let base = out.join(format!("wall_{}", t.saturation));
        write_file(&base.with_extension("csv"), t.csv().as_bytes())?;
        write_file(
            &base.with_extension("json"),
            serde_json::to_string(&t)?.as_bytes(),
        )?;
        let png = base.with_extension("png");
        write_with(&png, |tmp| {
            draw(
                &t,
                BitMapBackend::new(tmp, (900, 700)).into_drawing_area(),
                f_max,
            )
        })?;
        let svg = base.with_extension("svg");
        write_with(&svg, |tmp| {
            draw(
                &t,
                SVGBackend::new(tmp, (900, 700)).into_drawing_area(),
                f_max,
            )
        })?;
        written.extend([
            base.with_extension("csv"),
            base.with_extension("json"),
            png,
            svg,
        ]);
        traces.push(t);
    }
    let base = out.join("wall_compare");
    let png = base.with_extension("png");
    write_with(&png, |tmp| {
        draw_compare(
            &traces,
            BitMapBackend::new(tmp, (1000, 850)).into_drawing_area(),
            f_max,
        )
    })?;
    let svg = base.with_extension("svg");
    write_with(&svg, |tmp| {
        draw_compare(
            &traces,
            SVGBackend::new(tmp, (1000, 850)).into_drawing_area(),
            f_max,
        )
    })?;
    written.extend([png, svg]);
    for w in written {
        outln!("wrote {}", shown(&w));
    }
    Ok(())
}
