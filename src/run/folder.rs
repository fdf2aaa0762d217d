//! The run folder (DESIGN.md): `summary.json`, `trajectory.csv`, `joint_angles.csv`,
//! `events.csv`, `mpc_steps.csv` (one row per MPC step), the resolved `config.toml`,
//! `parameters.json` (the model parameters), and — drawn from those files by the report
//! module — `plots/`, `motion.mot` and `report.html`.
//!
//! Everything except the timing fields (in `summary.json`: `wall_time_s`, `real_time_factor`,
//! `timing` and the per-period solver times; in `mpc_steps.csv`: the last three columns) is a
//! function of the inputs alone: the same inputs give the same bytes.

use super::{Outcome, Prepared};
use crate::actuation::JOINT_NAMES;
use crate::contact::NP;
use crate::mpc::{PeriodEnd, PeriodKind, period_label};
use crate::plant::recorded_time;
use serde::Serialize;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// A run folder could not be written.
#[derive(Debug, thiserror::Error)]
pub enum RunFolderError {
    /// The folder exists and `force` was not given.
    #[error("{0}: exists already (use --force to replace it, or --out to choose another folder)")]
    Exists(PathBuf),
    /// The folder exists, is not empty and was not written by gait: `--force` does not
    /// replace it.
    #[error(
        "{0}: not a gait {1} folder (it is not empty and lacks {2}); --force replaces only folders gait wrote: choose another --out"
    )]
    NotReplaceable(PathBuf, &'static str, String),
    /// The path exists and is not a folder.
    #[error("{0}: exists and is not a folder")]
    NotAFolder(PathBuf),
    /// The folder is the working folder or holds it (`--out .`, `--out ..`): replacing it
    /// would delete the folder the program runs in.
    #[error(
        "{0}: is the current folder or holds it; gait replaces a folder whole, so choose an --out beside or below it"
    )]
    HoldsWorkingFolder(PathBuf),
    /// The folder's place cannot be written (no permission, or not a folder).
    #[error("{0}: cannot hold the {1} folder {2}: {3}")]
    NotWritable(PathBuf, &'static str, PathBuf, String),
    /// A file system operation failed.
    #[error("{path}: {source}")]
    Io {
        /// The path.
        path: PathBuf,
        /// The error.
        source: std::io::Error,
    },
    /// A plot could not be drawn.
    #[error("plot {path}: {message}")]
    Plot {
        /// The plot.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
}

fn io_error(path: &Path) -> impl FnOnce(std::io::Error) -> RunFolderError + '_ {
    move |source| RunFolderError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// `runs/SUBJECT-CONDITION`, or the first of `…-2`, `…-3`, … that does not exist yet.
pub fn default_run_dir(subject: &str, condition: &str) -> PathBuf {
    let base = format!("runs/{subject}-{condition}");
    let first = PathBuf::from(&base);
    if !first.exists() {
        return first;
    }
    (2..)
        .map(|k| PathBuf::from(format!("{base}-{k}")))
        .find(|p| !p.exists())
        .expect("an unused name")
}

/// The names of the contact points, in the order of the contact arrays.
pub const POINT_NAMES: [&str; NP] = ["heel_r", "toe_r", "heel_l", "toe_l"];

/// Coordinate names of sagittal7.
pub const COORDINATES: [&str; 9] = [
    "x",
    "y",
    "theta_hat",
    "hip_r",
    "knee_r",
    "ankle_r",
    "hip_l",
    "knee_l",
    "ankle_l",
];

#[derive(Serialize)]
struct SummaryEvent<'a> {
    kind: &'static str,
    side: &'static str,
    time_s: f64,
    point: &'a str,
}

#[derive(Serialize)]
struct SummarySolver {
    iterations: usize,
    failures: usize,
    applied: usize,
    held: usize,
    qp_iterations: usize,
    qp_time_s: f64,
    evaluation_time_s: f64,
    wall_time_s: f64,
}

#[derive(Serialize)]
struct SummaryPeriod {
    name: &'static str,
    kind: &'static str,
    lead: &'static str,
    /// The plant time of the state the period starts from (s): the end of the plant step in
    /// which the previous period's event was found.
    start_s: f64,
    /// The time of the period's event (s), located inside its plant step, so up to one step
    /// (0.1 ms) before the next period's `start_s`; or of its failure.
    end_s: f64,
    ended_by: String,
    mpc_steps: usize,
    solver: SummarySolver,
}

