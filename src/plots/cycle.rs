//! Joint angles and joint moments over the gait cycle: three stacked panels (hip, knee, ankle)
//! in the clinical gait-report convention (thesis Fig. 2.2).

use std::ops::Range;
use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;

use super::draw::{self, DrawFailure, Figure};
use super::{PlotError, write_both};
use crate::evaluation::JointAngleCycles;
use crate::subject::normative::{AngleBands, Band, MomentBands};

/// One panel: a joint's right and left curves over %GC and its normative band.
struct Panel<'a> {
    caption: &'static str,
    right: &'a [f64],
    left: &'a [f64],
    band: &'a Band,
}

/// The events marked on a %GC figure.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CycleMarks {
    /// Toe-off of the right and left side, % of each side's own cycle (a vertical line in the
    /// side's colour; a non-finite value is not drawn).
    pub toe_off_pct: [f64; 2],
    /// Where a right cycle wrapped around a single stride joins the stride's end to its start
    /// (% of the right cycle; `JointAngleCycles::right_seam_pct`): the right curves break
    /// there and a dotted grey line marks it.
    pub right_seam_pct: Option<f64>,
}

/// Three stacked %GC panels.
struct CycleFigure<'a> {
    title: &'a str,
    y_desc: &'static str,
    band_label: &'static str,
    percent_gc: &'a [f64],
    panels: [Panel<'a>; 3],
    marks: CycleMarks,
}

const X_RANGE: Range<f64> = 0.0..100.0;

impl Figure for CycleFigure<'_> {
    fn size(&self) -> (u32, u32) {
        (900, 1000)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), DrawFailure> {
        let body = root.titled(self.title, draw::font(draw::TITLE_SIZE))?;
        let areas = body.split_evenly((3, 1));
        for (k, (panel, area)) in self.panels.iter().zip(&areas).enumerate() {
            self.draw_panel(panel, area, k == 0)?;
        }
        Ok(())
    }
}

impl CycleFigure<'_> {
    fn draw_panel<DB: DrawingBackend>(
        &self,
        panel: &Panel<'_>,
        area: &DrawingArea<DB, Shift>,
        legend: bool,
    ) -> Result<(), DrawFailure> {
        let band = panel.band;
        let band_values = band
            .mean
            .iter()
            .zip(&band.sd)
            .flat_map(|(&m, &s)| [m - s, m + s]);
        let y_range = draw::padded(
            draw::finite_range(
                band_values
                    .chain(panel.right.iter().copied())
                    .chain(panel.left.iter().copied()),
            ),
            0.06,
            -1.0..1.0,
        );
        // The panel with the legend gets room above its data for it (band, two sides, and
        // the seam when there is one); a panel is about 250 px high.
        let y_range = if legend {
            let entries = 3 + usize::from(self.marks.right_seam_pct.is_some_and(f64::is_finite));
            draw::legend_headroom(y_range, entries, 250.0)
        } else {
            y_range
        };
        let mut chart = ChartBuilder::on(area)
            .caption(panel.caption, draw::font(draw::CAPTION_SIZE))
            .margin(8)
            .margin_right(24)
            .x_label_area_size(38)
            .y_label_area_size(56)
            .build_cartesian_2d(X_RANGE, y_range.clone())?;
        draw::configure_mesh(&mut chart, "% gait cycle", self.y_desc)?;

        // The band: mean + SD forward, mean − SD backward, over the finite samples.
        let rows: Vec<(f64, f64, f64)> = band
            .percent_gc
            .iter()
            .zip(&band.mean)
            .zip(&band.sd)
            .map(|((&p, &m), &s)| (p, m, s))
            .filter(|&(p, m, s)| p.is_finite() && m.is_finite() && s.is_finite())
            .filter(|&(p, _, _)| (X_RANGE.start..=X_RANGE.end).contains(&p))
            .collect();
        let outline: Vec<(f64, f64)> = rows
            .iter()
            .map(|&(p, m, s)| (p, m + s))
            .chain(rows.iter().rev().map(|&(p, m, s)| (p, m - s)))
            .collect();
        let fill = draw::BAND_FILL.mix(0.45).filled();
        let anno = chart.draw_series((outline.len() >= 3).then(|| Polygon::new(outline, fill)))?;
        anno.label(self.band_label)
            .legend(move |(x, y)| Rectangle::new([(x, y - 6), (x + 22, y + 6)], fill));
        draw::draw_curve(
            &mut chart,
            rows.iter().map(|&(p, m, _)| (p, m)),
            &X_RANGE,
            draw::BAND_MEAN.stroke_width(1),
            None,
        )?;

        let seam = self.marks.right_seam_pct.filter(|s| s.is_finite());
        for (side, curve, colour, index) in [
            ("Right", panel.right, draw::RIGHT, 0),
            ("Left", panel.left, draw::LEFT, 1),
        ] {
            let toe_off = self.marks.toe_off_pct[index];
            let label = if toe_off.is_finite() {
                format!("{side} (toe-off {toe_off:.0} %)")
            } else {
                side.to_string()
            };
            draw::draw_vertical(
                &mut chart,
                toe_off,
                &X_RANGE,
                &y_range,
                colour.stroke_width(1),
            )?;
            // The right curve breaks at its seam: a gap, not a line across the jump.
            let seam_here = if index == 0 { seam } else { None };
            let points = self.percent_gc.iter().copied().zip(curve.iter().copied());
            let mut broken = Vec::with_capacity(curve.len() + 1);
            let mut before = true;
            for (pct, value) in points {
                if let Some(s) = seam_here
                    && before
                    && pct > s
                {
                    broken.push((s, f64::NAN));
                    before = false;
                }
                broken.push((pct, value));
            }
            draw::draw_curve(
                &mut chart,
                broken,
                &X_RANGE,
                colour.stroke_width(2),
                Some(&label),
            )?;
        }
        if let Some(s) = seam {
            let style = draw::BAND_MEAN.stroke_width(1);
            if draw::draw_vertical_dashes(&mut chart, s, &X_RANGE, &y_range, style, 40)? {
                chart
                    .draw_series(std::iter::empty::<PathElement<(f64, f64)>>())?
                    .label(format!("Right wraps at {s:.0} % (one stride)"))
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 22, y)], style));
            }
        }
        if legend {
            draw::draw_legend(&mut chart, SeriesLabelPosition::UpperMiddle)?;
        }
        Ok(())
    }
}

