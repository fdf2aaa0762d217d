//! Subjects, conditions, defaults, model parameters, clinical convention and normative data,
//! through the public API of `gaitmpc::subject`.

use approx::assert_relative_eq;
use gaitmpc::subject::normative::{self, AngleSource};
use gaitmpc::subject::*;
use proptest::prelude::*;

const DATA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/subjects");

fn data(name: &str) -> String {
    format!("{DATA}/{name}")
}

fn load_err(name: &str) -> InputError {
    match load_subject(&data(name)) {
        Ok(_) => panic!("{name} should be rejected"),
        Err(e) => e,
    }
}

// ------------------------------------------------------------------------------------------
// The Appendix B script, Subject 2, to 1e-12
// ------------------------------------------------------------------------------------------

#[test]
fn script_reproduces_subject2() {
    let s = builtin_subject("subject2").unwrap();
    let p = ScriptParameters::from_subject(&s);
    // The script's inputs (App. B lines 13-26) and formulas (lines 29-50), written out.
    let (height, weight) = (1.78, 78.02);
    let (leg, thigh, ankle_d) = (1.01, 0.60, 0.07);
    let (prox, dist, mal) = (0.66, 0.45, 0.07);
    let (rocker, width) = (0.185, 0.10);
    let pi = std::f64::consts::PI;
    let f_m = 0.0145 * weight;
    let s_l = leg - thigh;
    let s_m = 0.0465 * weight;
    let t_m = 0.100 * weight;
    let hat_l = (0.818 - 0.530) * height;
    let hat_m = 0.678 * weight;
    let expected = [
        ("bodymass", weight),
        ("F_C", 0.33 * rocker),
        ("F_H", mal),
        ("F_L", rocker),
        ("F_M", f_m),
        ("F_I", f_m * (0.475 * mal) * (0.475 * mal)),
        ("F_W", width),
        ("S_L", s_l),
        ("S_R1", ankle_d / 2.0),
        ("S_R2", dist / (2.0 * pi)),
        ("S_M", s_m),
        ("S_I", s_m * (0.302 * s_l) * (0.302 * s_l)),
        ("T_L", thigh),
        ("T_R1", dist / (2.0 * pi)),
        ("T_R2", prox / (2.0 * pi)),
        ("T_M", t_m),
        ("T_I", t_m * (0.475 * thigh) * (0.475 * thigh)),
        ("HAT_L", hat_l),
        ("HAT_M", hat_m),
        ("HAT_I", hat_m * (0.496 * hat_l) * (0.496 * hat_l)),
        ("HAT_a", 0.2),
        ("HAT_b", 0.11),
    ];
    let named = p.named();
    assert_eq!(named.len(), expected.len());
    for ((name, value), (ename, evalue)) in named.iter().zip(expected.iter()) {
        assert_eq!(name, ename);
        assert!(
            (value - evalue).abs() <= 1e-12,
            "{name}: {value} vs script {evalue}"
        );
    }
    // A few absolute values, worked by hand from the script.
    assert!((p.F_C - 0.06105).abs() < 1e-12);
    assert!((p.S_L - 0.41).abs() < 1e-12);
    assert!((p.HAT_L - 0.51264).abs() < 1e-12);
    assert!((p.T_M - 7.802).abs() < 1e-12);
}

#[test]
fn model_parameters_follow_the_contract() {
    let s = builtin_subject("subject2").unwrap();
    let normal = load_condition("normal").unwrap();
    let p = model_parameters(&s, &normal, &ParameterOptions::default()).unwrap();
    let sp = ScriptParameters::from_subject(&s);
    let mut expected = vec![
        "gravity",
        "hat_mass",
        "hat_inertia",
        "hat_com",
        "hat_length",
    ]
    .into_iter()
    .map(String::from)
    .collect::<Vec<_>>();
    for side in Side::BOTH {
        expected.extend(parameters::leg_parameter_names(side));
    }
    assert_eq!(
        p.names(),
        expected.iter().map(|s| s.as_str()).collect::<Vec<_>>()
    );
    assert_eq!(p.len(), 35);
    let g = |n: &str| p.get(n).unwrap();
    assert_eq!(g("gravity"), 9.81);
    assert_eq!(g("hat_mass"), sp.HAT_M);
    assert_eq!(g("hat_inertia"), sp.HAT_I);
    assert_relative_eq!(g("hat_com"), 0.626 * sp.HAT_L, max_relative = 1e-14);
    assert_eq!(g("hat_length"), sp.HAT_L);
    for s in ["r", "l"] {
        assert_eq!(g(&format!("thigh_{s}_mass")), sp.T_M);
        assert_eq!(g(&format!("thigh_{s}_inertia")), sp.T_I);
        assert_relative_eq!(
            g(&format!("thigh_{s}_com")),
            0.433 * sp.T_L,
            max_relative = 1e-14
        );
        assert_eq!(g(&format!("thigh_{s}_length")), sp.T_L);
        assert_eq!(g(&format!("shank_{s}_mass")), sp.S_M);
        assert_eq!(g(&format!("shank_{s}_inertia")), sp.S_I);
        assert_relative_eq!(
            g(&format!("shank_{s}_com")),
            0.433 * sp.S_L,
            max_relative = 1e-14
        );
        assert_eq!(g(&format!("shank_{s}_length")), sp.S_L);
        assert_eq!(g(&format!("foot_{s}_mass")), sp.F_M);
        assert_eq!(g(&format!("foot_{s}_inertia")), sp.F_I);
        assert_relative_eq!(
            g(&format!("foot_{s}_com_x")),
            (sp.F_L - sp.F_C) / 2.0,
            max_relative = 1e-14
        );
        assert_relative_eq!(
            g(&format!("foot_{s}_com_y")),
            -sp.F_H / 2.0,
            max_relative = 1e-14
        );
        assert_eq!(g(&format!("foot_{s}_heel_back")), sp.F_C);
        assert_relative_eq!(
            g(&format!("foot_{s}_toe_forward")),
            sp.F_L - sp.F_C,
            max_relative = 1e-14
        );
        assert_eq!(g(&format!("foot_{s}_ankle_height")), sp.F_H);
    }
    // Segment masses add up to the body mass (Winter's fractions sum to 1).
    assert_relative_eq!(p.total_mass_kg(), 78.02, max_relative = 1e-12);
    assert!(
        p.iter().all(|(_, v)| !v.estimated),
        "Subject 2 is fully measured"
    );
    assert_eq!(p.get("no_such_parameter"), None);
    assert!(p.values_of(&["hat_mass", "nope"]).is_err());
    assert_eq!(
        p.values_of(&["hat_mass", "gravity"]).unwrap(),
        vec![sp.HAT_M, 9.81]
    );
}

