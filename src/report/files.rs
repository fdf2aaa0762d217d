//! Reading a run folder's files, in the formats `src/run/folder.rs` writes. Every problem is a
//! [`ReportError`] naming the file (and the line or field) at fault; nothing here panics on bad
//! input. Unknown JSON fields and extra CSV columns are ignored, so older and newer run folders
//! both read; numbers that JSON cannot hold (NaN is written as `null`) read as "absent".

use std::path::Path;

use serde::Deserialize;

use super::ReportError;
use crate::actuation::{JOINT_NAMES, NJ};
use crate::contact::NP;
use crate::evaluation::{EventKind, JointAngleCycles};
use crate::model::{NQ, eom};
use crate::run::folder::{COORDINATES, POINT_NAMES};
use crate::subject::Side;

/// `summary.json` (the fields the report shows; see `src/run/folder.rs`).
#[derive(Debug, Clone, Deserialize)]
pub(crate) struct Summary {
    /// `ok`, `fell`, `solver_failed` or `incomplete` (any other value is a malformed file).
    pub status: crate::run::RunStatus,
    #[serde(default)]
    pub failure: Option<String>,
    pub subject: String,
    pub condition: String,
    #[serde(default)]
    pub configuration: Option<String>,
    #[serde(default)]
    pub strides_requested: Option<u64>,
    #[serde(default)]
    pub strides_completed: Option<u64>,
    /// Complete strides that meet every acceptance bound (absent in older folders).
    #[serde(default)]
    pub strides_within_bounds: Option<u64>,
    #[serde(default)]
    pub periods: Vec<Period>,
    #[serde(default)]
    pub metrics: Option<Stride>,
    #[serde(default)]
    pub strides: Vec<Stride>,
    #[serde(default)]
    pub targets: Option<Targets>,
    #[serde(default)]
    pub measured: Option<Measured>,
    #[serde(default)]
    pub angle_comparison: Vec<Comparison>,
    #[serde(default)]
    pub continuity: Option<Continuity>,
    #[serde(default)]
    pub simulated_time_s: Option<f64>,
    #[serde(default)]
    pub wall_time_s: Option<f64>,
    #[serde(default)]
    pub real_time_factor: Option<f64>,
    #[serde(default)]
    pub version: Option<String>,
}

impl Summary {
    /// The complete strides: `strides`, or the first one from `metrics` in folders without it.
    pub fn complete_strides(&self) -> Vec<&Stride> {
        if self.strides.is_empty() {
            self.metrics.iter().collect()
        } else {
            self.strides.iter().collect()
        }
    }
}

/// One period of `summary.json`.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(default)]
pub(crate) struct Period {
    pub name: Option<String>,
    pub kind: Option<String>,
    pub lead: Option<String>,
    pub start_s: Option<f64>,
    pub end_s: Option<f64>,
    pub ended_by: Option<String>,
    pub mpc_steps: Option<u64>,
    pub solver: Option<Solver>,
}

/// A period's solver statistics.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(default)]
pub(crate) struct Solver {
    pub iterations: Option<u64>,
    pub failures: Option<u64>,
    pub applied: Option<u64>,
    pub held: Option<u64>,
    pub qp_iterations: Option<u64>,
    pub qp_time_s: Option<f64>,
    pub evaluation_time_s: Option<f64>,
    pub wall_time_s: Option<f64>,
}

/// The metrics of one stride (`metrics`, `strides[k]`).
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(default)]
pub(crate) struct Stride {
    pub start_s: Option<f64>,
    pub cycle_time_s: Option<f64>,
    pub stride_length_m: Option<f64>,
    pub step_length_left_m: Option<f64>,
    pub step_length_right_m: Option<f64>,
    pub speed_mps: Option<f64>,
    pub cadence_steps_per_min: Option<f64>,
    pub stance_pct_left: Option<f64>,
    pub stance_pct_right: Option<f64>,
    pub double_support_pct: Option<f64>,
    /// Right TO, right HS, left TO, left HS (s).
    pub event_times_s: Vec<Option<f64>>,
}

