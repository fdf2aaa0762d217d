//! One simulation from its inputs to its run folder.
//!
//! [`prepare`] turns a subject, a condition and an MPC configuration into a plant, gait targets
//! and an initial state (every input error surfaces here, before anything is simulated);
//! [`execute`] walks the model and evaluates the walk; [`write_run_folder`] writes the run folder
//! of DESIGN.md atomically (into a hidden sibling folder that is renamed at the end, so a
//! reader never sees half a run).

pub mod folder;

use crate::actuation::Actuation;
use crate::contact::GroundContact;
use crate::cycle::{self, CycleResult, CycleSettings, GaitTargets};
use crate::evaluation::acceptance::{MeasuredGait, StrideAcceptance};
use crate::evaluation::{self, CurveComparison, GaitEvent, JointAngleCycles, StrideMetrics};
use crate::mpc::{MpcConfig, PeriodEnd, ResolvedRun};
use crate::plant::{Plant, PlantSettings, PlantState};
use crate::subject::{
    AngleSource, ClinicalOptions, Condition, InputError, InputErrorKind, Subject, normative,
};
use serde::Serialize;

pub use folder::{
    FolderKind, RUN_FOLDER, RunFolderError, STUDY_FOLDER, check_output_folder, check_replaceable,
    default_run_dir, write_run_folder, write_whole,
};

/// What a simulation is asked to do.
#[derive(Clone, Debug)]
pub struct Inputs {
    /// The subject.
    pub subject: Subject,
    /// The walking condition.
    pub condition: Condition,
    /// The MPC configuration (targets filled in by [`prepare`]).
    pub config: MpcConfig,
    /// Number of strides (gait cycles).
    pub strides: usize,
    /// Plant sampling interval of the recorded trajectory (s).
    pub record_interval_s: f64,
}

impl Inputs {
    /// The inputs with the default recording interval (1 ms).
    pub fn new(subject: Subject, condition: Condition, config: MpcConfig, strides: usize) -> Self {
        Inputs {
            subject,
            condition,
            config,
            strides,
            record_interval_s: 0.001,
        }
    }

    /// The run these inputs make, as a resolved configuration's first line names it.
    pub fn resolved_run(&self) -> ResolvedRun {
        ResolvedRun {
            subject: self.subject.id.clone(),
            condition: self.condition.name.clone(),
            strides: self.strides,
        }
    }
}

/// A simulation ready to run.
#[derive(Clone, Debug)]
pub struct Prepared {
    /// The inputs, with the configuration's targets resolved.
    pub inputs: Inputs,
    /// The plant.
    pub plant: Plant,
    /// The targets.
    pub targets: GaitTargets,
    /// The initial state (left heel strike).
    pub initial: PlantState,
    /// Model → clinical angle options.
    pub clinical: ClinicalOptions,
    /// Body weight m·g (N).
    pub body_weight_n: f64,
    /// The subject's measured-gait record the targets and comparisons use (the condition's,
    /// or `normal` when the subject was not measured in the condition).
    pub measured_gait: String,
    /// Where the step length and speed targets came from.
    pub step_source: TargetSource,
    /// Where the targets were given.
    pub target_origin: TargetOrigin,
}

impl Prepared {
    /// The same run with the double support's upward-velocity target `upward_velocity_mps`
    /// (m/s) in its targets and its resolved configuration: what [`prepare`] returns for these
    /// inputs with `[targets] upward_velocity_mps` set to it (nothing else depends on it; the
    /// initial state does not).
    pub fn with_upward_velocity_target(mut self, upward_velocity_mps: f64) -> Self {
        self.targets.upward_velocity_mps = upward_velocity_mps;
        self.inputs.config.targets.upward_velocity_mps = Some(upward_velocity_mps);
        self
    }

    /// The controller of the cycle's period number `period` (`cycle::CYCLE`: 0 the first
    /// double support, 1 the first single support, …) from `state`, for these inputs.
    pub fn period_controller(
        &self,
        period: usize,
        state: &PlantState,
    ) -> crate::mpc::PeriodController<'_> {
        let (kind, lead) = cycle::CYCLE[period];
        cycle::period_controller(
            &self.plant,
            &self.inputs.config,
            &self.targets,
            state,
            kind,
            lead,
        )
    }

    /// The condition's `target_speed_scale` when the targets are the normal gait slowed by it
    /// (`TargetOrigin::ScaledNormalGait`), else `None`.
    pub fn target_speed_scale(&self) -> Option<f64> {
        match self.target_origin {
            TargetOrigin::ScaledNormalGait => self.inputs.condition.target_speed_scale,
            _ => None,
        }
    }

    /// The measured cycle time and step length of `measured_gait`, which the acceptance bounds
    /// compare every stride with.
    pub fn measured_values(&self) -> MeasuredGait {
        let subject = &self.inputs.subject;
        MeasuredGait {
            cycle_time_s: subject.cycle_time_s(&self.measured_gait),
            step_length_m: subject.step_length_m(&self.measured_gait),
        }
    }
}