#[test]
fn winter_inertia_convention() {
    let s = builtin_subject("subject2").unwrap();
    let normal = load_condition("normal").unwrap();
    let opts = ParameterOptions {
        inertia: InertiaConvention::Winter,
        ..Default::default()
    };
    let p = model_parameters(&s, &normal, &opts).unwrap();
    let sp = ScriptParameters::from_subject(&s);
    assert_relative_eq!(
        p.get("thigh_r_inertia").unwrap(),
        sp.T_M * (0.323 * sp.T_L).powi(2),
        max_relative = 1e-14
    );
    let d = (sp.F_L - sp.F_C).hypot(sp.F_H);
    assert_relative_eq!(
        p.get("foot_l_inertia").unwrap(),
        sp.F_M * (0.475 * d).powi(2),
        max_relative = 1e-14
    );
    // Unchanged by the convention:
    assert_eq!(p.get("shank_r_inertia").unwrap(), sp.S_I);
    assert_eq!(p.get("hat_inertia").unwrap(), sp.HAT_I);
}

// ------------------------------------------------------------------------------------------
// Subjects and conditions load; measured gait accessors
// ------------------------------------------------------------------------------------------

#[test]
fn all_subjects_and_conditions_load_and_validate() {
    for name in builtin_subject_names() {
        let s = load_subject(name).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(s.id, name);
        for c in [
            "normal",
            "afo_right",
            "afo-right",
            "transtibial_right",
            "transtibial-right",
        ] {
            let cond = load_condition(c).unwrap();
            let p = model_parameters(&s, &cond, &ParameterOptions::default()).unwrap();
            assert_eq!(p.len(), 35);
            for (n, v) in p.iter() {
                assert!(v.value.is_finite(), "{name}/{c}: {n}");
                if n.ends_with("_mass") || n.ends_with("_inertia") || n.ends_with("_length") {
                    assert!(v.value > 0.0, "{name}/{c}: {n} = {}", v.value);
                }
            }
            let act = actuation(&s, &cond).unwrap();
            assert_eq!(act.joints.len(), 6);
            let text = show(&s, &cond, &ParameterOptions::default());
            assert!(text.contains("Model parameters"));
            assert!(!text.contains("error:"), "{text}");
        }
    }
    // The repository files read from disk equal the builtins.
    let disk = load_subject(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/subjects/subject1.toml"
    ))
    .unwrap();
    assert_eq!(
        disk.anthropometry,
        builtin_subject("subject1").unwrap().anthropometry
    );
    let cond = load_condition(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/subjects/conditions/afo_right.toml"
    ))
    .unwrap();
    assert_eq!(cond.name, "afo_right");
    assert!(load_subject(&data("valid_minimal.toml")).is_ok());
}

/// The built-in transtibial prosthesis: the right ankle without active torque and on the
/// prosthetic foot's spring-damper, the right shank and foot lighter by about the 1.95 kg of
/// Smith & Martin (2011) for Subject 2, the left leg unchanged, and the speed target scale.
#[test]
fn the_transtibial_prosthesis_condition_is_a_passive_lighter_shank_and_foot() {
    let s = builtin_subject("subject2").unwrap();
    let c = builtin_condition("transtibial-right").unwrap();
    assert_eq!(c.name, "transtibial_right");
    assert_eq!(c.measured_gait, "transtibial_right");
    assert_eq!(c.target_speed_scale, Some(0.9));
    let act = actuation(&s, &c).unwrap();
    let ankle_r = act.joint(Joint::new(JointKind::Ankle, Side::Right));
    assert_eq!(ankle_r.torque_limit_nm, 0.0);
    let lock = ankle_r.lock.unwrap();
    assert_eq!((lock.angle_rad, lock.stiffness_nm_per_rad), (0.0, 400.0));
    let ankle_l = act.joint(Joint::new(JointKind::Ankle, Side::Left));
    assert!(ankle_l.torque_limit_nm > 100.0 && ankle_l.lock.is_none());
    let opts = ParameterOptions::default();
    let n = model_parameters(&s, &load_condition("normal").unwrap(), &opts).unwrap();
    let p = model_parameters(&s, &c, &opts).unwrap();
    let get = |set: &ModelParameters, name: &str| set.get(name).unwrap();
    let removed = get(&n, "shank_r_mass") + get(&n, "foot_r_mass")
        - get(&p, "shank_r_mass")
        - get(&p, "foot_r_mass");
    assert!((removed - 1.95).abs() < 0.1, "{removed} kg removed");
    for name in [
        "shank_l_mass",
        "foot_l_mass",
        "shank_r_com",
        "shank_r_length",
    ] {
        assert_eq!(get(&p, name), get(&n, name), "{name}");
    }
}

