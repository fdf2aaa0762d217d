//! The text of `gait subject show FILE`.

use std::fmt::Write as _;

use super::anthropometry::{Avail, MeasuredGait, Sided, Stat, Subject};
use super::condition::Condition;
use super::convention::{ClinicalOptions, model_to_clinical_deg};
use super::names::{Segment, Side};
use super::parameters::{InertiaConvention, ParameterOptions, model_parameters};

fn stat_text(v: &Option<Avail<Stat>>, unit: &str) -> Option<String> {
    match v {
        None => None,
        Some(Avail::NotAvailable) => Some("n/a (not measured)".into()),
        Some(Avail::Value(s)) => Some(format!("{s} {unit}")),
    }
}

fn sided_text(v: &Option<Sided<Avail<Stat>>>, unit: &str) -> Option<String> {
    let s = v.as_ref()?;
    let one = |a: &Avail<Stat>| match a {
        Avail::NotAvailable => "n/a".to_string(),
        Avail::Value(s) => format!("{s} {unit}"),
    };
    Some(format!("left {}, right {}", one(&s.left), one(&s.right)))
}

fn gait_lines(out: &mut String, subject: &Subject, name: &str, g: &MeasuredGait) {
    let _ = writeln!(out, "  [{name}] {}", g.source);
    let rows: [(&str, Option<String>); 12] = [
        ("speed", stat_text(&g.speed_mps, "m/s")),
        (
            "speed (statures/s)",
            stat_text(&g.speed_statures_per_s, "1/s"),
        ),
        ("stride length", stat_text(&g.stride_length_m, "m")),
        ("stride width", stat_text(&g.stride_width_m, "m")),
        ("step length", stat_text(&g.step_length_m, "m")),
        ("cycle time (actual)", stat_text(&g.cycle_time_s, "s")),
        (
            "cycle time (computed)",
            stat_text(&g.cycle_time_computed_s, "s"),
        ),
        (
            "cycle time per side",
            sided_text(&g.cycle_time_per_side_s, "s"),
        ),
        ("stance time", sided_text(&g.stance_time_s, "s")),
        ("swing time", sided_text(&g.swing_time_s, "s")),
        ("strides/min", sided_text(&g.strides_per_min, "1/min")),
        ("double support", stat_text(&g.double_support_s, "s")),
    ];
    for (label, text) in rows {
        if let Some(t) = text {
            let _ = writeln!(out, "    {label:<24} {t}");
        }
    }
    let pct = |v: Option<f64>| v.map_or("n/a".to_string(), |x| format!("{x:.1} %"));
    let _ = writeln!(
        out,
        "    {:<24} step {} m, stride {} m, cycle {} s",
        "derived",
        subject
            .step_length_m(name)
            .map_or("n/a".into(), |x| format!("{x:.4}")),
        subject
            .stride_length_m(name)
            .map_or("n/a".into(), |x| format!("{x:.4}")),
        subject
            .cycle_time_s(name)
            .map_or("n/a".into(), |x| format!("{x:.4}")),
    );
    let _ = writeln!(
        out,
        "    {:<24} stance L {} R {}, swing L {} R {}, double support {}",
        "phases (% of cycle)",
        pct(subject.stance_pct(name, Side::Left)),
        pct(subject.stance_pct(name, Side::Right)),
        pct(subject.swing_pct(name, Side::Left)),
        pct(subject.swing_pct(name, Side::Right)),
        match subject.double_support_pct(name) {
            Some(x) => format!("{x:.1} %"),
            None => match subject.double_support_pct_from_stance(name) {
                Some(x) => format!("n/a ({x:.1} % implied by the stance times)"),
                None => "n/a".into(),
            },
        }
    );
    for n in &g.notes {
        let _ = writeln!(out, "    note: {n}");
    }
}