#[derive(Serialize)]
struct Continuity {
    max_state_jump: f64,
}

#[derive(Serialize)]
struct Targets {
    origin: super::TargetOrigin,
    source: super::TargetSource,
    /// The condition's `target_speed_scale`, when the targets are the scaled normal gait.
    #[serde(skip_serializing_if = "Option::is_none")]
    speed_scale: Option<f64>,
    step_length_m: f64,
    speed_mps: f64,
    upward_velocity_mps: f64,
    cycle_time_s: f64,
}

#[derive(Serialize)]
struct Measured {
    record: String,
    cycle_time_s: Option<f64>,
    step_length_m: Option<f64>,
    speed_mps: Option<f64>,
    stance_pct_left: Option<f64>,
    stance_pct_right: Option<f64>,
    double_support_pct: Option<f64>,
}

/// Where the wall time went (s): QP solves, predictions with their sensitivities, the rest of
/// the SQP (problem setup, globalisation), and the plant with recording and events.
#[derive(Serialize)]
struct Timing {
    qp_s: f64,
    prediction_and_sensitivities_s: f64,
    sqp_other_s: f64,
    plant_and_other_s: f64,
}

/// One stride of `strides[]`: its metrics and how they compare with the acceptance bounds.
#[derive(Serialize)]
struct SummaryStride<'a> {
    #[serde(flatten)]
    metrics: &'a crate::evaluation::StrideMetrics,
    #[serde(flatten)]
    acceptance: &'a crate::evaluation::acceptance::StrideAcceptance,
}

#[derive(Serialize)]
struct Summary<'a> {
    status: &'static str,
    failure: Option<&'a str>,
    subject: &'a str,
    condition: &'a str,
    configuration: &'a str,
    strides_requested: usize,
    strides_completed: usize,
    strides_within_bounds: usize,
    events: Vec<SummaryEvent<'a>>,
    periods: Vec<SummaryPeriod>,
    metrics: Option<&'a crate::evaluation::StrideMetrics>,
    strides: Vec<SummaryStride<'a>>,
    targets: Targets,
    measured: Measured,
    angle_comparison_source: &'static str,
    angle_comparison: &'a [crate::evaluation::CurveComparison],
    right_cycle_wrapped: Option<bool>,
    continuity: Continuity,
    simulated_time_s: f64,
    wall_time_s: f64,
    timing: Timing,
    real_time_factor: f64,
    version: &'static str,
}

