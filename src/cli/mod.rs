//! The `gait` subcommands (binary-only code: argument parsing, progress display, exit codes).

pub mod bench;
pub mod model_eval;
pub mod report;
pub mod simulate;
pub mod study;

use gaitmpc::mpc::MpcConfig;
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

/// The configuration `--config` names, with its warnings printed on stderr, or the default
/// preset without one.
pub fn load_config(path: Option<&std::path::Path>) -> Result<MpcConfig, CliError> {
    let Some(path) = path else {
        return Ok(MpcConfig::default_preset());
    };
    let (config, warnings) = MpcConfig::load_with_warnings(&path.to_string_lossy())?;
    for warning in warnings {
        eprintln!("warning: {warning}");
    }
    Ok(config)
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