/// `keep_body_mass = true` (a prosthesis user's own file, whose measured mass includes the
/// prosthesis): the scaled segments are as without it, the others heavier by one common
/// factor (inertias with them, COMs and lengths unchanged), and the body's mass is the
/// subject's again; without it the body is lighter by what the scales removed.
#[test]
fn keep_body_mass_gives_the_removed_mass_to_the_other_segments() {
    let s = builtin_subject("subject2").unwrap();
    let opts = ParameterOptions::default();
    let n = model_parameters(&s, &load_condition("normal").unwrap(), &opts).unwrap();
    let lighter = builtin_condition("transtibial-right").unwrap();
    let text = builtin_condition_text("transtibial_right")
        .unwrap()
        .replacen(
            "target_speed_scale = 0.9",
            "target_speed_scale = 0.9\nkeep_body_mass = true",
            1,
        );
    let kept = parse_condition("user_transtibial.toml", &text).unwrap();
    assert!(kept.keep_body_mass && !lighter.keep_body_mass);
    let (p, k) = (
        model_parameters(&s, &lighter, &opts).unwrap(),
        model_parameters(&s, &kept, &opts).unwrap(),
    );
    let get = |set: &ModelParameters, name: &str| set.get(name).unwrap();
    assert!((n.total_mass_kg() - s.anthropometry.mass_kg).abs() < 1e-9);
    assert!(
        (k.total_mass_kg() - n.total_mass_kg()).abs() < 1e-9,
        "{}",
        k.total_mass_kg()
    );
    assert!(p.total_mass_kg() < n.total_mass_kg() - 1.9);
    for name in [
        "shank_r_mass",
        "foot_r_mass",
        "shank_r_inertia",
        "foot_r_inertia",
    ] {
        assert_eq!(get(&k, name), get(&p, name), "{name}");
    }
    let factor = get(&k, "hat_mass") / get(&n, "hat_mass");
    assert!(factor > 1.02 && factor < 1.04, "{factor}");
    for segment in ["hat", "thigh_r", "thigh_l", "shank_l", "foot_l"] {
        for quantity in ["mass", "inertia"] {
            let name = format!("{segment}_{quantity}");
            let ratio = get(&k, &name) / get(&n, &name);
            assert!((ratio - factor).abs() < 1e-12, "{name}: {ratio}");
        }
    }
    for name in ["thigh_r_com", "shank_l_com", "hat_com", "shank_r_length"] {
        assert_eq!(get(&k, name), get(&n, name), "{name}");
    }
}

#[test]
fn subject2_keeps_script_values_and_table_rounding() {
    let s = builtin_subject("subject2").unwrap();
    let a = &s.anthropometry;
    assert_eq!(a.mass_kg, 78.02);
    assert_eq!(a.foot_rocker_m, Avail::Value(0.185));
    assert_eq!(a.knee_diameter_m, Avail::Value(0.1165));
    assert_eq!(a.malleolus_height_m, Avail::Value(0.07));
    let table = &a.other_records[0];
    assert_eq!(table.mass_kg, Some(78.0));
    assert_eq!(table.foot_rocker_m, Some(0.19));
    assert_eq!(table.knee_diameter_m, Some(0.12));
    // Thigh 0.60 m at 1.78 m passes, with a warning.
    assert!(s.warnings.iter().any(|w| w.contains("thigh_length_m")));
}

#[test]
fn subject4_choice_and_estimates() {
    let s = builtin_subject("subject4").unwrap();
    assert_eq!(s.anthropometry.mass_kg, 86.8);
    assert_eq!(s.anthropometry.height_m, 1.90);
    let rec = &s.anthropometry.other_records[0];
    assert_eq!((rec.mass_kg, rec.height_m), (Some(86.2), Some(1.91)));
    let r = s.resolved_anthropometry();
    assert!(
        r.thigh_length_m.estimated && r.foot_rocker_m.estimated && r.malleolus_height_m.estimated
    );
    assert!(!r.leg_length_m.estimated);
    assert!(r.thigh_length_m.source.contains("0.245"));
    let p = model_parameters(
        &s,
        &load_condition("normal").unwrap(),
        &ParameterOptions::default(),
    )
    .unwrap();
    let thigh = p.entry("thigh_r_length").unwrap();
    assert!(thigh.estimated && thigh.source.contains("estimated"));
    assert!(!p.entry("hat_length").unwrap().estimated);
    assert_relative_eq!(
        p.get("thigh_r_length").unwrap() + p.get("shank_r_length").unwrap(),
        1.03,
        max_relative = 1e-12
    );
    // Measured gait: Table 4.1.
    assert_eq!(s.step_length_m("normal"), Some(0.7345));
    assert_eq!(s.walking_speed_mps("normal"), Some(1.3854));
    assert_relative_eq!(
        s.cycle_time_s("normal").unwrap(),
        2.0 * 0.7345 / 1.3854,
        max_relative = 1e-14
    );
    assert_eq!(s.stance_pct("normal", Side::Left), None);
    assert_eq!(s.double_support_pct("normal"), None);
    assert!(s.measured_gait("afo_right").is_none());
    assert_eq!(s.walking_speed_mps("afo_right"), None);
}

/// A subject whose measured gait has no `normal` record (here a misspelt one) loads, with a
/// warning that names the records it has; the built-in subjects have none such.
#[test]
fn a_subject_without_normal_gait_is_warned_about() {
    let text = gaitmpc::subject::builtin_subject_text("subject2")
        .expect("a built-in subject")
        .replace("[gait.normal]", "[gait.nromal]");
    let subject = gaitmpc::subject::parse_subject("nromal.toml", &text).expect("it loads");
    assert!(
        subject
            .warnings
            .iter()
            .any(|w| w.starts_with("no [gait.normal]") && w.contains("[gait.nromal]")),
        "{:?}",
        subject.warnings
    );
    for name in gaitmpc::subject::builtin_subject_names() {
        let builtin = gaitmpc::subject::builtin_subject(name).expect("a built-in subject");
        assert!(builtin.warnings.iter().all(|w| !w.contains("gait.normal")));
    }
}

/// A changed copy of a built-in subject file that kept its id is warned about (its runs
/// would be labelled like the built-in's); the built-in itself, its own file read by path
/// and a file with an id of its own are not. The same for a condition file under a built-in
/// condition's name.
#[test]
fn a_file_under_a_built_in_id_is_warned_about() {
    let text = builtin_subject_text("subject2").expect("a built-in subject");
    let changed = text.replacen("mass_kg = 78.02", "mass_kg = 80.0", 1);
    assert_ne!(changed, text);
    let copy = parse_subject("my_subject.toml", &changed).expect("it loads");
    let warning = builtin_id_warning(&copy).expect("a warning");
    assert!(
        warning.starts_with("my_subject.toml: id = \"subject2\""),
        "{warning}"
    );
    let unchanged = parse_subject("subjects/subject2.toml", text).expect("it loads");
    assert_eq!(builtin_id_warning(&unchanged), None);
    let own_id = changed.replacen("id = \"subject2\"", "id = \"clinic_07\"", 1);
    assert_ne!(own_id, changed, "the built-in file names its id");
    let renamed = parse_subject("clinic_07.toml", &own_id).expect("it loads");
    assert_eq!(builtin_id_warning(&renamed), None);
    for name in builtin_subject_names() {
        let builtin = builtin_subject(name).expect("a built-in subject");
        assert_eq!(builtin_id_warning(&builtin), None, "{name}");
    }
    let normal = builtin_condition("normal").unwrap();
    assert!(show(&copy, &normal, &ParameterOptions::default()).contains(&warning));

    let condition_text = builtin_condition_text("transtibial_right").unwrap();
    let kept = condition_text.replacen(
        "target_speed_scale = 0.9",
        "target_speed_scale = 0.9\nkeep_body_mass = true",
        1,
    );
    let copy = parse_condition("my_prosthesis.toml", &kept).unwrap();
    let warning = builtin_name_warning(&copy).expect("a warning");
    assert!(
        warning.contains("name = \"transtibial_right\""),
        "{warning}"
    );
    assert!(show(&renamed, &copy, &ParameterOptions::default()).contains(&warning));
    let same = parse_condition("subjects/conditions/transtibial_right.toml", condition_text);
    assert_eq!(builtin_name_warning(&same.unwrap()), None);
    for name in builtin_condition_names() {
        assert_eq!(
            builtin_name_warning(&builtin_condition(name).unwrap()),
            None
        );
    }
}

