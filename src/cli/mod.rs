//! The `gait` subcommands (binary-only code: argument parsing, progress display, exit codes).

pub mod bench;
pub mod model_eval;
pub mod report;
pub mod simulate;
pub mod study;

use gaitmpc::mpc::{MpcConfig, ResolvedRun};
use gaitmpc::subject::{InputError, ParameterOptions};
use std::process::ExitCode;

/// Why a command stopped.
#[derive(Debug)]
pub enum CliError {
    /// Bad input: a file, a field or an argument (exit status 2; nothing was simulated).
    Input(String),
    /// Something failed that the input did not cause (exit status 1).
    Internal(String),
}

impl CliError {
    /// The process exit status.
    pub fn exit_status(&self) -> u8 {
        match self {
            CliError::Input(_) => 2,
            CliError::Internal(_) => 1,
        }
    }
}

impl std::fmt::Display for CliError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            CliError::Input(m) | CliError::Internal(m) => f.write_str(m),
        }
    }
}

impl From<InputError> for CliError {
    fn from(e: InputError) -> Self {
        CliError::Input(e.to_string())
    }
}

/// The warnings, for stderr, about a subject or condition file that is a changed copy of a
/// built-in keeping its id or name (`subject::builtin_id_warning`, `builtin_name_warning`).
pub fn copy_warnings(
    subject: &gaitmpc::subject::Subject,
    condition: &gaitmpc::subject::Condition,
) -> impl Iterator<Item = String> {
    gaitmpc::subject::builtin_id_warning(subject)
        .into_iter()
        .chain(gaitmpc::subject::builtin_name_warning(condition))
}

/// The configuration `--config` names, with its warnings printed on stderr, and the run it
/// was resolved for when it is a run folder's `config.toml`; the default preset without one.
pub fn load_config(
    path: Option<&std::path::Path>,
) -> Result<(MpcConfig, Option<ResolvedRun>), CliError> {
    let Some(path) = path else {
        return Ok((MpcConfig::default_preset(), None));
    };
    let (config, warnings, resolved_run) = MpcConfig::load_with_warnings(&path.to_string_lossy())?;
    for warning in warnings {
        eprintln!("warning: {warning}");
    }
    Ok((config, resolved_run))
}

/// The warning for a run's resolved configuration (`config`, from `path`) replayed with
/// another subject, condition or stride count than its run's: its `[targets]` are that run's.
pub fn replay_mismatch(
    path: &std::path::Path,
    resolved: &ResolvedRun,
    config: &MpcConfig,
    run: &ResolvedRun,
) -> Option<String> {
    if resolved == run {
        return None;
    }
    let targets = &config.targets;
    let number =
        |v: Option<f64>, unit: &str| v.map_or("–".to_string(), |v| format!("{v} {unit}"));
    Some(format!(
        "{} is the resolved configuration of a run of subject {}, condition {}, {} stride(s); \
         this run is subject {}, condition {}, {} stride(s), and takes that run's targets (step \
         length {}, speed {}); the file's second line gives the command that repeats its run",
        path.display(),
        resolved.subject,
        resolved.condition,
        resolved.strides,
        run.subject,
        run.condition,
        run.strides,
        number(targets.step_length_m, "m"),
        number(targets.speed_mps, "m/s"),
    ))
}

/// `gait subject show FILE`.
pub fn subject_show(file: &str, condition: &str) -> Result<ExitCode, CliError> {
    let subject = gaitmpc::subject::load_subject(file)?;
    let condition = gaitmpc::subject::load_condition(condition)?;
    // Resolving the parameters validates the combination before anything is printed.
    gaitmpc::subject::model_parameters(&subject, &condition, &ParameterOptions::default())?;
    gaitmpc::subject::actuation(&subject, &condition)?;
    print!(
        "{}",
        gaitmpc::subject::show(&subject, &condition, &ParameterOptions::default())
    );
    Ok(ExitCode::SUCCESS)
}
