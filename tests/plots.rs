//! The plots module: every figure writes a PNG and an SVG next to each other, the files are
//! well formed, NaN and empty data draw (empty) axes instead of panicking, bad arguments are
//! errors, and the SVG output is deterministic.

use std::f64::consts::PI;
use std::path::{Path, PathBuf};

use gaitmpc::actuation::Actuation;
use gaitmpc::contact::GroundContact;
use gaitmpc::evaluation::JointAngleCycles;
use gaitmpc::model::NQ;
use gaitmpc::plant::{NoTorque, Plant, PlantSample, PlantSettings};
use gaitmpc::plots::{self, PlotError};
use gaitmpc::subject::AngleSource;
use gaitmpc::subject::normative::{angle_bands, moment_bands};

const PNG_SIGNATURE: [u8; 8] = [0x89, b'P', b'N', b'G', 0x0D, 0x0A, 0x1A, 0x0A];

/// A fresh folder for one test's files.
fn out_dir(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("plots")
        .join(name);
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// The written files are `STEM.png` and `STEM.svg`, well formed; returns the PNG's (width,
/// height) in px (from its IHDR chunk).
fn check_files(stem: &Path, written: &[PathBuf]) -> (u32, u32) {
    let png = PathBuf::from(format!("{}.png", stem.display()));
    let svg = PathBuf::from(format!("{}.svg", stem.display()));
    assert_eq!(written, [png.clone(), svg.clone()]);
    let bytes = std::fs::read(&png).unwrap();
    assert!(bytes.len() > 1000, "{} is too small", png.display());
    assert_eq!(bytes[..8], PNG_SIGNATURE, "{} is not a PNG", png.display());
    assert_eq!(&bytes[12..16], b"IHDR");
    let width = u32::from_be_bytes(bytes[16..20].try_into().unwrap());
    let height = u32::from_be_bytes(bytes[20..24].try_into().unwrap());
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.contains("<svg"), "{} is not an SVG", svg.display());
    assert!(text.trim_end().ends_with("</svg>"));
    (width, height)
}

/// Joint-angle-like curves over 0..100 %GC: hip 20·cos, knee 30·(1 − cos 2π·…)/2, ankle 10·sin.
fn cycles() -> JointAngleCycles {
    let pct: Vec<f64> = (0..=100).map(f64::from).collect();
    let curve = |shift: f64, f: fn(f64) -> f64| {
        pct.iter()
            .map(|&p| f(2.0 * PI * (p + shift) / 100.0))
            .collect::<Vec<_>>()
    };
    let hip = |a: f64| 20.0 * a.cos() + 5.0;
    let knee = |a: f64| 30.0 * (1.0 - (a - 1.2).cos()) / 2.0 + 5.0;
    let ankle = |a: f64| 10.0 * a.sin();
    JointAngleCycles {
        percent_gc: pct.clone(),
        right: [curve(0.0, hip), curve(0.0, knee), curve(0.0, ankle)],
        left: [curve(3.0, hip), curve(3.0, knee), curve(3.0, ankle)],
        toe_off_pct: [61.0, 63.0],
        right_seam_pct: None,
    }
}

#[test]
fn joint_angles_writes_png_and_svg() {
    let dir = out_dir("joint_angles");
    let stem = dir.join("joint_angles");
    let written = plots::joint_angles(
        &stem,
        &cycles(),
        angle_bands(AngleSource::Winter),
        "Joint angles",
    )
    .unwrap();
    assert_eq!(check_files(&stem, &written), (900, 1000));
}

/// A right cycle wrapped around one stride: the right curves break at the seam, which is
/// marked (the figure still has the standard size).
#[test]
fn joint_angles_mark_a_wrapped_right_cycle() {
    let dir = out_dir("joint_angles_wrapped");
    let stem = dir.join("wrapped");
    let mut c = cycles();
    c.right_seam_pct = Some(50.4);
    for curve in &mut c.right {
        for value in &mut curve[51..] {
            *value += 10.0;
        }
    }
    let written =
        plots::joint_angles(&stem, &c, angle_bands(AngleSource::Winter), "Wrapped").unwrap();
    assert_eq!(check_files(&stem, &written), (900, 1000));
    let svg = std::fs::read_to_string(stem.with_extension("svg")).unwrap();
    assert!(svg.contains("Right wraps at 50 % (one stride)"));
}

