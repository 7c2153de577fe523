//! The plots of a recorded session: the path against the targets, the commanded tensions
//! against their bounds and the assistance (each PNG and SVG).

use std::path::{Path, PathBuf};

use cdpr_device::input::shown;
use plotters::coord::Shift;
use plotters::prelude::*;

use std::sync::OnceLock;

use plotters::style::FontStyle;

use super::*;
// ---------------------------------------------------------------------------------------
// Plots.

/// Thins a time series to about `max` points, keeping each bucket's smallest and largest
/// value (so short peaks stay visible).
pub(super) fn thin(points: &[(f64, f64)], max: usize) -> Vec<(f64, f64)> {
    if points.len() <= max || max < 4 {
        return points.to_vec();
    }
    let bucket = points.len().div_ceil(max / 2);
    let mut out = Vec::with_capacity(max + 2);
    for chunk in points.chunks(bucket) {
        let lo = chunk.iter().min_by(|a, b| a.1.total_cmp(&b.1));
        let hi = chunk.iter().max_by(|a, b| a.1.total_cmp(&b.1));
        if let (Some(&lo), Some(&hi)) = (lo, hi) {
            if lo.0 <= hi.0 {
                out.extend([lo, hi]);
            } else {
                out.extend([hi, lo]);
            }
        }
    }
    out
}

/// Every k-th point, so that about `max` remain (for paths, where order matters).
fn stride<T: Copy>(points: &[T], max: usize) -> Vec<T> {
    let k = points.len().div_ceil(max.max(1)).max(1);
    let mut v: Vec<T> = points.iter().step_by(k).copied().collect();
    if let Some(&last) = points.last()
        && k > 1
    {
        v.push(last);
    }
    v
}

/// Intervals of SafeHold or Fault (s), for shading.
fn bad_intervals(r: &Report) -> Vec<(f64, f64, bool)> {
    let mut out = Vec::new();
    let end = r.simulated_s;
    for (i, c) in r.state_changes.iter().enumerate() {
        let fault = c.to == "fault";
        if c.to == "safe-hold" || fault {
            let until = r.state_changes.get(i + 1).map_or(end, |n| n.t);
            out.push((c.t, until, fault));
        }
    }
    out
}

fn range(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |a, v| {
            (a.0.min(v), a.1.max(v))
        });
    (lo <= hi).then_some((lo, hi))
}

type PlotErr<DB> = DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>;

fn draw_path<DB: DrawingBackend>(r: &Report, root: &DrawingArea<DB, Shift>) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let err = |e: PlotErr<DB>| format!("{e:?}");
    root.fill(&WHITE).map_err(err)?;
    let u = r.units();
    let xy = |p: &Vec<f64>| -> Option<(f64, f64)> {
        match p.as_slice() {
            [a, b, ..] => Some((u.show(*a), u.show(*b))),
            _ => None,
        }
    };
    let path: Vec<(f64, f64)> = r.series.pose.iter().filter_map(xy).collect();
    let desired: Vec<(f64, f64)> = r.series.desired.iter().filter_map(xy).collect();
    let mut targets: Vec<(f64, f64)> = r.session.targets.iter().filter_map(xy).collect();
    if targets.is_empty() {
        targets = r.targets.iter().filter_map(|t| xy(&t.target)).collect();
    }
    let all = || path.iter().chain(&desired).chain(&targets);
    let (x0, x1) = range(all().map(|p| p.0)).unwrap_or((-1.0, 1.0));
    let (y0, y1) = range(all().map(|p| p.1)).unwrap_or((-1.0, 1.0));
    let tol = u.show(r.tolerance);
    // Equal scales on both axes (the drawing is square), with a margin.
    let half = ((x1 - x0).max(y1 - y0) / 2.0 + tol) * 1.12 + 1e-9;
    let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
    let names: Vec<String> = match r.session.pose_coords.as_slice() {
        [a, b, ..] => [a, b]
            .iter()
            .map(|c| {
                let name = c.split(' ').next().unwrap_or("");
                format!("{name} ({})", u.unit())
            })
            .collect(),
        _ => vec![format!("x ({})", u.unit()), format!("y ({})", u.unit())],
    };
    let mut c = ChartBuilder::on(root)
        .caption(
            format!("Path and targets: {}", r.title()),
            ("sans-serif", 18),
        )
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d((cx - half)..(cx + half), (cy - half)..(cy + half))
        .map_err(err)?;
    c.configure_mesh()
        .x_desc(names.first().cloned().unwrap_or_default())
        .y_desc(names.get(1).cloned().unwrap_or_default())
        .draw()
        .map_err(err)?;
    let grey = RGBColor(150, 150, 150);
    c.draw_series(LineSeries::new(
        stride(&desired, MAX_PLOT_POINTS),
        grey.stroke_width(1),
    ))
    .map_err(err)?
    .label("nominal (minimum jerk)")
    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], grey.stroke_width(1)));
    c.draw_series(LineSeries::new(
        stride(&path, MAX_PLOT_POINTS),
        BLUE.stroke_width(2),
    ))
    .map_err(err)?
    .label("pose estimate")
    .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], BLUE.stroke_width(2)));
    // Tolerance circles around the targets, in data coordinates.
    let mut unique: Vec<(f64, f64)> = Vec::new();
    for t in &targets {
        if !unique
            .iter()
            .any(|q| (q.0 - t.0).abs() + (q.1 - t.1).abs() < 1e-9)
        {
            unique.push(*t);
        }
    }
    for t in &unique {
        let ring: Vec<(f64, f64)> = (0..=48)
            .map(|k| {
                let a = k as f64 / 48.0 * std::f64::consts::TAU;
                (t.0 + tol * a.cos(), t.1 + tol * a.sin())
            })
            .collect();
        c.draw_series(std::iter::once(PathElement::new(ring, RED.stroke_width(1))))
            .map_err(err)?;
    }
    c.draw_series(unique.iter().map(|t| Circle::new(*t, 5, RED.filled())))
        .map_err(err)?
        .label(format!(
            "targets (rings: tolerance {:.1} {})",
            tol,
            u.unit()
        ))
        .legend(|(x, y)| Circle::new((x + 9, y), 5, RED.filled()));
    for (i, t) in unique.iter().enumerate() {
        c.draw_series(std::iter::once(Text::new(
            format!("{}", i + 1),
            (t.0 + tol * 1.3, t.1 + tol * 1.3),
            ("sans-serif", 13),
        )))
        .map_err(err)?;
    }
    if let Some(&start) = path.first() {
        c.draw_series(std::iter::once(Circle::new(start, 5, GREEN.filled())))
            .map_err(err)?
            .label("start")
            .legend(|(x, y)| Circle::new((x + 9, y), 5, GREEN.filled()));
    }
    c.configure_series_labels()
        .border_style(BLACK)
        .background_style(WHITE.mix(0.85))
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(err)?;
    root.present().map_err(err)?;
    Ok(())
}

