//! Reports of a run folder: plots, the OpenSim motion file and `report.html`, built from the
//! folder's files alone (a copied folder reports the same), as `gait report RUN_DIR` and
//! `gait simulate` do after the folder is written.
//!
//! [`build`] reads `summary.json`, `parameters.json` (the model parameters: the equations-of-
//! motion model is rebuilt from them), `events.csv`, `trajectory.csv`, `config.toml` and, when
//! the first gait cycle completed, `joint_angles.csv` (formats: `src/run/folder.rs`), and
//! writes, replacing earlier ones, each file atomically (a hidden temporary file renamed over
//! the target):
//!
//! - `plots/joint_angles.{png,svg}`: clinical angles over each side's first cycle against the
//!   Winter band, toe-off lines from the stride events of `summary.json`;
//! - `plots/joint_moments.{png,svg}`: joint moments over the same cycles, N·m/kg, against the
//!   Schwartz 2008 band (sign convention: the docs of `src/report/cycles.rs`);
//! - `plots/ground_reaction_forces.{png,svg}`, `plots/stick_figures.{png,svg}`,
//!   `plots/torques.{png,svg}`: over the whole simulation, failed runs included;
//! - `motion.mot`: the motion for OpenSim's gait2392 model ([`crate::export::mot`]), with the
//!   default pelvic tilt offset of 5° unless `parameters.json` records `pelvic_tilt_offset_deg`;
//! - `report.html`: one self-contained page (see `src/report/html.rs`).
//!
//! Without rows in `joint_angles.csv` or without a complete stride in `summary.json`, the two %GC plots
//! are skipped (and earlier copies of them removed, so the folder never shows plots of another
//! run); the page says why. A missing or malformed file is a [`ReportError`] naming it; a folder
//! without `summary.json` is "not a run folder".

mod cycles;
mod files;
mod html;

use std::path::{Path, PathBuf};

use crate::actuation::JOINT_NAMES;
use crate::evaluation::EventKind;
use crate::export::mot::{MotMapping, mot_text_with};
use crate::model::eom;
use crate::plant::PlantSample;
use crate::plots::{self, PlotError};
use crate::subject::normative::{angle_bands, moment_bands};
use crate::subject::{AngleSource, Side};
use files::{Parameters, Trajectory};

/// A report could not be built.
#[derive(Debug, thiserror::Error)]
#[error("{path}: {message}")]
pub struct ReportError {
    /// The file concerned.
    pub path: PathBuf,
    /// What went wrong.
    pub message: String,
    /// Whether writing the report failed (a plot, `motion.mot`, `report.html`), not reading
    /// the run folder's own files (a bad input).
    pub writing: bool,
}

impl ReportError {
    /// A run folder's file that is missing or malformed.
    fn new(path: &Path, message: impl Into<String>) -> Self {
        ReportError {
            path: path.to_path_buf(),
            message: message.into(),
            writing: false,
        }
    }

    /// A file of the report that could not be written.
    fn writing(path: &Path, message: impl Into<String>) -> Self {
        ReportError {
            writing: true,
            ..ReportError::new(path, message)
        }
    }
}

/// A plot error as a report error naming the plot file.
fn plot_error(stem: &Path, e: PlotError) -> ReportError {
    let path = match &e {
        PlotError::Draw { path, .. } | PlotError::Io { path, .. } => path.clone(),
        _ => stem.to_path_buf(),
    };
    ReportError::writing(&path, e.to_string())
}

/// Writes `bytes` to `path` atomically: into a hidden temporary sibling, then renamed over
/// `path`.
fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), ReportError> {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = path.with_file_name(format!(".{name}.tmp-{}", std::process::id()));
    let result = std::fs::write(&tmp, bytes).and_then(|()| std::fs::rename(&tmp, path));
    result.map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        ReportError::writing(path, format!("cannot be written: {e}"))
    })
}

