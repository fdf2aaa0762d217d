//! `report.html`: one self-contained page (inline CSS, plots embedded as base64 PNG data URIs,
//! no scripts, no external resources), so it opens offline and survives being mailed around.
//! Every text taken from the run folder's files is escaped. The page holds no timestamp: the
//! same folder gives the same bytes.

use std::fmt::Write as _;

use base64::Engine as _;

use super::files::{Event, Stride, Summary};
use crate::evaluation::CycleTiming;
use crate::evaluation::EventKind;
use crate::run::RunStatus;

/// A plot to embed.
pub(crate) struct Figure {
    /// Heading.
    pub title: String,
    /// What the plot shows (conventions, sources).
    pub caption: String,
    /// The PNG file's bytes.
    pub png: Vec<u8>,
    /// The plot's file names (PNG, SVG) relative to the run folder.
    pub files: [String; 2],
}

/// What the page shows.
pub(crate) struct Page<'a> {
    pub summary: &'a Summary,
    pub events: &'a [Event],
    pub timing: Option<&'a CycleTiming>,
    pub figures: &'a [Figure],
    /// Remarks on what could not be drawn, and why.
    pub notes: &'a [String],
    pub config: &'a str,
    pub body_mass_kg: f64,
    /// Rows written to motion.mot.
    pub mot_rows: usize,
}

/// `text` with `&`, `<`, `>`, `"` and `'` escaped for HTML text and attribute values.
pub(crate) fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            _ => out.push(c),
        }
    }
    out
}

/// `v` with `digits` decimals, or an em dash when absent or not finite.
fn num(v: Option<f64>, digits: usize) -> String {
    match v {
        Some(v) if v.is_finite() => format!("{v:.digits$}"),
        _ => "—".to_string(),
    }
}

fn count(v: Option<u64>) -> String {
    v.map(|v| v.to_string()).unwrap_or_else(|| "—".into())
}

/// (predicted − reference) / |reference| in %, signed.
fn relative(predicted: Option<f64>, reference: Option<f64>) -> String {
    match (predicted, reference) {
        (Some(p), Some(r)) if p.is_finite() && r.is_finite() && r != 0.0 => {
            format!("{:+.1} %", 100.0 * (p - r) / r.abs())
        }
        _ => "—".to_string(),
    }
}

const STYLE: &str = "body{font-family:system-ui,-apple-system,'Segoe UI',Helvetica,Arial,sans-serif;\
max-width:1000px;margin:2em auto;padding:0 1em;color:#222;line-height:1.4}\
h1{font-size:1.6em;margin-bottom:.2em}h2{font-size:1.25em;margin-top:1.6em;border-bottom:1px solid #ccc}\
table{border-collapse:collapse;margin:.5em 0;font-size:.92em}\
th,td{border:1px solid #ccc;padding:.25em .6em;text-align:right}\
th:first-child,td:first-child{text-align:left}th{background:#f2f2f2}\
tr.total td{font-weight:bold}\
.status{display:inline-block;padding:.1em .6em;border-radius:.3em;color:#fff;font-weight:bold}\
.ok{background:#2a7d2a}.failed{background:#b22222}\
.failure{border-left:4px solid #b22222;background:#fbeaea;padding:.5em 1em}\
.note{color:#555;font-size:.9em}figure{margin:1em 0}figure img{max-width:100%;height:auto;\
border:1px solid #ddd}figcaption{font-size:.9em;color:#444}pre{background:#f7f7f7;padding:.6em;\
overflow-x:auto;font-size:.85em}footer{margin-top:2em;border-top:1px solid #ccc;padding-top:.5em;\
font-size:.85em;color:#555}";

