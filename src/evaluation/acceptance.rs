//! The full-cycle acceptance bounds of a stride: stance 55–65 % of the cycle on each
//! side, double support 15–30 % in total, cycle time within 10 % and both step lengths within
//! 5 % of the subject's measured values, in the form |v − m| ≤ tol·m, applied to every stride
//! of a walk, so that a multi-stride run says itself how many strides meet them. (The
//! project's acceptance script outside this repository, `check_run.py`, applies the same
//! bounds to a run's first stride and also checks the status, the event order and the
//! continuity.)

use super::StrideMetrics;
use serde::Serialize;

/// Stance of each side, % of the cycle (lower, upper).
pub const STANCE_PCT: (f64, f64) = (55.0, 65.0);
/// Both double supports together, % of the cycle (lower, upper).
pub const DOUBLE_SUPPORT_PCT: (f64, f64) = (15.0, 30.0);
/// Largest relative cycle-time difference from the measured value.
pub const CYCLE_TIME_TOLERANCE: f64 = 0.10;
/// Largest relative step-length difference from the measured value.
pub const STEP_LENGTH_TOLERANCE: f64 = 0.05;

/// The measured values a stride is compared with; `None` skips that bound.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeasuredGait {
    /// Cycle (stride) time (s).
    pub cycle_time_s: Option<f64>,
    /// Step length (m), both sides.
    pub step_length_m: Option<f64>,
}

/// How one stride compares with the acceptance bounds.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StrideAcceptance {
    /// Every bound holds.
    pub within_bounds: bool,
    /// One line per bound missed, naming the quantity, its value and the bound.
    pub outside_bounds: Vec<String>,
}

/// The bounds `stride` misses against `measured`.
pub fn assess(stride: &StrideMetrics, measured: MeasuredGait) -> StrideAcceptance {
    let mut outside = Vec::new();
    let in_range = |v: f64, (lo, hi): (f64, f64)| (lo..=hi).contains(&v);
    for (side, stance) in [
        ("left", stride.stance_pct_left),
        ("right", stride.stance_pct_right),
    ] {
        if !in_range(stance, STANCE_PCT) {
            outside.push(format!(
                "stance {side} {stance:.1} % (bound {:.0}-{:.0} %)",
                STANCE_PCT.0, STANCE_PCT.1
            ));
        }
    }
    if !in_range(stride.double_support_pct, DOUBLE_SUPPORT_PCT) {
        outside.push(format!(
            "double support {:.1} % (bound {:.0}-{:.0} %)",
            stride.double_support_pct, DOUBLE_SUPPORT_PCT.0, DOUBLE_SUPPORT_PCT.1
        ));
    }
    if let Some(cycle) = measured.cycle_time_s {
        let off = stride.cycle_time_s / cycle - 1.0;
        if (stride.cycle_time_s - cycle).abs() > CYCLE_TIME_TOLERANCE * cycle || off.is_nan() {
            outside.push(format!(
                "cycle {:.3} s, {:+.1} % of the measured {cycle:.3} s (bound {:.0} %)",
                stride.cycle_time_s,
                100.0 * off,
                100.0 * CYCLE_TIME_TOLERANCE
            ));
        }
    }
    if let Some(step) = measured.step_length_m {
        for (side, length) in [
            ("left", stride.step_length_left_m),
            ("right", stride.step_length_right_m),
        ] {
            let off = length / step - 1.0;
            if (length - step).abs() > STEP_LENGTH_TOLERANCE * step || off.is_nan() {
                outside.push(format!(
                    "{side} step {length:.3} m, {:+.1} % of the measured {step:.3} m (bound {:.0} %)",
                    100.0 * off,
                    100.0 * STEP_LENGTH_TOLERANCE
                ));
            }
        }
    }
    StrideAcceptance {
        within_bounds: outside.is_empty(),
        outside_bounds: outside,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stride() -> StrideMetrics {
        StrideMetrics {
            start_s: 0.0,
            cycle_time_s: 1.16,
            stride_length_m: 1.42,
            step_length_left_m: 0.71,
            step_length_right_m: 0.71,
            speed_mps: 1.22,
            cadence_steps_per_min: 103.4,
            stance_pct_left: 60.8,
            stance_pct_right: 60.9,
            double_support_pct: 21.6,
            event_times_s: [0.12, 0.58, 0.70, 1.16],
        }
    }

    const MEASURED: MeasuredGait = MeasuredGait {
        cycle_time_s: Some(1.14),
        step_length_m: Some(0.71),
    };

    #[test]
    fn a_normal_stride_is_within_bounds() {
        let a = assess(&stride(), MEASURED);
        assert!(a.within_bounds, "{:?}", a.outside_bounds);
        assert!(a.outside_bounds.is_empty());
    }

    #[test]
    fn each_bound_is_reported_with_its_value() {
        let mut s = stride();
        s.stance_pct_right = 66.2;
        s.double_support_pct = 14.0;
        s.cycle_time_s = 1.26;
        s.step_length_left_m = 0.67;
        let a = assess(&s, MEASURED);
        assert!(!a.within_bounds);
        assert_eq!(a.outside_bounds.len(), 4, "{:?}", a.outside_bounds);
        assert!(a.outside_bounds[0].contains("stance right 66.2 %"));
        assert!(a.outside_bounds[1].contains("double support 14.0 %"));
        assert!(a.outside_bounds[2].contains("+10.5 %"));
        assert!(a.outside_bounds[3].contains("left step 0.670 m, -5.6 %"));
    }

    #[test]
    fn bounds_are_inclusive_and_missing_measurements_skip_theirs() {
        let mut s = stride();
        s.stance_pct_left = 65.0;
        s.double_support_pct = 15.0;
        s.cycle_time_s = 2.0;
        let unmeasured = MeasuredGait {
            cycle_time_s: None,
            step_length_m: None,
        };
        assert!(assess(&s, unmeasured).within_bounds);
        assert!(!assess(&s, MEASURED).within_bounds);
    }

    #[test]
    fn a_nan_metric_is_outside() {
        let mut s = stride();
        s.step_length_right_m = f64::NAN;
        s.stance_pct_left = f64::NAN;
        assert_eq!(assess(&s, MEASURED).outside_bounds.len(), 2);
    }
}