fn summary_json(prepared: &Prepared, outcome: &Outcome) -> String {
    let inputs = &prepared.inputs;
    let measured_key = &prepared.measured_gait;
    let subject = &inputs.subject;
    let events = outcome
        .events
        .iter()
        .map(|e| SummaryEvent {
            kind: e.kind.label(),
            side: e.side.name(),
            time_s: e.time_s,
            point: e.point,
        })
        .collect();
    let periods = outcome
        .result
        .periods
        .iter()
        .map(|p| {
            let (end_s, ended_by) = match &p.end {
                PeriodEnd::Event { time, .. } => (
                    *time,
                    if p.kind == PeriodKind::DoubleSupport {
                        "TO".to_string()
                    } else {
                        "HS".to_string()
                    },
                ),
                // A stumble ends at its touchdown, a located event; the other failures at
                // a plant step's end, a time on the plant's clock.
                PeriodEnd::Fell {
                    time,
                    touchdown: Some(_),
                    ..
                } => (*time, "fell".into()),
                PeriodEnd::Fell { time, .. } => (recorded_time(*time), "fell".into()),
                PeriodEnd::EventMissing { time } => (recorded_time(*time), "event_missing".into()),
                PeriodEnd::Diverged { time } => (recorded_time(*time), "diverged".into()),
            };
            SummaryPeriod {
                name: period_label(p.kind, p.lead),
                kind: if p.kind == PeriodKind::DoubleSupport {
                    "DS"
                } else {
                    "SS"
                },
                lead: p.lead.name(),
                start_s: recorded_time(p.start_s),
                end_s,
                ended_by,
                mpc_steps: p.steps.len(),
                solver: SummarySolver {
                    iterations: p.steps.iter().map(|s| s.sqp_iterations).sum(),
                    failures: p.failures(),
                    applied: p.steps.iter().filter(|s| s.applied).count(),
                    held: p.steps.iter().filter(|s| s.held).count(),
                    qp_iterations: p.steps.iter().map(|s| s.qp_iterations).sum(),
                    qp_time_s: p.steps.iter().map(|s| s.qp_time_s).sum(),
                    evaluation_time_s: p.steps.iter().map(|s| s.evaluation_time_s).sum(),
                    wall_time_s: p.steps.iter().map(|s| s.wall_time_s).sum(),
                },
            }
        })
        .collect();
    let simulated = recorded_time(outcome.result.last.t) - recorded_time(outcome.result.initial.t);
    let steps = || outcome.result.periods.iter().flat_map(|p| &p.steps);
    let qp_s: f64 = steps().map(|s| s.qp_time_s).sum();
    let prediction_s: f64 = steps().map(|s| s.evaluation_time_s).sum();
    let solve_s: f64 = steps().map(|s| s.wall_time_s).sum();
    let timing = Timing {
        qp_s,
        prediction_and_sensitivities_s: prediction_s,
        sqp_other_s: (solve_s - qp_s - prediction_s).max(0.0),
        plant_and_other_s: (outcome.wall_time_s - solve_s).max(0.0),
    };
    let summary = Summary {
        status: outcome.status.name(),
        failure: outcome.failure.as_deref(),
        subject: &subject.id,
        condition: &inputs.condition.name,
        configuration: &inputs.config.configuration,
        strides_requested: inputs.strides,
        strides_completed: outcome.strides.len(),
        strides_within_bounds: outcome.strides_within_bounds(),
        events,
        periods,
        metrics: outcome.strides.first(),
        strides: outcome
            .strides
            .iter()
            .zip(&outcome.acceptance)
            .map(|(metrics, acceptance)| SummaryStride {
                metrics,
                acceptance,
            })
            .collect(),
        targets: Targets {
            origin: prepared.target_origin,
            source: prepared.step_source,
            speed_scale: prepared.target_speed_scale(),
            step_length_m: prepared.targets.step_length_m,
            speed_mps: prepared.targets.speed_mps,
            upward_velocity_mps: prepared.targets.upward_velocity_mps,
            cycle_time_s: prepared.targets.cycle_time_s(),
        },
        measured: Measured {
            record: measured_key.clone(),
            cycle_time_s: subject.cycle_time_s(measured_key),
            step_length_m: subject.step_length_m(measured_key),
            speed_mps: subject.walking_speed_mps(measured_key),
            stance_pct_left: subject.stance_pct(measured_key, crate::subject::Side::Left),
            stance_pct_right: subject.stance_pct(measured_key, crate::subject::Side::Right),
            double_support_pct: subject.double_support_pct(measured_key),
        },
        angle_comparison_source: crate::subject::AngleSource::Winter.citation(),
        angle_comparison: &outcome.comparisons,
        right_cycle_wrapped: outcome.cycles.as_ref().map(|c| c.right_wrapped()),
        continuity: Continuity {
            max_state_jump: outcome.result.max_state_jump,
        },
        simulated_time_s: simulated,
        wall_time_s: outcome.wall_time_s,
        timing,
        real_time_factor: if simulated > 0.0 {
            outcome.wall_time_s / simulated
        } else {
            f64::NAN
        },
        version: env!("CARGO_PKG_VERSION"),
    };
    let mut text = serde_json::to_string_pretty(&summary).expect("the summary serialises");
    text.push('\n');
    text
}