/// Where the step-length and speed targets were given: the configuration's `[targets]` or the
/// subject's measured gait (`summary.json`'s `targets.origin`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum TargetOrigin {
    /// The configuration's `[targets]` (a resolved `config.toml` replayed gives both there).
    Configuration,
    /// The subject's measured gait for the condition (or its normal gait; `measured.record`).
    MeasuredGait,
    /// The subject's normal gait slowed by the condition's `target_speed_scale` (the targets
    /// come from the normal record; `targets.source` is then `speed_scaled`).
    ScaledNormalGait,
}

/// How the pair of step-length and speed targets was completed (`targets.source`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum TargetSource {
    /// Both given where `TargetOrigin` says.
    Given,
    /// The step length from the speed, by the walk ratio.
    StepFromSpeed,
    /// The speed from the step length, by the walk ratio.
    SpeedFromStep,
    /// The normal gait's speed × the condition's `target_speed_scale` s and its step length
    /// × √s, which keeps the subject's own walk ratio (step length / cadence; with L = WR·f
    /// and v = L·f/60, L ∝ √v). A normal record with only one of them completes it by the
    /// population walk ratio first.
    SpeedScaled,
}

/// The step length (m) and speed (m/s) of a gait of step length `step` at speed `speed`
/// slowed (or sped up) to `scale` × its speed at its own walk ratio: (step·√scale,
/// speed·scale).
pub fn scaled_at_own_walk_ratio(step: f64, speed: f64, scale: f64) -> (f64, f64) {
    (step * scale.sqrt(), speed * scale)
}

/// The resolved targets (`step`, m; `speed`, m/s) must be a pair a configuration's `[targets]`
/// accepts ([`target_pair_problem`](crate::mpc::config::target_pair_problem)), or the
/// command in the run's `config.toml` could not repeat the run. Targets from the subject's
/// measured gait are refused naming that record's field, scaled ones the condition's
/// `target_speed_scale`; the configuration's own were checked when it was read.
fn check_resolved_targets(
    subject: &crate::subject::Subject,
    condition: &crate::subject::Condition,
    measured: &str,
    scale: Option<f64>,
    step: f64,
    speed: f64,
) -> Result<(), InputError> {
    let Some((field, problem)) = crate::mpc::config::target_pair_problem(step, speed) else {
        return Ok(());
    };
    Err(match scale {
        Some(scale) => condition
            .ctx
            .error(InputErrorKind::Inconsistent, "target_speed_scale")
            .value(scale.to_string())
            .detail(format!(
                "applied to this subject's normal gait ({}) it gives {problem}",
                subject.file
            )),
        None => {
            // The record's field that gave the value: a step from its step or stride length
            // (else from the speed by the walk ratio), a speed from its speed (else from the
            // step).
            let step_field = subject.step_length_field(measured);
            let speed_field = subject
                .walking_speed_mps(measured)
                .map(|_| "speed_mps")
                .or(step_field);
            let named = match field {
                "step_length_m" => step_field.or(speed_field),
                _ => speed_field,
            };
            let field = format!("gait.{measured}.{}", named.unwrap_or(field));
            subject
                .ctx
                .error(InputErrorKind::Inconsistent, &field)
                .detail(format!(
                    "as this run's targets it gives {problem}; a configuration's [targets] can give other targets"
                ))
        }
    })
}

// The walk-ratio relation lives with the `[targets]` it completes (and validates).
pub use crate::mpc::config::{
    WALK_RATIO_M_PER_STEPS_PER_MIN, speed_from_step_length, step_length_from_speed,
};

