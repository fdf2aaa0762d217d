//! The report of a run folder, built from the folder's files alone: a small synthetic folder in
//! the exact formats of `src/run/folder.rs` (subject 2's model parameters, one second of a
//! walking-like motion) gives the plots, `motion.mot` (which reads back to the trajectory) and
//! `report.html`; a failed run still gets a report; missing and corrupted files are errors that
//! name the file.

use std::f64::consts::PI;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use gaitmpc::evaluation::JOINT_ANGLE_COLUMNS;
use gaitmpc::export::mot::{COLUMNS, MotMapping, parse_mot};
use gaitmpc::model::{NQ, eom, reference_model, total_mass};

const COORDINATES: [&str; NQ] = [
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
const JOINTS: [&str; 6] = ["hip_r", "knee_r", "ankle_r", "hip_l", "knee_l", "ankle_l"];
const POINTS: [&str; 4] = ["heel_r", "toe_r", "heel_l", "toe_l"];

/// Right TO, right HS, left TO, left HS (s) of the one stride, which starts at 0.
const EVENTS: [(&str, &str, f64, &str); 4] = [
    ("TO", "right", 0.12, "toe"),
    ("HS", "right", 0.5, "heel"),
    ("TO", "left", 0.62, "toe"),
    ("HS", "left", 1.0, "heel"),
];

/// A fresh folder for one test.
fn out_dir(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("report")
        .join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The pose at time t (s): the hip moves forward at 1.2 m/s, the legs swing in antiphase.
fn pose(p: &eom::Params, t: f64) -> [f64; NQ] {
    let a = 2.0 * PI * t;
    let height = p.foot_r_ankle_height + p.shank_r_length + p.thigh_r_length;
    [
        1.2 * t - 0.1,
        height - 0.03 + 0.01 * (2.0 * a).cos(),
        0.05 * a.sin(),
        0.4 * a.sin(),
        -0.3 * (1.0 + a.cos()),
        0.1 * a.cos(),
        -0.4 * a.sin(),
        -0.3 * (1.0 - a.cos()),
        -0.1 * a.cos(),
    ]
}

/// Sample times: every 10 ms over one second, and one row at a time with many digits.
fn times() -> Vec<f64> {
    let mut t: Vec<f64> = (0..=100).map(|k| k as f64 * 0.01).collect();
    t.insert(34, 0.333_333_333_333_333_3);
    t
}

/// `trajectory.csv` in the format of `run::folder::trajectory_csv`.
fn trajectory_csv(p: &eom::Params) -> String {
    let mut out = String::from("t_s");
    for c in COORDINATES {
        let unit = if c == "x" || c == "y" { "m" } else { "rad" };
        let _ = write!(out, ",{c}_{unit}");
    }
    for c in COORDINATES {
        let unit = if c == "x" || c == "y" { "mps" } else { "radps" };
        let _ = write!(out, ",{c}_dot_{unit}");
    }
    for j in JOINTS {
        let _ = write!(out, ",tau_{j}_nm");
    }
    for j in JOINTS {
        let _ = write!(out, ",tau_active_{j}_nm");
    }
    for pt in POINTS {
        let _ = write!(out, ",f_{pt}_x_n,f_{pt}_y_n");
    }
    out.push_str(",com_x_m,com_y_m,com_vx_mps,com_vy_mps\n");
    let weight = total_mass(p) * p.gravity;
    for t in times() {
        let a = 2.0 * PI * t;
        let q = pose(p, t);
        let _ = write!(out, "{t}");
        for v in q {
            let _ = write!(out, ",{v}");
        }
        for _ in 0..NQ {
            out.push_str(",0");
        }
        // Torques: an ankle push-off (plantarflexor, negative) and smaller hip and knee ones.
        let tau = [
            30.0 * a.cos(),
            20.0 * a.sin(),
            -80.0 * (a - 1.0).sin().max(0.0),
            -30.0 * a.cos(),
            -20.0 * a.sin(),
            -80.0 * (a + 2.0).sin().max(0.0),
        ];
        for v in tau.iter().chain(&tau) {
            let _ = write!(out, ",{v}");
        }
        let share = 0.5 + 0.5 * a.sin();
        let forces = [
            [0.02 * weight * share, 0.5 * weight * share],
            [0.0, 0.5 * weight * share],
            [-0.02 * weight * (1.0 - share), weight * (1.0 - share)],
            [0.0, 0.0],
        ];
        for f in forces {
            let _ = write!(out, ",{},{}", f[0], f[1]);
        }
        let _ = writeln!(out, ",{},{},1.2,0", q[0], q[1] + 0.1);
    }
    out
}

fn events_csv() -> String {
    let mut out = String::from("kind,side,time_s,point\n");
    for (kind, side, t, point) in EVENTS {
        let _ = writeln!(out, "{kind},{side},{t},{point}");
    }
    out
}

/// The header line gait writes in `joint_angles.csv`.
fn joint_angles_header() -> String {
    format!("percent_gc,{}\n", JOINT_ANGLE_COLUMNS.join(","))
}

fn joint_angles_csv() -> String {
    let mut out = joint_angles_header();
    for k in 0..=100 {
        let a = 2.0 * PI * k as f64 / 100.0;
        let _ = writeln!(
            out,
            "{k},{},{},{},{},{},{}",
            20.0 * a.cos() + 5.0,
            30.0 * (1.0 - (a - 1.2).cos()) / 2.0 + 5.0,
            10.0 * a.sin(),
            20.0 * (a + 0.2).cos() + 5.0,
            30.0 * (1.0 - (a - 1.0).cos()) / 2.0 + 5.0,
            10.0 * (a + 0.2).sin()
        );
    }
    out
}

fn parameters_json(params: &eom::Params) -> String {
    let map: serde_json::Map<String, serde_json::Value> = eom::Params::NAMES
        .iter()
        .zip(params.to_array())
        .map(|(name, value)| (name.to_string(), serde_json::json!(value)))
        .collect();
    serde_json::to_string_pretty(&serde_json::json!({
        "layout": "sagittal7",
        "subject": "subject2",
        "subject_file": "subjects/subject2.toml",
        "condition": "normal",
        "body_mass_kg": total_mass(params),
        "parameters": map,
    }))
    .unwrap()
}

fn stride_json() -> serde_json::Value {
    serde_json::json!({
        "start_s": 0.0, "cycle_time_s": 1.0, "stride_length_m": 1.2,
        "step_length_left_m": 0.6, "step_length_right_m": 0.62, "speed_mps": 1.2,
        "cadence_steps_per_min": 120.0, "stance_pct_left": 62.0, "stance_pct_right": 62.0,
        "double_support_pct": 24.0, "event_times_s": [0.12, 0.5, 0.62, 1.0]
    })
}

fn solver_json(iterations: u64) -> serde_json::Value {
    serde_json::json!({
        "iterations": iterations, "failures": 1, "applied": 8, "held": 2,
        "qp_iterations": 10 * iterations, "qp_time_s": 0.5, "evaluation_time_s": 0.1,
        "wall_time_s": 0.6
    })
}

/// `summary.json` of a completed run.
fn summary_ok() -> serde_json::Value {
    let periods: Vec<serde_json::Value> = [
        ("DS1", "DS", "left", 0.0, 0.12, "TO"),
        ("SS1", "SS", "left", 0.12, 0.5, "HS"),
        ("DS2", "DS", "right", 0.5, 0.62, "TO"),
        ("SS2", "SS", "right", 0.62, 1.0, "HS"),
    ]
    .iter()
    .enumerate()
    .map(|(k, (name, kind, lead, start, end, by))| {
        serde_json::json!({
            "name": name, "kind": kind, "lead": lead, "start_s": start, "end_s": end,
            "ended_by": by, "mpc_steps": 10 + k, "solver": solver_json(50 + k as u64)
        })
    })
    .collect();
    let events: Vec<serde_json::Value> = EVENTS
        .iter()
        .map(|(kind, side, t, point)| {
            serde_json::json!({"kind": kind, "side": side, "time_s": t, "point": point})
        })
        .collect();
    let comparison: Vec<serde_json::Value> = JOINT_ANGLE_COLUMNS
        .iter()
        .map(|name| {
            serde_json::json!({
                "name": name, "rms_deg": 7.26, "max_abs_deg": 15.0, "within_1sd_pct": 40.0,
                "within_2sd_pct": 70.0, "correlation": 0.93, "range_deg": 40.0,
                "normative_range_deg": 35.0
            })
        })
        .collect();
    serde_json::json!({
        "status": "ok",
        "failure": null,
        "subject": "subject2",
        "condition": "normal",
        "configuration": "default",
        "strides_requested": 1,
        "strides_completed": 1,
        "strides_within_bounds": 1,
        "events": events,
        "periods": periods,
        "metrics": stride_json(),
        "strides": [stride_json()],
        "targets": {"origin": "measured_gait", "source": "given", "step_length_m": 0.71, "speed_mps": 1.25,
                    "upward_velocity_mps": -0.0085, "cycle_time_s": 1.136},
        "measured": {"record": "normal", "cycle_time_s": 1.14, "step_length_m": 0.71,
                     "speed_mps": 1.25, "stance_pct_left": 62.6, "stance_pct_right": 62.8,
                     "double_support_pct": null},
        "angle_comparison": comparison,
        "right_cycle_wrapped": true,
        "continuity": {"max_state_jump": 0.0},
        "simulated_time_s": 1.0,
        "wall_time_s": 9.5,
        "real_time_factor": 9.5,
        "version": "0.1.0"
    })
}

const CONFIG: &str = "# Resolved MPC configuration of this run (subject subject2, condition normal, 1 stride(s)).\nconfiguration = \"default\"\n\n[mpc]\ninternal_step_s = 0.005\nbasis = \"bspline\"\n";

/// Writes a complete synthetic run folder into `dir`.
fn write_folder(dir: &Path, params: &eom::Params) {
    std::fs::create_dir_all(dir.join("plots")).unwrap();
    let files = [
        (
            "summary.json",
            serde_json::to_string_pretty(&summary_ok()).unwrap(),
        ),
        ("trajectory.csv", trajectory_csv(params)),
        ("events.csv", events_csv()),
        ("joint_angles.csv", joint_angles_csv()),
        ("parameters.json", parameters_json(params)),
        ("config.toml", CONFIG.to_string()),
    ];
    for (name, text) in files {
        std::fs::write(dir.join(name), text).unwrap();
    }
}

const PLOTS: [&str; 6] = [
    "joint_angles",
    "joint_moments",
    "ground_reaction_forces",
    "stick_figures",
    "torques",
    "com_energy",
];

#[test]
fn complete_run_gets_plots_motion_and_report() {
    let params = reference_model().params;
    let dir = out_dir("complete");
    write_folder(&dir, &params);
    let written = gaitmpc::report::build(&dir).unwrap();

    for stem in PLOTS {
        for ext in ["png", "svg"] {
            let path = dir.join("plots").join(format!("{stem}.{ext}"));
            assert!(path.is_file(), "{} is missing", path.display());
            assert!(
                written.contains(&path),
                "{} is not reported",
                path.display()
            );
        }
    }
    assert!(written.contains(&dir.join("motion.mot")));
    assert!(written.contains(&dir.join("report.html")));
    // No temporary file is left behind.
    for folder in [dir.clone(), dir.join("plots")] {
        for entry in std::fs::read_dir(&folder).unwrap() {
            let name = entry.unwrap().file_name().to_string_lossy().into_owned();
            assert!(!name.starts_with('.'), "left over: {name}");
        }
    }

    let html = std::fs::read_to_string(dir.join("report.html")).unwrap();
    assert!(html.starts_with("<!DOCTYPE html>"));
    assert!(html.contains("subject2"));
    assert!(html.contains("toe-off (TO)") && html.contains("heel strike (HS)"));
    for (_, _, t, _) in EVENTS {
        assert!(html.contains(&format!("<td>{t:.4}</td>")), "event at {t} s");
    }
    // Metrics next to the measured values, with the relative difference.
    assert!(html.contains("<td>1.140</td>"), "measured cycle time");
    assert!(html.contains("targets from: measured gait, given"));
    assert!(html.contains(&format!("{:+.1} %", 100.0 * (1.0 - 1.14) / 1.14)));
    // The angle comparison and the solver table.
    assert!(html.contains("knee_flexion_r") && html.contains("<td>7.3</td>"));
    // The fixture's one stride wraps the right cycle: the comparison says its rows are spliced.
    assert!(html.contains("the right cycle is spliced"));
    assert!(html.contains("<td>SS2</td>"));
    assert!(html.contains("1 within the acceptance bounds"));
    // The six plots are embedded, nothing is fetched from elsewhere.
    assert_eq!(html.matches("src=\"data:image/png;base64,").count(), 6);
    assert!(!html.contains("http://") && !html.contains("https://"));
    assert!(html.contains("wall time"));

    // The motion reads back: same rows and times, angles in degrees equal to q.
    let text = std::fs::read_to_string(dir.join("motion.mot")).unwrap();
    let table = parse_mot(&text).unwrap();
    assert_eq!(table.in_degrees, Some(true));
    assert_eq!(table.version, Some(1));
    assert_eq!(table.columns, COLUMNS);
    let t = times();
    assert_eq!(table.rows.len(), t.len());
    assert_eq!(table.column("time").unwrap(), t);
    let mapping = MotMapping::default();
    let tau = mapping.pelvic_tilt_offset_deg;
    for (row, &time) in table.rows.iter().zip(&t) {
        let q = pose(&params, time);
        let deg = |k: usize| q[k].to_degrees();
        let expected = [
            (3, deg(2) - tau),
            (4, deg(3) + tau),
            (5, deg(4)),
            (6, deg(5)),
            (7, deg(6) + tau),
            (8, deg(7)),
            (9, deg(8)),
        ];
        for (column, value) in expected {
            assert!(
                (row[column] - value).abs() < 1e-9,
                "{} at {time} s: {} vs {value}",
                COLUMNS[column],
                row[column]
            );
        }
    }
    // And back to the model's coordinates.
    for ((time, q), &t) in table.poses(&mapping).unwrap().iter().zip(&t) {
        assert_eq!(*time, t);
        let expected = pose(&params, t);
        for k in 0..NQ {
            assert!((q[k] - expected[k]).abs() < 1e-9, "q[{k}] at {t} s");
        }
    }

    // A second build replaces the files and gives the same page.
    gaitmpc::report::build(&dir).unwrap();
    assert_eq!(
        std::fs::read_to_string(dir.join("report.html")).unwrap(),
        html
    );
}

#[test]
fn failed_run_gets_a_report_without_cycle_plots() {
    let params = reference_model().params;
    let dir = out_dir("failed");
    write_folder(&dir, &params);
    // What a failed run writes: the header alone.
    std::fs::write(dir.join("joint_angles.csv"), joint_angles_header()).unwrap();
    // A stale %GC plot of an earlier report must go.
    std::fs::write(dir.join("plots/joint_angles.png"), "stale").unwrap();
    let mut summary = summary_ok();
    summary["status"] = "fell".into();
    summary["failure"] = "fell in SS2 at 0.9 s (hip < 0.5 m) & gave up".into();
    summary["metrics"] = serde_json::Value::Null;
    summary["strides"] = serde_json::json!([]);
    summary["strides_completed"] = 0.into();
    summary["angle_comparison"] = serde_json::json!([]);
    summary["real_time_factor"] = serde_json::Value::Null;
    std::fs::write(
        dir.join("summary.json"),
        serde_json::to_string_pretty(&summary).unwrap(),
    )
    .unwrap();
    std::fs::write(
        dir.join("events.csv"),
        "kind,side,time_s,point\nTO,right,0.12,toe\nHS,right,0.5,heel\nTO,left,0.62,toe\n",
    )
    .unwrap();

    let written = gaitmpc::report::build(&dir).unwrap();
    for stem in ["joint_angles", "joint_moments"] {
        for ext in ["png", "svg"] {
            assert!(!dir.join("plots").join(format!("{stem}.{ext}")).exists());
        }
    }
    for stem in &PLOTS[2..] {
        assert!(dir.join("plots").join(format!("{stem}.png")).is_file());
    }
    assert_eq!(written.len(), 4 * 2 + 2);
    let html = std::fs::read_to_string(dir.join("report.html")).unwrap();
    assert!(html.contains("fell"));
    assert!(
        html.contains("(hip &lt; 0.5 m) &amp; gave up"),
        "escaped failure"
    );
    assert!(html.contains("joint_angles.csv is absent or has no rows"));
    assert_eq!(html.matches("src=\"data:image/png;base64,").count(), 4);
    assert!(dir.join("motion.mot").is_file());
}

#[test]
fn folder_without_summary_is_not_a_run_folder() {
    let dir = out_dir("empty");
    let error = gaitmpc::report::build(&dir).unwrap_err();
    let message = error.to_string();
    assert!(message.contains("summary.json"), "{message}");
    assert!(message.contains("not a run folder"), "{message}");
    let error = gaitmpc::report::build(&dir.join("does-not-exist")).unwrap_err();
    assert!(error.to_string().contains("summary.json"));
    assert!(!error.writing, "a missing input, not a failed write");
}

/// A report file that cannot be written (here `plots` is a file, not a folder) is a failed
/// write, not a bad input: `gait report` exits 1 for it, 2 for a folder's bad file.
#[test]
fn a_report_that_cannot_be_written_is_not_a_bad_input() {
    let params = reference_model().params;
    let dir = out_dir("unwritable");
    write_folder(&dir, &params);
    let _ = std::fs::remove_dir_all(dir.join("plots"));
    std::fs::write(dir.join("plots"), "a file\n").unwrap();
    let error = gaitmpc::report::build(&dir).unwrap_err();
    assert!(error.writing, "{error}");
    let status = |dir: &Path| {
        std::process::Command::new(env!("CARGO_BIN_EXE_gait"))
            .arg("report")
            .arg(dir)
            .output()
            .expect("gait runs")
            .status
            .code()
    };
    assert_eq!(status(&dir), Some(1));
    assert_eq!(status(&dir.join("does-not-exist")), Some(2));
}

#[test]
fn corrupted_trajectory_names_the_file_and_line() {
    let params = reference_model().params;
    let dir = out_dir("corrupted");
    write_folder(&dir, &params);
    let text = std::fs::read_to_string(dir.join("trajectory.csv")).unwrap();
    // Line 5 is the fourth data row; spoil its knee_r angle.
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let mut fields: Vec<&str> = lines[4].split(',').collect();
    fields[5] = "1.2.3";
    lines[4] = fields.join(",");
    std::fs::write(dir.join("trajectory.csv"), lines.join("\n") + "\n").unwrap();
    let error = gaitmpc::report::build(&dir).unwrap_err();
    assert!(error.path.ends_with("trajectory.csv"), "{error}");
    let message = error.to_string();
    assert!(message.contains("trajectory.csv"), "{message}");
    assert!(message.contains("line 5"), "{message}");
    assert!(
        message.contains("knee_r_rad") && message.contains("1.2.3"),
        "{message}"
    );
    assert!(!dir.join("report.html").exists());
}

#[test]
fn missing_and_malformed_files_are_named() {
    let params = reference_model().params;
    let dir = out_dir("malformed");
    write_folder(&dir, &params);
    std::fs::write(dir.join("summary.json"), "{\"status\": \"ok\",").unwrap();
    let error = gaitmpc::report::build(&dir).unwrap_err();
    assert!(error.path.ends_with("summary.json"), "{error}");

    // A status no run writes.
    write_folder(&dir, &params);
    let mut summary = summary_ok();
    summary["status"] = "great".into();
    std::fs::write(dir.join("summary.json"), summary.to_string()).unwrap();
    let error = gaitmpc::report::build(&dir).unwrap_err();
    assert!(error.path.ends_with("summary.json"), "{error}");
    assert!(error.message.contains("great"), "{error}");

    write_folder(&dir, &params);
    std::fs::remove_file(dir.join("parameters.json")).unwrap();
    let error = gaitmpc::report::build(&dir).unwrap_err();
    assert!(error.path.ends_with("parameters.json"), "{error}");
    assert!(error.message.contains("not found"), "{error}");

    write_folder(&dir, &params);
    let text = parameters_json(&params).replace("\"hat_mass\"", "\"hat_mass_typo\"");
    std::fs::write(dir.join("parameters.json"), text).unwrap();
    let error = gaitmpc::report::build(&dir).unwrap_err();
    assert!(error.message.contains("hat_mass"), "{error}");

    write_folder(&dir, &params);
    std::fs::write(dir.join("config.toml"), "[mpc\n").unwrap();
    let error = gaitmpc::report::build(&dir).unwrap_err();
    assert!(error.path.ends_with("config.toml"), "{error}");

    write_folder(&dir, &params);
    let text = trajectory_csv(&params).replacen("tau_knee_r_nm", "tau_knee_right", 1);
    std::fs::write(dir.join("trajectory.csv"), text).unwrap();
    let error = gaitmpc::report::build(&dir).unwrap_err();
    assert!(error.message.contains("tau_knee_r_nm"), "{error}");

    // Rows that stop short of the simulated time: a truncated file.
    write_folder(&dir, &params);
    let text = trajectory_csv(&params);
    let kept: Vec<&str> = text.lines().take(text.lines().count() / 2).collect();
    std::fs::write(dir.join("trajectory.csv"), kept.join("\n") + "\n").unwrap();
    let error = gaitmpc::report::build(&dir).unwrap_err();
    assert!(error.path.ends_with("trajectory.csv"), "{error}");
    assert!(error.message.contains("truncated"), "{error}");
}