/// The whole page.
pub(crate) fn page(p: &Page<'_>) -> String {
    let s = p.summary;
    let mut out = String::with_capacity(
        16_000
            + p.figures
                .iter()
                .map(|f| f.png.len() * 4 / 3 + 512)
                .sum::<usize>(),
    );
    let title = format!("{} · {} · {}", s.subject, s.condition, s.status.name());
    let _ = write!(
        out,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
         <meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n\
         <title>gaitmpc report: {}</title>\n<style>{STYLE}</style>\n</head>\n<body>\n",
        escape(&title)
    );
    let status_class = if s.status == RunStatus::Ok {
        "ok"
    } else {
        "failed"
    };
    let _ = writeln!(
        out,
        "<h1>{} — {}</h1>\n<p><span class=\"status {status_class}\">{}</span> \
         configuration <b>{}</b>, strides completed {} of {}{}</p>",
        escape(&s.subject),
        escape(&s.condition),
        escape(s.status.name()),
        escape(s.configuration.as_deref().unwrap_or("—")),
        count(s.strides_completed),
        count(s.strides_requested),
        s.strides_within_bounds
            .map(|n| format!(", {n} within the acceptance bounds"))
            .unwrap_or_default(),
    );
    if let Some(failure) = &s.failure {
        let _ = writeln!(
            out,
            "<p class=\"failure\"><b>Failure:</b> {}</p>",
            escape(failure)
        );
    } else if s.status != RunStatus::Ok {
        let _ = writeln!(
            out,
            "<p class=\"failure\"><b>The run did not complete</b> (status {}).</p>",
            escape(s.status.name())
        );
    }
    run_table(&mut out, p);
    events_table(&mut out, p);
    metrics_table(&mut out, s);
    comparison_table(&mut out, s, p.timing.is_some_and(|t| t.right_wrapped));
    periods_table(&mut out, s);
    plots(&mut out, p);
    let _ = writeln!(
        out,
        "<h2>Configuration</h2>\n<details><summary>Resolved configuration \
         (config.toml)</summary>\n<pre>{}</pre>\n</details>",
        escape(p.config)
    );
    let _ = writeln!(
        out,
        "<footer>Simulated by gaitmpc {} in {} s wall time (real-time factor {}). Report built \
         by gaitmpc {} from the run folder's files (summary.json, trajectory.csv, events.csv, \
         joint_angles.csv, parameters.json, config.toml); motion.mot holds {} rows for OpenSim \
         (gait2392 coordinates).</footer>\n</body>\n</html>",
        escape(s.version.as_deref().unwrap_or("(unknown version)")),
        num(s.wall_time_s, 2),
        num(s.real_time_factor, 2),
        env!("CARGO_PKG_VERSION"),
        p.mot_rows
    );
    out
}

fn run_table(out: &mut String, p: &Page<'_>) {
    let s = p.summary;
    out.push_str("<h2>Run</h2>\n<table>\n");
    let rows = [
        ("Simulated time (s)", num(s.simulated_time_s, 3)),
        ("Wall time (s)", num(s.wall_time_s, 2)),
        (
            "Real-time factor (wall / simulated)",
            num(s.real_time_factor, 2),
        ),
        ("Body mass (kg)", num(Some(p.body_mass_kg), 2)),
        (
            "Largest state jump between periods",
            num(s.continuity.as_ref().and_then(|c| c.max_state_jump), 6),
        ),
    ];
    for (name, value) in rows {
        let _ = writeln!(out, "<tr><th>{name}</th><td>{value}</td></tr>");
    }
    out.push_str("</table>\n");
}

/// The stride (1-based) and %GC of time `t`, if it falls in a complete stride.
fn stride_position(strides: &[&Stride], t: f64) -> Option<(usize, f64)> {
    strides.iter().enumerate().find_map(|(k, s)| {
        let (start, cycle) = (s.start_s?, s.cycle_time_s?);
        let pct = 100.0 * (t - start) / cycle;
        (cycle > 0.0 && (-1e-9..=100.0 + 1e-9).contains(&pct)).then_some((k + 1, pct))
    })
}