/// `trajectory.csv`: time, q, q̇, total and active joint torques, ground forces per contact
/// point, whole-body COM position and velocity.
pub fn trajectory_csv(outcome: &Outcome) -> String {
    let mut out = String::from("t_s");
    for c in COORDINATES {
        let unit = if c == "x" || c == "y" { "m" } else { "rad" };
        let _ = write!(out, ",{c}_{unit}");
    }
    for c in COORDINATES {
        let unit = if c == "x" || c == "y" { "mps" } else { "radps" };
        let _ = write!(out, ",{c}_dot_{unit}");
    }
    for j in JOINT_NAMES {
        let _ = write!(out, ",tau_{j}_nm");
    }
    for j in JOINT_NAMES {
        let _ = write!(out, ",tau_active_{j}_nm");
    }
    for p in POINT_NAMES {
        let _ = write!(out, ",f_{p}_x_n,f_{p}_y_n");
    }
    out.push_str(",com_x_m,com_y_m,com_vx_mps,com_vy_mps\n");
    for s in &outcome.result.samples {
        let _ = write!(out, "{}", s.t);
        for v in s.q.iter().chain(s.qd.iter()) {
            let _ = write!(out, ",{v}");
        }
        for v in &s.torques.total {
            let _ = write!(out, ",{v}");
        }
        for j in 0..JOINT_NAMES.len() {
            let _ = write!(out, ",{}", s.torques.base[j] + s.torques.control[j]);
        }
        for f in &s.contact_forces {
            let _ = write!(out, ",{},{}", f[0], f[1]);
        }
        let _ = writeln!(
            out,
            ",{},{},{},{}",
            s.com[0], s.com[1], s.com_velocity[0], s.com_velocity[1]
        );
    }
    out
}

/// `joint_angles.csv`: clinical angles (deg) over 0..100 % GC.
pub fn joint_angles_csv(cycles: &crate::evaluation::JointAngleCycles) -> String {
    let columns = cycles.columns();
    let mut out = joint_angles_header();
    for (k, pct) in cycles.percent_gc.iter().enumerate() {
        let _ = write!(out, "{pct}");
        for (_, values) in &columns {
            let _ = write!(out, ",{}", values[k]);
        }
        out.push('\n');
    }
    out
}

/// The header line of `joint_angles.csv`.
fn joint_angles_header() -> String {
    format!(
        "percent_gc,{}\n",
        crate::evaluation::JOINT_ANGLE_COLUMNS.join(",")
    )
}

/// `events.csv`: every period-ending event.
pub fn events_csv(outcome: &Outcome) -> String {
    let mut out = String::from("kind,side,time_s,point\n");
    for e in &outcome.events {
        let _ = writeln!(
            out,
            "{},{},{},{}",
            e.kind.label(),
            e.side.name(),
            e.time_s,
            e.point
        );
    }
    out
}

/// `mpc_steps.csv`: one row per MPC step (timing columns vary from run to run).
pub fn mpc_steps_csv(outcome: &Outcome) -> String {
    let mut out = String::from(
        "period,t_s,horizon_steps,variables,sqp_iterations,qp_iterations,status,applied,held,constraint_violation,kkt_residual,objective,planned_end_s,qp_time_s,evaluation_time_s,wall_time_s\n",
    );
    for p in &outcome.result.periods {
        for s in &p.steps {
            let _ = writeln!(
                out,
                "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
                period_label(p.kind, p.lead),
                recorded_time(s.t),
                s.horizon_steps,
                s.variables,
                s.sqp_iterations,
                s.qp_iterations,
                s.status,
                s.applied,
                s.held,
                s.constraint_violation,
                s.kkt_residual,
                s.objective,
                s.planned_end_s,
                s.qp_time_s,
                s.evaluation_time_s,
                s.wall_time_s
            );
        }
    }
    out
}

/// `parameters.json`: the model parameters of the run (name → value, SI units), enough to
/// rebuild the model without the subject file.
pub fn parameters_json(prepared: &Prepared) -> String {
    let params = &prepared.plant.model().params;
    let map: serde_json::Map<String, serde_json::Value> = crate::model::eom::Params::NAMES
        .iter()
        .zip(params.to_array())
        .map(|(name, value)| (name.to_string(), serde_json::json!(value)))
        .collect();
    let body = serde_json::json!({
        "layout": "sagittal7",
        "subject": prepared.inputs.subject.id,
        "subject_file": prepared.inputs.subject.file,
        "condition": prepared.inputs.condition.name,
        "body_mass_kg": prepared.plant.total_mass(),
        "pelvic_tilt_offset_deg": prepared.clinical.pelvic_tilt_offset_deg,
        "parameters": map,
    });
    let mut text = serde_json::to_string_pretty(&body).expect("parameters serialise");
    text.push('\n');
    text
}