impl Stride {
    /// The k-th event time (right TO, right HS, left TO, left HS), if finite.
    pub fn event(&self, k: usize) -> Option<f64> {
        self.event_times_s
            .get(k)
            .copied()
            .flatten()
            .filter(|t| t.is_finite())
    }
}

/// `targets`.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(default)]
pub(crate) struct Targets {
    /// Where the targets were given (`configuration`, `measured_gait`, `scaled_normal_gait`).
    pub origin: Option<String>,
    pub source: Option<String>,
    /// The condition's `target_speed_scale` (with `origin` `scaled_normal_gait`).
    pub speed_scale: Option<f64>,
    pub step_length_m: Option<f64>,
    pub speed_mps: Option<f64>,
    pub upward_velocity_mps: Option<f64>,
    pub cycle_time_s: Option<f64>,
}

/// `measured`: the subject's measured gait.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(default)]
pub(crate) struct Measured {
    pub record: Option<String>,
    pub cycle_time_s: Option<f64>,
    pub step_length_m: Option<f64>,
    pub speed_mps: Option<f64>,
    pub stance_pct_left: Option<f64>,
    pub stance_pct_right: Option<f64>,
    pub double_support_pct: Option<f64>,
}

/// One row of `angle_comparison`.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(default)]
pub(crate) struct Comparison {
    pub name: String,
    pub rms_deg: Option<f64>,
    pub max_abs_deg: Option<f64>,
    pub within_1sd_pct: Option<f64>,
    pub within_2sd_pct: Option<f64>,
    pub correlation: Option<f64>,
    pub range_deg: Option<f64>,
    pub normative_range_deg: Option<f64>,
}

/// `continuity`.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(default)]
pub(crate) struct Continuity {
    pub max_state_jump: Option<f64>,
}

/// `parameters.json`: the model and the body mass.
pub(crate) struct Parameters {
    pub model: eom::Model,
    pub body_mass_kg: f64,
    /// `pelvic_tilt_offset_deg`, when the folder records it (the clinical hip-angle offset the
    /// run used); run folders so far do not, and the default 5° applies.
    pub pelvic_tilt_offset_deg: Option<f64>,
}

/// One row of `events.csv`.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Event {
    pub kind: EventKind,
    pub side: Side,
    pub time_s: f64,
    pub point: String,
}

/// `trajectory.csv`, the columns the report uses, one entry per sample.
#[derive(Debug, Clone, Default)]
pub(crate) struct Trajectory {
    pub t: Vec<f64>,
    pub q: Vec<[f64; NQ]>,
    /// Zero when the file has no velocity columns.
    pub qd: Vec<[f64; NQ]>,
    /// Total joint torques (N·m), in the order of [`JOINT_NAMES`].
    pub tau: Vec<[f64; NJ]>,
    /// Ground force (F_x, F_y) (N) on heel_r, toe_r, heel_l, toe_l.
    pub forces: Vec<[[f64; 2]; NP]>,
    /// Whole-body centre of mass (x, y) (m) and its velocity (m/s); empty when the file has
    /// no COM columns.
    pub com: Vec<[f64; 4]>,
}

fn error(path: &Path, message: impl Into<String>) -> ReportError {
    ReportError {
        path: path.to_path_buf(),
        message: message.into(),
        writing: false,
    }
}

/// The text of `path`; a missing file is "not found".
pub(crate) fn read_text(path: &Path) -> Result<String, ReportError> {
    std::fs::read_to_string(path).map_err(|e| {
        if e.kind() == std::io::ErrorKind::NotFound {
            error(path, "not found")
        } else {
            error(path, format!("cannot be read: {e}"))
        }
    })
}

/// The text of `path`, or `None` when it does not exist.
pub(crate) fn read_optional(path: &Path) -> Result<Option<String>, ReportError> {
    match std::fs::read_to_string(path) {
        Ok(text) => Ok(Some(text)),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(error(path, format!("cannot be read: {e}"))),
    }
}

/// Parses `summary.json`.
pub(crate) fn parse_summary(path: &Path, text: &str) -> Result<Summary, ReportError> {
    serde_json::from_str(text).map_err(|e| error(path, format!("malformed: {e}")))
}

