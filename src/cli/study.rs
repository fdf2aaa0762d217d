//! `gait study`: parameter studies run in parallel.

use super::CliError;
use gaitmpc::run;
use gaitmpc::study::{self, StudyKind};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::PathBuf;
use std::process::ExitCode;

/// Which study.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum StudyArg {
    /// Single-support initial conditions (thesis 4.1.1, Table 4.1), Subject 4.
    Ic,
    /// Actuation components switched off case by case (thesis 4.1.2), Subject 2.
    Actuation,
    /// Double-support cost functions (thesis 4.2), Subject 4.
    Costs,
    /// Torque bases: Laguerre (the thesis's and variants) against cubic B-splines.
    Laguerre,
    /// Five strides of the six acceptance cases (or of `--subject`, `--condition`) under four
    /// nearly equal inputs (about 3 minutes on two cores for the six).
    Strides,
}

/// Arguments of `gait study`.
#[derive(clap::Args, Debug)]
pub struct StudyArgs {
    /// The study.
    pub kind: StudyArg,
    /// Output folder (default: studies/KIND).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Parallel jobs, 1 to 256 (default: the number of cores, at most 256). The tables do not depend on it.
    #[arg(long, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..=256))]
    pub jobs: Option<usize>,
    /// MPC configuration the study starts from (default: the `default` preset). Some cases
    /// set what they study over it: ic also runs the other preset, actuation turns base
    /// torques on (it switches them off case by case), laguerre runs the thesis's cases in
    /// the `faithful` preset. A run's config.toml has its [targets] dropped (each case
    /// resolves its own).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// No progress bar.
    #[arg(long, short)]
    pub quiet: bool,
    /// Replace the output folder if it exists.
    #[arg(long)]
    pub force: bool,
    /// Strides study only: the offsets (m/s, comma-separated, each within ±1e-3) added to
    /// each case's double-support upward-velocity target, one input per offset (default
    /// 0,1e-6,-1e-6,2e-6). Other offsets sample other runs of the same closed loop.
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    pub offsets: Option<Vec<f64>>,
    /// Strides study only: walk this subject (a built-in name or a subject file) instead of
    /// Subjects 1, 2 and 4: the spread of its strides over the inputs is how far one
    /// `gait simulate --strides 5` of it can be trusted.
    #[arg(long)]
    pub subject: Option<String>,
    /// Strides study only: this condition (a built-in name or a condition file) instead of
    /// both normal and afo-right.
    #[arg(long)]
    pub condition: Option<String>,
}

/// Runs `gait study`.
pub fn run(args: &StudyArgs) -> Result<ExitCode, CliError> {
    let kind = match args.kind {
        StudyArg::Ic => StudyKind::Ic,
        StudyArg::Actuation => StudyKind::Actuation,
        StudyArg::Costs => StudyKind::Costs,
        StudyArg::Laguerre => StudyKind::Laguerre,
        StudyArg::Strides => StudyKind::Strides,
    };
    let (mut base, resolved_run) = super::load_config(args.config.as_deref())?;
    if let (Some(path), Some(run)) = (&args.config, &resolved_run) {
        // A run's `config.toml` holds that run's resolved targets; a study resolves each of
        // its cases' own (several subjects, conditions and inputs), so they are dropped.
        if base.targets != Default::default() {
            eprintln!(
                "warning: {} is the resolved configuration of a run of subject {}, condition {}; \
                 the study ignores that run's [targets] and resolves each case's own (the \
                 file's other settings apply)",
                path.display(),
                run.subject,
                run.condition
            );
            base.targets = Default::default();
        }
    }
    let jobs = args.jobs.unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map(|n| n.get().min(256))
            .unwrap_or(1)
    });
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("studies/{}", kind.name())));
    run::check_output_folder(&out, run::STUDY_FOLDER, args.force)
        .map_err(|e| CliError::Input(e.to_string()))?;
    let offsets = match (&args.offsets, kind) {
        (None, _) => study::STRIDE_STUDY_OFFSETS_MPS.to_vec(),
        (Some(_), k) if k != StudyKind::Strides => {
            return Err(CliError::Input(format!(
                "--offsets: only the strides study takes offsets (not {})",
                kind.name()
            )));
        }
        (Some(list), _) => {
            if list.is_empty() {
                return Err(CliError::Input(
                    "--offsets: give at least one offset".into(),
                ));
            }
            if let Some(bad) = list.iter().find(|o| !(o.is_finite() && o.abs() <= 1e-3)) {
                let shown = if bad.is_infinite() {
                    format!("{bad} (infinite, or beyond the range of 64-bit floats)")
                } else {
                    bad.to_string()
                };
                return Err(CliError::Input(format!(
                    "--offsets: {shown} is outside the allowed range [-1e-3, 1e-3] m/s"
                )));
            }
            list.clone()
        }
    };
    let only_strides = |flag: &str| {
        CliError::Input(format!(
            "--{flag}: only the strides study takes a {flag} (not {})",
            kind.name()
        ))
    };
    let cases = match (&args.subject, &args.condition) {
        (None, None) => study::cases_with_offsets(kind, &base, &offsets)?,
        _ if kind != StudyKind::Strides => {
            return Err(only_strides(if args.subject.is_some() {
                "subject"
            } else {
                "condition"
            }));
        }
        (subject, condition) => {
            let (subjects, conditions) =
                study::stride_selection(subject.as_deref(), condition.as_deref());
            study::stride_cases(&base, &subjects, &conditions, &offsets)?
        }
    };
    // Each changed copy of a built-in once (the cases share subjects and conditions).
    let warnings: std::collections::BTreeSet<String> = cases
        .iter()
        .flat_map(|case| {
            super::copy_warnings(
                &case.prepared.inputs.subject,
                &case.prepared.inputs.condition,
            )
        })
        .collect();
    for warning in warnings {
        eprintln!("warning: {warning}");
    }
    if cases.is_empty() {
        return Err(CliError::Internal(format!(
            "study {}: no case could be set up (the preparatory double support did not end)",
            kind.name()
        )));
    }
    let bar = if args.quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(cases.len() as u64)
    };
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} study {msg} [{bar:30}] {pos}/{len} cases, {elapsed}",
        )
        .expect("a valid template")
        .progress_chars("=> "),
    );
    bar.set_message(kind.name());
    bar.enable_steady_tick(std::time::Duration::from_millis(200));
    let outcomes = study::run_cases(&cases, jobs, &|done, _| bar.set_position(done as u64));
    bar.finish_and_clear();
    let region = match kind {
        StudyKind::Ic => Some(study::ic_region()?),
        _ => None,
    };
    // The cases ran: a folder that cannot be written now is not bad input (exit status 1).
    let summary = study::write(&out, kind, &outcomes, region.as_deref()).map_err(|e| {
        CliError::Internal(format!(
            "the study ran, but its folder {} could not be written: {e}",
            out.display()
        ))
    })?;
    print!("{summary}");
    println!("tables: {}", out.join("study.csv").display());
    Ok(ExitCode::SUCCESS)
}
