//! Parameter studies: many independent simulations run in parallel (rayon), their outcomes
//! tabulated.
//!
//! - `ic`: the thesis's single-support initial-condition study (4.1.1, Table 4.1): Subject 4,
//!   SS1 from 20 toe-off states with the pelvis at the table's positions relative to the
//!   stance heel, moving at 1.3854 m/s; success is heel strike at the step length within 2 %
//!   and no earlier contact of the swing foot.
//! - `actuation`: the torque-source study (4.1.2): Subject 2, SS1 from the end of a simulated
//!   DS1 with the actuation components of the four SS MPC joints switched off case by case.
//! - `costs`: the DS cost study (4.2): Subject 4, DS1 with the Sun target (pelvis velocity at
//!   toe-off), work on the COM, and dynamic effort; how much the joint trajectories differ.
//! - `laguerre`: the torque basis (issue evidence): Subject 2, SS1 from the end of DS1, one
//!   open-loop solve per basis (the thesis's Laguerre M = 6, a = 0.8, Laguerre variants, the
//!   cubic B-spline), with the sensitivity of the terminal step length and heel height to the
//!   decision vector, effort and peak torques; then the closed loop.
//! - `strides`: five strides of the acceptance cases: Subjects 1, 2 and 4, normal and with the right rigid
//!   AFO, each under nearly equal inputs (its double-support upward-velocity target moved by
//!   offsets of about 1e-6 m/s), how many whole strides each walks before a fall or stumble;
//!   or any one subject or condition (`stride_cases`), to see how far one run of it can be
//!   trusted.
//!
//! Each case is independent and its result depends on its inputs alone, so the tables are the
//! same for any number of jobs (timing columns aside, which `study.json` keeps apart).

use crate::cycle::{self, CycleSettings};
use crate::evaluation::GaitEvent;
use crate::mpc::{
    BasisKind, MpcConfig, PeriodEnd, PeriodKind, PeriodResult, PlanDiagnostics, StepStats,
    ToeOffRule, VelocityReference,
};
use crate::plant::{PlantSample, PlantState};
use crate::run::{self, Inputs, Prepared};
use crate::subject::{AngleSource, InputError, normative};
use serde::Serialize;
use std::fmt::Write as _;
use std::path::Path;

/// Which study.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum StudyKind {
    /// Initial conditions of single support (thesis Table 4.1).
    Ic,
    /// Actuation components (thesis 4.1.2).
    Actuation,
    /// Double-support cost functions (thesis 4.2).
    Costs,
    /// Torque bases (Laguerre vs B-spline).
    Laguerre,
    /// Five-stride walks of the six acceptance cases (or of a chosen subject and condition)
    /// under four nearly equal inputs.
    Strides,
}

impl StudyKind {
    /// `ic`, `actuation`, `costs`, `laguerre`, `strides`.
    pub fn name(self) -> &'static str {
        match self {
            StudyKind::Ic => "ic",
            StudyKind::Actuation => "actuation",
            StudyKind::Costs => "costs",
            StudyKind::Laguerre => "laguerre",
            StudyKind::Strides => "strides",
        }
    }
}

/// One simulation of a study.
#[derive(Clone, Debug)]
pub struct Case {
    /// Short name (a table row).
    pub name: String,
    /// The configuration preset the case runs (`default`, `faithful`).
    pub config: String,
    /// What distinguishes it: (parameter, value) pairs.
    pub parameters: Vec<(String, String)>,
    /// Plant, targets, configuration.
    pub prepared: Prepared,
    /// The state it starts from.
    pub initial: PlantState,
    /// Which periods it runs.
    pub settings: CycleSettings,
    /// Whether to start with a diagnostic open-loop solve of the first period.
    pub open_loop: bool,
}

/// What a single-support period achieved.
#[derive(Clone, Debug, Serialize)]
pub struct SingleSupportOutcome {
    /// Whether it ended by the swing foot's heel strike ahead of the stance foot.
    pub heel_strike: bool,
    /// Step length at the end (m).
    pub step_length_m: f64,
    /// Relative step-length error (%).
    pub step_error_pct: f64,
    /// Whether the swing foot touched the ground before (a scuff or a premature landing).
    pub early_contact: bool,
    /// When the first such contact came, after the period's start (s).
    pub early_contact_after_s: Option<f64>,
    /// Duration (s).
    pub duration_s: f64,
    /// Success: heel strike, step length within 2 %, no earlier contact.
    pub success: bool,
}

/// The outcome of one case.
#[derive(Clone, Debug, Serialize)]
#[cfg_attr(test, derive(Default))]
pub struct CaseOutcome {
    /// Name.
    pub name: String,
    /// Configuration preset.
    pub config: String,
    /// Single support: `hs_at_target` (heel strike, step within 2 %, no earlier contact),
    /// `premature_hs` (heel strike short of the target by more than 2 %), `hs_beyond_target`
    /// (heel strike past it by more than 2 %), `trip` (the swing foot touched the ground before
    /// its heel strike), `fall`, or `no_hs` (the period ended otherwise). Double support:
    /// `toe_off` or the run status. Full cycles: the run status.
    pub outcome: String,
    /// Stride metrics of the first full cycle, when the case ran one.
    pub metrics: Option<crate::evaluation::StrideMetrics>,
    /// The targets the case ran with (from the subject's measured gait, or Table 4.1): cycle
    /// time 2L/v (s) and step length L (m).
    pub targets: (f64, f64),
    /// Parameters.
    pub parameters: Vec<(String, String)>,
    /// `ok`, `fell`, `solver_failed`, `incomplete`.
    pub status: String,
    /// Why it failed.
    pub failure: Option<String>,
    /// Period-ending events.
    pub events: Vec<GaitEvent>,
    /// Single-support result, when the case ran one.
    pub single_support: Option<SingleSupportOutcome>,
    /// Pelvis forward and upward velocity at the end of the first period (m/s).
    pub end_pelvis_velocity_mps: [f64; 2],
    /// MPC steps, SQP iterations and unapplied solves over all periods.
    pub mpc_steps: usize,
    /// SQP iterations.
    pub sqp_iterations: usize,
    /// Solves not applied.
    pub failures: usize,
    /// Each complete stride (whole cycles before a fall, a stumble or a missing event):
    /// within every acceptance bound (`evaluation::acceptance`) or not.
    pub stride_verdicts: Vec<bool>,
    /// The open-loop solve's statistics and plan diagnostics.
    pub open_loop: Option<(StepStats, Option<PlanDiagnostics>)>,
    /// What `compared_angles` spans: `first_period`, or `first_stride` for a case of whole
    /// strides that completed its first four periods.
    pub compared_span: &'static str,
    /// Joint angles (deg, model convention) over `compared_span` at 101 evenly spaced times,
    /// for comparing cases (plots, RMS differences).
    #[serde(skip)]
    pub compared_angles: Vec<[f64; 6]>,
    /// Wall time (s).
    pub wall_time_s: f64,
}

impl CaseOutcome {
    /// The value of parameter `name`, if the case has it.
    pub fn parameter(&self, name: &str) -> Option<&str> {
        self.parameters
            .iter()
            .find(|(k, _)| k == name)
            .map(|(_, v)| v.as_str())
    }

    /// Complete strides.
    pub fn strides_completed(&self) -> usize {
        self.stride_verdicts.len()
    }

    /// Complete strides within every acceptance bound.
    pub fn strides_within_bounds(&self) -> usize {
        self.stride_verdicts.iter().filter(|&&w| w).count()
    }
}

fn load(subject: &str, condition: &str, config: MpcConfig) -> Result<Prepared, InputError> {
    let subject = crate::subject::load_subject(subject)?;
    let condition = crate::subject::load_condition(condition)?;
    let mut inputs = Inputs::new(subject, condition, config, 1);
    inputs.record_interval_s = 0.002;
    run::prepare(inputs)
}

/// Thesis Table 4.1: pelvis x, y (m) relative to the stance heel at toe-off; step length
/// 0.7345 m and pelvis speed 1.3854 m/s for all.
pub const TABLE_4_1: [[f64; 2]; 20] = [
    [-0.13616, 1.0699],
    [-0.42001, 0.94032],
    [-0.41074, 0.97891],
    [-0.37112, 0.95663],
    [-0.34705, 0.94385],
    [-0.28047, 0.95938],
    [-0.31293, 0.98134],
    [-0.34632, 1.0152],
    [-0.27879, 1.0461],
    [-0.25003, 1.0223],
    [-0.22071, 1.0062],
    [-0.16941, 1.0352],
    [-0.18462, 1.0808],
    [-0.17836, 1.0612],
    [-0.16389, 1.0417],
    [-0.15901, 1.0819],
    [-0.18873, 1.0486],
    [-0.36360, 0.97193],
    [-0.23249, 1.0283],
    [-0.4541, 0.95468],
];

/// Step length and pelvis speed of Table 4.1 (m, m/s).
pub const TABLE_4_1_STEP_SPEED: (f64, f64) = (0.7345, 1.3854);

/// The strides study's inputs: offsets (m/s) added to each case's resolved double-support
/// upward-velocity target (`[targets] upward_velocity_mps`: from normal gait unless the
/// base configuration gives it, then that value). With its
/// weight (1e3) a 1e-6 m/s offset changes the objective by about 1e-9 of its size, far
/// below anything a user could mean: the spread of the results over these inputs is the
/// closed loop's own sensitivity, the uncertainty of any one run's stride count.
pub const STRIDE_STUDY_OFFSETS_MPS: [f64; 4] = [0.0, 1e-6, -1e-6, 2e-6];

/// Strides each case of the strides study walks.
pub const STRIDE_STUDY_STRIDES: usize = 5;