/// Resolves the inputs: the model, the plant, the targets (configuration first, then the
/// subject's measured gait for the condition, else its normal gait, with its speed scaled by
/// the condition's `target_speed_scale` when it has one), the initial state.
pub fn prepare(mut inputs: Inputs) -> Result<Prepared, InputError> {
    let subject = &inputs.subject;
    let condition = &inputs.condition;
    let model = crate::model::subject_model(subject, condition, &Default::default())?;
    let defaults = crate::subject::load_defaults()?;
    let resolved = defaults.resolve(subject, condition)?;
    let plant = Plant::new(
        model,
        Actuation::new(&resolved),
        GroundContact::new(&resolved.contact),
        PlantSettings::default(),
    );
    // The measured gait the targets come from: the condition's own, else the subject's normal
    // walking (said in the summary).
    let measured = if subject.measured_gait(&condition.measured_gait).is_some() {
        condition.measured_gait.clone()
    } else {
        "normal".to_string()
    };
    let missing = |field: &str| {
        InputError::new(&subject.file, InputErrorKind::MissingField)
            .field(format!("gait.{measured}.{field}"))
            .detail(format!(
                "needed as a target (or the record's stride_length_m or step_length_m) unless the configuration's [targets] gives one (condition `{}`)",
                condition.name
            ))
    };
    // The configuration's [targets] replace the measured gait as a pair: one of them given
    // there, the other follows by the walk ratio (not from the measured gait, which would
    // pair a new speed with the old step length); neither, both from the measured gait (the
    // normal record slowed by the condition's `target_speed_scale` when it has one).
    let configured = &inputs.config.targets;
    let configured_any = configured.step_length_m.is_some() || configured.speed_mps.is_some();
    let scale = condition
        .target_speed_scale
        .filter(|_| !configured_any && measured == "normal");
    let (given_step, given_speed, target_origin) = if configured_any {
        (
            configured.step_length_m,
            configured.speed_mps,
            TargetOrigin::Configuration,
        )
    } else {
        (
            subject.step_length_m(&measured),
            subject.walking_speed_mps(&measured),
            TargetOrigin::MeasuredGait,
        )
    };
    let (step_length_m, speed_mps, step_source) = match (given_step, given_speed) {
        (Some(step), Some(speed)) => (step, speed, TargetSource::Given),
        (None, Some(speed)) => (
            step_length_from_speed(speed),
            speed,
            TargetSource::StepFromSpeed,
        ),
        (Some(step), None) => (
            step,
            speed_from_step_length(step),
            TargetSource::SpeedFromStep,
        ),
        (None, None) => return Err(missing("speed_mps")),
    };
    // The normal record's pair, completed as above, slowed at the subject's walk ratio.
    let (step_length_m, speed_mps, step_source, target_origin) = match scale {
        Some(scale) => {
            let (step, speed) = scaled_at_own_walk_ratio(step_length_m, speed_mps, scale);
            (
                step,
                speed,
                TargetSource::SpeedScaled,
                TargetOrigin::ScaledNormalGait,
            )
        }
        None => (step_length_m, speed_mps, step_source, target_origin),
    };
    if target_origin != TargetOrigin::Configuration {
        check_resolved_targets(
            subject,
            condition,
            &measured,
            scale,
            step_length_m,
            speed_mps,
        )?;
    }
    let clinical = resolved.clinical;
    let bands = normative::angle_bands(AngleSource::Winter);
    let mut targets = GaitTargets::new(&plant, bands, &clinical, step_length_m, speed_mps);
    if let Some(upward) = inputs.config.targets.upward_velocity_mps {
        targets.upward_velocity_mps = upward;
    }
    inputs.config.targets.step_length_m = Some(step_length_m);
    inputs.config.targets.speed_mps = Some(speed_mps);
    inputs.config.targets.upward_velocity_mps = Some(targets.upward_velocity_mps);
    let initial = cycle::initial_state(&plant, &targets, bands, &clinical);
    let body_weight_n = plant.model().params.gravity * plant.total_mass();
    let measured_gait = measured;
    Ok(Prepared {
        inputs,
        plant,
        targets,
        initial,
        clinical,
        body_weight_n,
        measured_gait,
        step_source,
        target_origin,
    })
}

/// How a simulation ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RunStatus {
    /// Every period ended by its event.
    Ok,
    /// The model fell.
    Fell,
    /// The plant diverged (a solver or integration failure).
    SolverFailed,
    /// A period's event did not come in time.
    Incomplete,
}

impl RunStatus {
    /// `ok`, `fell`, `solver_failed`, `incomplete`.
    pub fn name(self) -> &'static str {
        match self {
            RunStatus::Ok => "ok",
            RunStatus::Fell => "fell",
            RunStatus::SolverFailed => "solver_failed",
            RunStatus::Incomplete => "incomplete",
        }
    }
}

/// A finished simulation and its evaluation.
#[derive(Clone, Debug)]
pub struct Outcome {
    /// The raw result.
    pub result: CycleResult,
    /// Status.
    pub status: RunStatus,
    /// Why it failed, if it did.
    pub failure: Option<String>,
    /// Period-ending events.
    pub events: Vec<GaitEvent>,
    /// Metrics of each complete stride.
    pub strides: Vec<StrideMetrics>,
    /// Each complete stride against the acceptance bounds (same order as `strides`).
    pub acceptance: Vec<StrideAcceptance>,
    /// Clinical joint angles over the first cycle.
    pub cycles: Option<JointAngleCycles>,
    /// Comparison of the angle curves with the normative bands (Winter 2009).
    pub comparisons: Vec<CurveComparison>,
    /// Wall time of the simulation (s).
    pub wall_time_s: f64,
}

impl Outcome {
    /// How many complete strides meet every acceptance bound.
    pub fn strides_within_bounds(&self) -> usize {
        self.acceptance.iter().filter(|a| a.within_bounds).count()
    }
}