/// The resolved configuration with a header naming the run's subject, condition and strides
/// ([`ResolvedRun`](crate::mpc::ResolvedRun)) and the command that repeats the run from its
/// folder (a built-in subject or condition by its name, a file by its absolute path).
pub fn config_toml(prepared: &Prepared) -> String {
    let inputs = &prepared.inputs;
    let body = toml::to_string(&inputs.config).expect("the configuration serialises");
    let header = inputs.resolved_run().header_line(env!("CARGO_PKG_VERSION"));
    let subject = inputs.subject.builtin.map_or_else(
        || file_word(&inputs.subject.file, "SUBJECT_FILE"),
        str::to_string,
    );
    let condition = inputs.condition.builtin.map_or_else(
        || file_word(&inputs.condition.file, "CONDITION_FILE"),
        str::to_string,
    );
    format!(
        "{header}\n# Repeat it from this folder: gait simulate --subject {subject} --condition {condition} --strides {} --config config.toml\n{body}",
        inputs.strides
    )
}

/// The file `path` as one shell word of the replay command: its absolute path (as given when
/// it cannot be resolved), quoted where the shell would split it; `placeholder` for a path
/// with a control character (a line break would end the TOML comment).
fn file_word(path: &str, placeholder: &str) -> String {
    let absolute = std::fs::canonicalize(path)
        .map(|p| p.to_string_lossy().into_owned())
        .unwrap_or_else(|_| path.to_string());
    if absolute.chars().any(char::is_control) {
        placeholder.to_string()
    } else {
        shell_word(&absolute)
    }
}

/// `word` as one shell word: as it is when it has only safe characters, else in single quotes.
fn shell_word(word: &str) -> String {
    let safe = |c: char| c.is_ascii_alphanumeric() || "_-./+=:,@%".contains(c);
    if !word.is_empty() && word.chars().all(safe) {
        word.to_string()
    } else {
        format!("'{}'", word.replace('\'', "'\\''"))
    }
}

/// Writes the run folder `dir` (see the module docs): into a hidden sibling first, renamed at
/// the end; an existing `dir` is an error unless `force`.
pub fn write_run_folder(
    dir: &Path,
    prepared: &Prepared,
    outcome: &Outcome,
    force: bool,
) -> Result<(), RunFolderError> {
    if dir.exists() && !force {
        return Err(RunFolderError::Exists(dir.to_path_buf()));
    }
    check_replaceable(dir, RUN_FOLDER)?;
    write_whole(
        dir,
        "run",
        |path, source| io_error(path)(source),
        |staging| fill(staging, prepared, outcome),
    )
}