/// The strides study's subjects and conditions by default: the six acceptance cases.
pub const STRIDE_STUDY_SUBJECTS: [&str; 3] = ["subject1", "subject2", "subject4"];
/// See [`STRIDE_STUDY_SUBJECTS`].
pub const STRIDE_STUDY_CONDITIONS: [&str; 2] = ["normal", "afo-right"];

/// The subjects and conditions of a strides study asked for one subject or condition or
/// both (`gait study strides --subject S --condition C`): the one given, else the defaults
/// ([`STRIDE_STUDY_SUBJECTS`], [`STRIDE_STUDY_CONDITIONS`]).
pub fn stride_selection<'a>(
    subject: Option<&'a str>,
    condition: Option<&'a str>,
) -> (Vec<&'a str>, Vec<&'a str>) {
    (
        subject.map_or_else(|| STRIDE_STUDY_SUBJECTS.to_vec(), |s| vec![s]),
        condition.map_or_else(|| STRIDE_STUDY_CONDITIONS.to_vec(), |c| vec![c]),
    )
}

/// The strides study's cases: every subject of `subjects` in every condition of
/// `conditions` (built-in names or files, as `gait simulate` takes them), each under every
/// offset of `offsets_mps` (m/s) added to its resolved double-support upward-velocity target,
/// each run exactly as `gait simulate --config` with the offset target would run it. The
/// cases are named by the subject's id and the condition's name (a built-in condition's
/// spelt as in [`STRIDE_STUDY_CONDITIONS`], `afo-right`).
pub fn stride_cases(
    base: &MpcConfig,
    subjects: &[&str],
    conditions: &[&str],
    offsets_mps: &[f64],
) -> Result<Vec<Case>, InputError> {
    // Each case prepared once, with its resolved target.
    let mut prepared_cases = Vec::new();
    for &subject in subjects {
        for &condition in conditions {
            let prepared = load(subject, condition, base.clone())?;
            // A built-in by its name (a condition's as the full study spells it,
            // `afo-right`, however it was given), a file by its subject id or condition name.
            let inputs = &prepared.inputs;
            let names = (
                inputs.subject.id.clone(),
                inputs.condition.builtin.map_or_else(
                    || inputs.condition.name.clone(),
                    |builtin| builtin.replace('_', "-"),
                ),
            );
            prepared_cases.push((names, prepared));
        }
    }
    let mut out = Vec::new();
    for (input, offset) in offsets_mps.iter().enumerate() {
        for ((id, condition_name), prepared) in &prepared_cases {
            let resolved = prepared.targets.upward_velocity_mps;
            let prepared = prepared
                .clone()
                .with_upward_velocity_target(resolved + offset);
            let initial = prepared.initial.clone();
            let record_interval_s = prepared.inputs.record_interval_s;
            out.push(Case {
                name: format!("{id}_{condition_name}_input{input}"),
                config: base.configuration.clone(),
                parameters: vec![
                    ("subject".into(), id.clone()),
                    ("condition".into(), condition_name.clone()),
                    ("input".into(), input.to_string()),
                    ("upward_velocity_offset_mps".into(), offset.to_string()),
                    (
                        "upward_velocity_target_mps".into(),
                        (resolved + offset).to_string(),
                    ),
                ],
                prepared,
                initial,
                settings: CycleSettings::strides(STRIDE_STUDY_STRIDES, record_interval_s),
                open_loop: false,
            });
        }
    }
    Ok(out)
}

fn single_support_only() -> CycleSettings {
    CycleSettings::period(1, 0.002)
}

/// The toe-off state of the initial-condition study with the pelvis at `pelvis` (x, y relative
/// to the stance heel, m): Table 4.1's step length and speed, Winter's normal angles adjusted
/// by inverse kinematics; `None` when no pose puts both feet where the study asks.
pub fn table_4_1_toe_off(prepared: &Prepared, pelvis: [f64; 2]) -> Option<PlantState> {
    let (step, speed) = TABLE_4_1_STEP_SPEED;
    cycle::toe_off_state(
        &prepared.plant,
        normative::angle_bands(AngleSource::Winter),
        &prepared.clinical,
        step,
        pelvis,
        speed,
        prepared.targets.cycle_time_s(),
    )
}

/// The first Table 4.1 pelvis position (in the table's order) that admits a toe-off pose for
/// `prepared`'s model, as a single-support start state (for derivative checks and benchmarks).
pub fn first_table_4_1_toe_off(prepared: &Prepared) -> Option<PlantState> {
    TABLE_4_1
        .iter()
        .find_map(|&pelvis| table_4_1_toe_off(prepared, pelvis))
}

/// The end state of DS1 simulated from the standard initial state (for the SS studies).
fn after_double_support(prepared: &Prepared) -> Option<PlantState> {
    let result = run::simulate(prepared, &CycleSettings::period(0, 0.01), &mut |_, _| {});
    matches!(result.periods.first()?.end, PeriodEnd::Event { .. }).then_some(result.last)
}

/// The cases of a study (configuration `base` for the study's MPC; the `costs` and `laguerre`
/// studies vary it).
pub fn cases(kind: StudyKind, base: &MpcConfig) -> Result<Vec<Case>, InputError> {
    cases_with_offsets(kind, base, &STRIDE_STUDY_OFFSETS_MPS)
}

/// [`cases`], the strides study with its upward-velocity offsets (m/s) given: other
/// offsets sample other inputs of the same closed loop (`gait study strides --offsets`); the
/// other studies ignore them.
pub fn cases_with_offsets(
    kind: StudyKind,
    base: &MpcConfig,
    strides_offsets_mps: &[f64],
) -> Result<Vec<Case>, InputError> {
    let mut out = Vec::new();
    match kind {
        StudyKind::Ic => {
            let (step, speed) = TABLE_4_1_STEP_SPEED;
            let other = if base.configuration == "faithful" {
                MpcConfig::default_preset()
            } else {
                MpcConfig::faithful_preset()
            };
            for preset in [base.clone(), other] {
                let mut config = preset;
                config.targets.step_length_m = Some(step);
                config.targets.speed_mps = Some(speed);
                let label = config.configuration.clone();
                let prepared = load("subject4", "normal", config)?;
                for (k, pelvis) in TABLE_4_1.iter().enumerate() {
                    let Some(initial) = table_4_1_toe_off(&prepared, *pelvis) else {
                        continue;
                    };
                    out.push(Case {
                        name: format!("{label}_trial{:02}", k + 1),
                        config: label.clone(),
                        parameters: vec![
                            ("trial".into(), (k + 1).to_string()),
                            ("pelvis_x_m".into(), pelvis[0].to_string()),
                            ("pelvis_y_m".into(), pelvis[1].to_string()),
                            (
                                "stance_toe_lift_m".into(),
                                stance_toe_lift(&prepared, &initial).to_string(),
                            ),
                        ],
                        prepared: prepared.clone(),
                        initial,
                        settings: single_support_only(),
                        open_loop: false,
                    });
                }
            }
        }
        StudyKind::Actuation => {
            let prepared = load("subject2", "normal", base.clone())?;
            let Some(initial) = after_double_support(&prepared) else {
                return Ok(out);
            };
            // Thesis 4.1.2's seven cases, on the four SS MPC joints of SS1 (left stance): the
            // stance ankle and the swing hip, knee and ankle.
            let joints = [5usize, 0, 1, 2];
            let variants: [(&str, [bool; 5]); 8] = [
                ("all_actuation", [true, true, true, true, true]),
                ("joint_actuation_off", [false, false, false, false, false]),
                ("passive_only", [true, false, false, false, false]),
                ("mpc_actuation_off", [true, true, true, false, false]),
                ("control_off", [true, true, true, true, false]),
                ("base_off", [true, true, true, false, true]),
                ("passive_off", [false, true, true, true, true]),
                ("joint_limits_off", [true, false, true, true, true]),
            ];
            for (name, [linear, limit, hard_stop, base_on, control]) in variants {
                let mut p = prepared.clone();
                p.inputs.config.mpc.base_torques = true;
                for &j in &joints {
                    let s = &mut p.plant.actuation.switches[j];
                    s.linear = linear;
                    s.limit = limit;
                    s.hard_stop = hard_stop;
                    s.base = base_on;
                    s.control = control;
                }
                out.push(Case {
                    name: name.into(),
                    config: p.inputs.config.configuration.clone(),
                    parameters: vec![
                        ("linear".into(), linear.to_string()),
                        ("limit".into(), limit.to_string()),
                        ("hard_stop".into(), hard_stop.to_string()),
                        ("base".into(), base_on.to_string()),
                        ("control".into(), control.to_string()),
                        ("initial_guess_nm".into(), "0".into()),
                    ],
                    prepared: p,
                    initial: initial.clone(),
                    settings: single_support_only(),
                    open_loop: false,
                });
            }
            // Thesis Fig. 4.7: the thesis's Laguerre controller (faithful preset) with its
            // coefficient initial guess scaled ×1 and ×100.
            for scale in [1.0, 100.0] {
                let mut p = prepared.clone();
                p.inputs.config = MpcConfig::faithful_preset();
                p.inputs.config.mpc.initial_coefficient_nm = scale;
                out.push(Case {
                    name: format!("laguerre_guess_x{scale}"),
                    config: "faithful".into(),
                    parameters: vec![
                        ("linear".into(), "true".into()),
                        ("limit".into(), "true".into()),
                        ("hard_stop".into(), "true".into()),
                        ("base".into(), "true".into()),
                        ("control".into(), "true".into()),
                        ("initial_guess_nm".into(), scale.to_string()),
                    ],
                    prepared: p,
                    initial: initial.clone(),
                    settings: single_support_only(),
                    open_loop: false,
                });
            }
        }
        StudyKind::Costs => {
            // Thesis 4.2 (Figs. 4.8–4.10): DS1 with each target under both toe-off rules for
            // Subjects 1, 2 and 4; then full cycles with each target (SS as configured).
            let targets = [
                ("sun_velocity", 1.0e3, 0.0, 0.0, 1e-6),
                ("thesis_velocity", 1.0e3, 1.0e3, 0.0, 1e-6),
                ("com_work", 0.0, 0.0, 1.0e-2, 1e-6),
                ("dynamic_effort", 0.0, 0.0, 0.0, 1.0e-2),
            ];
            let rules = [
                (ToeOffRule::LagToeUnloaded, "lag_toe_unloaded"),
                (ToeOffRule::LagToeUnloadedLeadToeDown, "lead_toe_down"),
            ];
            for subject in ["subject4", "subject2", "subject1"] {
                for (periods, rule_list) in [("ds1", &rules[..]), ("cycle", &rules[1..])] {
                    for &(rule, rule_name) in rule_list {
                        for (name, forward, upward, work, effort) in targets {
                            if periods == "cycle" && name == "thesis_velocity" {
                                continue;
                            }
                            let mut config = base.clone();
                            config.constraints.toe_off_rule = rule;
                            let c = &mut config.costs.double_support;
                            c.forward_velocity = forward;
                            c.upward_velocity = upward;
                            c.com_work = work;
                            c.effort = effort;
                            c.end_posture = 0.0;
                            if periods == "ds1" {
                                // The thesis's targets measure the pelvis; the full cycles keep
                                // the configured reference.
                                c.velocity_reference = VelocityReference::Pelvis;
                            }
                            let reference = format!("{:?}", c.velocity_reference);
                            let label = config.configuration.clone();
                            let prepared = load(subject, "normal", config)?;
                            let initial = prepared.initial.clone();
                            out.push(Case {
                                name: format!("{subject}_{periods}_{rule_name}_{name}"),
                                config: label,
                                parameters: vec![
                                    ("subject".into(), subject.into()),
                                    ("periods".into(), periods.into()),
                                    ("toe_off_rule".into(), rule_name.into()),
                                    ("target".into(), name.into()),
                                    ("velocity_reference".into(), reference),
                                ],
                                prepared,
                                initial,
                                settings: CycleSettings {
                                    strides: 1,
                                    record_interval_s: 0.002,
                                    first_period: 0,
                                    periods: (periods == "ds1").then_some(1),
                                },
                                open_loop: false,
                            });
                        }
                    }
                }
            }
        }
        StudyKind::Strides => {
            out = stride_cases(
                base,
                &STRIDE_STUDY_SUBJECTS,
                &STRIDE_STUDY_CONDITIONS,
                strides_offsets_mps,
            )?;
        }
        StudyKind::Laguerre => {
            let reference = load("subject2", "normal", base.clone())?;
            let Some(initial) = after_double_support(&reference) else {
                return Ok(out);
            };
            for (name, basis, functions, scaling) in [
                ("laguerre_m6_a0.8", BasisKind::Laguerre, 6usize, 0.8),
                ("laguerre_m6_a0.95", BasisKind::Laguerre, 6, 0.95),
                ("laguerre_m10_a0.8", BasisKind::Laguerre, 10, 0.8),
                ("laguerre_m10_a0.95", BasisKind::Laguerre, 10, 0.95),
                ("bspline_8", BasisKind::Bspline, 8, 0.8),
                ("bspline_12", BasisKind::Bspline, 12, 0.8),
            ] {
                let mut config = base.clone();
                config.mpc.basis = basis;
                config.mpc.basis_functions = functions;
                config.mpc.laguerre_scaling = scaling;
                let mut prepared = reference.clone();
                prepared.inputs.config = config;
                out.push(Case {
                    name: name.into(),
                    config: prepared.inputs.config.configuration.clone(),
                    parameters: vec![
                        ("basis".into(), format!("{basis:?}").to_lowercase()),
                        ("functions".into(), functions.to_string()),
                        (
                            "laguerre_scaling".into(),
                            if basis == BasisKind::Laguerre {
                                scaling.to_string()
                            } else {
                                "-".into()
                            },
                        ),
                    ],
                    prepared,
                    initial: initial.clone(),
                    settings: single_support_only(),
                    open_loop: true,
                });
            }
        }
    }
    Ok(out)
}