#[test]
fn joint_angles_skip_nan_and_empty_data() {
    let dir = out_dir("joint_angles_nan");
    let mut c = cycles();
    for i in (10..40).chain([0, 100]) {
        c.right[0][i] = f64::NAN;
        c.left[2][i] = f64::INFINITY;
    }
    c.right[1] = vec![f64::NAN; 101];
    c.toe_off_pct = [f64::NAN, 140.0];
    let stem = dir.join("nan");
    let written =
        plots::joint_angles(&stem, &c, angle_bands(AngleSource::Schwartz2008), "NaN").unwrap();
    check_files(&stem, &written);

    let empty = JointAngleCycles {
        percent_gc: Vec::new(),
        right: Default::default(),
        left: Default::default(),
        toe_off_pct: [f64::NAN; 2],
        right_seam_pct: None,
    };
    let stem = dir.join("empty");
    let written = plots::joint_angles(&stem, &empty, angle_bands(AngleSource::Winter), "").unwrap();
    check_files(&stem, &written);
}

#[test]
fn joint_moments_writes_png_and_svg() {
    let dir = out_dir("joint_moments");
    let pct: Vec<f64> = (0..=50).map(|k| 2.0 * k as f64).collect();
    let wave = |amp: f64, shift: f64| {
        pct.iter()
            .map(|&p| amp * (2.0 * PI * (p + shift) / 100.0).sin())
            .collect::<Vec<_>>()
    };
    let (hip, knee, ankle) = (wave(0.6, 0.0), wave(0.4, 10.0), wave(-1.2, 25.0));
    let mut short_left = wave(0.6, 50.0);
    short_left.truncate(20);
    short_left[5] = f64::NAN;
    let stem = dir.join("joint_moments");
    let written = plots::joint_moments(
        &stem,
        &pct,
        [&hip, &knee, &ankle],
        [&short_left, &knee, &ankle],
        plots::CycleMarks {
            toe_off_pct: [60.0, f64::NAN],
            right_seam_pct: Some(50.4),
        },
        moment_bands(),
        "Joint moments",
    )
    .unwrap();
    assert_eq!(check_files(&stem, &written), (900, 1000));
}

/// Subject 2's plant, as `examples/run_cycle.rs` builds it.
fn plant() -> Plant {
    let subject = gaitmpc::subject::builtin_subject("subject2").unwrap();
    let condition = gaitmpc::subject::builtin_condition("normal").unwrap();
    let model = gaitmpc::model::subject_model(&subject, &condition, &Default::default()).unwrap();
    let defaults = gaitmpc::subject::load_defaults().unwrap();
    let resolved = defaults.resolve(&subject, &condition).unwrap();
    Plant::new(
        model,
        Actuation::new(&resolved),
        GroundContact::new(&resolved.contact),
        PlantSettings::default(),
    )
}

/// A walking-like sequence of poses over 1 s (every 10 ms): the hip moves forward at 1.2 m/s,
/// the legs swing in antiphase; ground forces are set by hand (each foot carries half of
/// 700 N, shifted by a sine).
fn samples(plant: &Plant) -> Vec<PlantSample> {
    let p = &plant.model().params;
    let height = p.foot_r_ankle_height + p.shank_r_length + p.thigh_r_length;
    (0..=100)
        .map(|k| {
            let t = k as f64 * 0.01;
            let a = 2.0 * PI * t;
            let mut q = [0.0; NQ];
            q[0] = 1.2 * t;
            q[1] = height - 0.03;
            q[2] = 0.05 * a.sin();
            q[3] = 0.4 * a.sin();
            q[4] = -0.3 * (1.0 + a.cos());
            q[5] = 0.1 * a.cos();
            q[6] = -0.4 * a.sin();
            q[7] = -0.3 * (1.0 - a.cos());
            q[8] = -0.1 * a.cos();
            let mut s = plant.sample(&plant.state_at(t, q, [0.0; NQ]), &NoTorque);
            let share = 0.5 + 0.5 * a.sin();
            s.contact_forces = [
                [20.0 * share, 350.0 * share],
                [0.0, 350.0 * share],
                [-20.0 * (1.0 - share), 700.0 * (1.0 - share)],
                [0.0, 0.0],
            ];
            s
        })
        .collect()
}

#[test]
fn ground_reaction_forces_writes_png_and_svg() {
    let dir = out_dir("grf");
    let plant = plant();
    let mut samples = samples(&plant);
    let stem = dir.join("grf");
    let events = [
        (0.12, "TO r"),
        (0.5, "HS r"),
        (0.62, "TO l"),
        (0.63, "HS l"),
        (5.0, "outside"),
        (f64::NAN, "nan"),
    ];
    let written =
        plots::ground_reaction_forces(&stem, &samples, 700.0, &events, "Ground reaction forces")
            .unwrap();
    check_files(&stem, &written);

    samples[10].contact_forces[0] = [f64::NAN, f64::NAN];
    samples[20].t = f64::NAN;
    let stem = dir.join("grf_nan");
    check_files(
        &stem,
        &plots::ground_reaction_forces(&stem, &samples, 700.0, &[], "NaN").unwrap(),
    );
    let stem = dir.join("grf_empty");
    check_files(
        &stem,
        &plots::ground_reaction_forces(&stem, &[], 700.0, &events, "empty").unwrap(),
    );

    for weight in [0.0, -1.0, f64::NAN] {
        let result = plots::ground_reaction_forces(&dir.join("bad"), &samples, weight, &[], "");
        assert!(
            matches!(
                result,
                Err(PlotError::InvalidArgument {
                    name: "body_weight_n",
                    ..
                })
            ),
            "{result:?}"
        );
    }
}