/// Parses `parameters.json` into the model and the body mass.
pub(crate) fn parse_parameters(path: &Path, text: &str) -> Result<Parameters, ReportError> {
    let value: serde_json::Value =
        serde_json::from_str(text).map_err(|e| error(path, format!("malformed: {e}")))?;
    let map = value
        .get("parameters")
        .and_then(|p| p.as_object())
        .ok_or_else(|| error(path, "no \"parameters\" object"))?;
    for (name, v) in map {
        if !v.is_number() {
            return Err(error(
                path,
                format!("parameter {name} = {v} is not a number"),
            ));
        }
    }
    let params = eom::Params::from_fn(|name| map.get(name).and_then(|v| v.as_f64()))
        .map_err(|missing| error(path, format!("parameter {missing} is missing")))?;
    let body_mass_kg = value
        .get("body_mass_kg")
        .and_then(|m| m.as_f64())
        .ok_or_else(|| error(path, "body_mass_kg is missing or not a number"))?;
    if !(body_mass_kg.is_finite() && body_mass_kg > 0.0) {
        return Err(error(
            path,
            format!("body_mass_kg = {body_mass_kg} is not a positive mass"),
        ));
    }
    if !(params.gravity.is_finite() && params.gravity > 0.0) {
        return Err(error(
            path,
            format!(
                "gravity = {} is not a positive acceleration",
                params.gravity
            ),
        ));
    }
    let pelvic_tilt_offset_deg = match value.get("pelvic_tilt_offset_deg") {
        None | Some(serde_json::Value::Null) => None,
        Some(v) => Some(v.as_f64().filter(|v| v.is_finite()).ok_or_else(|| {
            error(
                path,
                format!("pelvic_tilt_offset_deg = {v} is not a number"),
            )
        })?),
    };
    Ok(Parameters {
        model: eom::Model::new(params),
        body_mass_kg,
        pelvic_tilt_offset_deg,
    })
}

/// A CSV table: its header and records, with each record's line number.
struct Csv<'a> {
    path: &'a Path,
    header: Vec<String>,
    records: Vec<(u64, csv::StringRecord)>,
}

impl<'a> Csv<'a> {
    fn read(path: &'a Path, text: &str) -> Result<Csv<'a>, ReportError> {
        let mut reader = csv::ReaderBuilder::new()
            .has_headers(true)
            .from_reader(text.as_bytes());
        let header: Vec<String> = reader
            .headers()
            .map_err(|e| error(path, format!("malformed header: {e}")))?
            .iter()
            .map(|h| h.trim().to_string())
            .collect();
        if header.iter().all(|h| h.is_empty()) {
            return Err(error(path, "empty (no header line)"));
        }
        let mut records = Vec::new();
        for record in reader.records() {
            let record = record.map_err(|e| error(path, format!("malformed: {e}")))?;
            let line = record.position().map(|p| p.line()).unwrap_or(0);
            records.push((line, record));
        }
        Ok(Csv {
            path,
            header,
            records,
        })
    }

    /// The index of column `name`.
    fn column(&self, name: &str) -> Result<usize, ReportError> {
        self.header
            .iter()
            .position(|h| h == name)
            .ok_or_else(|| error(self.path, format!("no column {name}")))
    }

    fn optional_column(&self, name: &str) -> Option<usize> {
        self.header.iter().position(|h| h == name)
    }

    /// The number in column `index` of a record.
    fn number(
        &self,
        line: u64,
        record: &csv::StringRecord,
        index: usize,
    ) -> Result<f64, ReportError> {
        let name = &self.header[index];
        let field = record
            .get(index)
            .ok_or_else(|| error(self.path, format!("line {line}: no value for {name}")))?;
        field.trim().parse::<f64>().map_err(|_| {
            error(
                self.path,
                format!("line {line}, column {name}: \"{field}\" is not a number"),
            )
        })
    }

    fn text<'r>(
        &self,
        line: u64,
        record: &'r csv::StringRecord,
        index: usize,
    ) -> Result<&'r str, ReportError> {
        record.get(index).map(str::trim).ok_or_else(|| {
            error(
                self.path,
                format!("line {line}: no value for {}", self.header[index]),
            )
        })
    }
}