/// The open-loop diagnostic of a case's first period.
fn open_loop(case: &Case) -> (StepStats, Option<PlanDiagnostics>) {
    let p = &case.prepared;
    let mut controller = p.period_controller(case.settings.first_period % 4, &case.initial);
    controller.open_loop(&case.initial)
}

/// Runs one case.
pub fn run_case(case: &Case) -> CaseOutcome {
    let started = std::time::Instant::now();
    let diagnostics = case.open_loop.then(|| open_loop(case));
    let p = &case.prepared;
    let result = cycle::simulate(
        &p.plant,
        &p.inputs.config,
        &p.targets,
        case.initial.clone(),
        &case.settings,
        &mut |_, _| {},
    );
    let wall_time_s = started.elapsed().as_secs_f64();
    let mut prepared = p.clone();
    prepared.initial = case.initial.clone();
    let outcome = run::evaluate(&prepared, result, wall_time_s);
    let first = outcome.result.periods.first();
    let single_support = first
        .filter(|period| period.kind == PeriodKind::SingleSupport)
        .map(|period| {
            let q: [f64; 9] = std::array::from_fn(|i| period.end_state[i]);
            let points = p.plant.contact_positions(&q);
            let stance = crate::contact::heel_point(period.lead);
            let swing = crate::contact::heel_point(crate::mpc::law::other(period.lead));
            let step = points[swing][0] - points[stance][0];
            let target = p.targets.step_length_m;
            let heel_strike = matches!(period.end, PeriodEnd::Event { .. });
            let swing_foot = crate::contact::foot_of_point(swing);
            let early_contact_after_s = first_early_touchdown(period, swing_foot);
            let early_contact = early_contact_after_s.is_some();
            let step_error_pct = 100.0 * (step - target) / target;
            SingleSupportOutcome {
                heel_strike,
                step_length_m: step,
                step_error_pct,
                early_contact,
                early_contact_after_s,
                duration_s: period.end.time() - period.start_s,
                success: heel_strike && step_error_pct.abs() <= 2.0 && !early_contact,
            }
        });
    let end_pelvis_velocity_mps = first
        .map(|period| [period.end_state[9], period.end_state[10]])
        .unwrap_or([f64::NAN; 2]);
    // Whole strides are compared over the first stride (when its four periods ran and the
    // fourth ended at its event), anything else over its first period.
    let periods = &outcome.result.periods;
    let (compared_span, compared_angles) = match (case.settings.periods, periods.get(3)) {
        (None, Some(fourth)) if matches!(fourth.end, PeriodEnd::Event { .. }) => (
            "first_stride",
            period_joint_angles(
                &outcome.result.samples,
                periods[0].start_s,
                fourth.end.time(),
            ),
        ),
        _ => (
            "first_period",
            first
                .map(|period| {
                    period_joint_angles(&outcome.result.samples, period.start_s, period.end.time())
                })
                .unwrap_or_default(),
        ),
    };
    let outcome_label = match (&single_support, first.map(|p| p.kind)) {
        (Some(ss), _) => {
            if outcome.status == run::RunStatus::Fell {
                "fall"
            } else if ss.early_contact {
                "trip"
            } else if !ss.heel_strike {
                "no_hs"
            } else if ss.success {
                "hs_at_target"
            } else if ss.step_error_pct < 0.0 {
                "premature_hs"
            } else {
                "hs_beyond_target"
            }
        }
        (None, Some(PeriodKind::DoubleSupport)) if case.settings.periods == Some(1) => {
            if outcome.status == run::RunStatus::Ok {
                "toe_off"
            } else {
                outcome.status.name()
            }
        }
        _ => outcome.status.name(),
    }
    .to_string();
    CaseOutcome {
        name: case.name.clone(),
        config: case.config.clone(),
        outcome: outcome_label,
        metrics: outcome.strides.first().cloned(),
        targets: (p.targets.cycle_time_s(), p.targets.step_length_m),
        parameters: case.parameters.clone(),
        status: outcome.status.name().to_string(),
        failure: outcome.failure.clone(),
        events: outcome.events.clone(),
        single_support,
        end_pelvis_velocity_mps,
        mpc_steps: outcome.result.periods.iter().map(|p| p.steps.len()).sum(),
        sqp_iterations: outcome
            .result
            .periods
            .iter()
            .flat_map(|p| &p.steps)
            .map(|s| s.sqp_iterations)
            .sum(),
        failures: outcome.result.periods.iter().map(|p| p.failures()).sum(),
        stride_verdicts: outcome.acceptance.iter().map(|a| a.within_bounds).collect(),
        open_loop: diagnostics,
        compared_span,
        compared_angles,
        wall_time_s,
    }
}

/// Joint angles (deg, model convention: `q[3..9]`) at 101 evenly spaced times from `start_s`
/// to `end_s` (s), each from the sample nearest in time among those inside the period (a
/// multi-period run's later samples are not used); NaN where the period has no sample.
fn period_joint_angles(samples: &[PlantSample], start_s: f64, end_s: f64) -> Vec<[f64; 6]> {
    let inside: Vec<&PlantSample> = samples
        .iter()
        .filter(|s| s.t >= start_s - 1e-9 && s.t <= end_s + 1e-9)
        .collect();
    (0..=100)
        .map(|k| {
            let t = start_s + (end_s - start_s) * k as f64 / 100.0;
            inside
                .iter()
                .min_by(|a, b| (a.t - t).abs().total_cmp(&(b.t - t).abs()))
                .map(|s| std::array::from_fn(|j| s.q[3 + j].to_degrees()))
                .unwrap_or([f64::NAN; 6])
        })
        .collect()
}