/// The trajectory as plant samples for the plots (time, q, q̇, total torques, contact forces
/// and contact positions; the COM fields, which no plot reads, are zero).
fn samples(trajectory: &Trajectory, model: &eom::Model) -> Vec<PlantSample> {
    (0..trajectory.t.len())
        .map(|k| {
            let q = trajectory.q[k];
            let mut contact_positions = [[0.0; 2]; 4];
            if q.iter().all(|v| v.is_finite()) {
                let mut points = [[0.0; 2]; eom::POINTS.len()];
                eom::points(model, &eom::Trig::new(&q), &q, &mut points);
                contact_positions.copy_from_slice(&points[..4]);
            }
            PlantSample {
                t: trajectory.t[k],
                q,
                qd: trajectory.qd[k],
                torques: crate::actuation::TorqueBreakdown {
                    total: trajectory.tau[k],
                    ..Default::default()
                },
                contact_forces: trajectory.forces[k],
                contact_positions,
                com: [0.0; 2],
                com_velocity: [0.0; 2],
            }
        })
        .collect()
}

/// Removes `STEM.png` and `STEM.svg` if they exist (a plot this report does not draw).
fn remove_stale(stem: &Path) -> Result<(), ReportError> {
    for ext in ["png", "svg"] {
        let path = PathBuf::from(format!("{}.{ext}", stem.display()));
        match std::fs::remove_file(&path) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => {
                return Err(ReportError::writing(
                    &path,
                    format!("cannot be removed: {e}"),
                ));
            }
        }
    }
    Ok(())
}

/// Collects the plots drawn for the page.
struct Drawn<'a> {
    dir: &'a Path,
    written: Vec<PathBuf>,
    figures: Vec<html::Figure>,
}

impl Drawn<'_> {
    /// Records the files of one plot (PNG first) and embeds the PNG.
    fn add(&mut self, files: Vec<PathBuf>, title: &str, caption: &str) -> Result<(), ReportError> {
        let png = files
            .first()
            .ok_or_else(|| ReportError::writing(self.dir, "a plot wrote no file"))?;
        let bytes = std::fs::read(png)
            .map_err(|e| ReportError::writing(png, format!("cannot be read back: {e}")))?;
        let relative = |p: &PathBuf| {
            p.strip_prefix(self.dir)
                .unwrap_or(p)
                .to_string_lossy()
                .into_owned()
        };
        let names = [
            relative(&files[0]),
            files.get(1).map(relative).unwrap_or_default(),
        ];
        self.figures.push(html::Figure {
            title: title.to_string(),
            caption: caption.to_string(),
            png: bytes,
            files: names,
        });
        self.written.extend(files);
        Ok(())
    }
}