/// A gait record's measures must agree within 25 %: with two cycle-time measures (a cycle
/// time and stride / speed) the error names both; with several, the one farthest from the
/// median of the others; twice the step must be the stride. Spreads like the thesis's
/// records' (a few per cent) pass.
#[test]
fn a_gait_records_measures_must_agree() {
    let minimal = std::fs::read_to_string(data("valid_minimal.toml")).unwrap();
    let with = |extra: &str| {
        minimal.replacen(
            "speed_mps = 1.3\n",
            &format!("speed_mps = 1.3\n{extra}\n"),
            1,
        )
    };
    // Stride / speed = 1.40 / 1.3 = 1.077 s.
    assert!(parse_subject("m.toml", &with("cycle_time_s = 1.2")).is_ok());
    let error = parse_subject("m.toml", &with("cycle_time_s = 1.4")).unwrap_err();
    let message = error.to_string();
    assert_eq!(error.field.as_deref(), Some("gait.normal.cycle_time_s"));
    assert!(
        message.contains("gait.normal.stride_length_m.mean / gait.normal.speed_mps")
            && message.contains("one of the two is mistyped"),
        "{message}"
    );
    // Three measures, the per-side cycle mistyped: it is the one named.
    let error = parse_subject(
        "m.toml",
        &with("cycle_time_s = 1.08\ncycle_time_per_side_s = { left = 1.07, right = 0.107 }"),
    )
    .unwrap_err();
    assert_eq!(
        error.field.as_deref(),
        Some("gait.normal.cycle_time_per_side_s.right"),
        "{error}"
    );
    let error = parse_subject("m.toml", &with("step_length_m = 1.4")).unwrap_err();
    assert_eq!(error.field.as_deref(), Some("gait.normal.step_length_m"));
    assert!(parse_subject("m.toml", &with("step_length_m = 0.69")).is_ok());
    for name in builtin_subject_names() {
        assert!(builtin_subject(name).is_ok(), "{name}");
    }
}

#[test]
fn measured_gait_accessors() {
    let s1 = builtin_subject("subject1").unwrap();
    assert_eq!(s1.walking_speed_mps("normal"), Some(1.21));
    assert_eq!(s1.stride_length_m("normal"), Some(1.46));
    assert_eq!(s1.step_length_m("normal"), Some(0.73));
    assert_eq!(s1.cycle_time_s("normal"), Some(1.21));
    assert_relative_eq!(
        s1.stance_pct("normal", Side::Right).unwrap(),
        100.0 * 0.77 / 1.21
    );
    assert_relative_eq!(
        s1.swing_pct("afo_right", Side::Right).unwrap(),
        100.0 * 0.49 / 1.22
    );
    assert_relative_eq!(
        s1.double_support_pct("normal").unwrap(),
        100.0 * 0.32 / 1.21
    );
    assert_relative_eq!(
        s1.double_support_pct("afo_right").unwrap(),
        100.0 * 0.29 / 1.21
    );
    assert!(s1.resolved_anthropometry().malleolus_height_m.estimated);
    assert!(s1.resolved_anthropometry().orthosis_mass_kg.estimated);

    let s2 = builtin_subject("subject2").unwrap();
    assert_eq!(s2.walking_speed_mps("afo_right"), Some(1.12));
    assert_eq!(s2.step_length_m("afo_right"), Some(0.665));
    assert_eq!(s2.double_support_pct("normal"), None, "NO_DATA in B.4");
    let implied = s2.double_support_pct_from_stance("normal").unwrap();
    assert_relative_eq!(
        implied,
        100.0 * (0.72 + 0.71 - 1.14) / 1.14,
        max_relative = 1e-12
    );
    let g = s2.measured_gait("normal").unwrap();
    assert_eq!(g.stride_width_m, Some(Avail::NotAvailable));
    assert_eq!(g.stride_length_m.unwrap().value().unwrap().n, Some(6));
    assert_eq!(s2.walking_speed_mps("no_such_condition"), None);
}

// ------------------------------------------------------------------------------------------
// Conditions: the AFO, and changes expressed only in data
// ------------------------------------------------------------------------------------------