/// Runs the cases on `jobs` threads (in order of the input, whatever the thread count);
/// `progress(done, total)` after each case.
pub fn run_cases(
    cases: &[Case],
    jobs: usize,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Vec<CaseOutcome> {
    use rayon::prelude::*;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs.max(1))
        .build()
        .expect("a thread pool");
    let done = std::sync::atomic::AtomicUsize::new(0);
    pool.install(|| {
        cases
            .par_iter()
            .map(|case| {
                let outcome = run_case(case);
                let n = done.fetch_add(1, std::sync::atomic::Ordering::SeqCst) + 1;
                progress(n, cases.len());
                outcome
            })
            .collect()
    })
}

/// RMS difference (deg) of two cases' compared joint angles; NaN when they span different
/// things (a first period against a first stride).
pub fn trajectory_difference(a: &CaseOutcome, b: &CaseOutcome) -> f64 {
    if a.compared_span != b.compared_span {
        return f64::NAN;
    }
    let (mut sum, mut n) = (0.0, 0usize);
    for (x, y) in a.compared_angles.iter().zip(&b.compared_angles) {
        for j in 0..6 {
            let d = x[j] - y[j];
            if d.is_finite() {
                sum += d * d;
                n += 1;
            }
        }
    }
    if n == 0 {
        f64::NAN
    } else {
        (sum / n as f64).sqrt()
    }
}

/// `study.csv`: one row per case (no timing: the same bytes for any number of jobs).
pub fn table_csv(outcomes: &[CaseOutcome]) -> String {
    let mut out = String::from("case,config");
    let parameter_names: Vec<String> = outcomes
        .first()
        .map(|o| o.parameters.iter().map(|(k, _)| k.clone()).collect())
        .unwrap_or_default();
    for name in &parameter_names {
        let _ = write!(out, ",{name}");
    }
    out.push_str(",status,outcome,events,ss_heel_strike,ss_step_length_m,ss_step_error_pct,ss_early_contact,ss_early_contact_after_s,ss_success,end_pelvis_vx_mps,end_pelvis_vy_mps,mpc_steps,sqp_iterations,unapplied_solves,strides_completed,strides_within_bounds,stride_verdicts");
    out.push_str(",target_cycle_time_s,target_step_length_m,cycle_time_s,step_length_left_m,step_length_right_m,stance_pct_left,stance_pct_right,double_support_pct");
    out.push_str(",open_loop_status,open_loop_iterations,open_loop_step_length_m,open_loop_heel_height_m,sensitivity_sv_max,sensitivity_sv_min,open_loop_effort,open_loop_peak_torque_nm\n");
    for o in outcomes {
        let _ = write!(out, "{},{}", o.name, o.config);
        for (_, v) in &o.parameters {
            let _ = write!(out, ",{v}");
        }
        let events: Vec<String> = o
            .events
            .iter()
            .map(|e| format!("{} {} {:.4}", e.kind.label(), e.side.name(), e.time_s))
            .collect();
        let _ = write!(out, ",{},{},{}", o.status, o.outcome, events.join("; "));
        match &o.single_support {
            Some(s) => {
                let _ = write!(
                    out,
                    ",{},{},{},{},{},{}",
                    s.heel_strike,
                    s.step_length_m,
                    s.step_error_pct,
                    s.early_contact,
                    s.early_contact_after_s
                        .map(|t| t.to_string())
                        .unwrap_or_default(),
                    s.success
                );
            }
            None => out.push_str(",,,,,,"),
        }
        let _ = write!(
            out,
            ",{},{},{},{},{},{},{},{}",
            o.end_pelvis_velocity_mps[0],
            o.end_pelvis_velocity_mps[1],
            o.mpc_steps,
            o.sqp_iterations,
            o.failures,
            o.strides_completed(),
            o.strides_within_bounds(),
            bounds_pattern(&o.stride_verdicts)
        );
        let _ = write!(out, ",{},{}", o.targets.0, o.targets.1);
        match &o.metrics {
            Some(m) => {
                let _ = write!(
                    out,
                    ",{},{},{},{},{},{}",
                    m.cycle_time_s,
                    m.step_length_left_m,
                    m.step_length_right_m,
                    m.stance_pct_left,
                    m.stance_pct_right,
                    m.double_support_pct
                );
            }
            None => out.push_str(",,,,,,"),
        }
        match &o.open_loop {
            Some((stats, diagnostics)) => {
                let _ = write!(out, ",{},{}", stats.status, stats.sqp_iterations);
                match diagnostics {
                    Some(d) => {
                        let (step, height, sv) = d
                            .terminal
                            .as_ref()
                            .map(|t| {
                                (
                                    t.step_length_m,
                                    t.heel_height_m,
                                    t.sensitivity_singular_values,
                                )
                            })
                            .unwrap_or((f64::NAN, f64::NAN, [f64::NAN; 2]));
                        let peak = d.peak_torque_nm.iter().cloned().fold(0.0, f64::max);
                        let _ = writeln!(
                            out,
                            ",{step},{height},{},{},{},{peak}",
                            sv[0], sv[1], d.effort
                        );
                    }
                    None => out.push_str(",,,,,,\n"),
                }
            }
            None => out.push_str(",,,,,,,,\n"),
        }
    }
    out
}

/// The region of reachable pelvis positions of the initial-condition study (thesis Fig. 4.3):
/// on a grid of pelvis positions relative to the stance heel, whether inverse kinematics finds
/// a Subject 4 toe-off pose for the Table 4.1 step length (both feet where the study puts
/// them; see [`cycle::toe_off_state`]) and with how much stance toe lift.
pub fn ic_region() -> Result<Vec<RegionPoint>, InputError> {
    let (step, speed) = TABLE_4_1_STEP_SPEED;
    let mut config = MpcConfig::default_preset();
    config.targets.step_length_m = Some(step);
    config.targets.speed_mps = Some(speed);
    let prepared = load("subject4", "normal", config)?;
    let mut out = Vec::new();
    for i in 0..=36 {
        for k in 0..=28 {
            let pelvis = [-0.7 + 0.025 * i as f64, 0.80 + 0.0125 * k as f64];
            let stance_toe_lift_m =
                table_4_1_toe_off(&prepared, pelvis).map(|s| stance_toe_lift(&prepared, &s));
            out.push(RegionPoint {
                pelvis_x_m: pelvis[0],
                pelvis_y_m: pelvis[1],
                stance_toe_lift_m,
            });
        }
    }
    Ok(out)
}

/// The height (m) of the left (stance) toe of a Table 4.1 toe-off state: 0 for a flat foot
/// (heights below 1 nm, the inverse kinematics' rounding, read as 0), positive where the foot
/// pivots on its heel to reach the pelvis position.
fn stance_toe_lift(prepared: &Prepared, state: &PlantState) -> f64 {
    let height = prepared.plant.contact_positions(&state.q)[3][1];
    if height < 1e-9 { 0.0 } else { height }
}

/// One grid point of [`ic_region`].
#[derive(Clone, Copy, Debug)]
pub struct RegionPoint {
    /// Pelvis x relative to the stance heel (m).
    pub pelvis_x_m: f64,
    /// Pelvis height (m).
    pub pelvis_y_m: f64,
    /// The stance toe's lift (m) of the toe-off pose, `None` where no pose reaches.
    pub stance_toe_lift_m: Option<f64>,
}

/// A reachable-region grid of [`ic_region`] (flat stance foot or heel pivot).
pub type Region = [RegionPoint];

/// Writes `study.csv`, `study.json` (the outcomes with timing, and the pairwise trajectory
/// differences), `summary.md` and `plots/` into `dir` (for `ic`, with `region` from
/// [`ic_region`], also `region.csv` and the region plot); returns the plain-text summary.
pub fn write(
    dir: &Path,
    kind: StudyKind,
    outcomes: &[CaseOutcome],
    region: Option<&Region>,
) -> std::io::Result<String> {
    // Only a folder a study wrote is replaced (see `run::check_replaceable`).
    run::check_replaceable(dir, run::STUDY_FOLDER)
        .map_err(|e| std::io::Error::new(std::io::ErrorKind::AlreadyExists, e.to_string()))?;
    // Into a hidden sibling first, renamed over `dir` at the end: nothing half-written.
    run::write_whole(
        dir,
        "study",
        // The caller names `dir` in its message.
        |_, e| e,
        |staging| fill(staging, kind, outcomes, region),
    )
}

fn fill(
    dir: &Path,
    kind: StudyKind,
    outcomes: &[CaseOutcome],
    region: Option<&Region>,
) -> std::io::Result<String> {
    std::fs::create_dir_all(dir)?;
    std::fs::write(dir.join("study.csv"), table_csv(outcomes))?;
    let differences: Vec<(String, String, f64)> = outcomes
        .iter()
        .enumerate()
        .flat_map(|(i, a)| {
            outcomes[i + 1..]
                .iter()
                .map(move |b| (a.name.clone(), b.name.clone(), trajectory_difference(a, b)))
        })
        .collect();
    let json = serde_json::json!({
        "study": kind.name(),
        "cases": outcomes,
        "rms_difference_deg": differences,
    });
    std::fs::write(
        dir.join("study.json"),
        serde_json::to_string_pretty(&json).expect("serialisable") + "\n",
    )?;
    let plots = write_plots(dir, kind, outcomes, region)?;
    let summary = summary_text(kind, outcomes, &differences);
    std::fs::write(
        dir.join("summary.md"),
        summary_markdown(kind, outcomes, &plots, &summary),
    )?;
    Ok(summary)
}

