//! `gait simulate`.

use super::CliError;
use gaitmpc::run::{self, Inputs, RunStatus};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `gait simulate`.
#[derive(clap::Args, Debug)]
pub struct SimulateArgs {
    /// Subject file, or a builtin name (subject1, subject2, subject4).
    #[arg(long, default_value = "subject2")]
    pub subject: String,
    /// Condition: normal, afo-right, transtibial-right, or a condition file.
    #[arg(long, default_value = "normal")]
    pub condition: String,
    /// MPC configuration file (TOML; a preset with overrides). Default: the `default` preset.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Number of gait cycles (strides), 1 to 20.
    #[arg(
        long,
        default_value_t = 1,
        allow_negative_numbers = true,
        value_parser = clap::value_parser!(u32).range(1..=20)
    )]
    pub strides: u32,
    /// Run folder (default: runs/SUBJECT-CONDITION, numbered when it exists).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Replace the run folder if it exists.
    #[arg(long)]
    pub force: bool,
    /// No progress bar.
    #[arg(long, short)]
    pub quiet: bool,
    /// Skip the plots, the report and motion.mot (faster; `gait report DIR` writes them later).
    #[arg(long)]
    pub no_plots: bool,
}

/// Loads and validates every input: subject, condition, configuration, output folder.
pub fn load_inputs(args: &SimulateArgs) -> Result<(Inputs, PathBuf), CliError> {
    let subject = gaitmpc::subject::load_subject(&args.subject)?;
    let condition = gaitmpc::subject::load_condition(&args.condition)?;
    for warning in super::copy_warnings(&subject, &condition) {
        eprintln!("warning: {warning}");
    }
    let (config, resolved_run) = super::load_config(args.config.as_deref())?;
    let inputs = Inputs::new(subject, condition, config, args.strides as usize);
    if let (Some(path), Some(resolved)) = (&args.config, &resolved_run) {
        let run = inputs.resolved_run();
        if let Some(warning) = super::replay_mismatch(path, resolved, &inputs.config, &run) {
            eprintln!("warning: {warning}");
        }
    }
    let out = match &args.out {
        Some(dir) => dir.clone(),
        None => run::default_run_dir(&inputs.subject.id, &inputs.condition.name),
    };
    // Refused before simulating: an existing folder without `--force`, a file or a folder
    // gait did not write (`--force` or not), the working folder, a place that cannot be
    // written.
    run::check_output_folder(&out, run::RUN_FOLDER, args.force)
        .map_err(|e| CliError::Input(e.to_string()))?;
    Ok((inputs, out))
}

/// Runs `gait simulate`.
pub fn run(args: &SimulateArgs) -> Result<ExitCode, CliError> {
    let (inputs, out) = load_inputs(args)?;
    let strides = inputs.strides;
    let prepared = run::prepare(inputs)?;
    let asked = &prepared.inputs.condition.measured_gait;
    if *asked != prepared.measured_gait {
        let records: Vec<&str> = prepared
            .inputs
            .subject
            .gait
            .keys()
            .map(String::as_str)
            .collect();
        let used = &prepared.measured_gait;
        let targets = match (prepared.target_origin, prepared.target_speed_scale()) {
            (run::TargetOrigin::Configuration, _) => {
                format!(
                    "the targets are the configuration's and the acceptance bounds use '{used}'"
                )
            }
            (run::TargetOrigin::ScaledNormalGait, Some(scale)) => format!(
                "the targets use '{used}' with its speed × {scale} and its step length × \
                 √{scale} (the condition's target_speed_scale, at the subject's own walk \
                 ratio) and the acceptance bounds '{used}'"
            ),
            _ => format!("the targets and the acceptance bounds use '{used}'"),
        };
        // A built-in subject's file is named by its repository path, which need not exist
        // where gait runs.
        let subject = &prepared.inputs.subject;
        let who = if gaitmpc::subject::builtin_subject_names().contains(&subject.id.as_str())
            && !std::path::Path::new(&subject.file).exists()
        {
            format!("the built-in subject {} ({})", subject.id, subject.file)
        } else {
            subject.file.clone()
        };
        eprintln!(
            "note: {who} has no measured gait '{asked}' (the condition's measured_gait; its records: {}); {targets}",
            if records.is_empty() {
                "none".to_string()
            } else {
                records.join(", ")
            },
        );
    }
    let bar = if args.quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(4 * strides as u64)
    };
    bar.set_style(
        ProgressStyle::with_template("{spinner} {msg} [{bar:30}] {pos}/{len} periods, {elapsed}")
            .expect("a valid template")
            .progress_chars("=> "),
    );
    bar.set_message(format!(
        "{} {}",
        prepared.inputs.subject.id, prepared.inputs.condition.name
    ));
    bar.enable_steady_tick(std::time::Duration::from_millis(200));
    let outcome = run::execute(&prepared, &mut |done, _total| bar.set_position(done as u64));
    bar.finish_and_clear();
    // Simulated: a folder that cannot be written now is not bad input (exit status 1).
    run::write_run_folder(&out, &prepared, &outcome, args.force).map_err(|e| {
        CliError::Internal(format!(
            "simulated, but the run folder was not written: {e}"
        ))
    })?;
    if !args.no_plots {
        // The run folder is written: a report that cannot be drawn is our failure, not the
        // input's.
        super::report::build(&out).map_err(|e| {
            CliError::Internal(format!(
                "the run folder {} is written, but its report failed: {e}",
                out.display()
            ))
        })?;
    }
    print_result(&out, &prepared, &outcome);
    Ok(if outcome.status == RunStatus::Ok {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(3)
    })
}