#[test]
fn afo_adds_orthosis_mass_by_parallel_axis() {
    let s = builtin_subject("subject2").unwrap();
    let opts = ParameterOptions::default();
    let n = model_parameters(&s, &load_condition("normal").unwrap(), &opts).unwrap();
    let a = model_parameters(&s, &load_condition("afo_right").unwrap(), &opts).unwrap();
    assert_relative_eq!(a.total_mass_kg(), 78.02 + 1.0, max_relative = 1e-12);
    let g = |p: &ModelParameters, k: &str| p.get(k).unwrap();
    // Left side and HAT unchanged; lengths unchanged.
    for k in [
        "foot_l_mass",
        "foot_l_inertia",
        "shank_l_com",
        "hat_inertia",
        "shank_r_length",
        "foot_r_toe_forward",
    ] {
        assert_eq!(g(&n, k), g(&a, k), "{k}");
    }
    // Foot: 0.5 kg on the sole midway between heel and ball.
    let (m0, x0, y0, i0) = (
        g(&n, "foot_r_mass"),
        g(&n, "foot_r_com_x"),
        g(&n, "foot_r_com_y"),
        g(&n, "foot_r_inertia"),
    );
    let (heel, toe, h) = (
        g(&n, "foot_r_heel_back"),
        g(&n, "foot_r_toe_forward"),
        g(&n, "foot_r_ankle_height"),
    );
    let (px, py) = (-heel + 0.5 * (heel + toe), -h);
    let m = m0 + 0.5;
    let (cx, cy) = ((m0 * x0 + 0.5 * px) / m, (m0 * y0 + 0.5 * py) / m);
    let i = i0
        + m0 * ((x0 - cx).powi(2) + (y0 - cy).powi(2))
        + 0.5 * ((px - cx).powi(2) + (py - cy).powi(2));
    assert_relative_eq!(g(&a, "foot_r_mass"), m, max_relative = 1e-12);
    assert_relative_eq!(g(&a, "foot_r_com_x"), cx, max_relative = 1e-12);
    assert_relative_eq!(g(&a, "foot_r_com_y"), cy, max_relative = 1e-12);
    assert_relative_eq!(g(&a, "foot_r_inertia"), i, max_relative = 1e-12);
    assert!(
        g(&a, "foot_r_com_y") < g(&n, "foot_r_com_y"),
        "COM moves toward the sole"
    );
    // Shank: 0.5 kg at 0.6 of its length from the knee.
    let (m0, c0, i0, l) = (
        g(&n, "shank_r_mass"),
        g(&n, "shank_r_com"),
        g(&n, "shank_r_inertia"),
        g(&n, "shank_r_length"),
    );
    let m = m0 + 0.5;
    let c = (m0 * c0 + 0.5 * 0.6 * l) / m;
    let i = i0 + m0 * (c0 - c).powi(2) + 0.5 * (0.6 * l - c).powi(2);
    assert_relative_eq!(g(&a, "shank_r_mass"), m, max_relative = 1e-12);
    assert_relative_eq!(g(&a, "shank_r_com"), c, max_relative = 1e-12);
    assert_relative_eq!(g(&a, "shank_r_inertia"), i, max_relative = 1e-12);

    // The ankle is held at neutral by the stiff spring-damper.
    let act = actuation(&s, &load_condition("afo_right").unwrap()).unwrap();
    let ankle_r = act.joint(Joint::new(JointKind::Ankle, Side::Right));
    let lock = ankle_r.lock.expect("AFO locks the right ankle");
    assert_eq!(lock.angle_rad, 0.0);
    assert_eq!(lock.stiffness_nm_per_rad, 1000.0);
    assert!(ankle_r.sources.iter().any(|s| s.contains("afo_right")));
    assert!(
        act.joint(Joint::new(JointKind::Ankle, Side::Left))
            .lock
            .is_none()
    );
    assert_relative_eq!(ankle_r.lock_torque(0.1, 0.0), -100.0, max_relative = 1e-12);
}

#[test]
fn data_only_condition_changes_joints_segments_contact() {
    let s = builtin_subject("subject2").unwrap();
    let c = load_condition(&data("condition_prosthesis.toml")).unwrap();
    let act = actuation(&s, &c).unwrap();
    let knee_r = act.joint(Joint::new(JointKind::Knee, Side::Right));
    let lock = knee_r.lock.unwrap();
    assert_relative_eq!(lock.angle_rad, -5f64.to_radians(), max_relative = 1e-12);
    assert_eq!(
        lock.stiffness_nm_per_rad, 1000.0,
        "lock stiffness from defaults.toml [lock]"
    );
    assert_eq!(knee_r.torque_limit_nm, 0.0);
    let ankle_l = act.joint(Joint::new(JointKind::Ankle, Side::Left));
    assert_eq!(ankle_l.passive_stiffness_nm_per_rad, 50.0);
    assert_relative_eq!(
        ankle_l.rest_angle_rad,
        -5f64.to_radians(),
        max_relative = 1e-12
    );
    assert_eq!(
        act.joint(Joint::new(JointKind::Hip, Side::Right))
            .torque_limit_nm,
        80.0
    );
    assert_relative_eq!(
        act.joint(Joint::new(JointKind::Hip, Side::Left))
            .torque_limit_nm,
        2.5 * 78.02,
        max_relative = 1e-12
    );
    assert_eq!(act.contact.heel_r.mu, 0.6);
    assert_eq!(act.contact.toe_l.k_y_n_per_m, 200000.0);

    let opts = ParameterOptions::default();
    let n = model_parameters(&s, &load_condition("normal").unwrap(), &opts).unwrap();
    let p = model_parameters(&s, &c, &opts).unwrap();
    assert_relative_eq!(
        p.get("thigh_l_length").unwrap(),
        1.1 * 0.60,
        max_relative = 1e-12
    );
    assert_relative_eq!(
        p.get("thigh_l_com").unwrap(),
        1.1 * n.get("thigh_l_com").unwrap(),
        max_relative = 1e-12
    );
    assert_relative_eq!(
        p.get("thigh_l_inertia").unwrap(),
        1.21 * n.get("thigh_l_inertia").unwrap(),
        max_relative = 1e-12
    );
    assert_eq!(p.get("thigh_r_length"), n.get("thigh_r_length"));
    // A mass scale halves the shank's mass and its own inertia; its COM and length stay.
    for (name, factor) in [
        ("shank_r_mass", 0.5),
        ("shank_r_inertia", 0.5),
        ("shank_r_com", 1.0),
        ("shank_r_length", 1.0),
    ] {
        assert_relative_eq!(
            p.get(name).unwrap(),
            factor * n.get(name).unwrap(),
            max_relative = 1e-12
        );
    }
    assert_eq!(p.get("shank_l_mass"), n.get("shank_l_mass"));
    let (m0, c0) = (n.get("hat_mass").unwrap(), n.get("hat_com").unwrap());
    assert_relative_eq!(p.get("hat_mass").unwrap(), m0 + 10.0, max_relative = 1e-12);
    assert_relative_eq!(
        p.get("hat_com").unwrap(),
        (m0 * c0 + 4.0) / (m0 + 10.0),
        max_relative = 1e-12
    );
}