/// The study's pictures (PNG and SVG): for `ic` the reachable region (flat / heel pivot) with
/// the trials marked by outcome; for the others the right leg's hip, knee and ankle angles over
/// the compared span of up to ten cases (the first stride for `strides`, the first period
/// otherwise; for `costs`, the first subject's double supports); for `strides` also the
/// strides each case completed under every input. Returns the PNG names.
fn write_plots(
    dir: &Path,
    kind: StudyKind,
    outcomes: &[CaseOutcome],
    region: Option<&Region>,
) -> std::io::Result<Vec<String>> {
    let plots = dir.join("plots");
    std::fs::create_dir_all(&plots)?;
    let failed = |e: crate::plots::PlotError| std::io::Error::other(e.to_string());
    let mut written = Vec::new();
    if let (StudyKind::Ic, Some(region)) = (kind, region) {
        let reached = |flat: bool| -> Vec<(f64, f64)> {
            region
                .iter()
                .filter(|r| {
                    r.stance_toe_lift_m
                        .is_some_and(|lift| (lift == 0.0) == flat)
                })
                .map(|r| (r.pelvis_x_m, r.pelvis_y_m))
                .collect()
        };
        let (flat, pivot) = (reached(true), reached(false));
        let mut labels: Vec<String> = Vec::new();
        let mut groups: Vec<Vec<(f64, f64)>> = Vec::new();
        for o in outcomes {
            let label = format!("{}: {}", o.config, o.outcome);
            let (Some(x), Some(y)) = (o.parameter("pelvis_x_m"), o.parameter("pelvis_y_m")) else {
                continue;
            };
            let (Ok(x), Ok(y)) = (x.parse::<f64>(), y.parse::<f64>()) else {
                continue;
            };
            // Faithful markers are drawn slightly lower so that both configurations show.
            let y = if o.config == "faithful" { y - 0.004 } else { y };
            push_grouped(&mut labels, &mut groups, label, (x, y));
        }
        let mut all: Vec<(&str, &[(f64, f64)])> = vec![
            ("reachable, stance foot flat", flat.as_slice()),
            ("reachable, stance toe lifted", pivot.as_slice()),
        ];
        for (label, group) in labels.iter().zip(&groups) {
            all.push((label.as_str(), group.as_slice()));
        }
        let backgrounds = 2; // flat, lifted
        crate::plots::scatter(
            &plots.join("region"),
            &all,
            backgrounds,
            (crate::plots::Axis::Quantity, crate::plots::Axis::Quantity),
            "pelvis x relative to the stance heel (m)",
            "pelvis height (m)",
            "Single-support initial conditions (Subject 4, Table 4.1) by outcome",
        )
        .map_err(failed)?;
        written.push("plots/region.png".to_string());
        let mut csv = String::from("pelvis_x_m,pelvis_y_m,feasible,stance_toe_lift_m\n");
        for r in region {
            let (x, y) = (r.pelvis_x_m, r.pelvis_y_m);
            match r.stance_toe_lift_m {
                Some(lift) => writeln!(csv, "{x},{y},true,{lift}"),
                None => writeln!(csv, "{x},{y},false,"),
            }
            .expect("writing to a String cannot fail");
        }
        std::fs::write(dir.join("region.csv"), csv)?;
        return Ok(written);
    }
    if kind == StudyKind::Strides {
        strides_plot(&plots, outcomes).map_err(failed)?;
        written.push("plots/strides_completed.png".to_string());
    }
    let shown: Vec<&CaseOutcome> = outcomes
        .iter()
        .filter(|o| {
            kind != StudyKind::Costs
                || o.name
                    .starts_with(outcomes[0].name.split('_').next().unwrap_or(""))
                    && o.name.contains("_ds1_")
        })
        .filter(|o| !o.compared_angles.is_empty())
        .collect();
    // The strides study: the cases of its first input (the six, or the chosen ones; the
    // others are nearly equal inputs of the same cases, their outcomes in the table).
    let first_input = |o: &CaseOutcome| o.parameter("input").is_none_or(|input| input == "0");
    let shown: Vec<&CaseOutcome> = shown
        .into_iter()
        .filter(|o| kind != StudyKind::Strides || first_input(o))
        .collect();
    // One span per plot: the first stride where any case walked one, else the first period.
    let span_key = if shown.iter().any(|o| o.compared_span == "first_stride") {
        "first_stride"
    } else {
        "first_period"
    };
    let shown: Vec<&CaseOutcome> = shown
        .into_iter()
        .filter(|o| o.compared_span == span_key)
        .take(10)
        .collect();
    if shown.is_empty() {
        return Ok(written);
    }
    let labels: Vec<String> = shown.iter().map(|o| plot_label(kind, o)).collect();
    let span = span_key.replace('_', " ");
    let percent: Vec<f64> = (0..=100).map(f64::from).collect();
    for (joint, name) in [(0usize, "hip"), (1, "knee"), (2, "ankle")] {
        let values: Vec<Vec<f64>> = shown
            .iter()
            .map(|o| o.compared_angles.iter().map(|a| a[joint]).collect())
            .collect();
        let series: Vec<(&str, &[f64])> = labels
            .iter()
            .zip(&values)
            .map(|(label, v)| (label.as_str(), v.as_slice()))
            .collect();
        let stem = format!("right_{name}");
        crate::plots::line_plot(
            &plots.join(&stem),
            &percent,
            &series,
            &format!("% of the {span}"),
            &format!("right {name} angle, model convention (deg)"),
            &format!("Right {name} over the {span}, by case ({})", kind.name()),
        )
        .map_err(failed)?;
        written.push(format!("plots/{stem}.png"));
    }
    Ok(written)
}

/// Add `item` to the group named `label`, a new group (after the others) for a new label:
/// groups in the order their labels first appear.
fn push_grouped<T>(labels: &mut Vec<String>, groups: &mut Vec<Vec<T>>, label: String, item: T) {
    match labels.iter().position(|l| *l == label) {
        Some(i) => groups[i].push(item),
        None => {
            labels.push(label);
            groups.push(vec![item]);
        }
    }
}

/// A strides-study case's subject and condition, "subject condition" (its inputs aside).
fn case_label(outcome: &CaseOutcome) -> String {
    format!(
        "{} {}",
        outcome.parameter("subject").unwrap_or_default(),
        outcome.parameter("condition").unwrap_or_default()
    )
}

/// `outcomes` grouped by [`case_label`], the groups in the order their cases first appear.
fn outcomes_by_case(outcomes: &[CaseOutcome]) -> (Vec<String>, Vec<Vec<&CaseOutcome>>) {
    let (mut cases, mut groups) = (Vec::new(), Vec::new());
    for o in outcomes {
        push_grouped(&mut cases, &mut groups, case_label(o), o);
    }
    (cases, groups)
}

/// The strides study's outcome at a glance: per case (one colour each), the strides it
/// completed under each input (x: the input's number, 0 the given input unless `--offsets` moved it; the cases sit side by
/// side around it). `plots/strides_completed.png` and `.svg`.
fn strides_plot(plots: &Path, outcomes: &[CaseOutcome]) -> Result<(), crate::plots::PlotError> {
    let mut cases: Vec<String> = Vec::new();
    let mut points: Vec<Vec<(f64, f64)>> = Vec::new();
    for o in outcomes {
        let case = case_label(o);
        let Some(input) = o.parameter("input").and_then(|i| i.parse::<f64>().ok()) else {
            continue;
        };
        push_grouped(
            &mut cases,
            &mut points,
            case,
            (input, o.strides_completed() as f64),
        );
    }
    // Input 0 is the given input unless `--offsets` moved it.
    let given_input_first = outcomes.iter().any(|o| {
        o.parameter("input") == Some("0")
            && o.parameter("upward_velocity_offset_mps")
                .and_then(|v| v.parse::<f64>().ok())
                == Some(0.0)
    });
    // Side by side within ±0.25 of the input's number.
    let count = cases.len().max(1) as f64;
    for (index, group) in points.iter_mut().enumerate() {
        let shift = 0.5 * ((index as f64 + 0.5) / count - 0.5);
        group.iter_mut().for_each(|p| p.0 += shift);
    }
    let groups: Vec<(&str, &[(f64, f64)])> = cases
        .iter()
        .zip(&points)
        .map(|(case, group)| (case.as_str(), group.as_slice()))
        .collect();
    crate::plots::scatter(
        &plots.join("strides_completed"),
        &groups,
        0,
        (crate::plots::Axis::Index, crate::plots::Axis::Index),
        if given_input_first {
            "input (0 = as given; the offsets are in summary.md)"
        } else {
            "input (its upward-velocity offset is in summary.md)"
        },
        &format!("strides completed of {STRIDE_STUDY_STRIDES}"),
        "Strides completed before a fall or stumble, by case and input",
    )?;
    Ok(())
}

/// How long after a single support's start a touchdown of the swing foot, before any lift-off
/// of it, is taken as the start state's own contact (s): a Table 4.1 state has its swing toe
/// at the ground with its contact off, and the plant registers it in its first steps (in the
/// IC study within 0.1 ms, lifting off again within 7 ms; the scuffs it then finds last 12–19
/// ms and come 50 ms and more after the start).
const START_CONTACT_WINDOW_S: f64 = 0.002;

/// The time after the period's start (s) of the swing foot's first touchdown before the
/// period's event, if any: a scuff or a trip, even one the foot lifts off from again. A
/// single support starts with the swing foot off the ground (at toe-off) or at it (a Table
/// 4.1 state), so a touchdown counts once the foot has lifted off in the period or once
/// [`START_CONTACT_WINDOW_S`] has passed: only a first touchdown before any lift-off in the
/// period and within 2 ms of its start is the start's own contact. The window applies to a
/// period that starts after a toe-off too (then within 2.1 ms of the toe leaving the ground).
/// The period's end (its heel strike, or a stumble's touchdown) is not early.
fn first_early_touchdown(period: &PeriodResult, swing_foot: usize) -> Option<f64> {
    let end_time = period.end.time();
    let mut lifted = false;
    for e in &period.contact_events {
        if crate::contact::foot_of_point(e.point) != swing_foot {
            continue;
        }
        if !e.touchdown {
            lifted = true;
        } else if e.t < end_time - 1e-9 && (lifted || e.t > period.start_s + START_CONTACT_WINDOW_S)
        {
            return Some(e.t - period.start_s);
        }
    }
    None
}