fn print_result(out: &std::path::Path, prepared: &run::Prepared, outcome: &run::Outcome) {
    let status = outcome.status.name();
    println!(
        "{status}: {} {} -> {}",
        prepared.inputs.subject.id,
        prepared.inputs.condition.name,
        out.display()
    );
    if let Some(failure) = &outcome.failure {
        println!("  {failure}");
    }
    for e in &outcome.events {
        println!(
            "  {} {:<5} at {:.3} s ({})",
            e.kind.label(),
            e.side.name(),
            e.time_s,
            e.point
        );
    }
    if let Some(m) = outcome.strides.first() {
        println!(
            "  cycle {:.3} s (target {:.3}), steps L {:.3} m / R {:.3} m (target {:.3}), speed {:.2} m/s",
            m.cycle_time_s,
            prepared.targets.cycle_time_s(),
            m.step_length_left_m,
            m.step_length_right_m,
            prepared.targets.step_length_m,
            m.speed_mps
        );
        println!(
            "  stance L {:.1} % / R {:.1} %, double support {:.1} %, cadence {:.0} steps/min",
            m.stance_pct_left, m.stance_pct_right, m.double_support_pct, m.cadence_steps_per_min
        );
        if let Some(a) = outcome.acceptance.first() {
            println!("  {}", acceptance_text(a));
        }
    }
    // Each later stride on one line: whether the walk stayed a walk is read here.
    for (index, (m, a)) in outcome
        .strides
        .iter()
        .zip(&outcome.acceptance)
        .enumerate()
        .skip(1)
    {
        println!(
            "  stride {} from {:.3} s: cycle {:.3} s, steps L {:.3} / R {:.3} m, stance {:.1} / {:.1} %, double support {:.1} %; {}",
            index + 1,
            m.start_s,
            m.cycle_time_s,
            m.step_length_left_m,
            m.step_length_right_m,
            m.stance_pct_left,
            m.stance_pct_right,
            m.double_support_pct,
            acceptance_text(a)
        );
    }
    if outcome.strides.len() > 1 {
        let measured = prepared.measured_values();
        println!(
            "  {} of {} strides within the acceptance bounds (against the '{}' record: cycle {}, step {})",
            outcome.strides_within_bounds(),
            outcome.strides.len(),
            prepared.measured_gait,
            measured
                .cycle_time_s
                .map_or("not measured".into(), |c| format!("{c:.3} s")),
            measured
                .step_length_m
                .map_or("not measured".into(), |l| format!("{l:.3} m")),
        );
    }
    let simulated = outcome.result.last.t - outcome.result.initial.t;
    println!(
        "  {:.2} s simulated in {:.1} s wall time",
        simulated, outcome.wall_time_s
    );
}

/// `within the acceptance bounds` or the bounds missed.
fn acceptance_text(acceptance: &gaitmpc::evaluation::acceptance::StrideAcceptance) -> String {
    if acceptance.within_bounds {
        "within the acceptance bounds".into()
    } else {
        format!("outside: {}", acceptance.outside_bounds.join("; "))
    }
}
