//! Bad inputs, data-driven: every file in `tests/bad_inputs/` (listed with what its error must
//! say in `tests/bad_inputs/cases.toml`) is rejected by the library parsers and file loaders
//! with an error naming the file, the field and the allowed range or the reason, and never a
//! panic; a selection is also run through the `gait` program, which must exit with status 2,
//! say the same on stderr, and write nothing. Plus the command-line checks of DESIGN.md that
//! need no simulation (existing run folder, `model eval --q`, `subject show`).

use gaitmpc::mpc::MpcConfig;
use gaitmpc::subject::{InputError, builtin_subject_text};
use serde::Deserialize;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::atomic::{AtomicUsize, Ordering};

const DIR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/bad_inputs");
const MANIFEST: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/bad_inputs/cases.toml");

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Manifest {
    case: Vec<Case>,
}

#[derive(Deserialize, Clone, Copy, Debug, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
enum Kind {
    Subject,
    Condition,
    Config,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Case {
    file: String,
    kind: Kind,
    defect: String,
    contains: Vec<String>,
    /// Text the message must not hold (a wrong field or range named).
    #[serde(default)]
    forbids: Vec<String>,
    #[serde(default)]
    cli: bool,
    #[serde(default)]
    expect_fail: bool,
}

impl Case {
    fn path(&self) -> PathBuf {
        Path::new(DIR).join(&self.file)
    }
}

fn manifest() -> Vec<Case> {
    let text = std::fs::read_to_string(MANIFEST).expect("tests/bad_inputs/cases.toml");
    let m: Manifest = toml::from_str(&text).expect("cases.toml parses");
    assert!(!m.case.is_empty());
    m.case
}

/// What one parser call did.
enum Outcome {
    Accepted,
    Rejected(String),
    Panicked(String),
}

fn guarded(f: impl FnOnce() -> Result<(), InputError>) -> Outcome {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(Ok(())) => Outcome::Accepted,
        Ok(Err(e)) => Outcome::Rejected(e.to_string()),
        Err(payload) => Outcome::Panicked(
            payload
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| payload.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_else(|| "(non-string panic payload)".into()),
        ),
    }
}

fn parse_text(kind: Kind, file: &str, text: &str) -> Outcome {
    guarded(|| match kind {
        Kind::Subject => gaitmpc::subject::parse_subject(file, text).map(|_| ()),
        Kind::Condition => gaitmpc::subject::parse_condition(file, text).map(|_| ()),
        Kind::Config => MpcConfig::parse(file, text).map(|_| ()),
    })
}

fn load_file(kind: Kind, path: &str) -> Outcome {
    guarded(|| match kind {
        Kind::Subject => gaitmpc::subject::load_subject(path).map(|_| ()),
        Kind::Condition => gaitmpc::subject::load_condition(path).map(|_| ()),
        Kind::Config => MpcConfig::load(path).map(|_| ()),
    })
}

/// The problems of one outcome against the case's expectations (empty: as expected).
fn judge(case: &Case, how: &str, outcome: Outcome, contains: &[String]) -> Vec<String> {
    match outcome {
        Outcome::Accepted => vec![format!("{how}: accepted (expected an error)")],
        Outcome::Panicked(m) => vec![format!("{how}: panicked: {m}")],
        Outcome::Rejected(message) => {
            let missing: Vec<&String> = contains.iter().filter(|s| !message.contains(*s)).collect();
            let wrong: Vec<&String> = case
                .forbids
                .iter()
                .filter(|s| message.contains(*s))
                .collect();
            let mut problems = Vec::new();
            if !missing.is_empty() {
                problems.push(format!(
                    "{how}: the message lacks {missing:?}\n      message: {message}\n      ({})",
                    case.defect
                ));
            }
            if !wrong.is_empty() {
                problems.push(format!(
                    "{how}: the message holds {wrong:?}\n      message: {message}\n      ({})",
                    case.defect
                ));
            }
            problems
        }
    }
}

/// Every problem of a case through the library: the text parser (with the file name as the
/// name) and the file loader (with the full path).
fn library_problems(case: &Case) -> Vec<String> {
    let bytes = std::fs::read(case.path()).expect("a case file");
    let path = case.path().to_string_lossy().into_owned();
    let mut problems = judge(case, "load", load_file(case.kind, &path), &case.contains);
    match std::str::from_utf8(&bytes) {
        Ok(text) => problems.extend(judge(
            case,
            "parse",
            parse_text(case.kind, &case.file, text),
            &case.contains,
        )),
        // Not text: the parsers take &str, so feed them the lossy text; it must be rejected,
        // naming the file (the "not UTF-8" reason is the loader's).
        Err(_) => {
            let text = String::from_utf8_lossy(&bytes);
            problems.extend(judge(
                case,
                "parse (lossy text)",
                parse_text(case.kind, &case.file, &text),
                &case.contains[..1],
            ))
        }
    }
    problems
}