/// A case's legend entry: its name, and for the strides study its subject, condition and
/// upward-velocity offset (the input it ran).
fn plot_label(kind: StudyKind, outcome: &CaseOutcome) -> String {
    match (
        kind,
        outcome.parameter("subject"),
        outcome.parameter("condition"),
        outcome.parameter("upward_velocity_offset_mps"),
    ) {
        (StudyKind::Strides, Some(subject), Some(condition), Some(offset)) => {
            format!("{subject} {condition}, offset {offset} m/s")
        }
        _ => outcome.name.clone(),
    }
}

/// `summary.md`: what the study asks, the thesis's answer, a table of the cases, the plots,
/// and the plain-text detail.
fn summary_markdown(
    kind: StudyKind,
    outcomes: &[CaseOutcome],
    plots: &[String],
    detail: &str,
) -> String {
    let mut out = String::new();
    let strides_question = if kind != StudyKind::Strides {
        String::new()
    } else {
        format!(
            "Five strides of {}, each under nearly equal inputs: its double-support upward-velocity target moved by small offsets (by default 0, +1e-6, -1e-6 and +2e-6 m/s, about 1e-9 of the objective; other offsets with `--offsets`; the detail below lists each input's). A stride counts when all four periods end by their events with no fall and no stumble (a step under `mpc.stumble_step_fraction` of the target); it is within the bounds when it also meets every single-cycle acceptance bound.",
            stride_study_cases(outcomes)
        )
    };
    let (question, thesis) = match kind {
        StudyKind::Ic => (
            "Single support of Subject 4 from the 20 initial conditions of thesis Table 4.1 (pelvis position relative to the stance heel at toe-off, step length 0.7345 m, speed 1.3854 m/s), with the default and the faithful configuration. The stance foot is flat where a flat foot reaches the pelvis position, else it pivots on its heel by the least toe lift that does (column stance_toe_lift_m).",
            "The thesis: 0 of 20 reached heel strike at the target step length.",
        ),
        StudyKind::Actuation => (
            "Single support of Subject 2 from the end of a simulated double support, with the joint-actuation components of the four MPC joints switched off case by case (thesis 4.1.2), and the thesis's Laguerre controller with its coefficient initial guess ×1 and ×100 (Fig. 4.7).",
            "The thesis: the joint angles were the same with and without the controller term, and a 100× initial guess changed nearly nothing.",
        ),
        StudyKind::Costs => (
            "Double support with the Sun target (pelvis forward velocity at toe-off), the thesis's (forward and upward velocity), work on the COM and dynamic effort, under both toe-off rules, for Subjects 1, 2 and 4; then full cycles with each target (thesis 4.2, Figs. 4.8–4.10).",
            "The thesis compared the targets over double support only; its cycle had no real toe-off or heel strike.",
        ),
        StudyKind::Strides => (
            strides_question.as_str(),
            "The thesis never completed one cycle.",
        ),
        StudyKind::Laguerre => (
            "Single support of Subject 2 with each torque basis: the thesis's Laguerre network (M = 6, a = 0.8), Laguerre variants and cubic B-splines; one open-loop solve with the sensitivity of the terminal step length and heel height to the decision vector, then the closed loop.",
            "The thesis used Laguerre M = 6, a = 0.8 added to base polynomials and never reached heel strike.",
        ),
    };
    let _ = writeln!(
        out,
        "# gait study {}

{question}

{thesis}
",
        kind.name()
    );
    let mut counts: Vec<(String, usize)> = Vec::new();
    for o in outcomes {
        let key = format!("{} / {}", o.config, o.outcome);
        match counts.iter_mut().find(|(k, _)| *k == key) {
            Some((_, n)) => *n += 1,
            None => counts.push((key, 1)),
        }
    }
    let _ = writeln!(
        out,
        "## Outcomes

| configuration / outcome | cases |
|---|---:|"
    );
    for (k, n) in &counts {
        let _ = writeln!(out, "| {k} | {n} |");
    }
    let _ = writeln!(
        out,
        "
## Cases

| case | configuration | status | outcome | SS step (m) | SS step error (%) | pelvis vx, vy at the first event (m/s) | cycle (s) | steps L / R (m) | stance L / R (%) | MPC steps | unapplied solves |
|---|---|---|---|---:|---:|---|---:|---|---|---:|---:|"
    );
    for o in outcomes {
        let (step, error) = o
            .single_support
            .as_ref()
            .map(|s| {
                (
                    format!("{:.4}", s.step_length_m),
                    format!("{:+.2}", s.step_error_pct),
                )
            })
            .unwrap_or_default();
        let (cycle, steps, stance) = o
            .metrics
            .as_ref()
            .map(|m| {
                (
                    format!("{:.3} (target {:.3})", m.cycle_time_s, o.targets.0),
                    format!(
                        "{:.3} / {:.3} (target {:.3})",
                        m.step_length_left_m, m.step_length_right_m, o.targets.1
                    ),
                    format!("{:.1} / {:.1}", m.stance_pct_left, m.stance_pct_right),
                )
            })
            .unwrap_or_default();
        let _ = writeln!(
            out,
            "| {} | {} | {} | {} | {step} | {error} | {:.3}, {:.3} | {cycle} | {steps} | {stance} | {} | {} |",
            o.name,
            o.config,
            o.status,
            o.outcome,
            o.end_pelvis_velocity_mps[0],
            o.end_pelvis_velocity_mps[1],
            o.mpc_steps,
            o.failures
        );
    }
    if !plots.is_empty() {
        let _ = writeln!(
            out,
            "
## Plots
"
        );
        for p in plots {
            let _ = writeln!(
                out,
                "![{p}]({p})
"
            );
        }
    }
    let _ = writeln!(
        out,
        "## Detail

```text
{detail}```"
    );
    out
}

fn summary_text(
    kind: StudyKind,
    outcomes: &[CaseOutcome],
    differences: &[(String, String, f64)],
) -> String {
    let mut out = String::new();
    let ok = outcomes.iter().filter(|o| o.status == "ok").count();
    let _ = writeln!(
        out,
        "study {}: {} cases, {} ended by their event",
        kind.name(),
        outcomes.len(),
        ok
    );
    let ss: Vec<&SingleSupportOutcome> = outcomes
        .iter()
        .filter_map(|o| o.single_support.as_ref())
        .collect();
    if !ss.is_empty() {
        let success = ss.iter().filter(|s| s.success).count();
        let _ = writeln!(
            out,
            "single support: {success}/{} reached heel strike with the step length within 2 % and no earlier contact",
            ss.len()
        );
    }
    for o in outcomes {
        let detail = match &o.single_support {
            Some(s) => format!(
                "HS {} step {:.4} m ({:+.2} %) early contact {}{} success {}",
                s.heel_strike,
                s.step_length_m,
                s.step_error_pct,
                s.early_contact,
                s.early_contact_after_s
                    .map(|t| format!(" (after {t:.3} s)"))
                    .unwrap_or_default(),
                s.success
            ),
            None => format!(
                "end pelvis velocity ({:.3}, {:.3}) m/s",
                o.end_pelvis_velocity_mps[0], o.end_pelvis_velocity_mps[1]
            ),
        };
        let _ = writeln!(out, "  {:<22} {:<13} {detail}", o.name, o.status);
        if let Some((stats, Some(d))) = &o.open_loop {
            let terminal = d
                .terminal
                .as_ref()
                .map(|t| {
                    format!(
                        "step {:.4} m heel {:+.4} m σ(∂end/∂z) = {:.3}/{:.3}",
                        t.step_length_m,
                        t.heel_height_m,
                        t.sensitivity_singular_values[0],
                        t.sensitivity_singular_values[1]
                    )
                })
                .unwrap_or_default();
            let peak = d.peak_torque_nm.iter().cloned().fold(0.0, f64::max);
            let _ = writeln!(
                out,
                "      open loop: {} after {} iterations; planned end {:.3} s after the start; {terminal}; effort {:.1} N²m²s; peak torque {:.1} N·m",
                stats.status,
                stats.sqp_iterations,
                d.end_time_s - stats.t,
                d.effort,
                peak
            );
        }
    }
    if kind == StudyKind::Strides {
        out.push_str(&strides_text(outcomes));
    }
    if kind == StudyKind::Costs || kind == StudyKind::Actuation {
        // Each case's angles span its first stride when it completed one, else its first
        // period (`CaseOutcome::compared_span`).
        let spans: Vec<&str> = outcomes.iter().map(|o| o.compared_span).collect();
        let span = match spans.first() {
            Some(&first) if spans.iter().all(|&s| s == first) => first.replace('_', " "),
            _ => "first stride where a case completed one, else first period".to_string(),
        };
        let _ = writeln!(
            out,
            "joint-angle RMS difference between cases over the {span} (deg):"
        );
        for (a, b, d) in differences {
            let _ = writeln!(out, "  {a} vs {b}: {d:.2}");
        }
    }
    out
}

/// One letter per complete stride: `y` within every acceptance bound, `n` not (`-` for none).
fn bounds_pattern(within: &[bool]) -> String {
    if within.is_empty() {
        return "-".into();
    }
    within.iter().map(|&w| if w { 'y' } else { 'n' }).collect()
}

/// Which cases a strides study walked: the six acceptance cases by their description, other selections
/// (`--subject`, `--condition`) as "subject condition" pairs in their order.
fn stride_study_cases(outcomes: &[CaseOutcome]) -> String {
    let (cases, _) = outcomes_by_case(outcomes);
    let six: Vec<String> = STRIDE_STUDY_SUBJECTS
        .iter()
        .flat_map(|&s| {
            STRIDE_STUDY_CONDITIONS
                .iter()
                .map(move |&c| format!("{s} {c}"))
        })
        .collect();
    if cases == six {
        return "Subjects 1, 2 and 4, normal and with the right rigid AFO (the acceptance cases)"
            .into();
    }
    cases.join(", ")
}