/// What marks a folder as gait's: its kind and the files every such folder holds.
pub type FolderKind = (&'static str, &'static [&'static str]);

/// A run folder holds `summary.json` and `config.toml` (both always written).
pub const RUN_FOLDER: FolderKind = ("run", &["summary.json", "config.toml"]);

/// A study folder holds `study.csv` and `study.json`.
pub const STUDY_FOLDER: FolderKind = ("study", &["study.csv", "study.json"]);

/// Whether `--force` may replace `dir`: it does not exist, is an empty folder, or holds every
/// file that marks a folder of `kind` (so a mistyped `--out ~/data --force` cannot delete a
/// user's files); an existing file that is not a folder is never replaced.
pub fn check_replaceable(dir: &Path, kind: FolderKind) -> Result<(), RunFolderError> {
    if !dir.exists() {
        return Ok(());
    }
    if !dir.is_dir() {
        return Err(RunFolderError::NotAFolder(dir.to_path_buf()));
    }
    if kind.1.iter().all(|marker| dir.join(marker).is_file()) {
        return Ok(());
    }
    let mut entries = std::fs::read_dir(dir).map_err(io_error(dir))?;
    if entries.next().is_none() {
        return Ok(());
    }
    Err(RunFolderError::NotReplaceable(
        dir.to_path_buf(),
        kind.0,
        kind.1.join(" and "),
    ))
}

/// Checks, before anything is simulated, that the output folder `dir` of `kind` can be
/// written, in this order: it is neither the working folder nor one holding it (`--out .`,
/// `--out ..`; compared with symbolic links resolved), its name does not end in `.` or `..`,
/// it does not exist (or `force` is given and [`check_replaceable`] allows it), and its
/// nearest existing ancestor is a folder in which a folder can be created (probed with an
/// empty hidden folder of a unique name, removed at once).
pub fn check_output_folder(
    dir: &Path,
    kind: FolderKind,
    force: bool,
) -> Result<(), RunFolderError> {
    if let (Ok(target), Ok(working)) = (std::fs::canonicalize(dir), std::env::current_dir())
        && working.starts_with(&target)
    {
        return Err(RunFolderError::HoldsWorkingFolder(dir.to_path_buf()));
    }
    if let Some(source) = dots_refusal(dir) {
        return Err(RunFolderError::Io {
            path: dir.to_path_buf(),
            source,
        });
    }
    if dir.exists() && !force {
        return Err(RunFolderError::Exists(dir.to_path_buf()));
    }
    check_replaceable(dir, kind)?;
    let ancestor = dir
        .ancestors()
        .skip(1)
        .find(|a| !a.as_os_str().is_empty() && a.exists())
        .unwrap_or(Path::new("."));
    let refuse = |reason: String| {
        RunFolderError::NotWritable(ancestor.to_path_buf(), kind.0, dir.to_path_buf(), reason)
    };
    if !ancestor.is_dir() {
        return Err(refuse("it is not a folder".into()));
    }
    static PROBES: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.subsec_nanos());
    let probe = ancestor.join(format!(
        ".gait-probe-{}-{}-{nanos}",
        std::process::id(),
        PROBES.fetch_add(1, std::sync::atomic::Ordering::Relaxed)
    ));
    std::fs::create_dir(&probe)
        .map_err(|e| refuse(format!("a test folder could not be created in it ({e})")))?;
    std::fs::remove_dir(&probe).map_err(io_error(&probe))?;
    Ok(())
}

/// The refusal of a path whose last component is `.` or `..`: it names its folder only
/// through another one, and a sibling staged beside it would land inside the folder it
/// replaces.
fn dots_refusal(dir: &Path) -> Option<std::io::Error> {
    ends_in_dots(dir).then(|| {
        std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "ends in . or ..: give the folder by its name",
        )
    })
}

/// Whether the path's last component is `.` or `..`.
fn ends_in_dots(dir: &Path) -> bool {
    use std::path::Component;
    let text = dir.as_os_str().to_string_lossy();
    let trimmed = text.trim_end_matches('/');
    trimmed.is_empty()
        || matches!(
            Path::new(trimmed).components().next_back(),
            Some(Component::CurDir | Component::ParentDir)
        )
        // `components` drops a trailing `.` after a name (`a/.` reads as `a`).
        || trimmed.ends_with("/.")
}

/// Writes the folder `dir` whole: `fill` writes into a hidden sibling
/// (`.NAME.partial-PID`, `fallback_name` when `dir` has no name), which then replaces `dir`:
/// an existing `dir` is first renamed aside (`.NAME.previous-PID`), the sibling renamed into
/// its place, and only then the old folder deleted. On an error before the swap the sibling
/// is removed and `dir` is left as it was; if the second rename fails, the old folder is
/// renamed back. Only deleting the set-aside folder can fail after the swap: it is then left
/// beside `dir` (hidden, removed by the next write from the same process id) and the write
/// counts as done. `io_error` names the path of a failed file-system operation.
pub fn write_whole<T, E>(
    dir: &Path,
    fallback_name: &str,
    io_error: impl Fn(&Path, std::io::Error) -> E,
    fill: impl FnOnce(&Path) -> Result<T, E>,
) -> Result<T, E> {
    if let Some(refusal) = dots_refusal(dir) {
        return Err(io_error(dir, refusal));
    }
    let parent = dir
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(parent).map_err(|e| io_error(parent, e))?;
    let name = dir
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| fallback_name.into());
    let sibling = |role: &str| parent.join(format!(".{name}.{role}-{}", std::process::id()));
    let (staging, previous) = (sibling("partial"), sibling("previous"));
    for leftover in [&staging, &previous] {
        if leftover.exists() {
            std::fs::remove_dir_all(leftover).map_err(|e| io_error(leftover, e))?;
        }
    }
    let written = match fill(&staging) {
        Ok(written) => written,
        Err(e) => {
            let _ = std::fs::remove_dir_all(&staging);
            return Err(e);
        }
    };
    // Renames only until the new folder is in place: a failure leaves `dir` as it was.
    let had_previous = dir.exists();
    if had_previous && let Err(e) = std::fs::rename(dir, &previous) {
        let _ = std::fs::remove_dir_all(&staging);
        return Err(io_error(dir, e));
    }
    if let Err(e) = std::fs::rename(&staging, dir) {
        if had_previous {
            let _ = std::fs::rename(&previous, dir);
        }
        let _ = std::fs::remove_dir_all(&staging);
        return Err(io_error(dir, e));
    }
    if had_previous {
        // `dir` is whole: a folder set aside that cannot be deleted is left beside it (the
        // next write removes it), not reported as a failed write.
        let _ = std::fs::remove_dir_all(&previous);
    }
    Ok(written)
}