/// Render what `gait subject show FILE` prints: anthropometry (measured and estimated), derived
/// model parameters with units (estimated ones marked `*`), measured gait per condition, and the
/// condition's resolved overrides and joint actuation.
pub fn show(subject: &Subject, condition: &Condition, options: &ParameterOptions) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "Subject {} — {} ({})",
        subject.id, subject.name, subject.file
    );
    let _ = writeln!(out, "  {}", subject.description.trim());
    for n in &subject.notes {
        let _ = writeln!(out, "  note: {n}");
    }
    let age = match subject.demographics.age_years {
        Avail::Value(a) => a.to_string(),
        Avail::NotAvailable => "n/a".into(),
    };
    let _ = writeln!(out, "  age {age} years, sex {:?}", subject.demographics.sex);

    let _ = writeln!(out, "\nAnthropometry (* = estimated, not measured)");
    let a = subject.resolved_anthropometry();
    for (name, q, unit) in a.entries() {
        let mark = if q.estimated { "*" } else { " " };
        let _ = writeln!(
            out,
            "  {mark} {name:<32} {:>9.4} {unit:<3} {}",
            q.value, q.source
        );
    }
    let raw = &subject.anthropometry;
    for (name, v) in [
        ("inter_asis_m", raw.inter_asis_m),
        ("knee_diameter_m", raw.knee_diameter_m),
    ] {
        let text = v.value().map_or("n/a (not used by the model)".into(), |x| {
            format!("{x:>9.4} m   measured (anthropometry.{name}; not used by the model)")
        });
        let _ = writeln!(out, "    {name:<32} {text}");
    }
    for r in &raw.other_records {
        let mut vals = Vec::new();
        for (n, v) in [
            ("height_m", r.height_m),
            ("mass_kg", r.mass_kg),
            ("knee_diameter_m", r.knee_diameter_m),
            ("ankle_diameter_m", r.ankle_diameter_m),
            ("foot_rocker_m", r.foot_rocker_m),
            ("foot_length_m", r.foot_length_m),
            ("leg_length_m", r.leg_length_m),
            ("thigh_length_m", r.thigh_length_m),
        ] {
            if let Some(v) = v {
                vals.push(format!("{n} = {v}"));
            }
        }
        let _ = writeln!(
            out,
            "    also recorded in {}: {}",
            r.source,
            vals.join(", ")
        );
        if let Some(note) = &r.note {
            let _ = writeln!(out, "      ({note})");
        }
    }
    for w in subject
        .warnings
        .iter()
        .chain(&super::builtin_id_warning(subject))
    {
        let _ = writeln!(out, "  warning: {w}");
    }

    let convention = match options.inertia {
        InertiaConvention::Script => "script",
        InertiaConvention::Winter => "winter",
    };
    let _ = writeln!(
        out,
        "\nModel parameters (sagittal7; condition {}; inertia convention {convention}; * = estimated)",
        condition.name
    );
    match model_parameters(subject, condition, options) {
        Ok(p) => {
            for (name, v) in p.iter() {
                let mark = if v.estimated { "*" } else { " " };
                let _ = writeln!(
                    out,
                    "  {mark} {name:<22} {:>11.6} {:<6} {}",
                    v.value, v.unit, v.source
                );
            }
            let _ = writeln!(out, "    total mass {:.3} kg", p.total_mass_kg());
        }
        Err(e) => {
            let _ = writeln!(out, "  error: {e}");
        }
    }

    let _ = writeln!(out, "\nMeasured gait");
    if subject.gait.is_empty() {
        let _ = writeln!(out, "  none");
    }
    for (name, g) in &subject.gait {
        gait_lines(&mut out, subject, name, g);
    }

    let _ = writeln!(out, "\nCondition {} ({})", condition.name, condition.file);
    let _ = writeln!(out, "  {}", condition.description.trim());
    if let Some(s) = &condition.source {
        let _ = writeln!(out, "  source: {s}");
    }
    // How the condition's speed scale slows targets that come from the normal record.
    let scaled = |from_normal: bool| {
        condition
            .target_speed_scale
            .filter(|_| from_normal)
            .map(|scale| {
                format!(
                    "the target speed × {scale} and the step length × √{scale}, at its own \
                     walk ratio"
                )
            })
    };
    let _ = writeln!(
        out,
        "  compared with measured gait: {}{}",
        condition.measured_gait,
        if subject.measured_gait(&condition.measured_gait).is_some() {
            match scaled(condition.measured_gait == "normal") {
                Some(scaled) => format!(" ({scaled})"),
                None => String::new(),
            }
        } else if subject.measured_gait("normal").is_some() {
            let scaled = scaled(true).map_or(String::new(), |s| format!(", {s}"));
            format!(
                " (not measured for {}: its normal gait is used instead{scaled})",
                subject.id
            )
        } else {
            format!(
                " (not measured for {}, and it has no [gait.normal] to fall back on: \
                 `gait simulate` needs a step length or a speed (or both) from a \
                 configuration's [targets])",
                subject.id
            )
        }
    );
    if condition.overrides.is_empty() && condition.segments.is_empty() {
        let _ = writeln!(out, "  no overrides");
    }
    for segment in Segment::ALL {
        if let Some(spec) = condition.segments.get(segment) {
            if let Some(s) = spec.length_scale {
                let _ = writeln!(out, "  {segment}: length × {s}");
            }
            if let Some(s) = spec.mass_scale {
                let _ = writeln!(out, "  {segment}: mass × {s}");
            }
            for m in &spec.added_masses {
                let mass = match (m.mass_kg, m.orthosis_mass_fraction) {
                    (Some(kg), _) => format!("{kg} kg"),
                    (None, Some(f)) => format!(
                        "{f} × orthosis mass = {:.3} kg",
                        f * a.orthosis_mass_kg.value
                    ),
                    _ => "?".into(),
                };
                let _ = writeln!(
                    out,
                    "  {segment}: + {} {mass}{}",
                    m.label.as_deref().unwrap_or("mass"),
                    m.source
                        .as_ref()
                        .map_or(String::new(), |s| format!(" — {s}"))
                );
            }
        }
    }
    if condition.keep_body_mass {
        let _ = writeln!(
            out,
            "  keep_body_mass: the other segments take up the mass the scales remove"
        );
    }
    if let Some(warning) = super::builtin_name_warning(condition) {
        let _ = writeln!(out, "  warning: {warning}");
    }

    let _ = writeln!(
        out,
        "\nResolved joint actuation (clinical degrees; defaults ← subject ← condition)"
    );
    match super::actuation(subject, condition) {
        Ok(act) => {
            let c: ClinicalOptions = act.clinical;
            let _ = writeln!(
                out,
                "  pelvic tilt offset {} deg (clinical hip = model hip + offset)",
                c.pelvic_tilt_offset_deg
            );
            for j in &act.joints {
                let k = j.joint.kind;
                let deg = |r: f64| model_to_clinical_deg(k, r, &c);
                let range = |r: [f64; 2]| {
                    let (x, y) = (deg(r[0]), deg(r[1]));
                    format!("[{:.1}, {:.1}]", x.min(y), x.max(y))
                };
                let _ = writeln!(
                    out,
                    "  {:<7} k {} N·m/rad, b {} N·m·s/rad, rest {:.1}°, normal {}°, hard stops {}°, \
                     τmax {:.1} N·m{}",
                    j.joint.name(),
                    j.passive_stiffness_nm_per_rad,
                    j.passive_damping_nms_per_rad,
                    deg(j.rest_angle_rad),
                    range(j.normal_range_rad),
                    range(j.hard_stop_rad),
                    j.torque_limit_nm,
                    match j.lock {
                        Some(l) => format!(
                            ", LOCKED at {:.1}° (k {} N·m/rad, b {} N·m·s/rad)",
                            deg(l.angle_rad),
                            l.stiffness_nm_per_rad,
                            l.damping_nms_per_rad
                        ),
                        None => String::new(),
                    }
                );
            }
            for (name, p) in act.contact.points() {
                let _ = writeln!(
                    out,
                    "  contact {name:<6} k_y {} N/m, c_y {} N·s/m, k_x {} N/m, c_x {} N·s/m, μ {}",
                    p.k_y_n_per_m, p.c_y_ns_per_m, p.k_x_n_per_m, p.c_x_ns_per_m, p.mu
                );
            }
        }
        Err(e) => {
            let _ = writeln!(out, "  error: {e}");
        }
    }
    out
}