/// Builds the report of the run folder `dir` (see the module docs); returns the files
/// written: the plots (PNG, SVG), `motion.mot` and `report.html`.
pub fn build(dir: &Path) -> Result<Vec<PathBuf>, ReportError> {
    let summary_path = dir.join("summary.json");
    let Some(summary_text) = files::read_optional(&summary_path)? else {
        return Err(ReportError::new(
            &summary_path,
            "not found: not a run folder",
        ));
    };
    let summary = files::parse_summary(&summary_path, &summary_text)?;
    let path = dir.join("parameters.json");
    let Parameters {
        model,
        body_mass_kg,
        pelvic_tilt_offset_deg,
    } = files::parse_parameters(&path, &files::read_text(&path)?)?;
    let path = dir.join("events.csv");
    let events = files::parse_events(&path, &files::read_text(&path)?)?;
    let path = dir.join("trajectory.csv");
    let trajectory = files::parse_trajectory(&path, &files::read_text(&path)?)?;
    files::check_trajectory_length(&path, &trajectory, summary.simulated_time_s)?;
    let path = dir.join("joint_angles.csv");
    // A failed first cycle leaves the header alone.
    let angles = files::read_optional(&path)?
        .map(|text| files::parse_joint_angles(&path, &text))
        .transpose()?
        .filter(|cycles| !cycles.percent_gc.is_empty());
    let path = dir.join("config.toml");
    let config = files::read_text(&path)?;
    files::check_config(&path, &config)?;

    let strides = summary.complete_strides();
    let timing = cycles::timing_from_strides(&strides);
    let who = format!("{}, {}", summary.subject, summary.condition);
    let plots_dir = dir.join("plots");
    let mut drawn = Drawn {
        dir,
        written: Vec::new(),
        figures: Vec::new(),
    };
    let mut notes = Vec::new();

    // Joint angles over %GC.
    let stem = plots_dir.join("joint_angles");
    match angles {
        Some(mut cycles) => {
            if let Some(t) = &timing {
                cycles.toe_off_pct = t.toe_off_pct;
                cycles.right_seam_pct = t.right_seam_pct();
            }
            let title = format!("Joint angles — {who} (first gait cycle)");
            let files =
                plots::joint_angles(&stem, &cycles, angle_bands(AngleSource::Winter), &title)
                    .map_err(|e| plot_error(&stem, e))?;
            drawn.add(
                files,
                "Joint angles",
                "Clinical joint angles (hip flexion, knee flexion, ankle dorsiflexion positive; \
                 degrees) over each side's first gait cycle, from its own heel strike (joint_angles.csv): \
                 right red, left blue, toe-off as vertical lines; grey: Winter adult normal \
                 gait, mean ± 1 SD.",
            )?;
        }
        None => {
            remove_stale(&stem)?;
            notes.push(
                "No joint-angle plot: joint_angles.csv is absent or has no rows (the first gait \
                 cycle did not complete)."
                    .to_string(),
            );
        }
    }

    // Joint moments over %GC.
    let stem = plots_dir.join("joint_moments");
    match &timing {
        Some(t) => {
            let pct = cycles::percent_grid();
            let right = cycles::moment_curves(&trajectory, t, Side::Right, body_mass_kg, &pct);
            let left = cycles::moment_curves(&trajectory, t, Side::Left, body_mass_kg, &pct);
            let title = format!("Joint moments — {who} (first gait cycle)");
            let files = plots::joint_moments(
                &stem,
                &pct,
                [&right[0], &right[1], &right[2]],
                [&left[0], &left[1], &left[2]],
                plots::CycleMarks {
                    toe_off_pct: t.toe_off_pct,
                    right_seam_pct: t.right_seam_pct(),
                },
                moment_bands(),
                &title,
            )
            .map_err(|e| plot_error(&stem, e))?;
            drawn.add(
                files,
                "Joint moments",
                "Internal joint moments (the model's total joint torques, divided by body mass; \
                 hip flexor, knee flexor and ankle dorsiflexor positive, so the knee's model \
                 torque is negated) over each side's first gait cycle: right red, left blue; \
                 grey: Schwartz et al. 2008 free-speed normal gait (children), mean ± 1 SD.",
            )?;
        }
        None => {
            remove_stale(&stem)?;
            notes.push("No joint-moment plot: summary.json has no complete stride.".to_string());
        }
    }

    // Whole-simulation plots.
    let samples = samples(&trajectory, &model);
    let labels: Vec<String> = events
        .iter()
        .map(|e| {
            let kind = match e.kind {
                EventKind::ToeOff => "TO",
                EventKind::HeelStrike => "HS",
            };
            format!("{kind} {}", e.side.suffix())
        })
        .collect();
    let marks: Vec<(f64, &str)> = events
        .iter()
        .zip(&labels)
        .map(|(e, l)| (e.time_s, l.as_str()))
        .collect();
    let stem = plots_dir.join("ground_reaction_forces");
    let weight = body_mass_kg * model.params.gravity;
    let title = format!("Ground reaction forces — {who}");
    let files = plots::ground_reaction_forces(&stem, &samples, weight, &marks, &title)
        .map_err(|e| plot_error(&stem, e))?;
    drawn.add(
        files,
        "Ground reaction forces",
        &format!(
            "Ground force on each foot (heel and toe summed), % of body weight ({weight:.0} N): \
             vertical up positive, horizontal forward positive; right red, left blue; events \
             from events.csv."
        ),
    )?;

    let duration = match (trajectory.t.first(), trajectory.t.last()) {
        (Some(a), Some(b)) if b > a => b - a,
        _ => 0.0,
    };
    let every_s = if duration > 2.5 { duration / 25.0 } else { 0.1 };
    let stem = plots_dir.join("stick_figures");
    let title = format!("Stick figures — {who} (every {every_s:.2} s)");
    let files = plots::stick_figures(&stem, &model, &samples, every_s, &title)
        .map_err(|e| plot_error(&stem, e))?;
    drawn.add(
        files,
        "Stick figures",
        &format!(
            "The model every {every_s:.2} s at its world position (equal scales): HAT black, \
             right leg red, left leg blue."
        ),
    )?;

    let stem = plots_dir.join("torques");
    let columns: Vec<Vec<f64>> = (0..JOINT_NAMES.len())
        .map(|j| trajectory.tau.iter().map(|tau| tau[j]).collect())
        .collect();
    let series: Vec<(&str, &[f64])> = JOINT_NAMES
        .iter()
        .zip(&columns)
        .map(|(name, values)| (*name, values.as_slice()))
        .collect();
    let title = format!("Joint torques — {who}");
    let files = plots::time_series(&stem, &trajectory.t, &series, "torque (N·m)", &title)
        .map_err(|e| plot_error(&stem, e))?;
    drawn.add(
        files,
        "Joint torques",
        "Total joint torque on the distal segment (N·m; every actuation component), in the \
         model convention: counter-clockwise positive seen from the right, so positive is a \
         hip flexor, knee extensor and ankle dorsiflexor torque.",
    )?;

    if trajectory.com.len() == trajectory.t.len() && !trajectory.com.is_empty() {
        // Thesis eq. 3.1: E_COM = m·g·(y_c − y_c,0) + ½·m·|v_c|², the energy whose changes
        // the COM-work cost penalises (eq. 3.2).
        let g = model.params.gravity;
        let y0 = trajectory.com[0][1];
        let potential: Vec<f64> = trajectory
            .com
            .iter()
            .map(|c| body_mass_kg * g * (c[1] - y0))
            .collect();
        let kinetic: Vec<f64> = trajectory
            .com
            .iter()
            .map(|c| 0.5 * body_mass_kg * (c[2] * c[2] + c[3] * c[3]))
            .collect();
        let kinetic0 = kinetic[0];
        let kinetic: Vec<f64> = kinetic.iter().map(|k| k - kinetic0).collect();
        let total: Vec<f64> = potential.iter().zip(&kinetic).map(|(p, k)| p + k).collect();
        let stem = plots_dir.join("com_energy");
        let title = format!("Centre-of-mass energy — {who}");
        let files = plots::time_series(
            &stem,
            &trajectory.t,
            &[
                ("potential m·g·Δy", potential.as_slice()),
                ("kinetic ½m|v|² − start", kinetic.as_slice()),
                ("total (eq. 3.1)", total.as_slice()),
            ],
            "energy change from the start (J)",
            &title,
        )
        .map_err(|e| plot_error(&stem, e))?;
        drawn.add(
            files,
            "Centre-of-mass energy",
            "Potential and kinetic energy of the whole-body centre of mass relative to the \
             start (J): their exchange is the inverted-pendulum mechanism of walking; the \
             total's changes are the work on the COM of thesis eq. 3.1–3.2.",
        )?;
    }

    // The OpenSim motion.
    let mut mapping = MotMapping::default();
    if let Some(offset) = pelvic_tilt_offset_deg {
        mapping.pelvic_tilt_offset_deg = offset;
    }
    let mot = mot_text_with(
        &format!("{}-{}", summary.subject, summary.condition),
        &trajectory.t,
        &trajectory.q,
        &mapping,
    );
    let mot_rows = trajectory
        .t
        .iter()
        .zip(&trajectory.q)
        .filter(|(t, q)| t.is_finite() && q.iter().all(|v| v.is_finite()))
        .count();
    let mot_path = dir.join("motion.mot");
    write_atomic(&mot_path, mot.as_bytes())?;
    if mot_rows < trajectory.t.len() {
        notes.push(format!(
            "motion.mot leaves out {} trajectory row(s) with non-finite values.",
            trajectory.t.len() - mot_rows
        ));
    }

    let page = html::page(&html::Page {
        summary: &summary,
        events: &events,
        timing: timing.as_ref(),
        figures: &drawn.figures,
        notes: &notes,
        config: &config,
        body_mass_kg,
        mot_rows,
    });
    let html_path = dir.join("report.html");
    write_atomic(&html_path, page.as_bytes())?;

    let mut written = drawn.written;
    written.push(mot_path);
    written.push(html_path);
    Ok(written)
}