#[test]
fn every_bad_input_is_rejected_with_file_field_and_reason() {
    let cases = manifest();
    let mut failures = Vec::new();
    let mut known = Vec::new();
    for case in &cases {
        let problems = library_problems(case);
        match (case.expect_fail, problems.is_empty()) {
            (false, true) => {}
            (false, false) => failures.push(format!("{}:\n    {}", case.file, problems.join("\n    "))),
            (true, false) => known.push(format!("{}:\n    {}", case.file, problems.join("\n    "))),
            (true, true) => failures.push(format!(
                "{}: marked expect_fail but handled correctly now: remove expect_fail from cases.toml",
                case.file
            )),
        }
    }
    if !known.is_empty() {
        eprintln!(
            "{} known bug(s) skipped (expect_fail in cases.toml):\n  {}",
            known.len(),
            known.join("\n  ")
        );
    }
    assert!(
        failures.is_empty(),
        "{} of {} bad inputs not rejected properly:\n  {}",
        failures.len(),
        cases.len(),
        failures.join("\n  ")
    );
}

#[test]
fn manifest_lists_every_file_once_and_names_it_first() {
    let cases = manifest();
    let mut listed: Vec<&str> = cases.iter().map(|c| c.file.as_str()).collect();
    listed.sort_unstable();
    let before = listed.len();
    listed.dedup();
    assert_eq!(before, listed.len(), "a file is listed twice in cases.toml");
    let mut present: Vec<String> = std::fs::read_dir(DIR)
        .unwrap()
        .map(|e| e.unwrap())
        .filter(|e| e.file_type().unwrap().is_file())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n != "cases.toml")
        .collect();
    present.sort_unstable();
    assert_eq!(
        listed, present,
        "cases.toml and the files of tests/bad_inputs/ differ"
    );
    for c in &cases {
        assert_eq!(
            c.contains.first(),
            Some(&c.file),
            "{}: contains must start with the file name",
            c.file
        );
        assert!(
            c.contains.len() >= 2,
            "{}: name the field or the reason too",
            c.file
        );
    }
    for kind in [Kind::Subject, Kind::Condition, Kind::Config] {
        let n = cases.iter().filter(|c| c.kind == kind).count();
        assert!(n >= 10, "only {n} {kind:?} cases");
    }
}

#[test]
fn the_files_the_cases_start_from_are_valid() {
    // Each case is one defect away from one of these, so each defect alone causes the error.
    gaitmpc::subject::parse_subject(
        "subjects/subject2.toml",
        builtin_subject_text("subject2").unwrap(),
    )
    .unwrap();
    for name in ["normal", "afo_right"] {
        gaitmpc::subject::builtin_condition(name).unwrap();
    }
    let base = format!("{DIR}/valid/config_base.toml");
    let config = MpcConfig::load(&base).unwrap();
    assert_eq!(config, MpcConfig::default_preset());
}

// ------------------------------------------------------------------------------------------
// The `gait` program
// ------------------------------------------------------------------------------------------

fn gait(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_gait"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("the gait binary runs")
}

