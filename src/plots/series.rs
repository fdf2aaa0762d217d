//! A generic line plot over time.

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;

use super::draw::{self, DrawFailure, Figure};
use super::{PlotError, write_both};

/// Line colours in series order (Tableau 10), repeated when there are more series.
pub(super) const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

struct SeriesFigure<'a> {
    title: &'a str,
    x_desc: &'a str,
    y_desc: &'a str,
    t: &'a [f64],
    series: &'a [(&'a str, &'a [f64])],
}

impl Figure for SeriesFigure<'_> {
    fn size(&self) -> (u32, u32) {
        (900, 500)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), DrawFailure> {
        let body = root.titled(self.title, draw::font(draw::TITLE_SIZE))?;
        let x_range = draw::padded(draw::finite_range(self.t.iter().copied()), 0.0, 0.0..1.0);
        // Only values at finite times inside the plot count for the y range.
        let values = self.series.iter().flat_map(|(_, v)| {
            self.t
                .iter()
                .zip(v.iter())
                .filter(|(t, _)| t.is_finite())
                .map(|(_, &v)| v)
        });
        let y_range = draw::padded(draw::finite_range(values), 0.06, -1.0..1.0);
        let y_range = draw::legend_headroom(y_range, self.series.len(), 420.0);
        let mut chart = ChartBuilder::on(&body)
            .margin(10)
            .margin_right(24)
            .x_label_area_size(40)
            .y_label_area_size(64)
            .build_cartesian_2d(x_range.clone(), y_range)?;
        draw::configure_mesh(&mut chart, self.x_desc, self.y_desc)?;
        for (k, (name, values)) in self.series.iter().enumerate() {
            let colour = PALETTE[k % PALETTE.len()];
            draw::draw_curve(
                &mut chart,
                self.t.iter().copied().zip(values.iter().copied()),
                &x_range,
                colour.stroke_width(2),
                Some(name),
            )?;
        }
        if !self.series.is_empty() {
            draw::draw_legend(&mut chart, SeriesLabelPosition::UpperRight)?;
        }
        Ok(())
    }
}

/// A generic line plot: each `(name, values)` of `series` against time `t` (s), one colour per
/// series (Tableau 10 order) with a legend, the y axis labelled `y_label` (give the unit, e.g.
/// `"torque (N·m)"`). A series shorter or longer than `t` is drawn over the common length. Used
/// for joint torques, COM height and the like. Writes `STEM.png` and `STEM.svg` (900 × 500 px).
pub fn time_series(
    stem: &Path,
    t: &[f64],
    series: &[(&str, &[f64])],
    y_label: &str,
    title: &str,
) -> Result<Vec<PathBuf>, PlotError> {
    line_plot(stem, t, series, "time (s)", y_label, title)
}

/// [`time_series`] against any abscissa `x`, labelled `x_label` (with its unit).
pub fn line_plot(
    stem: &Path,
    x: &[f64],
    series: &[(&str, &[f64])],
    x_label: &str,
    y_label: &str,
    title: &str,
) -> Result<Vec<PathBuf>, PlotError> {
    write_both(
        stem,
        &SeriesFigure {
            title,
            x_desc: x_label,
            y_desc: y_label,
            t: x,
            series,
        },
    )
}