fn write(path: &Path, text: &str) -> Result<(), RunFolderError> {
    std::fs::write(path, text).map_err(io_error(path))
}

fn fill(dir: &Path, prepared: &Prepared, outcome: &Outcome) -> Result<(), RunFolderError> {
    std::fs::create_dir_all(dir.join("plots")).map_err(io_error(dir))?;
    write(&dir.join("summary.json"), &summary_json(prepared, outcome))?;
    write(&dir.join("trajectory.csv"), &trajectory_csv(outcome))?;
    write(&dir.join("events.csv"), &events_csv(outcome))?;
    write(&dir.join("mpc_steps.csv"), &mpc_steps_csv(outcome))?;
    write(&dir.join("config.toml"), &config_toml(prepared))?;
    write(&dir.join("parameters.json"), &parameters_json(prepared))?;
    // Without a complete first cycle, the header alone: the file is always there.
    let joint_angles = match &outcome.cycles {
        Some(cycles) => joint_angles_csv(cycles),
        None => joint_angles_header(),
    };
    write(&dir.join("joint_angles.csv"), &joint_angles)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::{file_word, shell_word, write_whole};

    /// `write_whole` replaces a folder by renames, leaving no sibling behind; a failing `fill`
    /// leaves the old folder as it was.
    #[test]
    fn a_folder_is_replaced_whole_or_not_at_all() {
        let root = std::env::temp_dir().join(format!("gait-write-whole-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        let dir = root.join("run");
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("old.txt"), "old").unwrap();
        let io = |_: &std::path::Path, e: std::io::Error| e.to_string();
        let entries = |d: &std::path::Path| {
            let mut names: Vec<String> = std::fs::read_dir(d)
                .unwrap()
                .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
                .collect();
            names.sort();
            names
        };
        let failed = write_whole(&dir, "run", io, |staging| {
            std::fs::create_dir_all(staging).unwrap();
            std::fs::write(staging.join("new.txt"), "new").unwrap();
            Err::<(), _>("fill failed".to_string())
        });
        assert_eq!(failed, Err("fill failed".to_string()));
        assert_eq!(entries(&root), ["run"]);
        assert_eq!(entries(&dir), ["old.txt"]);
        let replaced = write_whole(&dir, "run", io, |staging| {
            std::fs::create_dir_all(staging).map_err(|e| e.to_string())?;
            std::fs::write(staging.join("new.txt"), "new").map_err(|e| e.to_string())
        });
        assert_eq!(replaced, Ok(()));
        assert_eq!(entries(&root), ["run"]);
        assert_eq!(entries(&dir), ["new.txt"]);
        std::fs::remove_dir_all(&root).unwrap();
    }

    /// A path with spaces or quotes stays one shell word in the replay command; a file is
    /// named by its absolute path, and one with a line break by the placeholder.
    #[test]
    fn shell_words_quote_what_the_shell_would_split() {
        assert_eq!(shell_word("subjects/me.toml"), "subjects/me.toml");
        assert_eq!(shell_word("my subjects/me.toml"), "'my subjects/me.toml'");
        assert_eq!(shell_word("it's.toml"), "'it'\\''s.toml'");
        assert_eq!(shell_word(""), "''");
        let manifest = env!("CARGO_MANIFEST_DIR");
        let absolute = file_word("Cargo.toml", "X");
        assert!(absolute.starts_with('/') && absolute.ends_with("/Cargo.toml"));
        assert!(absolute.contains(manifest.rsplit('/').next().unwrap()));
        assert_eq!(
            file_word("no such\nfile.toml", "SUBJECT_FILE"),
            "SUBJECT_FILE"
        );
    }
}