/// The strides study's totals: per input, the strides completed (within the bounds) of
/// every case and their sum; then the mean over the inputs.
fn strides_text(outcomes: &[CaseOutcome]) -> String {
    let mut out = String::new();
    let mut inputs: Vec<&str> = outcomes
        .iter()
        .filter_map(|o| o.parameter("input"))
        .collect();
    inputs.dedup();
    let _ = writeln!(
        out,
        "strides completed of {STRIDE_STUDY_STRIDES} per case (within the acceptance bounds; stride by stride, y within):"
    );
    let mut totals = Vec::new();
    for input in &inputs {
        let cases: Vec<&CaseOutcome> = outcomes
            .iter()
            .filter(|o| o.parameter("input") == Some(*input))
            .collect();
        let completed: usize = cases.iter().map(|o| o.strides_completed()).sum();
        let within: usize = cases.iter().map(|o| o.strides_within_bounds()).sum();
        totals.push(completed);
        let offset = cases
            .first()
            .and_then(|o| o.parameter("upward_velocity_offset_mps"))
            .unwrap_or_default();
        let per_case: Vec<String> = cases
            .iter()
            .map(|o| {
                format!(
                    "{} {} ({}, {})",
                    case_label(o),
                    o.strides_completed(),
                    o.strides_within_bounds(),
                    bounds_pattern(&o.stride_verdicts)
                )
            })
            .collect();
        let _ = writeln!(
            out,
            "  input {input} (offset {offset} m/s): {completed} of {} ({within}); {}",
            STRIDE_STUDY_STRIDES * cases.len(),
            per_case.join(", ")
        );
    }
    if !totals.is_empty() {
        let mean = totals.iter().sum::<usize>() as f64 / totals.len() as f64;
        let cases_per_input = outcomes.len() as f64 / totals.len() as f64;
        let _ = writeln!(
            out,
            "mean over the inputs: {mean:.2} of {:.0} strides ({:.2} per case)",
            STRIDE_STUDY_STRIDES as f64 * cases_per_input,
            mean / cases_per_input
        );
    }
    if inputs.len() > 1 {
        out.push_str(&stride_spread_text(outcomes));
    }
    out
}

