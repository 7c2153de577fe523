//! Heatmaps with contour lines, a colour bar, axes with units and a title, written as PNG
//! and SVG with plotters, plus the data as CSV and JSON beside them.
//!
//! The data is a grid of nodes `na × nb` (row-major), each with plot coordinates and a value
//! (`None` = no value: drawn grey). Cells are the quadrilaterals between neighbouring nodes,
//! so any chart works: rectangles for the box workspaces and design grids, annular sectors
//! for Shao's spherical cap. Text is rendered with plotters' `ab_glyph` backend from the
//! DejaVu Sans font of the Debian package `fonts-dejavu-core` (or `CDPR_FONT`).

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, anyhow};
use cdpr_device::input::shown;
use plotters::prelude::*;
use serde::Serialize;

use crate::out::{write_file, write_with};

pub(crate) use cdpr_hil::report::plots::register_font;

/// A node-grid heatmap.
#[derive(Clone, Debug, Serialize)]
pub struct Heatmap {
    /// Title (names the device and the parameters).
    pub title: String,
    /// x-axis label with unit.
    pub x_label: String,
    /// y-axis label with unit.
    pub y_label: String,
    /// Colour-bar label with unit.
    pub value_label: String,
    /// Nodes along the first chart coordinate.
    pub na: usize,
    /// Nodes along the second chart coordinate.
    pub nb: usize,
    /// Whether the second coordinate wraps around.
    pub periodic_b: bool,
    /// Plot coordinates of each node (row-major), in the axes' units.
    pub points: Vec<[f64; 2]>,
    /// Value at each node.
    pub values: Vec<Option<f64>>,
    /// Contour levels to draw (in the value's unit).
    pub contours: Vec<f64>,
    /// Fixed colour range; `None`: the data's range.
    pub range: Option<[f64; 2]>,
}

