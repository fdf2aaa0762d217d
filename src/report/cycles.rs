//! Each side's first gait cycle, from the stride events of `summary.json`, timed by the same
//! [`CycleTiming`] as [`crate::evaluation::joint_angle_cycles`] times the joint-angle curves,
//! and the joint moments over those cycles.
//!
//! # Moment sign convention
//!
//! The model's joint torque `tau_J_nm` (trajectory.csv; the total of every actuation component,
//! including a device lock) is the generalised force of the relative joint coordinate: the
//! torque the proximal segment exerts on the distal one, counter-clockwise positive seen from
//! the right (`src/actuation.rs`). That is the internal (net muscle, passive and device) joint
//! moment acting on the distal segment. The normative bands ([`MomentBands`], Schwartz 2008,
//! `subjects/normative/README.md`) are internal moments with **hip flexor, knee flexor and ankle
//! dorsiflexor positive**. A hip flexor moment swings the thigh forward, counter-clockwise:
//! +τ_hip. A knee flexor moment turns the shank clockwise relative to the thigh (knee flexion
//! is a negative model angle, `src/subject/convention.rs`): −τ_knee. An ankle dorsiflexor moment
//! lifts the toes, counter-clockwise: +τ_ankle. So
//!
//! moment (N·m/kg) = s_J · τ_J / body mass, s = +1 (hip), −1 (knee), +1 (ankle),
//!
//! the same signs as the model → clinical angle map ([`JointKind::clinical_sign`]). Late-stance
//! push-off then reads negative at the ankle, as in the bands (about −1.2 N·m/kg at 50 %GC).
//!
//! [`MomentBands`]: crate::subject::normative::MomentBands

use super::files::{Stride, Trajectory};
use crate::evaluation::CycleTiming;
use crate::subject::{JointKind, Side};

/// The [`CycleTiming`] of the first of `strides` (the next one's events, if any, end the
/// right cycle); `None` without a complete first stride.
pub(crate) fn timing_from_strides(strides: &[&Stride]) -> Option<CycleTiming> {
    let first = strides.first()?;
    let start = first.start_s.filter(|t| t.is_finite())?;
    let cycle = first.cycle_time_s.filter(|c| c.is_finite() && *c > 0.0)?;
    let events = [first.event(0)?, first.event(1)?, first.event(2)?];
    let next = strides.get(1);
    Some(CycleTiming::new(
        start,
        cycle,
        events,
        [next.and_then(|s| s.event(0)), next.and_then(|s| s.event(1))],
    ))
}

/// Linear interpolation of `values` (at ascending times `t`) at `x`, constant beyond the ends.
pub(crate) fn interpolate(t: &[f64], values: impl Fn(usize) -> f64, x: f64) -> f64 {
    if t.is_empty() {
        return f64::NAN;
    }
    let k = t.partition_point(|&ti| ti <= x);
    if k == 0 {
        return values(0);
    }
    if k >= t.len() {
        return values(t.len() - 1);
    }
    let (a, b) = (t[k - 1], t[k]);
    let w = if b > a { (x - a) / (b - a) } else { 0.0 };
    values(k - 1) + w * (values(k) - values(k - 1))
}

/// 0, 1, …, 100 (%GC).
pub(crate) fn percent_grid() -> Vec<f64> {
    (0..=100).map(f64::from).collect()
}

/// The joint moments (N·m/kg, hip flexor, knee flexor, ankle dorsiflexor positive; see the
/// module docs) of `side`'s hip, knee and ankle over its first cycle at `percent_gc`.
pub(crate) fn moment_curves(
    trajectory: &Trajectory,
    timing: &CycleTiming,
    side: Side,
    body_mass_kg: f64,
    percent_gc: &[f64],
) -> [Vec<f64>; 3] {
    let curve = |joint: JointKind| -> Vec<f64> {
        let j = 3 * usize::from(side == Side::Left)
            + JointKind::ALL
                .iter()
                .position(|&k| k == joint)
                .expect("a joint kind");
        percent_gc
            .iter()
            .map(|&pct| {
                let t = timing.time(side, pct);
                let tau = interpolate(&trajectory.t, |k| trajectory.tau[k][j], t);
                joint.clinical_sign() * tau / body_mass_kg
            })
            .collect()
    };
    [
        curve(JointKind::Hip),
        curve(JointKind::Knee),
        curve(JointKind::Ankle),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stride(start: f64, events: [f64; 4]) -> Stride {
        Stride {
            start_s: Some(start),
            cycle_time_s: Some(events[3] - start),
            event_times_s: events.iter().map(|&t| Some(t)).collect(),
            ..Default::default()
        }
    }

    #[test]
    fn one_stride_wraps_the_right_cycle() {
        let s = stride(0.0, [0.1, 0.5, 0.6, 1.0]);
        let timing = timing_from_strides(&[&s]).unwrap();
        assert!(timing.right_wrapped);
        assert!((timing.time(Side::Left, 50.0) - 0.5).abs() < 1e-12);
        assert!((timing.time(Side::Right, 0.0) - 0.5).abs() < 1e-12);
        // 80 % of the right cycle is 0.5 + 0.8 s = 1.3 s, wrapped to 0.3 s.
        assert!((timing.time(Side::Right, 80.0) - 0.3).abs() < 1e-12);
        // Right TO at 0.1 + 1.0 s: 60 % of the right cycle; left TO at 60 %.
        assert!((timing.toe_off_pct[0] - 60.0).abs() < 1e-9);
        assert!((timing.toe_off_pct[1] - 60.0).abs() < 1e-9);
    }

    #[test]
    fn two_strides_give_the_right_cycle_its_own_events() {
        let (a, b) = (
            stride(0.0, [0.1, 0.5, 0.6, 1.0]),
            stride(1.0, [1.2, 1.7, 1.8, 2.2]),
        );
        let timing = timing_from_strides(&[&a, &b]).unwrap();
        assert!(!timing.right_wrapped);
        assert!((timing.time(Side::Right, 100.0) - 1.7).abs() < 1e-12);
        assert!((timing.toe_off_pct[0] - 100.0 * 0.7 / 1.2).abs() < 1e-9);
        assert!(timing_from_strides(&[]).is_none());
    }

    #[test]
    fn interpolation_is_linear_and_clamped() {
        let t = [0.0, 1.0, 2.0];
        let v = [0.0, 10.0, 30.0];
        assert_eq!(interpolate(&t, |k| v[k], 0.5), 5.0);
        assert_eq!(interpolate(&t, |k| v[k], 1.5), 20.0);
        assert_eq!(interpolate(&t, |k| v[k], -1.0), 0.0);
        assert_eq!(interpolate(&t, |k| v[k], 3.0), 30.0);
        assert!(interpolate(&[], |_| 0.0, 1.0).is_nan());
    }
}