/// Clinical joint angles over the gait cycle: three stacked panels (hip flexion, knee flexion,
/// ankle dorsiflexion; degrees against % gait cycle 0..100), right leg red and left blue, the
/// normative band (mean ± 1 SD of `bands`) shaded light grey with its mean as a thin grey line,
/// each side's toe-off (`cycles.toe_off_pct`) as a vertical line in its colour, and a legend.
/// Writes `STEM.png` and `STEM.svg` (900 × 1000 px).
pub fn joint_angles(
    stem: &Path,
    cycles: &JointAngleCycles,
    bands: &AngleBands,
    title: &str,
) -> Result<Vec<PathBuf>, PlotError> {
    let figure = CycleFigure {
        title,
        y_desc: "deg",
        band_label: "Normal (mean ± 1 SD)",
        percent_gc: &cycles.percent_gc,
        panels: [
            Panel {
                caption: "Hip flexion",
                right: &cycles.right[0],
                left: &cycles.left[0],
                band: &bands.hip_flexion,
            },
            Panel {
                caption: "Knee flexion",
                right: &cycles.right[1],
                left: &cycles.left[1],
                band: &bands.knee_flexion,
            },
            Panel {
                caption: "Ankle dorsiflexion",
                right: &cycles.right[2],
                left: &cycles.left[2],
                band: &bands.ankle_dorsiflexion,
            },
        ],
        marks: CycleMarks {
            toe_off_pct: cycles.toe_off_pct,
            right_seam_pct: cycles.right_seam_pct,
        },
    };
    write_both(stem, &figure)
}

/// Joint moments over the gait cycle, laid out as [`joint_angles`]: three stacked panels (hip,
/// knee, ankle; N·m/kg against % gait cycle 0..100), right red, left blue, the normative band of
/// `bands` (Schwartz 2008) shaded grey with its mean line, each side's toe-off and a wrapped
/// right cycle's seam as in [`joint_angles`] (`marks`), and a legend.
///
/// `right` and `left` are the hip, knee and ankle curves at the `percent_gc` samples (a curve
/// shorter than `percent_gc` is drawn over its own length), already divided by body mass and in
/// the sign convention of [`MomentBands`]: internal (net muscle) moments, **hip flexor, knee
/// flexor and ankle dorsiflexor positive** (so late-stance push-off is negative at the ankle).
/// Writes `STEM.png` and `STEM.svg` (900 × 1000 px).
pub fn joint_moments(
    stem: &Path,
    percent_gc: &[f64],
    right: [&[f64]; 3],
    left: [&[f64]; 3],
    marks: CycleMarks,
    bands: &MomentBands,
    title: &str,
) -> Result<Vec<PathBuf>, PlotError> {
    let figure = CycleFigure {
        title,
        y_desc: "N·m/kg",
        band_label: "Normal (mean ± 1 SD)",
        percent_gc,
        panels: [
            Panel {
                caption: "Hip moment (flexor +)",
                right: right[0],
                left: left[0],
                band: &bands.hip_flexor,
            },
            Panel {
                caption: "Knee moment (flexor +)",
                right: right[1],
                left: left[1],
                band: &bands.knee_flexor,
            },
            Panel {
                caption: "Ankle moment (dorsiflexor +)",
                right: right[2],
                left: left[2],
                band: &bands.ankle_dorsiflexor,
            },
        ],
        marks,
    };
    write_both(stem, &figure)
}