/// Per case of the strides study, the range over its inputs of the strides completed and of
/// the first cycle's metrics: how far one run of that case can be trusted.
fn stride_spread_text(outcomes: &[CaseOutcome]) -> String {
    let mut out = String::from(
        "spread over the inputs, per case (strides completed; first cycle: cycle time, steps \
         L / R, stance L / R):\n",
    );
    let (cases, groups) = outcomes_by_case(outcomes);
    for (case, runs) in cases.iter().zip(&groups) {
        let strides: Vec<f64> = runs.iter().map(|o| o.strides_completed() as f64).collect();
        let metrics: Vec<&crate::evaluation::StrideMetrics> =
            runs.iter().filter_map(|o| o.metrics.as_ref()).collect();
        let range = |values: &[f64], digits: usize| {
            let low = values.iter().copied().fold(f64::INFINITY, f64::min);
            let high = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            format!("{low:.digits$}–{high:.digits$}")
        };
        let mean = strides.iter().sum::<f64>() / strides.len() as f64;
        let mut line = format!("  {case}: strides {} (mean {mean:.2})", range(&strides, 0));
        if metrics.is_empty() {
            line.push_str("; no first cycle completed");
        } else {
            let of = |f: fn(&crate::evaluation::StrideMetrics) -> f64| -> Vec<f64> {
                metrics.iter().map(|m| f(m)).collect()
            };
            let _ = write!(
                line,
                "; {} of {} first cycles: cycle {} s, steps L {} m / R {} m, stance L {} % / R {} %",
                metrics.len(),
                runs.len(),
                range(&of(|m| m.cycle_time_s), 3),
                range(&of(|m| m.step_length_left_m), 3),
                range(&of(|m| m.step_length_right_m), 3),
                range(&of(|m| m.stance_pct_left), 1),
                range(&of(|m| m.stance_pct_right), 1),
            );
        }
        out.push_str(&line);
        out.push('\n');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A strides case is prepared once and given its offset target afterwards: the same
    /// plant, targets, initial state and resolved configuration as preparing it with the
    /// offset target in its configuration.
    #[test]
    fn an_offset_target_prepares_like_a_configured_one() {
        let base = MpcConfig::default_preset();
        let cases = stride_cases(&base, &["subject2"], &["afo-right"], &[3e-6]).unwrap();
        let [case] = &cases[..] else {
            panic!("one case")
        };
        let target = case.prepared.targets.upward_velocity_mps;
        let mut config = base.clone();
        config.targets.upward_velocity_mps = Some(target);
        let configured = load("subject2", "afo-right", config).unwrap();
        assert_eq!(format!("{:?}", case.prepared), format!("{configured:?}"));
        assert_eq!(
            format!("{:?}", case.initial),
            format!("{:?}", configured.initial)
        );
        let resolved = load("subject2", "afo-right", base).unwrap();
        assert_eq!(target, resolved.targets.upward_velocity_mps + 3e-6);
    }

    /// A touchdown of the swing foot before the heel strike is early even when the foot lifts
    /// off again (a scuff); the start state's own toe contact, the heel strike itself and the
    /// stance foot's contacts are not.
    #[test]
    fn a_scuff_before_heel_strike_is_an_early_contact() {
        let touch = |t: f64, point: usize, touchdown: bool| crate::plant::ContactEvent {
            t,
            point,
            touchdown,
        };
        // Left stance (points 2, 3), right swing (points 0 heel, 1 toe), from 0.1 s.
        let mut period = PeriodResult {
            kind: PeriodKind::SingleSupport,
            lead: crate::subject::Side::Left,
            start_s: 0.1,
            end: PeriodEnd::Event {
                time: 0.5,
                point: 0,
            },
            steps: Vec::new(),
            contact_events: vec![
                touch(0.2, 3, true),
                touch(0.3, 2, false),
                touch(0.5, 0, true),
            ],
            start_state: [0.0; 2 * crate::model::NQ],
            end_state: [0.0; 2 * crate::model::NQ],
            first_plan: None,
            mpc_joints: Vec::new(),
        };
        let swing = crate::contact::foot_of_point(0);
        assert_eq!(first_early_touchdown(&period, swing), None);
        // The swing toe scuffs at 0.2 s and lifts off at 0.202 s.
        period.contact_events = vec![
            touch(0.2, 1, true),
            touch(0.202, 1, false),
            touch(0.3, 2, false),
            touch(0.5, 0, true),
        ];
        let after = first_early_touchdown(&period, swing).expect("an early contact");
        assert!((after - 0.1).abs() < 1e-12, "{after}");
        // The start state's own contact (a Table 4.1 state's toe at the ground) is not a
        // scuff; a touchdown after it has lifted off is.
        period.contact_events = vec![touch(0.1001, 1, true), touch(0.5, 0, true)];
        assert_eq!(first_early_touchdown(&period, swing), None);
        period.contact_events = vec![
            touch(0.1001, 1, true),
            touch(0.15, 1, false),
            touch(0.16, 1, true),
            touch(0.5, 0, true),
        ];
        let after = first_early_touchdown(&period, swing).expect("an early contact");
        assert!((after - 0.06).abs() < 1e-12, "{after}");
        // A stumble's touchdown ends the period and is not early either.
        period.end = PeriodEnd::Fell {
            time: 0.5,
            reason: "stumble".into(),
            touchdown: Some(0),
        };
        period.contact_events = vec![touch(0.5, 0, true)];
        assert_eq!(first_early_touchdown(&period, swing), None);
    }

    /// The first period's angles come from its own samples only: a later period's samples
    /// (here a knee at 90 deg) never appear, and the 101 times span the period, not the run.
    #[test]
    fn period_joint_angles_stays_inside_the_period() {
        let sample = |t: f64, knee_deg: f64| PlantSample {
            t,
            q: std::array::from_fn(|i| if i == 4 { knee_deg.to_radians() } else { 0.0 }),
            qd: [0.0; crate::model::NQ],
            torques: Default::default(),
            contact_forces: [[0.0; 2]; crate::contact::NP],
            contact_positions: [[0.0; 2]; crate::contact::NP],
            com: [0.0; 2],
            com_velocity: [0.0; 2],
        };
        // First period 0-0.1 s with the knee going 0 -> 10 deg; a second period to 1 s at 90.
        let mut samples: Vec<_> = (0..=10)
            .map(|k| sample(0.01 * k as f64, k as f64))
            .collect();
        samples.extend((1..=90).map(|k| sample(0.1 + 0.01 * k as f64, 90.0)));
        let angles = period_joint_angles(&samples, 0.0, 0.1);
        assert_eq!(angles.len(), 101);
        assert!((angles[0][1] - 0.0).abs() < 1e-12);
        assert!((angles[50][1] - 5.0).abs() < 1e-9);
        assert!((angles[100][1] - 10.0).abs() < 1e-9);
        assert!(angles.iter().all(|a| a[1] <= 10.0 + 1e-9));
        // No sample inside: NaN, not a neighbour from outside.
        assert!(
            period_joint_angles(&samples, 2.0, 3.0)
                .iter()
                .all(|a| a[1].is_nan())
        );
    }

    /// Cases are compared only over the same span: a first stride against a first period
    /// has no RMS difference; the same span gives the RMS over the joints and times.
    #[test]
    fn trajectory_differences_compare_like_spans() {
        let case = |span: &'static str, knee: f64| CaseOutcome {
            compared_span: span,
            compared_angles: vec![[0.0, knee, 0.0, 0.0, 0.0, 0.0]; 101],
            ..Default::default()
        };
        let d = trajectory_difference(&case("first_stride", 6.0), &case("first_stride", 0.0));
        assert!((d - 6.0 / 6f64.sqrt()).abs() < 1e-12, "{d}");
        assert!(
            trajectory_difference(&case("first_stride", 6.0), &case("first_period", 0.0)).is_nan()
        );
    }

    /// A strides case's legend names its subject, condition and input offset; other
    /// studies' cases their name.
    #[test]
    fn strides_plot_labels_name_the_input() {
        let case = CaseOutcome {
            name: "subject1_normal_input1".into(),
            parameters: vec![
                ("subject".into(), "subject1".into()),
                ("condition".into(), "normal".into()),
                ("input".into(), "1".into()),
                ("upward_velocity_offset_mps".into(), "0.000003".into()),
            ],
            ..Default::default()
        };
        assert_eq!(
            plot_label(StudyKind::Strides, &case),
            "subject1 normal, offset 0.000003 m/s"
        );
        assert_eq!(case.parameter("input"), Some("1"));
        assert_eq!(plot_label(StudyKind::Ic, &case), "subject1_normal_input1");
    }

    /// The strides plot is written (PNG and SVG) with one group per case over all inputs.
    #[test]
    fn strides_plot_shows_every_input() {
        let case = |subject: &str, input: &str, strides: usize| CaseOutcome {
            name: format!("{subject}_normal_input{input}"),
            parameters: vec![
                ("subject".into(), subject.into()),
                ("condition".into(), "normal".into()),
                ("input".into(), input.into()),
            ],
            stride_verdicts: vec![true; strides],
            ..Default::default()
        };
        let outcomes = [
            case("subject1", "0", 5),
            case("subject2", "0", 2),
            case("subject1", "1", 3),
            case("subject2", "1", 0),
        ];
        let dir = std::env::temp_dir().join(format!("gaitmpc-strides-plot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        strides_plot(&dir, &outcomes).expect("the strides plot draws");
        let svg = std::fs::read_to_string(dir.join("strides_completed.svg")).unwrap();
        assert!(dir.join("strides_completed.png").is_file());
        assert!(svg.contains("subject1 normal") && svg.contains("subject2 normal"));
        // One marker per case and input (and one per legend entry).
        assert_eq!(svg.matches("<circle").count(), outcomes.len() + 2, "{svg}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// The strides study: the six cases under each input, whole strides with the stumble
    /// test on, the first input the configuration as given and the others its resolved
    /// upward-velocity target moved by the offsets.
    #[test]
    fn the_strides_study_offsets_the_resolved_target() {
        let cases = cases(StudyKind::Strides, &MpcConfig::default_preset()).expect("inputs");
        assert_eq!(cases.len(), 6 * STRIDE_STUDY_OFFSETS_MPS.len());
        for (k, offset) in STRIDE_STUDY_OFFSETS_MPS.iter().enumerate() {
            let block = &cases[k * 6..(k + 1) * 6];
            for (case, reference) in block.iter().zip(&cases[..6]) {
                let moved = case.prepared.targets.upward_velocity_mps
                    - reference.prepared.targets.upward_velocity_mps;
                assert!((moved - offset).abs() < 1e-12, "{}: {moved}", case.name);
                assert_eq!(case.settings.strides, STRIDE_STUDY_STRIDES);
                // Whole strides: the stumble test applies (cycle::stumble_test).
                assert!(case.settings.periods.is_none(), "whole strides");
            }
        }
        let given = load("subject2", "normal", MpcConfig::default_preset()).expect("inputs");
        assert_eq!(
            cases[2].prepared.targets.upward_velocity_mps, given.targets.upward_velocity_mps,
            "{}",
            cases[2].name
        );
        // Other offsets (`--offsets`): one input per offset, from the same resolved targets.
        let other = cases_with_offsets(StudyKind::Strides, &MpcConfig::default_preset(), &[3e-6])
            .expect("inputs");
        assert_eq!(other.len(), 6);
        for (case, reference) in other.iter().zip(&cases[..6]) {
            let moved = case.prepared.targets.upward_velocity_mps
                - reference.prepared.targets.upward_velocity_mps;
            assert!((moved - 3e-6).abs() < 1e-12, "{}: {moved}", case.name);
            assert_eq!(case.name, reference.name);
        }
        assert_eq!(cases[1].name, "subject1_afo-right_input0");
    }

    /// `--subject`, `--condition`: the chosen cases only, a file named by its subject id (not
    /// its file name), a built-in condition spelt as in the full study however it is given;
    /// each the same run as the full study's; the summary names them.
    #[test]
    fn the_strides_study_walks_a_chosen_subject_and_condition() {
        let base = MpcConfig::default_preset();
        let full = cases(StudyKind::Strides, &base).expect("inputs");
        // Subject 2 under another id, in a file of another name.
        let dir = std::env::temp_dir().join(format!("gaitmpc-stride-cases-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("walker.toml");
        let text = crate::subject::builtin_subject_text("subject2").expect("a built-in");
        std::fs::write(
            &file,
            text.replacen("id = \"subject2\"", "id = \"mine\"", 1),
        )
        .unwrap();
        let chosen = stride_cases(
            &base,
            &[file.to_str().unwrap()],
            &["afo_right", "subjects/conditions/normal.toml"],
            &[0.0, 2e-6],
        )
        .expect("inputs");
        std::fs::remove_dir_all(&dir).unwrap();
        let names: Vec<&str> = chosen.iter().map(|c| c.name.as_str()).collect();
        assert_eq!(
            names,
            [
                "mine_afo-right_input0",
                "mine_normal_input0",
                "mine_afo-right_input1",
                "mine_normal_input1",
            ]
        );
        // The same runs as the full study's Subject 2 at input 0 and input 3 (offset 2e-6):
        // the parameters but the subject's name and the input's number, the targets, the
        // start and the settings.
        for (case, reference) in chosen
            .iter()
            .zip([&full[3], &full[2], &full[21], &full[20]])
        {
            let at = format!("{} against {}", case.name, reference.name);
            assert_eq!(
                case.parameters[0],
                ("subject".into(), "mine".into()),
                "{at}"
            );
            // The input's number differs (the chosen offsets are numbered afresh).
            assert_eq!(case.parameters[1], reference.parameters[1], "{at}");
            assert_eq!(case.parameters[3..], reference.parameters[3..], "{at}");
            assert_eq!(
                case.prepared.targets.upward_velocity_mps.to_bits(),
                reference.prepared.targets.upward_velocity_mps.to_bits(),
                "{at}"
            );
            assert_eq!(
                case.prepared.targets.step_length_m.to_bits(),
                reference.prepared.targets.step_length_m.to_bits(),
                "{at}"
            );
            assert_eq!(case.initial.q, reference.initial.q, "{at}");
            assert_eq!(case.initial.qd, reference.initial.qd, "{at}");
            assert_eq!(case.settings.strides, reference.settings.strides, "{at}");
        }
        // One flag alone: the other list stays the default's.
        assert_eq!(
            stride_selection(Some("me.toml"), None),
            (vec!["me.toml"], STRIDE_STUDY_CONDITIONS.to_vec())
        );
        assert_eq!(
            stride_selection(None, Some("brace")),
            (STRIDE_STUDY_SUBJECTS.to_vec(), vec!["brace"])
        );
        let outcome = |name: &str, subject: &str, condition: &str| CaseOutcome {
            name: name.into(),
            parameters: vec![
                ("subject".into(), subject.into()),
                ("condition".into(), condition.into()),
            ],
            ..CaseOutcome::default()
        };
        // The spread over the inputs: strides and the first cycle's metrics, min–max.
        let stride = |cycle_time_s: f64, step_m: f64| crate::evaluation::StrideMetrics {
            start_s: 0.0,
            cycle_time_s,
            stride_length_m: 2.0 * step_m,
            step_length_left_m: step_m,
            step_length_right_m: step_m + 0.01,
            speed_mps: 1.0,
            cadence_steps_per_min: 100.0,
            stance_pct_left: 60.0,
            stance_pct_right: 61.25,
            double_support_pct: 20.0,
            event_times_s: [0.1, 0.5, 0.6, cycle_time_s],
        };
        let walked = |input: &str, verdicts: Vec<bool>, metrics| CaseOutcome {
            parameters: vec![
                ("subject".into(), "me".into()),
                ("condition".into(), "brace".into()),
                ("input".into(), input.into()),
            ],
            stride_verdicts: verdicts,
            metrics,
            ..CaseOutcome::default()
        };
        let runs = [
            walked("0", vec![true], Some(stride(1.2, 0.7))),
            walked("1", vec![true, false, false], Some(stride(1.25, 0.72))),
            walked("2", vec![], None),
        ];
        let text = strides_text(&runs);
        assert!(
            text.contains(
                "  me brace: strides 0–3 (mean 1.33); 2 of 3 first cycles: cycle 1.200–1.250 s, \
                 steps L 0.700–0.720 m / R 0.710–0.730 m, stance L 60.0–60.0 % / R 61.2–61.2 %"
            ),
            "{text}"
        );
        assert!(
            !strides_text(&runs[..1]).contains("spread"),
            "one input: no spread"
        );
        let none = [walked("0", vec![], None), walked("1", vec![], None)];
        assert!(strides_text(&none).contains("me brace: strides 0–0 (mean 0.00); no first cycle"));
        let one = [outcome("a", "me", "brace"), outcome("b", "me", "brace")];
        assert_eq!(stride_study_cases(&one), "me brace");
        let parameter = |case: &Case, key: &str| {
            let (_, value) = case.parameters.iter().find(|(k, _)| k == key).expect(key);
            value.clone()
        };
        let six: Vec<CaseOutcome> = full[..6]
            .iter()
            .map(|c| {
                outcome(
                    &c.name,
                    &parameter(c, "subject"),
                    &parameter(c, "condition"),
                )
            })
            .collect();
        assert!(stride_study_cases(&six).contains("the acceptance cases"));
    }
}