/// A colour map (viridis-like, from dark blue to yellow) on `t ∈ [0, 1]`.
fn colour(t: f64) -> RGBColor {
    const STOPS: [(f64, [f64; 3]); 5] = [
        (0.0, [68.0, 1.0, 84.0]),
        (0.25, [59.0, 82.0, 139.0]),
        (0.5, [33.0, 145.0, 140.0]),
        (0.75, [94.0, 201.0, 98.0]),
        (1.0, [253.0, 231.0, 37.0]),
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let mut out = STOPS[4].1;
    for w in STOPS.windows(2) {
        let (a, b) = (w[0], w[1]);
        if t <= b.0 {
            let u = (t - a.0) / (b.0 - a.0);
            out = [0, 1, 2].map(|k| a.1[k] + u * (b.1[k] - a.1[k]));
            break;
        }
    }
    RGBColor(out[0] as u8, out[1] as u8, out[2] as u8)
}

impl Heatmap {
    fn value_range(&self) -> [f64; 2] {
        if let Some(r) = self.range {
            return r;
        }
        let mut lo = f64::INFINITY;
        let mut hi = f64::NEG_INFINITY;
        for v in self.values.iter().flatten() {
            if v.is_finite() {
                lo = lo.min(*v);
                hi = hi.max(*v);
            }
        }
        if !lo.is_finite() {
            return [0.0, 1.0];
        }
        if hi - lo < 1e-12 {
            [lo - 0.5, hi + 0.5]
        } else {
            [lo, hi]
        }
    }

    fn cells(&self) -> Vec<([usize; 4], Option<f64>)> {
        let mut out = Vec::new();
        let nbc = if self.periodic_b {
            self.nb
        } else {
            self.nb.saturating_sub(1)
        };
        for i in 0..self.na.saturating_sub(1) {
            for j in 0..nbc {
                let j1 = (j + 1) % self.nb;
                let idx = [
                    i * self.nb + j,
                    (i + 1) * self.nb + j,
                    (i + 1) * self.nb + j1,
                    i * self.nb + j1,
                ];
                let vals: Vec<f64> = idx
                    .iter()
                    .filter_map(|k| self.values.get(*k).copied().flatten())
                    .filter(|v| v.is_finite())
                    .collect();
                let v = if vals.len() == 4 {
                    Some(vals.iter().sum::<f64>() / 4.0)
                } else {
                    None
                };
                out.push((idx, v));
            }
        }
        out
    }

    /// Contour segments at `level` (marching squares over the cells).
    fn contour(&self, level: f64) -> Vec<[[f64; 2]; 2]> {
        let mut segs = Vec::new();
        for (idx, _) in self.cells() {
            let v: Vec<Option<f64>> = idx
                .iter()
                .map(|k| self.values.get(*k).copied().flatten())
                .collect();
            if v.iter().any(|x| x.is_none_or(|x| !x.is_finite())) {
                continue;
            }
            let v: Vec<f64> = v.into_iter().flatten().collect();
            let p: Vec<[f64; 2]> = idx.iter().map(|k| self.points[*k]).collect();
            let mut cross = Vec::new();
            for e in 0..4 {
                let (a, b) = (e, (e + 1) % 4);
                let (va, vb) = (v[a], v[b]);
                if (va < level) != (vb < level) {
                    let t = (level - va) / (vb - va);
                    cross.push([
                        p[a][0] + t * (p[b][0] - p[a][0]),
                        p[a][1] + t * (p[b][1] - p[a][1]),
                    ]);
                }
            }
            if cross.len() == 2 {
                segs.push([cross[0], cross[1]]);
            } else if cross.len() == 4 {
                segs.push([cross[0], cross[1]]);
                segs.push([cross[2], cross[3]]);
            }
        }
        segs
    }

    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, plotters::coord::Shift>) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("plot: {e:?}");
        root.fill(&WHITE).map_err(err)?;
        let (main, bar) = root.split_horizontally(root.dim_in_pixel().0.saturating_sub(130));
        let (mut x0, mut x1, mut y0, mut y1) = (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        );
        for p in &self.points {
            x0 = x0.min(p[0]);
            x1 = x1.max(p[0]);
            y0 = y0.min(p[1]);
            y1 = y1.max(p[1]);
        }
        if x1.partial_cmp(&x0) != Some(std::cmp::Ordering::Greater) {
            x1 = x0 + 1.0;
        }
        if y1.partial_cmp(&y0) != Some(std::cmp::Ordering::Greater) {
            y1 = y0 + 1.0;
        }
        let mut chart = ChartBuilder::on(&main)
            .caption(&self.title, ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(45)
            .y_label_area_size(60)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(err)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc(&self.x_label)
            .y_desc(&self.y_label)
            .label_style(("sans-serif", 13))
            .draw()
            .map_err(err)?;
        let [lo, hi] = self.value_range();
        let grey = RGBColor(200, 200, 200);
        for (idx, v) in self.cells() {
            let pts: Vec<(f64, f64)> = idx
                .iter()
                .map(|k| (self.points[*k][0], self.points[*k][1]))
                .collect();
            let c = match v {
                Some(v) => colour((v - lo) / (hi - lo)),
                None => grey,
            };
            chart
                .draw_series(std::iter::once(Polygon::new(pts, c.filled())))
                .map_err(err)?;
        }
        for level in &self.contours {
            let segs = self.contour(*level);
            chart
                .draw_series(segs.into_iter().map(|s| {
                    PathElement::new(
                        vec![(s[0][0], s[0][1]), (s[1][0], s[1][1])],
                        WHITE.stroke_width(2),
                    )
                }))
                .map_err(err)?;
        }
        // Colour bar.
        let mut cb = ChartBuilder::on(&bar)
            .margin_top(40)
            .margin_bottom(57)
            .margin_right(10)
            .y_label_area_size(70)
            .build_cartesian_2d(0.0..1.0, lo..hi)
            .map_err(err)?;
        cb.configure_mesh()
            .disable_mesh()
            .disable_x_axis()
            .y_desc(&self.value_label)
            .label_style(("sans-serif", 12))
            .draw()
            .map_err(err)?;
        let steps = 100;
        cb.draw_series((0..steps).map(|k| {
            let a = lo + (hi - lo) * k as f64 / steps as f64;
            let b = lo + (hi - lo) * (k + 1) as f64 / steps as f64;
            Rectangle::new(
                [(0.0, a), (1.0, b)],
                colour((k as f64 + 0.5) / steps as f64).filled(),
            )
        }))
        .map_err(err)?;
        for level in &self.contours {
            if *level >= lo && *level <= hi {
                cb.draw_series(std::iter::once(PathElement::new(
                    vec![(0.0, *level), (1.0, *level)],
                    WHITE.stroke_width(2),
                )))
                .map_err(err)?;
            }
        }
        root.present().map_err(err)?;
        Ok(())
    }

    /// Writes `<base>.png`, `<base>.svg`, `<base>.csv` and `<base>.json`, each whole or
    /// not at all (see [`crate::out::write_with`]); returns the paths.
    pub fn write(&self, base: &Path) -> Result<Vec<PathBuf>> {
        if let Some(dir) = base.parent().filter(|d| !d.as_os_str().is_empty()) {
            crate::out::output_dir(dir)?;
        }
        let with = |ext: &str| base.with_extension(ext);
        let mut written = Vec::new();
        // Data first, so it exists even if the plot cannot be drawn.
        let mut csv = format!(
            "# {}\n\"{}\",\"{}\",\"{}\"\n",
            self.title, self.x_label, self.y_label, self.value_label
        );
        for (p, v) in self.points.iter().zip(self.values.iter()) {
            let v = v.map_or_else(|| "NaN".to_string(), |v| format!("{v}"));
            csv += &format!("{},{},{}\n", p[0], p[1], v);
        }
        write_file(&with("csv"), csv.as_bytes())?;
        written.push(with("csv"));
        write_file(
            &with("json"),
            serde_json::to_string_pretty(self)?.as_bytes(),
        )?;
        written.push(with("json"));
        register_font()?;
        let png = with("png");
        write_with(&png, |tmp| {
            self.draw(BitMapBackend::new(tmp, (900, 720)).into_drawing_area())
                .with_context(|| format!("cannot draw {}", shown(&png)))
        })?;
        written.push(png);
        let svg = with("svg");
        write_with(&svg, |tmp| {
            self.draw(SVGBackend::new(tmp, (900, 720)).into_drawing_area())
                .with_context(|| format!("cannot draw {}", shown(&svg)))
        })?;
        written.push(svg);
        Ok(written)
    }
}