/// The `trajectory.csv` column of coordinate `c` (`x_m`, `hip_r_rad`, …).
fn coordinate_column(c: &str, rate: bool) -> String {
    let linear = c == "x" || c == "y";
    match (rate, linear) {
        (false, true) => format!("{c}_m"),
        (false, false) => format!("{c}_rad"),
        (true, true) => format!("{c}_dot_mps"),
        (true, false) => format!("{c}_dot_radps"),
    }
}

/// Parses `trajectory.csv`: time, q, q̇ (optional), total joint torques and contact forces;
/// times must not decrease.
pub(crate) fn parse_trajectory(path: &Path, text: &str) -> Result<Trajectory, ReportError> {
    let csv = Csv::read(path, text)?;
    let t_col = csv.column("t_s")?;
    let q_cols: Vec<usize> = COORDINATES
        .iter()
        .map(|c| csv.column(&coordinate_column(c, false)))
        .collect::<Result<_, _>>()?;
    let qd_cols: Option<Vec<usize>> = COORDINATES
        .iter()
        .map(|c| csv.optional_column(&coordinate_column(c, true)))
        .collect();
    let tau_cols: Vec<usize> = JOINT_NAMES
        .iter()
        .map(|j| csv.column(&format!("tau_{j}_nm")))
        .collect::<Result<_, _>>()?;
    let force_cols: Vec<[usize; 2]> = POINT_NAMES
        .iter()
        .map(|p| {
            Ok([
                csv.column(&format!("f_{p}_x_n"))?,
                csv.column(&format!("f_{p}_y_n"))?,
            ])
        })
        .collect::<Result<_, ReportError>>()?;
    let com_cols: Option<Vec<usize>> = ["com_x_m", "com_y_m", "com_vx_mps", "com_vy_mps"]
        .iter()
        .map(|c| csv.optional_column(c))
        .collect();
    let mut out = Trajectory::default();
    let mut last_t = f64::NEG_INFINITY;
    for (line, record) in &csv.records {
        let line = *line;
        let t = csv.number(line, record, t_col)?;
        if t < last_t {
            return Err(error(
                path,
                format!("line {line}: time {t} s is before the previous row's {last_t} s"),
            ));
        }
        if t.is_finite() {
            last_t = t;
        }
        let mut q = [0.0; NQ];
        for (v, &k) in q.iter_mut().zip(&q_cols) {
            *v = csv.number(line, record, k)?;
        }
        let mut qd = [0.0; NQ];
        if let Some(cols) = &qd_cols {
            for (v, &k) in qd.iter_mut().zip(cols) {
                *v = csv.number(line, record, k)?;
            }
        }
        let mut tau = [0.0; NJ];
        for (v, &k) in tau.iter_mut().zip(&tau_cols) {
            *v = csv.number(line, record, k)?;
        }
        let mut forces = [[0.0; 2]; NP];
        for (f, cols) in forces.iter_mut().zip(&force_cols) {
            f[0] = csv.number(line, record, cols[0])?;
            f[1] = csv.number(line, record, cols[1])?;
        }
        if let Some(cols) = &com_cols {
            let mut com = [0.0; 4];
            for (v, &k) in com.iter_mut().zip(cols) {
                *v = csv.number(line, record, k)?;
            }
            out.com.push(com);
        }
        out.t.push(t);
        out.q.push(q);
        out.qd.push(qd);
        out.tau.push(tau);
        out.forces.push(forces);
    }
    Ok(out)
}

/// Checks that the trajectory runs to the simulated time `summary.json` gives (to within 10 ms
/// and two of its own row spacings): a truncated file would otherwise draw a part of the walk
/// beside a summary of all of it.
pub(crate) fn check_trajectory_length(
    path: &Path,
    trajectory: &Trajectory,
    simulated_time_s: Option<f64>,
) -> Result<(), ReportError> {
    let Some(simulated) = simulated_time_s.filter(|s| s.is_finite()) else {
        return Ok(());
    };
    // A run starts at t = 0, so its rows end at the simulated time (since 0.4.4, which
    // writes the final state; before, up to one recording interval short of it).
    let end = trajectory.t.last().copied().unwrap_or(0.0);
    let spacing = match trajectory.t.len() {
        n if n >= 2 => trajectory.t[n - 1] - trajectory.t[n - 2],
        _ => 0.0,
    };
    if end < simulated - (0.01 + 2.0 * spacing) {
        return Err(error(
            path,
            format!(
                "its rows end at t = {end} s, but summary.json records {simulated} s simulated \
                 (a truncated file?)"
            ),
        ));
    }
    Ok(())
}