/// A fresh empty folder under the target's test tmp dir.
fn scratch(tag: &str) -> PathBuf {
    static N: AtomicUsize = AtomicUsize::new(0);
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!(
        "bad_inputs-{tag}-{}-{}",
        std::process::id(),
        N.fetch_add(1, Ordering::Relaxed)
    ));
    if dir.exists() {
        std::fs::remove_dir_all(&dir).unwrap();
    }
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn entries(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

fn status(out: &Output) -> Option<i32> {
    out.status.code()
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

/// Problems of a `gait` run that must be rejected as bad input naming `needles`.
fn rejected_problems(out: &Output, needles: &[String]) -> Vec<String> {
    let stderr = text(&out.stderr);
    let mut problems = Vec::new();
    if status(out) != Some(2) {
        problems.push(format!("exit status {:?}, expected 2", status(out)));
    }
    let missing: Vec<&String> = needles.iter().filter(|s| !stderr.contains(*s)).collect();
    if !missing.is_empty() {
        problems.push(format!("stderr lacks {missing:?}"));
    }
    if stderr.contains("panicked") {
        problems.push("it panicked".into());
    }
    if !problems.is_empty() {
        problems.push(format!("stderr: {}", stderr.trim()));
    }
    problems
}

#[test]
fn simulate_rejects_bad_inputs_with_status_2_and_writes_nothing() {
    let cases = manifest();
    let mut failures = Vec::new();
    let mut ran = 0;
    for case in cases.iter().filter(|c| c.cli) {
        let tmp = scratch("simulate");
        let out_dir = tmp.join("run");
        let path = case.path().to_string_lossy().into_owned();
        let flag = match case.kind {
            Kind::Subject => "--subject",
            Kind::Condition => "--condition",
            Kind::Config => "--config",
        };
        let out = gait(&[
            "simulate",
            flag,
            &path,
            "--out",
            &out_dir.to_string_lossy(),
            "--no-plots",
            "-q",
        ]);
        ran += 1;
        // A known bug (expect_fail) concerns the message: still exit 2 and nothing written.
        let needles = if case.expect_fail {
            &case.contains[..1]
        } else {
            &case.contains[..]
        };
        let mut problems = rejected_problems(&out, needles);
        if out_dir.exists() {
            problems.push(format!("{} was written", out_dir.display()));
        }
        let left = entries(&tmp);
        if !left.is_empty() {
            problems.push(format!("files left beside --out: {left:?}"));
        }
        if problems.is_empty() {
            std::fs::remove_dir_all(&tmp).unwrap();
        } else {
            failures.push(format!(
                "{} ({}):\n    {}",
                case.file,
                case.defect,
                problems.join("\n    ")
            ));
        }
    }
    assert!(ran >= 20, "only {ran} cli cases");
    assert!(
        failures.is_empty(),
        "gait simulate:\n  {}",
        failures.join("\n  ")
    );
}

#[test]
fn subject_show_rejects_every_bad_subject_and_condition() {
    // `gait subject show` parses and validates without simulating: cheap enough for all cases.
    let cases = manifest();
    let mut failures = Vec::new();
    for case in cases.iter().filter(|c| !c.expect_fail) {
        let path = case.path().to_string_lossy().into_owned();
        let out = match case.kind {
            Kind::Subject => gait(&["subject", "show", &path]),
            Kind::Condition => gait(&["subject", "show", "subject2", "--condition", &path]),
            Kind::Config => continue,
        };
        let problems = rejected_problems(&out, &case.contains);
        if !problems.is_empty() {
            failures.push(format!("{}:\n    {}", case.file, problems.join("\n    ")));
        }
    }
    assert!(
        failures.is_empty(),
        "gait subject show:\n  {}",
        failures.join("\n  ")
    );
}

/// Runs `args` with `--out out_dir -q` where `out_dir` (inside `tmp`) exists, and checks the
/// refusal: exit 2, a message naming the folder and `--force`, nothing written beside it.
fn assert_refuses_existing_folder(tmp: &Path, out_dir: &Path, args: &[&str]) {
    let out_arg = out_dir.to_string_lossy().into_owned();
    let mut full: Vec<&str> = args.to_vec();
    full.extend(["--out", &out_arg, "-q"]);
    let out = gait(&full);
    let problems = rejected_problems(&out, &[out_arg.clone(), "--force".to_string()]);
    assert!(problems.is_empty(), "{}", problems.join("\n"));
    let name = out_dir.file_name().unwrap().to_string_lossy().into_owned();
    assert_eq!(
        entries(tmp),
        [name],
        "something was written beside the folder"
    );
}

#[test]
fn simulate_refuses_an_existing_out_folder_without_force() {
    let tmp = scratch("exists");
    let out_dir = tmp.join("run");
    std::fs::create_dir_all(out_dir.join("plots")).unwrap();
    std::fs::write(out_dir.join("summary.json"), "{\"status\": \"mine\"}\n").unwrap();
    std::fs::write(out_dir.join("plots/keep.txt"), "keep me\n").unwrap();
    assert_refuses_existing_folder(&tmp, &out_dir, &["simulate", "--no-plots"]);
    assert_eq!(entries(&out_dir), ["plots", "summary.json"]);
    assert_eq!(
        std::fs::read_to_string(out_dir.join("summary.json")).unwrap(),
        "{\"status\": \"mine\"}\n"
    );
    assert_eq!(
        std::fs::read_to_string(out_dir.join("plots/keep.txt")).unwrap(),
        "keep me\n"
    );
    std::fs::remove_dir_all(&tmp).unwrap();
}

#[test]
fn study_refuses_an_existing_out_folder_without_force() {
    let tmp = scratch("study_exists");
    let out_dir = tmp.join("study");
    std::fs::create_dir_all(&out_dir).unwrap();
    std::fs::write(out_dir.join("study.csv"), "mine\n").unwrap();
    assert_refuses_existing_folder(&tmp, &out_dir, &["study", "laguerre"]);
    assert_eq!(entries(&out_dir), ["study.csv"]);
    assert_eq!(
        std::fs::read_to_string(out_dir.join("study.csv")).unwrap(),
        "mine\n"
    );
    std::fs::remove_dir_all(&tmp).unwrap();
}

/// `--force` replaces only folders gait wrote: a non-empty folder without the run's
/// `summary.json` (or the study's `study.csv`) is refused with status 2 before anything runs,
/// and every file in it stays.
#[test]
fn force_does_not_replace_a_folder_gait_did_not_write() {
    for (args, kind) in [
        (&["simulate", "--no-plots"][..], "run"),
        (&["study", "laguerre"][..], "study"),
    ] {
        let tmp = scratch("force_foreign");
        let out_dir = tmp.join("data");
        std::fs::create_dir_all(out_dir.join("sub")).unwrap();
        std::fs::write(out_dir.join("sub/thesis.docx"), "my thesis\n").unwrap();
        let out_arg = out_dir.to_string_lossy().into_owned();
        let mut full: Vec<&str> = args.to_vec();
        full.extend(["--out", &out_arg, "--force", "-q"]);
        let out = gait(&full);
        let needles = [out_arg.clone(), format!("not a gait {kind} folder")];
        let problems = rejected_problems(&out, &needles);
        assert!(problems.is_empty(), "{args:?}: {}", problems.join("\n"));
        assert_eq!(
            std::fs::read_to_string(out_dir.join("sub/thesis.docx")).unwrap(),
            "my thesis\n"
        );
        assert_eq!(
            entries(&tmp),
            ["data"],
            "something was written beside the folder"
        );
        // A folder holding only a `summary.json` or `study.csv` of its own is not gait's.
        std::fs::write(out_dir.join("summary.json"), "{}\n").unwrap();
        std::fs::write(out_dir.join("study.csv"), "mine\n").unwrap();
        let problems = rejected_problems(&gait(&full), &needles);
        assert!(problems.is_empty(), "{args:?}: {}", problems.join("\n"));
        assert_eq!(entries(&out_dir), ["study.csv", "sub", "summary.json"]);
        // A file is never replaced, and nothing is left beside it.
        let file = tmp.join("notes.txt");
        std::fs::write(&file, "notes\n").unwrap();
        let file_arg = file.to_string_lossy().into_owned();
        let mut on_file: Vec<&str> = args.to_vec();
        on_file.extend(["--out", &file_arg, "--force", "-q"]);
        let needles = [file_arg.clone(), "is not a folder".to_string()];
        let problems = rejected_problems(&gait(&on_file), &needles);
        assert!(problems.is_empty(), "{args:?}: {}", problems.join("\n"));
        assert_eq!(std::fs::read_to_string(&file).unwrap(), "notes\n");
        assert_eq!(
            entries(&tmp),
            ["data", "notes.txt"],
            "a partial folder was left"
        );
        std::fs::remove_dir_all(&tmp).unwrap();
    }
}

/// `gait ARGS` exits 2 saying every needle on stderr, and `out_dir` does not appear.
fn assert_rejected_writing_nothing(args: &[&str], needles: &[&str], out_dir: &Path) {
    let needles: Vec<String> = needles.iter().map(|n| n.to_string()).collect();
    let out = gait(args);
    let problems = rejected_problems(&out, &needles);
    assert!(
        problems.is_empty(),
        "gait {args:?}:\n{}",
        problems.join("\n")
    );
    assert!(
        !out_dir.exists(),
        "gait {args:?} wrote {}",
        out_dir.display()
    );
}

/// A run's resolved `config.toml` given to a study: its `[targets]` are that run's (here
/// Subject 2's), so the study warns, drops them and resolves each case's own (Subject 4's
/// 0.7345 m step), keeping the file's other settings.
#[test]
fn a_study_ignores_a_runs_resolved_targets() {
    let tmp = scratch("study_resolved");
    let config = tmp.join("config.toml");
    let header = gaitmpc::mpc::ResolvedRun {
        subject: "subject2".into(),
        condition: "normal".into(),
        strides: 1,
    }
    .header_line(env!("CARGO_PKG_VERSION"));
    std::fs::write(
        &config,
        format!("{header}\n[targets]\nstep_length_m = 0.71\nspeed_mps = 1.25\n"),
    )
    .unwrap();
    let out_dir = tmp.join("study");
    let (c, o) = (config.to_string_lossy(), out_dir.to_string_lossy());
    let out = gait(&[
        "study",
        "strides",
        "--subject",
        "subject4",
        "--condition",
        "normal",
        "--offsets",
        "0",
        "--jobs",
        "1",
        "-q",
        "--config",
        &c,
        "--out",
        &o,
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(stderr.contains("ignores that run's [targets]"), "{stderr}");
    let csv = std::fs::read_to_string(out_dir.join("study.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let row: Vec<&str> = lines.next().unwrap().split(',').collect();
    let column = header
        .iter()
        .position(|h| *h == "target_step_length_m")
        .unwrap();
    assert_eq!(row[column], "0.7345", "{csv}");
}

/// `gait study --offsets`: only the strides study takes them, each within ±1e-3 m/s; a bad
/// list exits 2 naming the option, before any case runs, and writes nothing. So do
/// `--subject` and `--condition` for another study, or naming an unknown subject or
/// condition.
#[test]
fn study_rejects_bad_offsets_subjects_and_conditions_with_status_2() {
    let tmp = scratch("offsets");
    let out_dir = tmp.join("study");
    let o = out_dir.to_string_lossy().into_owned();
    for (args, needles) in [
        (
            vec!["study", "ic", "--offsets", "1e-6", "--out", &o],
            vec!["--offsets", "strides"],
        ),
        (
            vec!["study", "strides", "--offsets", "1e-6,0.5", "--out", &o],
            vec!["--offsets", "0.5", "[-1e-3, 1e-3]"],
        ),
        (
            vec!["study", "strides", "--offsets", "-1e-6,nan", "--out", &o],
            vec!["--offsets"],
        ),
        (
            vec!["study", "strides", "--offsets", "fast", "--out", &o],
            vec!["--offsets"],
        ),
        (
            vec!["study", "strides", "--offsets", "0,1e400", "--out", &o],
            vec![
                "--offsets",
                "inf (infinite, or beyond the range of 64-bit floats)",
                "[-1e-3, 1e-3]",
            ],
        ),
        // `--subject` and `--condition` likewise: the strides study only, known names or
        // readable files.
        (
            vec!["study", "ic", "--subject", "subject2", "--out", &o],
            vec!["--subject", "strides"],
        ),
        (
            vec!["study", "laguerre", "--condition", "normal", "--out", &o],
            vec!["--condition", "strides"],
        ),
        (
            vec!["study", "strides", "--subject", "subject3", "--out", &o],
            vec!["subject3"],
        ),
        (
            vec![
                "study",
                "strides",
                "--condition",
                "no_such.toml",
                "--out",
                &o,
            ],
            vec!["no_such.toml"],
        ),
    ] {
        assert_rejected_writing_nothing(&args, &needles, &out_dir);
    }
    std::fs::remove_dir_all(&tmp).unwrap();
}

/// `--strides` outside 1..=20, a negative count included, names the option and its range.
#[test]
fn simulate_strides_outside_their_range_are_rejected() {
    let tmp = scratch("strides");
    let out_dir = tmp.join("run");
    let o = out_dir.to_string_lossy().into_owned();
    for strides in ["0", "21", "-1"] {
        let args = ["simulate", "--strides", strides, "--out", &o, "-q"];
        assert_rejected_writing_nothing(&args, &["--strides", strides, "1..=20"], &out_dir);
    }
    std::fs::remove_dir_all(&tmp).unwrap();
}

#[test]
fn study_jobs_outside_their_range_are_rejected() {
    let tmp = scratch("jobs");
    let out_dir = tmp.join("study");
    let o = out_dir.to_string_lossy().into_owned();
    for jobs in ["0", "257", "1000000"] {
        let args = ["study", "actuation", "--jobs", jobs, "--out", &o];
        assert_rejected_writing_nothing(&args, &["--jobs", jobs, "1..=256"], &out_dir);
    }
    std::fs::remove_dir_all(&tmp).unwrap();
}

/// A simulation that fails (here: one SQP iteration per step, no recovery, so the first single
/// support never reaches its heel strike) exits 3 and still writes every file DESIGN.md lists;
/// `joint_angles.csv` holds its header alone, as no cycle completed.
#[test]
fn a_failed_simulation_writes_its_whole_run_folder() {
    let tmp = scratch("failed");
    let config = tmp.join("starved.toml");
    std::fs::write(
        &config,
        "configuration = \"default\"\n[mpc]\nfirst_step_iterations = 1\nstep_iterations = 1\n\
         recovery_solves = 0\nmax_duration_factor = 1.0\n",
    )
    .unwrap();
    let run = tmp.join("run");
    let out = gait(&[
        "simulate",
        "-q",
        "--config",
        &config.to_string_lossy(),
        "--out",
        &run.to_string_lossy(),
    ]);
    assert_eq!(out.status.code(), Some(3), "{out:?}");
    for file in [
        "summary.json",
        "trajectory.csv",
        "joint_angles.csv",
        "events.csv",
        "config.toml",
        "motion.mot",
        "report.html",
        "plots/stick_figures.png",
    ] {
        assert!(run.join(file).is_file(), "{file} missing");
    }
    let angles = std::fs::read_to_string(run.join("joint_angles.csv")).unwrap();
    assert_eq!(
        angles,
        "percent_gc,hip_flexion_r,knee_flexion_r,ankle_dorsiflexion_r,hip_flexion_l,knee_flexion_l,ankle_dorsiflexion_l\n"
    );
    let summary = std::fs::read_to_string(run.join("summary.json")).unwrap();
    assert!(summary.contains("\"status\": \"incomplete\""), "{summary}");
    std::fs::remove_dir_all(&tmp).unwrap();
}

/// `gait … | head`: a closed standard output ends the program by SIGPIPE, without a panic.
/// The pipe's reading end is closed before the program starts, so its first write fails.
#[test]
#[cfg(unix)]
fn a_closed_stdout_ends_the_program_quietly() {
    use std::os::unix::process::ExitStatusExt;
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    let out = Command::new(env!("CARGO_BIN_EXE_gait"))
        .args(["model", "eval", "--q", "0,0.95,0,0.1,-0.2,0.05,-0.1,-0.3,0"])
        .stdout(writer)
        .stderr(std::process::Stdio::piped())
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert_eq!(out.status.signal(), Some(13), "{:?}", out.status);
}

#[test]
fn simulate_refuses_an_out_path_that_is_a_file() {
    let tmp = scratch("file");
    let out_file = tmp.join("run");
    std::fs::write(&out_file, "not a folder\n").unwrap();
    let out = gait(&[
        "simulate",
        "--out",
        &out_file.to_string_lossy(),
        "--force",
        "--no-plots",
        "-q",
    ]);
    let problems = rejected_problems(&out, &[out_file.to_string_lossy().into_owned()]);
    assert!(problems.is_empty(), "{}", problems.join("\n"));
    assert_eq!(
        std::fs::read_to_string(&out_file).unwrap(),
        "not a folder\n"
    );
    assert_eq!(entries(&tmp), ["run"]);
    std::fs::remove_dir_all(&tmp).unwrap();
}

#[test]
fn simulate_rejects_bad_arguments_with_status_2() {
    let tmp = scratch("args");
    let out_dir = tmp.join("run");
    let o = out_dir.to_string_lossy().into_owned();
    for (args, needle) in [
        (vec!["simulate", "--strides", "0", "--out", &o], "--strides"),
        (
            vec!["simulate", "--strides", "many", "--out", &o],
            "--strides",
        ),
        (
            vec!["simulate", "--subject", "subject3", "--out", &o],
            "subject3",
        ),
        (
            vec!["simulate", "--condition", "afo-left", "--out", &o],
            "afo-left",
        ),
        (vec!["simulate", "--bogus", "--out", &o], "--bogus"),
    ] {
        assert_rejected_writing_nothing(&args, &[needle], &out_dir);
    }
    std::fs::remove_dir_all(&tmp).unwrap();
}

#[test]
fn model_eval_rejects_bad_vectors_naming_the_option() {
    for (args, needles) in [
        (
            vec!["model", "eval", "--q", "1,2"],
            vec!["--q", "2 values given", "9 expected"],
        ),
        (
            vec!["model", "eval", "--q", "1,2,3,4,5,6,7,8,x"],
            vec!["--q", "1,2,3,4,5,6,7,8,x"],
        ),
        (
            vec!["model", "eval", "--q", "0,1,0,0,0,0,0,0,nan"],
            vec!["--q", "ankle_l", "finite"],
        ),
        (
            vec![
                "model",
                "eval",
                "--q",
                "0,1,0,0,0,0,0,0,0",
                "--qd",
                "1,inf,0,0,0,0,0,0,0",
            ],
            vec!["--qd", "y", "finite"],
        ),
        (
            vec![
                "model",
                "eval",
                "--q",
                "0,0.95,0,0.1,-0.2,0.05,-0.1,-0.3,0",
                "--qd",
                "0,0,0,1e200,0,0,0,0,0",
            ],
            vec!["--qd", "hip_r", "out of range", "1e3"],
        ),
        (vec!["model", "eval", "--q", ""], vec!["--q"]),
        (vec!["model", "eval"], vec!["--q"]),
    ] {
        let out = gait(&args);
        let needles: Vec<String> = needles.into_iter().map(String::from).collect();
        let problems = rejected_problems(&out, &needles);
        assert!(
            problems.is_empty(),
            "gait {args:?}:\n{}",
            problems.join("\n")
        );
        assert!(
            out.stdout.is_empty(),
            "gait {args:?} printed {}",
            text(&out.stdout)
        );
    }
}

#[test]
fn model_eval_accepts_a_good_vector() {
    let out = gait(&[
        "model",
        "eval",
        "--q",
        "0,0.95,0,0.1,-0.2,0.05,-0.1,-0.3,0",
        "--json",
    ]);
    assert_eq!(status(&out), Some(0), "{}", text(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON on stdout");
    assert_eq!(v["layout"], "sagittal7");
    assert_eq!(v["mass_matrix"].as_array().map(|m| m.len()), Some(9));
}

#[test]
fn subject_show_prints_the_subject() {
    let out = gait(&["subject", "show", "subjects/subject2.toml"]);
    assert_eq!(status(&out), Some(0), "{}", text(&out.stderr));
    let stdout = text(&out.stdout);
    assert!(stdout.contains("Subject 2"), "{stdout}");
    assert!(stdout.contains("subject2"), "{stdout}");
}

#[test]
fn subject_show_of_a_missing_file_exits_2() {
    let missing = format!("{DIR}/no_such_subject.toml");
    let out = gait(&["subject", "show", &missing]);
    let problems = rejected_problems(&out, &[missing.clone(), "cannot be read".into()]);
    assert!(problems.is_empty(), "{}", problems.join("\n"));
    let out = gait(&["subject", "show", "subject2", "--condition", &missing]);
    let problems = rejected_problems(&out, &[missing, "cannot be read".into()]);
    assert!(problems.is_empty(), "{}", problems.join("\n"));
    let tmp = scratch("dir");
    let dir = tmp.to_string_lossy().into_owned();
    let out = gait(&["subject", "show", &dir]);
    let problems = rejected_problems(&out, &[dir]);
    assert!(
        problems.is_empty(),
        "a folder as subject file:\n{}",
        problems.join("\n")
    );
    std::fs::remove_dir_all(&tmp).unwrap();
}

#[test]
fn simulate_rejects_a_subject_without_gait_targets_before_simulating() {
    // Valid as a subject file (measured gait is optional), but the targets need it: rejected
    // by `run::prepare`, before anything is simulated or written.
    let tmp = scratch("nogait");
    let text = builtin_subject_text("subject2").unwrap();
    let cut = text
        .find("# Appendix B.4")
        .expect("the gait section of subject2.toml");
    let file = tmp.join("subject_without_gait.toml");
    std::fs::write(&file, &text[..cut]).unwrap();
    gaitmpc::subject::load_subject(&file.to_string_lossy()).expect("a valid subject file");
    let out_dir = tmp.join("run");
    let out = gait(&[
        "simulate",
        "--subject",
        &file.to_string_lossy(),
        "--out",
        &out_dir.to_string_lossy(),
        "--no-plots",
        "-q",
    ]);
    let problems = rejected_problems(
        &out,
        &["subject_without_gait.toml".into(), "gait.normal".into()],
    );
    assert!(problems.is_empty(), "{}", problems.join("\n"));
    assert!(!out_dir.exists());
    assert_eq!(entries(&tmp), ["subject_without_gait.toml"]);
    std::fs::remove_dir_all(&tmp).unwrap();
}

/// An `--out` whose parent cannot hold a folder (here a regular file) is rejected up front,
/// before simulating, like an existing `--out` without `--force`: exit 2, nothing written.
#[test]
fn simulate_rejects_an_out_folder_under_a_file_before_simulating() {
    let tmp = scratch("under-file");
    let blocker = tmp.join("a_file");
    std::fs::write(&blocker, "x\n").unwrap();
    let out_dir = blocker.join("run");
    let out = gait(&[
        "simulate",
        "--out",
        &out_dir.to_string_lossy(),
        "--no-plots",
        "-q",
    ]);
    let problems = rejected_problems(&out, &[blocker.to_string_lossy().into_owned()]);
    assert!(problems.is_empty(), "{}", problems.join("\n"));
    assert_eq!(entries(&tmp), ["a_file"], "something was written");
    std::fs::remove_dir_all(&tmp).unwrap();
}

/// `--out .` or `--out ..` with `--force`, run inside a folder gait wrote, is refused up
/// front: replacing the working folder (or one holding it) would delete the folder the
/// program runs in (it used to empty the folder and write nothing). So is a name ending in
/// `.` or `..` (before simulating; it used to fail only when writing). Exit 2, the folder as
/// it was.
#[test]
fn force_does_not_replace_the_working_folder() {
    let tmp = scratch("working");
    let run_dir = tmp.join("run");
    std::fs::create_dir_all(&run_dir).unwrap();
    for marker in ["summary.json", "config.toml", "trajectory.csv"] {
        std::fs::write(run_dir.join(marker), "kept\n").unwrap();
    }
    for (out_arg, force, needle) in [
        (".", true, "current folder"),
        ("..", true, "current folder"),
        ("./", true, "current folder"),
        ("../run", true, "current folder"),
        // Without --force the message does not send the user to --force.
        (".", false, "current folder"),
        // A name ending in `..` that is not the working folder.
        ("new/sub/..", true, "ends in . or .."),
        ("sub/.", true, "ends in . or .."),
    ] {
        let mut args = vec!["simulate", "--out", out_arg, "--no-plots", "-q"];
        if force {
            args.push("--force");
        }
        let out = Command::new(env!("CARGO_BIN_EXE_gait"))
            .args(&args)
            .current_dir(&run_dir)
            .output()
            .expect("the gait binary runs");
        let problems = rejected_problems(&out, &[needle.to_string()]);
        assert!(
            problems.is_empty(),
            "--out {out_arg}: {}",
            problems.join("\n")
        );
        assert_eq!(
            entries(&run_dir),
            ["config.toml", "summary.json", "trajectory.csv"],
            "--out {out_arg}: the folder changed"
        );
        assert_eq!(
            entries(&tmp),
            ["run"],
            "--out {out_arg}: something written beside"
        );
    }
    std::fs::remove_dir_all(&tmp).unwrap();
}

/// A study's `--out` under a regular file is rejected before the study runs, as simulate's
/// is: exit 2, the file named, nothing written.
#[test]
fn study_rejects_an_out_folder_under_a_file_before_running() {
    let tmp = scratch("study-under-file");
    let blocker = tmp.join("a_file");
    std::fs::write(&blocker, "x\n").unwrap();
    let out_dir = blocker.join("study");
    let out = gait(&["study", "ic", "--out", &out_dir.to_string_lossy(), "-q"]);
    let problems = rejected_problems(
        &out,
        &[
            blocker.to_string_lossy().into_owned(),
            "not a folder".to_string(),
        ],
    );
    assert!(problems.is_empty(), "{}", problems.join("\n"));
    assert_eq!(entries(&tmp), ["a_file"], "something was written");
    std::fs::remove_dir_all(&tmp).unwrap();
}

/// The text of the shipped condition file `subjects/conditions/NAME.toml`.
fn condition_text(name: &str) -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("subjects/conditions")
        .join(format!("{name}.toml"));
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// `gait subject show` validates what `gait simulate` does: a condition whose defect shows
/// only when the layers are resolved (no layer sets the lock's angle; hard stops inside the
/// joint's normal range from defaults.toml) exits 2 with the error on stderr, as simulate
/// would (it used to print the error inside the table and exit 0).
#[test]
fn subject_show_rejects_conditions_that_fail_to_resolve() {
    let tmp = scratch("show-resolve");
    let afo = condition_text("afo_right");
    let normal = condition_text("normal");
    assert!(afo.contains("angle_deg = 0.0\n"));
    let cases = [
        (
            "no_lock_angle.toml",
            afo.replace("angle_deg = 0.0\n", ""),
            vec!["joints.ankle_r.lock.angle_deg", "missing"],
        ),
        (
            "stop_inside_range.toml",
            format!("{normal}\n[joints.knee_r]\nhard_stop_deg = [10.0, 20.0]\n"),
            vec!["joints.knee_r.hard_stop_deg", "outside the normal range"],
        ),
    ];
    for (name, text, needles) in cases {
        let path = tmp.join(name);
        std::fs::write(&path, text).unwrap();
        let path = path.to_string_lossy().into_owned();
        let mut expected = vec![name.to_string()];
        expected.extend(needles.iter().map(|s| s.to_string()));
        for args in [
            vec!["subject", "show", "subject2", "--condition", &path],
            vec!["simulate", "--condition", &path, "--out", "unused", "-q"],
        ] {
            let out = gait(&args);
            let problems = rejected_problems(&out, &expected);
            assert!(problems.is_empty(), "{args:?}: {}", problems.join("\n"));
        }
    }
    assert!(
        !Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("unused")
            .exists()
    );
    std::fs::remove_dir_all(&tmp).unwrap();
}

/// A condition whose `measured_gait` the subject has no record of (a typo, or a condition
/// not measured, as Subject 4's AFO walking) is compared with the subject's normal gait, and
/// `subject show` says so (`simulate` prints a note on stderr; not run here, it simulates).
#[test]
fn an_unmeasured_condition_is_said_to_use_the_normal_gait() {
    let tmp = scratch("unmeasured");
    let afo = condition_text("afo_right");
    let path = tmp.join("typo.toml");
    std::fs::write(
        &path,
        afo.replace(
            "measured_gait = \"afo_right\"",
            "measured_gait = \"afo_rigth\"",
        ),
    )
    .unwrap();
    let path = path.to_string_lossy().into_owned();
    let show = gait(&["subject", "show", "subject2", "--condition", &path]);
    assert_eq!(status(&show), Some(0));
    assert!(
        text(&show.stdout)
            .contains("afo_rigth (not measured for subject2: its normal gait is used instead)"),
        "{}",
        text(&show.stdout)
    );
    let four = gait(&["subject", "show", "subject4", "--condition", "afo-right"]);
    assert_eq!(status(&four), Some(0));
    assert!(text(&four.stdout).contains("not measured for subject4"));
    std::fs::remove_dir_all(&tmp).unwrap();
}