#[test]
fn bad_conditions_are_rejected() {
    let e = load_condition(&data("condition_bad_joint.toml")).unwrap_err();
    assert_eq!(e.kind, InputErrorKind::UnknownField);
    assert_eq!(e.field.as_deref(), Some("joints.elbow_r"));
    assert_eq!(e.line, Some(4));
    let e = load_condition(&data("condition_bad_position.toml")).unwrap_err();
    assert_eq!(e.kind, InputErrorKind::Inconsistent);
    assert_eq!(e.field.as_deref(), Some("segments.thigh_r.added_masses[0]"));
    let s = builtin_subject("subject1").unwrap();
    let c = load_condition(&data("condition_bad_lock.toml")).unwrap();
    let e = actuation(&s, &c).unwrap_err();
    assert_eq!(e.kind, InputErrorKind::Inconsistent);
    assert!(e.to_string().contains("lock.angle_deg"), "{e}");
    let e = load_condition("no_such_condition_file.toml").unwrap_err();
    assert_eq!(e.kind, InputErrorKind::Io);
    let e = builtin_condition("afo_left").unwrap_err();
    assert_eq!(e.kind, InputErrorKind::UnknownName);
    assert!(e.to_string().contains("normal, afo_right"));
}

#[test]
fn subject_overrides_are_merged_between_defaults_and_condition() {
    let base = std::fs::read_to_string(data("valid_minimal.toml")).unwrap();
    let text = format!(
        "{base}\n[overrides.joints.knee]\npassive_stiffness_nm_per_rad = 7.0\n\n[overrides.joints.knee_r]\npassive_stiffness_nm_per_rad = 9.0\n"
    );
    let s = parse_subject("inline.toml", &text).unwrap();
    let normal = load_condition("normal").unwrap();
    let act = actuation(&s, &normal).unwrap();
    assert_eq!(
        act.joint(Joint::new(JointKind::Knee, Side::Left))
            .passive_stiffness_nm_per_rad,
        7.0
    );
    assert_eq!(
        act.joint(Joint::new(JointKind::Knee, Side::Right))
            .passive_stiffness_nm_per_rad,
        9.0
    );
    assert_eq!(
        act.joint(Joint::new(JointKind::Hip, Side::Right))
            .passive_stiffness_nm_per_rad,
        1.0
    );
    // The condition wins over the subject.
    let cond = parse_condition(
        "c.toml",
        "name = \"stiff\"\ndescription = \"x\"\n[joints.knee_r]\npassive_stiffness_nm_per_rad = 11.0\n",
    )
    .unwrap();
    let act = actuation(&s, &cond).unwrap();
    assert_eq!(
        act.joint(Joint::new(JointKind::Knee, Side::Right))
            .passive_stiffness_nm_per_rad,
        11.0
    );
}

#[test]
fn defaults_are_typed_and_converted_to_the_model_convention() {
    let d = load_defaults().unwrap();
    assert_eq!(d.file.convention.pelvic_tilt_offset_deg, Some(5.0));
    let s = builtin_subject("subject2").unwrap();
    let act = d.resolve(&s, &load_condition("normal").unwrap()).unwrap();
    assert_eq!(act.clinical.pelvic_tilt_offset_deg, 5.0);
    let knee = act.joint(Joint::new(JointKind::Knee, Side::Left));
    // Clinical knee [-7.45, 137.5] deg is model [-137.5, 7.45] deg; the clinical "below" spring
    // (hyperextension, k = 6.09) is the model upper one.
    assert_relative_eq!(
        knee.normal_range_rad[0],
        -137.5f64.to_radians(),
        max_relative = 1e-12
    );
    assert_relative_eq!(
        knee.normal_range_rad[1],
        7.45f64.to_radians(),
        max_relative = 1e-12
    );
    assert_eq!(knee.limit_upper.k_nm, 6.09);
    assert_eq!(knee.limit_lower.k_nm, 11.03);
    // Hyperextension is resisted by a flexing (negative model) torque.
    assert!(knee.limit_torque(10f64.to_radians(), 0.0) < 0.0);
    let hip = act.joint(Joint::new(JointKind::Hip, Side::Right));
    assert_relative_eq!(
        hip.normal_range_rad[0],
        (-40.0f64 - 5.0).to_radians(),
        max_relative = 1e-12
    );
    assert!(hip.limit_torque(-60f64.to_radians(), 0.0) > 0.0);
    assert!(hip.hard_stop_torque(-60f64.to_radians(), 0.0) > 0.0);
    assert_eq!(hip.limit_torque(0.0, 1.0), 0.0);
    for j in &act.joints {
        assert!(
            j.hard_stop_rad[0] <= j.normal_range_rad[0]
                && j.normal_range_rad[1] <= j.hard_stop_rad[1]
        );
        assert!(!j.sources.is_empty());
        assert!(j.torque_limit_nm > 0.0);
    }
    assert_eq!(act.contact.points().len(), 4);
}

// ------------------------------------------------------------------------------------------
// Bad input: every kind gives an InputError naming file, field, value and range
// ------------------------------------------------------------------------------------------

#[test]
fn absurd_height_names_file_line_field_value_range() {
    let e = load_err("absurd_height.toml");
    assert_eq!(e.kind, InputErrorKind::OutOfRange);
    assert!(e.file.ends_with("absurd_height.toml"));
    assert_eq!(e.line, Some(7));
    assert_eq!(e.field.as_deref(), Some("anthropometry.height_m"));
    assert_eq!(e.value.as_deref(), Some("3.1"));
    assert_eq!(e.allowed.as_deref(), Some("1.0..=2.3 m"));
    let text = e.to_string();
    assert!(
        text.ends_with("absurd_height.toml:7: anthropometry.height_m = 3.1 is outside the allowed range 1.0..=2.3 m"),
        "{text}"
    );
    assert!(!text.contains('\n'));
}