/// A line chart (e.g. the GA's best value per generation), same outputs as [`Heatmap`].
#[derive(Clone, Debug, Serialize)]
pub struct LineChart {
    /// Title.
    pub title: String,
    /// x-axis label with unit.
    pub x_label: String,
    /// y-axis label with unit.
    pub y_label: String,
    /// The points.
    pub points: Vec<[f64; 2]>,
}

impl LineChart {
    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, plotters::coord::Shift>) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("plot: {e:?}");
        root.fill(&WHITE).map_err(err)?;
        let xs = self.points.iter().map(|p| p[0]);
        let ys = self.points.iter().map(|p| p[1]).filter(|v| v.is_finite());
        let (x0, x1) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |a, v| {
            (a.0.min(v), a.1.max(v))
        });
        let (y0, y1) = ys.fold((f64::INFINITY, f64::NEG_INFINITY), |a, v| {
            (a.0.min(v), a.1.max(v))
        });
        let (x0, x1) = if x1 > x0 { (x0, x1) } else { (0.0, 1.0) };
        let pad = ((y1 - y0).abs() * 0.05).max(1e-6);
        let (y0, y1) = if y1.is_finite() {
            (y0 - pad, y1 + pad)
        } else {
            (0.0, 1.0)
        };
        let mut chart = ChartBuilder::on(&root)
            .caption(&self.title, ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(45)
            .y_label_area_size(70)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc(&self.x_label)
            .y_desc(&self.y_label)
            .label_style(("sans-serif", 13))
            .draw()
            .map_err(err)?;
        chart
            .draw_series(LineSeries::new(
                self.points
                    .iter()
                    .filter(|p| p[1].is_finite())
                    .map(|p| (p[0], p[1])),
                BLUE.stroke_width(2),
            ))
            .map_err(err)?;
        root.present().map_err(err)?;
        Ok(())
    }

    /// Writes `<base>.{png,svg,csv,json}`, each whole or not at all.
    pub fn write(&self, base: &Path) -> Result<Vec<PathBuf>> {
        if let Some(dir) = base.parent().filter(|d| !d.as_os_str().is_empty()) {
            crate::out::output_dir(dir)?;
        }
        let with = |ext: &str| base.with_extension(ext);
        let mut csv = format!(
            "# {}\n\"{}\",\"{}\"\n",
            self.title, self.x_label, self.y_label
        );
        for p in &self.points {
            csv += &format!("{},{}\n", p[0], p[1]);
        }
        write_file(&with("csv"), csv.as_bytes())?;
        write_file(
            &with("json"),
            serde_json::to_string_pretty(self)?.as_bytes(),
        )?;
        register_font()?;
        write_with(&with("png"), |tmp| {
            self.draw(BitMapBackend::new(tmp, (900, 600)).into_drawing_area())
        })?;
        write_with(&with("svg"), |tmp| {
            self.draw(SVGBackend::new(tmp, (900, 600)).into_drawing_area())
        })?;
        Ok(vec![with("csv"), with("json"), with("png"), with("svg")])
    }
}
