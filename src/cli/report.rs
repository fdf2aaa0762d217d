//! `gait report RUN_DIR`: rebuilds a run folder's plots, `motion.mot` and `report.html` from
//! the folder's own files.

use super::CliError;
use std::path::Path;
use std::process::ExitCode;

/// Draws the plots and writes the motion file and the report of the run folder `dir`: a
/// missing or malformed file of the folder is a bad input (exit 2), a report file that
/// cannot be written is not (exit 1).
pub fn build(dir: &Path) -> Result<(), CliError> {
    gaitmpc::report::build(dir).map(|_| ()).map_err(|e| {
        if e.writing {
            CliError::Internal(e.to_string())
        } else {
            CliError::Input(e.to_string())
        }
    })
}

/// Runs `gait report`.
pub fn run(dir: &Path) -> Result<ExitCode, CliError> {
    build(dir)?;
    println!("report: {}", dir.join("report.html").display());
    Ok(ExitCode::SUCCESS)
}