const CABLE_COLOURS: [RGBColor; 4] = [RED, BLUE, GREEN, MAGENTA];

fn shade<DB: DrawingBackend>(
    r: &Report,
    c: &mut ChartContext<
        '_,
        DB,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
    y: (f64, f64),
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    for (a, b, fault) in bad_intervals(r) {
        let col = if fault {
            RGBColor(255, 160, 160)
        } else {
            RGBColor(255, 220, 150)
        };
        c.draw_series(std::iter::once(Rectangle::new(
            [(a, y.0), (b, y.1)],
            col.mix(0.5).filled(),
        )))
        .map_err(|e| format!("{e:?}"))?;
    }
    Ok(())
}

fn draw_tensions<DB: DrawingBackend>(
    r: &Report,
    root: &DrawingArea<DB, Shift>,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let err = |e: PlotErr<DB>| format!("{e:?}");
    root.fill(&WHITE).map_err(err)?;
    let t_end = r.simulated_s.max(1e-3);
    let data_max = range(r.series.tension.iter().flatten().copied()).map_or(1.0, |x| x.1);
    let top = r.session.f_max_n.unwrap_or(data_max).max(data_max) * 1.1;
    let mut c = ChartBuilder::on(root)
        .caption(
            format!("Commanded tensions: {}", r.title()),
            ("sans-serif", 18),
        )
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..t_end, 0.0..top)
        .map_err(err)?;
    c.configure_mesh()
        .x_desc("simulated time (s); shaded: safe-hold (orange), fault (red)")
        .y_desc("commanded tension (N)")
        .draw()
        .map_err(err)?;
    shade(r, &mut c, (0.0, top))?;
    let cables = r.series.tension.iter().map(Vec::len).max().unwrap_or(0);
    for i in 0..cables {
        let col = CABLE_COLOURS[i % CABLE_COLOURS.len()];
        let pts: Vec<(f64, f64)> = r
            .series
            .t
            .iter()
            .zip(&r.series.tension)
            .filter_map(|(t, f)| f.get(i).map(|f| (*t, *f)))
            .collect();
        c.draw_series(LineSeries::new(
            thin(&pts, MAX_PLOT_POINTS),
            col.stroke_width(1),
        ))
        .map_err(err)?
        .label(format!("f{}", i + 1))
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], col.stroke_width(2)));
    }
    for (name, bound) in [("f_min", r.session.f_min_n), ("f_max", r.session.f_max_n)] {
        if let Some(b) = bound {
            c.draw_series(DashedLineSeries::new(
                [(0.0, b), (t_end, b)],
                8,
                5,
                BLACK.stroke_width(1),
            ))
            .map_err(err)?;
            c.draw_series(std::iter::once(Text::new(
                format!("{name} = {b:.1} N"),
                (t_end * 0.01, b + top * 0.03),
                ("sans-serif", 13),
            )))
            .map_err(err)?;
        }
    }
    c.configure_series_labels()
        .border_style(BLACK)
        .background_style(WHITE.mix(0.85))
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(err)?;
    root.present().map_err(err)?;
    Ok(())
}