fn events_table(out: &mut String, p: &Page<'_>) {
    out.push_str("<h2>Events</h2>\n");
    if p.events.is_empty() {
        out.push_str("<p>No gait event was reached.</p>\n");
        return;
    }
    let strides = p.summary.complete_strides();
    out.push_str(
        "<table>\n<tr><th>#</th><th>event</th><th>side</th><th>contact point</th>\
         <th>time (s)</th><th>stride</th><th>% of stride</th></tr>\n",
    );
    for (k, e) in p.events.iter().enumerate() {
        let kind = match e.kind {
            EventKind::ToeOff => "toe-off (TO)",
            EventKind::HeelStrike => "heel strike (HS)",
        };
        let position = stride_position(&strides, e.time_s);
        let _ = writeln!(
            out,
            "<tr><td>{}</td><td>{kind}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td>\
             <td>{}</td></tr>",
            k + 1,
            e.side.name(),
            escape(&e.point),
            num(Some(e.time_s), 4),
            position
                .map(|(s, _)| s.to_string())
                .unwrap_or_else(|| "—".into()),
            num(position.map(|(_, pct)| pct), 1),
        );
    }
    out.push_str("</table>\n");
    if let Some(t) = p.timing {
        let _ = writeln!(
            out,
            "<p class=\"note\">Toe-off in each side's own first cycle: right {} %, left {} % \
             (the gait cycle runs from left heel strike to left heel strike{}).</p>",
            num(Some(t.toe_off_pct[0]), 1),
            num(Some(t.toe_off_pct[1]), 1),
            if t.right_wrapped {
                "; with one stride the right cycle runs from right heel strike to the \
                 stride's end and continues from its start, which assumes periodic gait"
            } else {
                ""
            }
        );
    }
}