#[test]
fn each_kind_of_bad_input_is_an_input_error() {
    use InputErrorKind::*;
    // (file, kind, field, value, allowed contains)
    type Case = (
        &'static str,
        InputErrorKind,
        Option<&'static str>,
        Option<&'static str>,
        Option<&'static str>,
    );
    let cases: [Case; 23] = [
        (
            "short_height.toml",
            OutOfRange,
            Some("anthropometry.height_m"),
            Some("0.5"),
            Some("1.0..=2.3 m"),
        ),
        (
            "negative_mass.toml",
            OutOfRange,
            Some("anthropometry.mass_kg"),
            Some("-72"),
            Some("20.0..=250.0 kg"),
        ),
        (
            "zero_mass.toml",
            OutOfRange,
            Some("anthropometry.mass_kg"),
            Some("0"),
            Some("20.0..=250.0 kg"),
        ),
        (
            "absurd_mass.toml",
            OutOfRange,
            Some("anthropometry.mass_kg"),
            Some("900"),
            Some("20.0..=250.0 kg"),
        ),
        (
            "nan_mass.toml",
            NotFinite,
            Some("anthropometry.mass_kg"),
            Some("NaN"),
            Some("20.0..=250.0 kg"),
        ),
        (
            "inf_height.toml",
            NotFinite,
            Some("anthropometry.height_m"),
            Some("inf"),
            Some("1.0..=2.3 m"),
        ),
        (
            "negative_length.toml",
            OutOfRange,
            Some("anthropometry.thigh_length_m"),
            Some("-0.43"),
            Some(" m"),
        ),
        (
            "zero_length.toml",
            OutOfRange,
            Some("anthropometry.leg_length_m"),
            Some("0"),
            Some(" m"),
        ),
        (
            "centimetres.toml",
            OutOfRange,
            Some("anthropometry.leg_length_m"),
            Some("88"),
            Some(" m"),
        ),
        (
            "unknown_field.toml",
            UnknownField,
            Some("anthropometry.shoe_size"),
            None,
            Some("height_m"),
        ),
        (
            "missing_field.toml",
            MissingField,
            Some("anthropometry.height_m"),
            None,
            None,
        ),
        (
            "wrong_type.toml",
            WrongType,
            Some("anthropometry.height_m"),
            Some("\"tall\""),
            Some("a number"),
        ),
        (
            "bad_na.toml",
            WrongType,
            Some("anthropometry.thigh_length_m"),
            Some("\"unknown\""),
            Some("n/a"),
        ),
        ("malformed.toml", Syntax, None, None, None),
        (
            "rocker_too_long.toml",
            Inconsistent,
            Some("anthropometry.foot_rocker_m"),
            Some("0.3"),
            Some("0.26"),
        ),
        (
            "thigh_too_long.toml",
            Inconsistent,
            Some("anthropometry.thigh_length_m"),
            Some("0.63"),
            Some(" m"),
        ),
        (
            "bad_gait.toml",
            OutOfRange,
            Some("gait.normal.speed_mps"),
            Some("-1.3"),
            Some("0.1..=3.0 m/s"),
        ),
        (
            "bad_gait_sd.toml",
            OutOfRange,
            Some("gait.normal.stride_length_m.sd"),
            Some("-0.04"),
            Some(" m"),
        ),
        (
            "unknown_gait_field.toml",
            UnknownField,
            Some("gait.normal.cadence"),
            None,
            None,
        ),
        (
            "bad_override.toml",
            OutOfRange,
            Some("overrides.joints.knee.passive_stiffness_nm_per_rad"),
            Some("-5"),
            Some("N·m/rad"),
        ),
        ("empty.toml", Empty, None, None, None),
        ("whitespace.toml", Empty, None, None, None),
        ("binary.toml", NotText, None, None, None),
    ];
    for (file, kind, field, value, allowed) in cases {
        let e = load_err(file);
        let text = e.to_string();
        assert_eq!(e.kind, kind, "{file}: {text}");
        assert!(e.file.ends_with(file), "{file}: {text}");
        assert!(text.starts_with(&*e.file), "{file}: {text}");
        assert!(!text.contains('\n'), "{file}: one line: {text}");
        assert_eq!(e.field.as_deref(), field, "{file}: {text}");
        if let Some(f) = field {
            assert!(text.contains(f), "{file}: {text}");
        }
        if let Some(v) = value {
            assert_eq!(e.value.as_deref(), Some(v), "{file}: {text}");
            assert!(text.contains(v), "{file}: {text}");
        }
        if let Some(a) = allowed {
            assert!(
                e.allowed.as_deref().unwrap_or("").contains(a),
                "{file}: {text}"
            );
        }
        if !matches!(kind, Empty | NotText) {
            assert!(e.line.is_some(), "{file}: a line number: {text}");
        }
    }
    let e = load_err("latin1.toml");
    assert_eq!(e.kind, NotText);
    let e = load_subject("/no/such/subject.toml").unwrap_err();
    assert_eq!(e.kind, Io);
    assert!(
        e.to_string()
            .starts_with("/no/such/subject.toml: cannot be read")
    );
    let e = builtin_subject("subject3").unwrap_err();
    assert_eq!(e.kind, UnknownName);
    assert!(e.to_string().contains("subject1, subject2, subject4"));
}

#[test]
fn line_numbers_point_at_the_field() {
    let e = load_err("malformed.toml");
    assert_eq!(e.line, Some(8));
    let e = load_err("unknown_field.toml");
    assert_eq!(e.line, Some(21));
    let e = load_err("bad_gait.toml");
    assert_eq!(e.line, Some(24));
}

// ------------------------------------------------------------------------------------------
// Clinical convention
// ------------------------------------------------------------------------------------------

#[test]
fn clinical_convention_signs() {
    let o = ClinicalOptions::default();
    assert_eq!(o.pelvic_tilt_offset_deg, 5.0);
    assert_relative_eq!(
        model_to_clinical_deg(JointKind::Hip, 20f64.to_radians(), &o),
        25.0,
        max_relative = 1e-12
    );
    assert_relative_eq!(
        model_to_clinical_deg(JointKind::Knee, -1.0, &o),
        1f64.to_degrees(),
        max_relative = 1e-12
    );
    assert_relative_eq!(
        model_to_clinical_deg(JointKind::Ankle, -0.2, &o),
        -0.2f64.to_degrees(),
        max_relative = 1e-12
    );
    let zero = ClinicalOptions {
        pelvic_tilt_offset_deg: 0.0,
    };
    assert_eq!(model_to_clinical_deg(JointKind::Hip, 0.0, &zero), 0.0);
}