fn draw_assistance<DB: DrawingBackend>(
    r: &Report,
    root: &DrawingArea<DB, Shift>,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let err = |e: PlotErr<DB>| format!("{e:?}");
    root.fill(&WHITE).map_err(err)?;
    let u = r.units();
    let t_end = r.simulated_s.max(1e-3);
    let hi = range(r.series.assistance.iter().chain(&r.series.learned).copied())
        .map_or(1.0, |x| x.1)
        .max(1e-3)
        * 1.1;
    let mut c = ChartBuilder::on(root)
        .caption(format!("Assistance: {}", r.title()), ("sans-serif", 18))
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..t_end, 0.0..hi)
        .map_err(err)?;
    c.configure_mesh()
        .x_desc("simulated time (s); shaded: safe-hold (orange), fault (red)")
        .y_desc(format!("assistance magnitude ({})", u.wrench()))
        .draw()
        .map_err(err)?;
    shade(r, &mut c, (0.0, hi))?;
    let series: [(&str, &Vec<f64>, RGBColor); 2] = [
        ("assistance (total)", &r.series.assistance, BLACK),
        ("learned (adaptive part)", &r.series.learned, BLUE),
    ];
    for (name, values, col) in series {
        let pts: Vec<(f64, f64)> = r
            .series
            .t
            .iter()
            .zip(values)
            .filter(|(_, v)| v.is_finite())
            .map(|(t, v)| (*t, *v))
            .collect();
        c.draw_series(LineSeries::new(
            thin(&pts, MAX_PLOT_POINTS),
            col.stroke_width(1),
        ))
        .map_err(err)?
        .label(name)
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], col.stroke_width(2)));
    }
    c.configure_series_labels()
        .border_style(BLACK)
        .background_style(WHITE.mix(0.85))
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(err)?;
    root.present().map_err(err)?;
    Ok(())
}

/// The three plots of a report.
#[derive(Clone, Copy, Debug)]
enum Plot {
    Path,
    Tensions,
    Assistance,
}

impl Plot {
    fn draw<DB: DrawingBackend>(
        self,
        r: &Report,
        root: &DrawingArea<DB, Shift>,
    ) -> Result<(), String>
    where
        DB::ErrorType: 'static,
    {
        match self {
            Plot::Path => draw_path(r, root),
            Plot::Tensions => draw_tensions(r, root),
            Plot::Assistance => draw_assistance(r, root),
        }
    }
}

/// Draws `<out>/{path,tensions,assistance}.{png,svg}`; returns the files written.
pub fn write_plots(report: &Report, out: &Path) -> Result<Vec<PathBuf>> {
    cdpr_device::output::output_dir(out)?;
    register_font()?;
    let plots: [(&str, (u32, u32), Plot); 3] = [
        ("path", (800, 800), Plot::Path),
        ("tensions", (1000, 600), Plot::Tensions),
        ("assistance", (1000, 500), Plot::Assistance),
    ];
    let mut written = Vec::new();
    for (name, size, plot) in plots {
        let png = out.join(format!("{name}.png"));
        cdpr_device::output::write_with(&png, |tmp| {
            plot.draw(report, &BitMapBackend::new(tmp, size).into_drawing_area())
                .map_err(|detail| ReportError::Draw {
                    path: shown(&png),
                    detail,
                })
        })?;
        let svg = out.join(format!("{name}.svg"));
        cdpr_device::output::write_with(&svg, |tmp| {
            plot.draw(report, &SVGBackend::new(tmp, size).into_drawing_area())
                .map_err(|detail| ReportError::Draw {
                    path: shown(&svg),
                    detail,
                })
        })?;
        written.extend([png, svg]);
    }
    Ok(written)
}

/// Candidate font files, in order (after `$CDPR_FONT`).
const FONT_PATHS: [&str; 3] = [
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
];

/// Registers the plots' font with plotters, once: `$CDPR_FONT`, else DejaVu Sans from the
/// Debian package `fonts-dejavu-core`.
pub fn register_font() -> Result<()> {
    static DONE: OnceLock<Result<(), String>> = OnceLock::new();
    DONE.get_or_init(|| {
        let mut paths: Vec<PathBuf> = Vec::new();
        if let Some(p) = std::env::var_os("CDPR_FONT") {
            paths.push(PathBuf::from(p));
        }
        paths.extend(FONT_PATHS.iter().map(PathBuf::from));
        for p in &paths {
            // A font is at most a few MiB; a FIFO or a device is skipped like a missing file.
            if let Ok(bytes) = cdpr_device::input::read_bytes(p, 64 << 20, "a font file") {
                let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
                return plotters::style::register_font("sans-serif", FontStyle::Normal, bytes)
                    .map_err(|_| format!("{} is not a usable font file", p.display()));
            }
        }
        Err(format!(
            "no font for plot text: install the Debian package fonts-dejavu-core \
             (apt-get install fonts-dejavu-core) or set CDPR_FONT to a .ttf file; tried {}",
            paths
                .iter()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ))
    })
    .clone()
    .map_err(ReportError::Font)
}
