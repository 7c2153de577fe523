//! `cdpr wall`: the Sophia paper's virtual-wall test (figs 6 to 8) on the simulated Sophia-4,
//! with and without force scaling, drawn as the paper draws it: cable tensions and the
//! exerted force against the handle's position.

use std::path::{Path, PathBuf};

use anyhow::{Result, anyhow};
use cdpr::rig::{WallTrace, wall_trace};
use plotters::coord::Shift;
use plotters::prelude::*;
use tension::input::shown;

use crate::out::{outln, write_file, write_with};

/// Draws tensions (top) and forces (bottom) against y for one run.
fn draw<DB: DrawingBackend>(t: &WallTrace, root: DrawingArea<DB, Shift>, f_max: f64) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("plot: {e:?}");
    root.fill(&WHITE).map_err(err)?;
    let title = if t.force_scaling {
        "Sophia-4 wall test with force scaling (paper fig. 8)"
    } else {
        "Sophia-4 wall test, each cable clamped at f_max (paper fig. 7)"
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
    type Pick = fn(&cdpr::rig::WallSample) -> f64;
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

/// Runs both cases, prints the figures and writes `<out>/wall_{scaled,clamped}.{csv,json,png,svg}`.
pub fn run(scenario: &str, out: &Path) -> Result<()> {
    let path = crate::session::resolve_scenario(scenario)?;
    let s = sim::Scenario::load(&path)?;
    crate::out::output_dir(out)?;
    crate::plot::register_font()?;
    let mut written: Vec<PathBuf> = Vec::new();
    for scaling in [true, false] {
        let t = wall_trace(&s, scaling).map_err(|e| anyhow!(e))?;
        outln!(
            "{}: {} periods with a cable at f_max; worst direction error {:.3}°; largest unwanted |Fx| {:.2} N",
            if scaling {
                "force scaling      "
            } else {
                "per-cable clamping "
            },
            t.saturated_periods,
            t.worst_direction_error_deg,
            t.max_unwanted_fx
        );
        let base = out.join(if scaling {
            "wall_scaled"
        } else {
            "wall_clamped"
        });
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
                s.device.tension.f_max,
            )
        })?;
        let svg = base.with_extension("svg");
        write_with(&svg, |tmp| {
            draw(
                &t,
                SVGBackend::new(tmp, (900, 700)).into_drawing_area(),
                s.device.tension.f_max,
            )
        })?;
        written.extend([
            base.with_extension("csv"),
            base.with_extension("json"),
            png,
            svg,
        ]);
    }
    for w in written {
        outln!("wrote {}", shown(&w));
    }
    Ok(())
}