proptest! {
    #[test]
    fn clinical_round_trip(model in -3.0f64..3.0, offset in -15.0f64..15.0, k in 0usize..3) {
        let joint = JointKind::ALL[k];
        let o = ClinicalOptions { pelvic_tilt_offset_deg: offset };
        let clinical = model_to_clinical_deg(joint, model, &o);
        let back = clinical_deg_to_model(joint, clinical, &o);
        prop_assert!((back - model).abs() < 1e-12);
        let again = model_to_clinical_deg(joint, back, &o);
        prop_assert!((again - clinical).abs() < 1e-9);
    }

    #[test]
    fn subject_reader_never_panics_on_tomlish_text(text in "[a-z_\\[\\]=\\.\" 0-9\\-\\+\\n{},#]{0,400}") {
        let _ = parse_subject("fuzz.toml", &text);
        let _ = parse_condition("fuzz.toml", &text);
    }

    #[test]
    fn subject_reader_never_panics_on_mutated_valid_files(
        line in 0usize..40,
        replacement in prop_oneof![
            Just(String::new()),
            "[a-z_]{1,12} = -?[0-9]{1,4}(\\.[0-9]{0,3})?",
            "[a-z_]{1,12} = \"[a-z/ ]{0,8}\"",
            Just("height_m = nan".to_string()),
            Just("mass_kg = inf".to_string()),
            Just("[gait.x]".to_string()),
            Just("[[anthropometry.other_records]]".to_string()),
            Just("stride_length_m = { mean = -1 }".to_string()),
            "[\\[\\]{}=\"\\.,]{1,6}",
        ],
        which in 0usize..3,
    ) {
        let base = match which {
            0 => std::fs::read_to_string(data("valid_minimal.toml")).unwrap(),
            1 => builtin_subject_text("subject2").unwrap().to_string(),
            _ => builtin_subject_text("subject4").unwrap().to_string(),
        };
        let mut lines: Vec<&str> = base.lines().collect();
        if line < lines.len() {
            lines[line] = &replacement;
        } else {
            lines.push(&replacement);
        }
        let text = lines.join("\n");
        if let Err(e) = parse_subject("mutated.toml", &text) {
            let msg = e.to_string();
            prop_assert!(msg.starts_with("mutated.toml"));
            prop_assert!(!msg.contains('\n'));
        }
    }
}

// ------------------------------------------------------------------------------------------
// Normative data
// ------------------------------------------------------------------------------------------

#[test]
fn normative_angles_have_the_right_signs() {
    let w = normative::angle_bands(AngleSource::Winter);
    let (pct, peak) = w.knee_flexion.peak();
    assert!(
        (60.0..=65.5).contains(&peak),
        "Winter knee flexion peak {peak}"
    );
    assert!((60.0..=80.0).contains(&pct), "in swing: {pct} %GC");
    // Ankle plantarflexion (negative) around toe-off; hip flexed at heel strike.
    let (pct, trough) = w.ankle_dorsiflexion.trough();
    assert!(
        trough < -10.0 && (55.0..=70.0).contains(&pct),
        "{trough} at {pct}"
    );
    assert!(w.hip_flexion.mean_at(0.0) > 10.0);
    assert!(w.hip_flexion.trough().1 < 0.0, "hip extends in late stance");
    // Periodic: 100 % equals 0 %, and the band has a positive width.
    assert_eq!(w.hip_flexion.mean_at(100.0), w.hip_flexion.mean_at(0.0));
    let (lo, hi) = w.knee_flexion.band_at(37.3);
    assert!(lo < hi);

    let s = normative::angle_bands(AngleSource::Schwartz2008);
    let (pct, peak) = s.knee_flexion.peak();
    assert!((55.0..=65.0).contains(&peak) && (65.0..=80.0).contains(&pct));
    assert_eq!(s.joint(JointKind::Ankle).percent_gc.len(), 51);
    assert_eq!(w.joint(JointKind::Ankle).percent_gc.len(), 51);
    assert_eq!(AngleSource::default(), AngleSource::Winter);
    assert_eq!(
        "schwartz2008".parse::<AngleSource>().unwrap(),
        AngleSource::Schwartz2008
    );
    assert_eq!(
        "Winter".parse::<AngleSource>().unwrap(),
        AngleSource::Winter
    );
    assert_eq!(
        "perry".parse::<AngleSource>().unwrap_err().kind,
        InputErrorKind::UnknownName
    );
}

#[test]
fn normative_moments_and_spatiotemporal() {
    let m = normative::moment_bands();
    // Internal plantarflexor moment in late stance: negative (dorsiflexor positive), ~ -1.2 N·m/kg.
    for pct in [40.0, 45.0, 50.0, 55.0] {
        assert!(m.ankle_dorsiflexor.mean_at(pct) < -0.5, "{pct}");
    }
    let (pct, min) = m.ankle_dorsiflexor.trough();
    assert!((-1.3..=-1.1).contains(&min) && (40.0..=55.0).contains(&pct));
    // Hip: extensor (negative) after heel strike, flexor (positive) before toe-off.
    assert!(m.hip_flexor.mean_at(4.0) < 0.0);
    assert!(m.hip_flexor.peak().1 > 0.4);
    // Knee: extensor (negative) moment in loading response around 12 %.
    assert!(m.knee_flexor.mean_at(12.0) < -0.2);
    assert_eq!(m.joint(JointKind::Knee).unit, "N·m/kg");

    let stance = normative::spatiotemporal("Ipsilateral Foot Off", "Free").unwrap();
    assert_eq!((stance.mean, stance.sd), (59.0, 2.0));
    let speed = normative::spatiotemporal("dimensionless speed", "free").unwrap();
    assert_eq!(speed.n, Some(82));
    assert_eq!(normative::spatiotemporal_norms().len(), 35);
    assert!(normative::spatiotemporal("Nope", "Free").is_none());
}

/// Many integers too long for TOML: the first is reported (the re-reading that names a
/// field's range happens once, not once per integer), quickly and without exhausting the
/// stack.
#[test]
fn many_too_long_integers_report_the_first_once() {
    let base = include_str!("../subjects/subject2.toml");
    let mut text = base.to_string();
    for _ in 0..1000 {
        text.push_str("\n[[anthropometry.other_records]]\nmass_kg = 100000000000000000000\n");
    }
    let error = parse_subject("many.toml", &text).unwrap_err();
    assert_eq!(error.kind, InputErrorKind::OutOfRange, "{error}");
    let first_line = base.lines().count() + 3;
    assert_eq!(error.line, Some(first_line), "{error}");
}