/// One row of the metrics table: name, predicted, target, measured, decimals.
type MetricRow = (&'static str, Option<f64>, Option<f64>, Option<f64>, usize);

fn metrics_table(out: &mut String, s: &Summary) {
    out.push_str("<h2>Spatiotemporal parameters</h2>\n");
    let m = s.metrics.clone().unwrap_or_default();
    let t = s.targets.clone().unwrap_or_default();
    let r = s.measured.clone().unwrap_or_default();
    if s.metrics.is_none() {
        out.push_str("<p>No complete stride: there are no predicted parameters.</p>\n");
    }
    let double = |v: Option<f64>| v.map(|v| 2.0 * v);
    let cadence = |cycle: Option<f64>| cycle.filter(|c| *c > 0.0).map(|c| 120.0 / c);
    let rows: [MetricRow; 9] = [
        (
            "Cycle time (s)",
            m.cycle_time_s,
            t.cycle_time_s,
            r.cycle_time_s,
            3,
        ),
        (
            "Stride length (m) †",
            m.stride_length_m,
            double(t.step_length_m),
            double(r.step_length_m),
            3,
        ),
        (
            "Step length, left (m)",
            m.step_length_left_m,
            t.step_length_m,
            r.step_length_m,
            3,
        ),
        (
            "Step length, right (m)",
            m.step_length_right_m,
            t.step_length_m,
            r.step_length_m,
            3,
        ),
        ("Speed (m/s) ‡", m.speed_mps, t.speed_mps, r.speed_mps, 3),
        (
            "Cadence (steps/min) †",
            m.cadence_steps_per_min,
            cadence(t.cycle_time_s),
            cadence(r.cycle_time_s),
            1,
        ),
        (
            "Stance, left (% GC)",
            m.stance_pct_left,
            None,
            r.stance_pct_left,
            1,
        ),
        (
            "Stance, right (% GC)",
            m.stance_pct_right,
            None,
            r.stance_pct_right,
            1,
        ),
        (
            "Double support (% GC)",
            m.double_support_pct,
            None,
            r.double_support_pct,
            1,
        ),
    ];
    out.push_str(
        "<table>\n<tr><th>parameter</th><th>predicted</th><th>target</th><th>measured</th>\
         <th>predicted vs measured</th></tr>\n",
    );
    for (name, predicted, target, measured, digits) in rows {
        let _ = writeln!(
            out,
            "<tr><td>{name}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            num(predicted, digits),
            num(target, digits),
            num(measured, digits),
            relative(predicted, measured)
        );
    }
    out.push_str("</table>\n");
    let record = r
        .record
        .as_deref()
        .map(|k| format!(" (record <b>{}</b>)", escape(k)))
        .unwrap_or_default();
    let words = |k: &str| escape(&k.replace('_', " "));
    let scale = t
        .speed_scale
        .map(|s| format!(" (speed × {s}, step length × √{s})"))
        .unwrap_or_default();
    let source = match (t.origin.as_deref(), t.source.as_deref()) {
        (Some(origin), Some(source)) => {
            format!(
                "; targets from: {}{scale}, {}",
                words(origin),
                words(source)
            )
        }
        (None, Some(source)) => format!("; target source: {}", words(source)),
        (Some(origin), None) => format!("; targets from: {}", words(origin)),
        (None, None) => String::new(),
    };
    let stride_speed = match (m.stride_length_m, m.cycle_time_s) {
        (Some(stride), Some(cycle)) if cycle > 0.0 => format!(
            "; here stride length / cycle time is {} m/s",
            num(Some(stride / cycle), 3)
        ),
        _ => String::new(),
    };
    let _ = writeln!(
        out,
        "<p class=\"note\">Measured: the subject's measured gait{record}{source}. \
         Differences are (predicted − measured) / measured. † Derived in the target and \
         measured columns: stride = two steps, cadence = 120 / cycle time; the predicted \
         stride is the left heel's displacement between its heel strikes. ‡ The predicted \
         speed is the pelvis's forward displacement over the cycle time; for a gait that \
         repeats exactly it equals stride length / cycle time, but a first cycle need not \
         end in the state it started from{stride_speed}.</p>"
    );
}

/// The joint-angle comparison; `right_wrapped`: whether the right cycle wraps around the one
/// complete stride ([`CycleTiming`], as the toe-off note has it).
fn comparison_table(out: &mut String, s: &Summary, right_wrapped: bool) {
    out.push_str("<h2>Joint angles against the normative band</h2>\n");
    if s.angle_comparison.is_empty() {
        out.push_str("<p>No comparison: the first gait cycle did not complete.</p>\n");
        return;
    }
    out.push_str(
        "<table>\n<tr><th>curve</th><th>RMS deviation (deg)</th><th>max |deviation| (deg)</th>\
         <th>within 1 SD (%)</th><th>within 2 SD (%)</th><th>correlation r</th>\
         <th>range (deg)</th><th>normative range (deg)</th></tr>\n",
    );
    for c in &s.angle_comparison {
        let _ = writeln!(
            out,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td>\
             <td>{}</td></tr>",
            escape(&c.name),
            num(c.rms_deg, 1),
            num(c.max_abs_deg, 1),
            num(c.within_1sd_pct, 0),
            num(c.within_2sd_pct, 0),
            num(c.correlation, 2),
            num(c.range_deg, 1),
            num(c.normative_range_deg, 1),
        );
    }
    out.push_str(
        "</table>\n<p class=\"note\">Clinical angles (hip flexion, knee flexion, ankle \
         dorsiflexion positive) over each side's first cycle, against the Winter adult band \
         (mean ± 1 SD) at 101 points.",
    );
    if right_wrapped {
        out.push_str(
            " With only one complete stride the right cycle is spliced: from the right heel \
             strike to the stride's end, then on from the stride's start, as if the gait \
             repeated exactly. The right rows compare this spliced curve with the band; it \
             steps at the seam by the difference between the stride's end and start states \
             (the plots mark it). Two or more complete strides give a continuous right cycle.",
        );
    }
    out.push_str("</p>\n");
}

fn periods_table(out: &mut String, s: &Summary) {
    out.push_str("<h2>Periods and solver</h2>\n");
    if s.periods.is_empty() {
        out.push_str("<p>No period was simulated.</p>\n");
        return;
    }
    out.push_str(
        "<table>\n<tr><th>period</th><th>lead</th><th>start (s)</th><th>end (s)</th>\
         <th>ended by</th><th>MPC steps</th><th>SQP iterations</th><th>failures</th>\
         <th>applied</th><th>held</th><th>QP iterations</th><th>QP time (s)</th>\
         <th>evaluation time (s)</th><th>wall time (s)</th></tr>\n",
    );
    let mut totals = [0u64; 6];
    let mut times = [0.0f64; 3];
    for p in &s.periods {
        let solver = p.solver.clone().unwrap_or_default();
        let counts = [
            p.mpc_steps,
            solver.iterations,
            solver.failures,
            solver.applied,
            solver.held,
            solver.qp_iterations,
        ];
        for (total, c) in totals.iter_mut().zip(counts) {
            *total += c.unwrap_or(0);
        }
        let secs = [
            solver.qp_time_s,
            solver.evaluation_time_s,
            solver.wall_time_s,
        ];
        for (total, v) in times.iter_mut().zip(secs) {
            *total += v.filter(|v| v.is_finite()).unwrap_or(0.0);
        }
        let name = p
            .name
            .clone()
            .or_else(|| p.kind.clone())
            .unwrap_or_default();
        let _ = write!(
            out,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td>",
            escape(&name),
            escape(p.lead.as_deref().unwrap_or("—")),
            num(p.start_s, 4),
            num(p.end_s, 4),
            escape(p.ended_by.as_deref().unwrap_or("—")),
        );
        for c in counts {
            let _ = write!(out, "<td>{}</td>", count(c));
        }
        for v in secs {
            let _ = write!(out, "<td>{}</td>", num(v, 3));
        }
        out.push_str("</tr>\n");
    }
    out.push_str("<tr class=\"total\"><td>total</td><td></td><td></td><td></td><td></td>");
    for c in totals {
        let _ = write!(out, "<td>{c}</td>");
    }
    for v in times {
        let _ = write!(out, "<td>{v:.3}</td>");
    }
    out.push_str(
        "</tr>\n</table>\n<p class=\"note\">Failures: MPC steps whose solve gave no plan that \
         could be applied (infeasible or failed; a solve that stops at its iteration cap with a \
         feasible plan is applied, so it is not a failure); applied: steps whose plan was \
         applied; held: steps that kept the running plan without a solve.</p>\n",
    );
}

fn plots(out: &mut String, p: &Page<'_>) {
    out.push_str("<h2>Plots</h2>\n");
    for note in p.notes {
        let _ = writeln!(out, "<p class=\"note\">{}</p>", escape(note));
    }
    let engine = base64::engine::general_purpose::STANDARD;
    for f in p.figures {
        let _ = writeln!(
            out,
            "<figure>\n<h3>{}</h3>\n<img alt=\"{}\" src=\"data:image/png;base64,{}\">\n\
             <figcaption>{} Files: {}, {}.</figcaption>\n</figure>",
            escape(&f.title),
            escape(&f.title),
            engine.encode(&f.png),
            escape(&f.caption),
            escape(&f.files[0]),
            escape(&f.files[1]),
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn escapes_markup() {
        assert_eq!(
            escape("<b>\"a\" & 'b'</b>"),
            "&lt;b&gt;&quot;a&quot; &amp; &#39;b&#39;&lt;/b&gt;"
        );
    }

    #[test]
    fn numbers_and_differences() {
        assert_eq!(num(Some(1.23456), 2), "1.23");
        assert_eq!(num(Some(f64::NAN), 2), "—");
        assert_eq!(num(None, 2), "—");
        assert_eq!(relative(Some(1.1), Some(1.0)), "+10.0 %");
        assert_eq!(relative(Some(0.9), Some(1.0)), "-10.0 %");
        assert_eq!(relative(Some(0.9), Some(0.0)), "—");
    }

    /// The comparison's note says the right rows are spliced only when the run's right cycle
    /// wraps around its one stride.
    #[test]
    fn the_comparison_notes_a_spliced_right_cycle() {
        let summary: Summary = serde_json::from_str(
            r#"{"status": "ok", "subject": "s", "condition": "normal",
            "angle_comparison": [{"name": "knee_flexion_r", "rms_deg": 1.0,
            "max_abs_deg": 2.0, "within_1sd_pct": 50.0, "within_2sd_pct": 90.0,
            "correlation": 0.9, "range_deg": 60.0, "normative_range_deg": 64.3}]}"#,
        )
        .unwrap();
        for wrapped in [true, false] {
            let mut out = String::new();
            comparison_table(&mut out, &summary, wrapped);
            assert!(out.contains("knee_flexion_r"));
            assert_eq!(
                out.contains("the right cycle is spliced"),
                wrapped,
                "{wrapped}"
            );
        }
    }
}