/// Runs the prepared simulation; `progress(periods_done, periods_total)` is called after every
/// period.
pub fn execute(prepared: &Prepared, progress: &mut dyn FnMut(usize, usize)) -> Outcome {
    let started = std::time::Instant::now();
    let settings =
        CycleSettings::strides(prepared.inputs.strides, prepared.inputs.record_interval_s);
    let result = simulate(prepared, &settings, progress);
    let wall_time_s = started.elapsed().as_secs_f64();
    evaluate(prepared, result, wall_time_s)
}

/// The prepared walk from its initial state (left heel strike) under `settings`, without
/// evaluation; `progress(periods_done, periods_total)` after every period.
pub fn simulate(
    prepared: &Prepared,
    settings: &CycleSettings,
    progress: &mut dyn FnMut(usize, usize),
) -> CycleResult {
    cycle::simulate(
        &prepared.plant,
        &prepared.inputs.config,
        &prepared.targets,
        prepared.initial.clone(),
        settings,
        progress,
    )
}

/// Evaluates a finished walk.
pub fn evaluate(prepared: &Prepared, result: CycleResult, wall_time_s: f64) -> Outcome {
    let (status, failure) = match result.periods.last().map(|p| (&p.end, p.kind, p.lead)) {
        None => (
            RunStatus::Incomplete,
            Some("no period was simulated".to_string()),
        ),
        Some((end, kind, lead)) => {
            // Which stride (counted from left heel strike, wherever the run's first period
            // sits in the cycle: a study may start at a later period), and how many of the
            // period's and the run's solves gave a plan that was applied (a walk no plan
            // drove is not the controller's fall).
            let first_place = result
                .periods
                .first()
                .and_then(|p| {
                    cycle::CYCLE
                        .iter()
                        .position(|&(k, l)| k == p.kind && l == p.lead)
                })
                .unwrap_or(0);
            let stride = (first_place + result.periods.len() - 1) / cycle::CYCLE.len() + 1;
            let solves = |p: &crate::mpc::PeriodResult| p.steps.iter().filter(|s| !s.held).count();
            let applied = |p: &crate::mpc::PeriodResult| solves(p) - p.failures();
            let last = result.periods.last().expect("a period");
            let (run_applied, run_solves) = result
                .periods
                .iter()
                .fold((0, 0), |(a, n), p| (a + applied(p), n + solves(p)));
            let in_run = if result.periods.len() > 1 {
                format!(", {run_applied} of {run_solves} in the run")
            } else {
                String::new()
            };
            let what = format!(
                "stride {stride}, {} ({} {}; plans applied: {} of {} solves in the period{in_run})",
                crate::mpc::period_label(kind, lead),
                kind_name(kind),
                lead.name(),
                applied(last),
                solves(last),
            );
            match end {
                PeriodEnd::Event { .. } if result.completed => (RunStatus::Ok, None),
                PeriodEnd::Event { .. } => (
                    RunStatus::Incomplete,
                    Some("the simulation stopped early".into()),
                ),
                PeriodEnd::Fell { time, reason, .. } => (
                    RunStatus::Fell,
                    Some(format!("fell in {what} at t = {time:.3} s: {reason}")),
                ),
                PeriodEnd::EventMissing { time } => (
                    RunStatus::Incomplete,
                    Some(format!(
                        "{what} did not reach its event by t = {time:.3} s (the period's longest allowed duration)"
                    )),
                ),
                PeriodEnd::Diverged { time } => (
                    RunStatus::SolverFailed,
                    Some(format!(
                        "the plant's state diverged in {what} at t = {time:.3} s"
                    )),
                ),
            }
        }
    };
    let events = evaluation::events(&result.periods);
    let strides = evaluation::stride_metrics(&prepared.plant, &result);
    let measured = prepared.measured_values();
    let acceptance: Vec<StrideAcceptance> = strides
        .iter()
        .map(|m| evaluation::acceptance::assess(m, measured))
        .collect();
    // One verdict per stride: the writers zip the two.
    debug_assert_eq!(acceptance.len(), strides.len());
    let cycles = evaluation::joint_angle_cycles(&result.samples, &strides, &prepared.clinical);
    let comparisons = cycles
        .as_ref()
        .map(|c| evaluation::compare_all(c, normative::angle_bands(AngleSource::Winter)))
        .unwrap_or_default();
    Outcome {
        result,
        status,
        failure,
        events,
        strides,
        acceptance,
        cycles,
        comparisons,
        wall_time_s,
    }
}

fn kind_name(kind: crate::mpc::PeriodKind) -> &'static str {
    match kind {
        crate::mpc::PeriodKind::DoubleSupport => "double support, leading",
        crate::mpc::PeriodKind::SingleSupport => "single support on the",
    }
}