#[test]
fn stick_figures_strip_has_equal_scales() {
    let dir = out_dir("stick");
    let plant = plant();
    let mut samples = samples(&plant);
    let stem = dir.join("stick");
    let written =
        plots::stick_figures(&stem, plant.model(), &samples, 0.1, "Stick figures").unwrap();
    let (width, height) = check_files(&stem, &written);
    assert_eq!(height, 350);
    assert!((700..=2800).contains(&width), "width {width}");
    // Eleven figures, each of three polylines.
    let svg = std::fs::read_to_string(&written[1]).unwrap();
    assert!(svg.matches("<polyline").count() >= 33);

    samples[30].q[4] = f64::NAN;
    samples[50].t = f64::NAN;
    let stem = dir.join("stick_nan");
    check_files(
        &stem,
        &plots::stick_figures(&stem, plant.model(), &samples, 0.05, "NaN").unwrap(),
    );
    let stem = dir.join("stick_empty");
    check_files(
        &stem,
        &plots::stick_figures(&stem, plant.model(), &[], 0.05, "empty").unwrap(),
    );
    // A tiny interval draws every sample (and does not loop over the empty multiples).
    let stem = dir.join("stick_all");
    check_files(
        &stem,
        &plots::stick_figures(&stem, plant.model(), &samples[..5], 1e-12, "all").unwrap(),
    );

    for every in [0.0, -0.1, f64::INFINITY] {
        let result = plots::stick_figures(&dir.join("bad"), plant.model(), &samples, every, "");
        assert!(
            matches!(
                result,
                Err(PlotError::InvalidArgument {
                    name: "every_s",
                    ..
                })
            ),
            "{result:?}"
        );
    }
}

#[test]
fn time_series_handles_mismatched_nan_and_empty_series() {
    let dir = out_dir("time_series");
    let t: Vec<f64> = (0..200).map(|k| k as f64 * 0.005).collect();
    let a: Vec<f64> = t.iter().map(|t| (2.0 * PI * t).sin() * 40.0).collect();
    let mut b: Vec<f64> = t.iter().map(|t| (2.0 * PI * t).cos() * 20.0).collect();
    b[50] = f64::NAN;
    let short = [1.0, 2.0, f64::NAN, 4.0];
    let stem = dir.join("torques");
    let series = [
        ("hip_r", &a[..]),
        ("knee_r", &b[..]),
        ("short", &short[..]),
        ("none", &[][..]),
    ];
    let written = plots::time_series(&stem, &t, &series, "torque (N·m)", "Joint torques").unwrap();
    assert_eq!(check_files(&stem, &written), (900, 500));

    let stem = dir.join("empty");
    check_files(&stem, &plots::time_series(&stem, &[], &[], "", "").unwrap());
    let nan = vec![f64::NAN; 10];
    let stem = dir.join("all_nan");
    check_files(
        &stem,
        &plots::time_series(&stem, &nan, &[("nan", &nan[..])], "m", "NaN").unwrap(),
    );
}

#[test]
fn svg_output_is_deterministic() {
    let dir = out_dir("deterministic");
    let c = cycles();
    let bands = angle_bands(AngleSource::Winter);
    let first = plots::joint_angles(&dir.join("a"), &c, bands, "same").unwrap();
    let second = plots::joint_angles(&dir.join("b"), &c, bands, "same").unwrap();
    for (x, y) in first.iter().zip(&second) {
        assert_eq!(
            std::fs::read(x).unwrap(),
            std::fs::read(y).unwrap(),
            "{} differs from {}",
            x.display(),
            y.display()
        );
    }
}

#[test]
fn stem_keeps_its_dots() {
    let dir = out_dir("dots");
    let stem = dir.join("run.1");
    let written =
        plots::time_series(&stem, &[0.0, 1.0], &[("y", &[0.0, 1.0][..])], "m", "").unwrap();
    assert_eq!(written, [dir.join("run.1.png"), dir.join("run.1.svg")]);
}

#[test]
fn unwritable_path_is_an_error() {
    let dir = out_dir("unwritable");
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("a_file");
    std::fs::write(&file, "not a folder").unwrap();
    let result = plots::time_series(&file.join("plot"), &[0.0], &[], "", "");
    assert!(matches!(result, Err(PlotError::Io { .. })), "{result:?}");
    let message = result.unwrap_err().to_string();
    assert!(message.contains("a_file"), "{message}");
}