/// Parses `events.csv` (`kind,side,time_s,point`).
pub(crate) fn parse_events(path: &Path, text: &str) -> Result<Vec<Event>, ReportError> {
    let csv = Csv::read(path, text)?;
    let (kind, side, time, point) = (
        csv.column("kind")?,
        csv.column("side")?,
        csv.column("time_s")?,
        csv.optional_column("point"),
    );
    let mut out = Vec::new();
    for (line, record) in &csv.records {
        let line = *line;
        let kind = match csv.text(line, record, kind)? {
            "TO" => EventKind::ToeOff,
            "HS" => EventKind::HeelStrike,
            other => {
                return Err(error(
                    path,
                    format!("line {line}: kind \"{other}\" is neither TO nor HS"),
                ));
            }
        };
        let side = match csv.text(line, record, side)? {
            "right" => Side::Right,
            "left" => Side::Left,
            other => {
                return Err(error(
                    path,
                    format!("line {line}: side \"{other}\" is neither right nor left"),
                ));
            }
        };
        let time_s = csv.number(line, record, time)?;
        let point = match point {
            Some(k) => csv.text(line, record, k)?.to_string(),
            None => String::new(),
        };
        out.push(Event {
            kind,
            side,
            time_s,
            point,
        });
    }
    Ok(out)
}

/// Parses `joint_angles.csv` into curves (the toe-off percentages are left NaN for the caller).
pub(crate) fn parse_joint_angles(path: &Path, text: &str) -> Result<JointAngleCycles, ReportError> {
    let csv = Csv::read(path, text)?;
    let pct_col = csv.column("percent_gc")?;
    let cols: Vec<usize> = crate::evaluation::JOINT_ANGLE_COLUMNS
        .iter()
        .map(|c| csv.column(c))
        .collect::<Result<_, _>>()?;
    let mut percent_gc = Vec::new();
    let mut curves: [Vec<f64>; 6] = Default::default();
    for (line, record) in &csv.records {
        percent_gc.push(csv.number(*line, record, pct_col)?);
        for (curve, &k) in curves.iter_mut().zip(&cols) {
            curve.push(csv.number(*line, record, k)?);
        }
    }
    let [hr, kr, ar, hl, kl, al] = curves;
    Ok(JointAngleCycles {
        percent_gc,
        right: [hr, kr, ar],
        left: [hl, kl, al],
        toe_off_pct: [f64::NAN; 2],
        right_seam_pct: None,
    })
}

/// Checks that `config.toml` is TOML.
pub(crate) fn check_config(path: &Path, text: &str) -> Result<(), ReportError> {
    text.parse::<toml::Table>()
        .map(|_| ())
        .map_err(|e| error(path, format!("malformed TOML: {}", e.to_string().trim())))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn column_names_follow_the_run_folder() {
        assert_eq!(coordinate_column("x", false), "x_m");
        assert_eq!(coordinate_column("hip_r", false), "hip_r_rad");
        assert_eq!(coordinate_column("y", true), "y_dot_mps");
        assert_eq!(coordinate_column("knee_l", true), "knee_l_dot_radps");
    }

    #[test]
    fn events_name_the_bad_line() {
        let path = Path::new("events.csv");
        let e = parse_events(
            path,
            "kind,side,time_s,point\nTO,right,0.1,toe\nXX,left,0.2,heel\n",
        )
        .unwrap_err();
        assert!(e.message.contains("line 3"), "{e}");
        let e = parse_events(path, "kind,side,time_s,point\nTO,right,zero,toe\n").unwrap_err();
        assert!(e.message.contains("line 2, column time_s"), "{e}");
        let ok = parse_events(path, "kind,side,time_s,point\nHS,left,1.5,heel\n").unwrap();
        assert_eq!(ok[0].kind, EventKind::HeelStrike);
        assert_eq!(ok[0].side, Side::Left);
    }
}
