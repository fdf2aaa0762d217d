//! Evaluation of a simulated walk: gait events, spatiotemporal metrics, clinical joint angles
//! over the gait cycle and their comparison with normative bands.
//!
//! Conventions (DESIGN.md): the gait cycle runs from left heel strike to left heel strike; each
//! stride is DS1 (left leads, ends at right toe-off), SS1 (left stance, ends at right heel
//! strike), DS2, SS2 (ends at left heel strike). Step length is the lead heel's x minus the lag
//! heel's x at the lead foot's heel strike.

pub mod acceptance;

use crate::cycle::{CycleResult, heels_at_end};
use crate::mpc::{PeriodEnd, PeriodKind, PeriodResult};
use crate::plant::PlantSample;
use crate::subject::normative::{AngleBands, Band};
use crate::subject::{ClinicalOptions, JointKind, Side, model_to_clinical_deg};
use serde::Serialize;

/// Toe-off or heel strike.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum EventKind {
    /// Toe-off: the last point of a foot leaves the ground.
    #[serde(rename = "TO")]
    ToeOff,
    /// Heel strike (initial contact), by whichever point of the foot lands first.
    #[serde(rename = "HS")]
    HeelStrike,
}

impl EventKind {
    /// `TO` or `HS`.
    pub fn label(self) -> &'static str {
        match self {
            EventKind::ToeOff => "TO",
            EventKind::HeelStrike => "HS",
        }
    }
}

/// One gait event.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct GaitEvent {
    /// TO or HS.
    pub kind: EventKind,
    /// The foot.
    pub side: Side,
    /// Time (s).
    pub time_s: f64,
    /// The contact point that made the event (`heel` or `toe`).
    pub point: &'static str,
}

/// The events that ended the periods, in order: each period's toe-off or heel strike, and the
/// heel strike of a stumble (a fall found at a touchdown); other failed periods contribute
/// none.
pub fn events(periods: &[PeriodResult]) -> Vec<GaitEvent> {
    periods
        .iter()
        .filter_map(|p| match p.end {
            PeriodEnd::Event { time, point }
            | PeriodEnd::Fell {
                time,
                touchdown: Some(point),
                ..
            } => {
                let moving = crate::mpc::law::other(p.lead);
                let kind = match p.kind {
                    PeriodKind::DoubleSupport => EventKind::ToeOff,
                    PeriodKind::SingleSupport => EventKind::HeelStrike,
                };
                let point = if point % 2 == 0 { "heel" } else { "toe" };
                Some(GaitEvent {
                    kind,
                    side: moving,
                    time_s: time,
                    point,
                })
            }
            _ => None,
        })
        .collect()
}

/// Spatiotemporal parameters of one stride (left HS to left HS).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StrideMetrics {
    /// Stride start: the left heel strike (s).
    pub start_s: f64,
    /// Cycle (stride) time (s).
    pub cycle_time_s: f64,
    /// Left heel displacement over the stride (m).
    pub stride_length_m: f64,
    /// Left step: left heel x − right heel x at left HS (m).
    pub step_length_left_m: f64,
    /// Right step: right heel x − left heel x at right HS (m).
    pub step_length_right_m: f64,
    /// Pelvis (hip point) displacement over the cycle time (m/s).
    pub speed_mps: f64,
    /// Steps per minute.
    pub cadence_steps_per_min: f64,
    /// Left stance time, % of the cycle.
    pub stance_pct_left: f64,
    /// Right stance time, % of the cycle.
    pub stance_pct_right: f64,
    /// Both double supports together, % of the cycle.
    pub double_support_pct: f64,
    /// Time of right TO, right HS, left TO, left HS (s).
    pub event_times_s: [f64; 4],
}

/// The metrics of every complete stride of `result`.
pub fn stride_metrics(plant: &crate::plant::Plant, result: &CycleResult) -> Vec<StrideMetrics> {
    let mut out = Vec::new();
    for stride in result.periods.chunks(4) {
        if stride.len() < 4
            || !stride
                .iter()
                .all(|p| matches!(p.end, PeriodEnd::Event { .. }))
        {
            break;
        }
        let time = |p: &PeriodResult| match p.end {
            PeriodEnd::Event { time, .. } => time,
            _ => f64::NAN,
        };
        let start = stride[0].start_s;
        let [right_to, right_hs, left_to, left_hs] = [
            time(&stride[0]),
            time(&stride[1]),
            time(&stride[2]),
            time(&stride[3]),
        ];
        let cycle = left_hs - start;
        let (heel_r_at_right_hs, heel_l_at_right_hs) = heels_at_end(plant, &stride[1]);
        let (heel_r_at_left_hs, heel_l_at_left_hs) = heels_at_end(plant, &stride[3]);
        let start_q: Vec<f64> = stride[0].start_state[..crate::model::NQ].to_vec();
        let mut q0 = [0.0; crate::model::NQ];
        q0.copy_from_slice(&start_q);
        let heel_l_start = plant.contact_positions(&q0)[2];
        let pelvis_start = stride[0].start_state[0];
        let pelvis_end = stride[3].end_state[0];
        out.push(StrideMetrics {
            start_s: start,
            cycle_time_s: cycle,
            stride_length_m: heel_l_at_left_hs[0] - heel_l_start[0],
            step_length_left_m: heel_l_at_left_hs[0] - heel_r_at_left_hs[0],
            step_length_right_m: heel_r_at_right_hs[0] - heel_l_at_right_hs[0],
            speed_mps: (pelvis_end - pelvis_start) / cycle,
            cadence_steps_per_min: 120.0 / cycle,
            stance_pct_left: 100.0 * (1.0 - (left_hs - left_to) / cycle),
            stance_pct_right: 100.0 * (1.0 - (right_hs - right_to) / cycle),
            double_support_pct: 100.0 * ((right_to - start) + (left_to - right_hs)) / cycle,
            event_times_s: [right_to, right_hs, left_to, left_hs],
        });
    }
    out
}

/// The curve columns of `joint_angles.csv` (after `percent_gc`): right hip, knee, ankle, then
/// left (DESIGN.md).
pub const JOINT_ANGLE_COLUMNS: [&str; 6] = [
    "hip_flexion_r",
    "knee_flexion_r",
    "ankle_dorsiflexion_r",
    "hip_flexion_l",
    "knee_flexion_l",
    "ankle_dorsiflexion_l",
];

/// Clinical joint angles (degrees) of both legs over one gait cycle each, 0..100 % GC in 1 %
/// steps, each side from its own heel strike.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct JointAngleCycles {
    /// 0, 1, …, 100.
    pub percent_gc: Vec<f64>,
    /// Right hip flexion, knee flexion, ankle dorsiflexion (deg), each of length 101.
    pub right: [Vec<f64>; 3],
    /// Left hip flexion, knee flexion, ankle dorsiflexion (deg).
    pub left: [Vec<f64>; 3],
    /// Toe-off of each side, % of its own cycle (right, left).
    pub toe_off_pct: [f64; 2],
    /// Where the right cycle wraps around the stride (% of the right cycle), if it does: with
    /// one stride only, the right cycle runs from right HS to the stride's end and continues
    /// from the stride's start, which assumes a periodic gait. The curves step there by the
    /// difference between the stride's end and start states (not a motion: the plots break
    /// the line at the seam).
    pub right_seam_pct: Option<f64>,
}

impl JointAngleCycles {
    /// Whether the right cycle wraps around the stride (see [`Self::right_seam_pct`]).
    pub fn right_wrapped(&self) -> bool {
        self.right_seam_pct.is_some()
    }

    /// The curve of `side`'s `joint`.
    pub fn curve(&self, side: Side, joint: JointKind) -> &[f64] {
        let index = JointKind::ALL
            .iter()
            .position(|&j| j == joint)
            .expect("a joint kind");
        match side {
            Side::Right => &self.right[index],
            Side::Left => &self.left[index],
        }
    }

    /// The `joint_angles.csv` curves in [`JOINT_ANGLE_COLUMNS`]' order.
    pub fn columns(&self) -> [(&'static str, &[f64]); 6] {
        let c = JOINT_ANGLE_COLUMNS;
        [
            (c[0], &self.right[0]),
            (c[1], &self.right[1]),
            (c[2], &self.right[2]),
            (c[3], &self.left[0]),
            (c[4], &self.left[1]),
            (c[5], &self.left[2]),
        ]
    }
}

/// Linear interpolation of the recorded joint angle (model rad) of coordinate `i` at `t`.
fn sample_at(samples: &[PlantSample], t: f64, i: usize) -> f64 {
    let k = samples.partition_point(|s| s.t <= t);
    if k == 0 {
        return samples[0].q[i];
    }
    if k >= samples.len() {
        return samples[samples.len() - 1].q[i];
    }
    let (a, b) = (&samples[k - 1], &samples[k]);
    let w = if b.t > a.t {
        (t - a.t) / (b.t - a.t)
    } else {
        0.0
    };
    a.q[i] + w * (b.q[i] - a.q[i])
}

/// The time windows of each side's first gait cycle and its toe-off percentages: the left
/// cycle is the first stride (left HS to left HS); the right one runs from the stride's right
/// HS to the next stride's, or, with one stride only, to the stride's end and on from its
/// start (wrapped; a periodic gait assumed). The joint-angle curves here and the report's
/// joint-moment curves are timed by it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CycleTiming {
    /// Start (left HS) and duration of the first stride (s).
    stride_start: f64,
    stride_cycle: f64,
    /// Right HS within the first stride and the right cycle's duration (s).
    right_start: f64,
    right_cycle: f64,
    /// Whether the right cycle wraps around the stride (one stride only).
    pub right_wrapped: bool,
    /// Toe-off of the right and left side, % of their own cycles.
    pub toe_off_pct: [f64; 2],
}

impl CycleTiming {
    /// The timing of a first stride starting at `start_s` and lasting `cycle_s`, with its
    /// right TO, right HS and left TO times `events` (s), and the next stride's right TO and
    /// right HS when there is one (`next`).
    pub fn new(start_s: f64, cycle_s: f64, events: [f64; 3], next: [Option<f64>; 2]) -> Self {
        let [right_to, right_hs, left_to] = events;
        let [next_to, next_hs] = next;
        let right_cycle = next_hs
            .map(|t| t - right_hs)
            .filter(|c| *c > 0.0)
            .unwrap_or(cycle_s);
        // The right toe-off that ends the right cycle's stance: the next stride's, or this
        // stride's shifted by one cycle.
        let next_to = next_to.unwrap_or(right_to + cycle_s);
        CycleTiming {
            stride_start: start_s,
            stride_cycle: cycle_s,
            right_start: right_hs,
            right_cycle,
            right_wrapped: next_hs.is_none(),
            toe_off_pct: [
                100.0 * (next_to - right_hs) / right_cycle,
                100.0 * (left_to - start_s) / cycle_s,
            ],
        }
    }

    /// Where a wrapped right cycle joins the stride's end to its start (% of the right cycle).
    pub fn right_seam_pct(&self) -> Option<f64> {
        self.right_wrapped.then(|| {
            100.0 * (self.stride_start + self.stride_cycle - self.right_start) / self.right_cycle
        })
    }

    /// The time (s) at `pct` % of `side`'s cycle.
    pub fn time(&self, side: Side, pct: f64) -> f64 {
        match side {
            Side::Left => self.stride_start + pct / 100.0 * self.stride_cycle,
            Side::Right => {
                let t = self.right_start + pct / 100.0 * self.right_cycle;
                if self.right_wrapped && t > self.stride_start + self.stride_cycle {
                    t - self.stride_cycle
                } else {
                    t
                }
            }
        }
    }
}

/// The clinical joint angles over the first stride (see [`JointAngleCycles`]); `None` when the
/// first stride is not complete.
pub fn joint_angle_cycles(
    samples: &[PlantSample],
    strides: &[StrideMetrics],
    clinical: &ClinicalOptions,
) -> Option<JointAngleCycles> {
    let first = strides.first()?;
    if samples.len() < 2 {
        return None;
    }
    let [right_to, right_hs, left_to, _] = first.event_times_s;
    let next = strides.get(1).map(|s| s.event_times_s);
    let timing = CycleTiming::new(
        first.start_s,
        first.cycle_time_s,
        [right_to, right_hs, left_to],
        [next.map(|e| e[0]), next.map(|e| e[1])],
    );
    let percent_gc: Vec<f64> = (0..=100).map(f64::from).collect();
    let curve = |side: Side, joint: JointKind| -> Vec<f64> {
        let coordinate = 3
            + 3 * usize::from(side == Side::Left)
            + JointKind::ALL
                .iter()
                .position(|&j| j == joint)
                .expect("a joint");
        percent_gc
            .iter()
            .map(|&pct| {
                let t = timing.time(side, pct);
                model_to_clinical_deg(joint, sample_at(samples, t, coordinate), clinical)
            })
            .collect()
    };
    let for_side = |side| {
        [
            curve(side, JointKind::Hip),
            curve(side, JointKind::Knee),
            curve(side, JointKind::Ankle),
        ]
    };
    let (right, left) = (for_side(Side::Right), for_side(Side::Left));
    Some(JointAngleCycles {
        percent_gc,
        right,
        left,
        toe_off_pct: timing.toe_off_pct,
        right_seam_pct: timing.right_seam_pct(),
    })
}

/// How one predicted curve compares with a normative band.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CurveComparison {
    /// `hip_flexion_r` etc.
    pub name: String,
    /// Root-mean-square difference from the normative mean (deg).
    pub rms_deg: f64,
    /// Largest absolute difference from the mean (deg).
    pub max_abs_deg: f64,
    /// Percent of the 101 points inside mean ± 1 SD.
    pub within_1sd_pct: f64,
    /// Percent of the points inside mean ± 2 SD.
    pub within_2sd_pct: f64,
    /// Pearson correlation with the mean curve.
    pub correlation: f64,
    /// Predicted range of motion (max − min) (deg).
    pub range_deg: f64,
    /// Normative range of motion of the mean curve (deg).
    pub normative_range_deg: f64,
}

/// Compares `curve` (101 values over %GC) with `band`.
pub fn compare(name: &str, percent_gc: &[f64], curve: &[f64], band: &Band) -> CurveComparison {
    let n = curve.len() as f64;
    let mean: Vec<f64> = percent_gc.iter().map(|&p| band.mean_at(p)).collect();
    let sd: Vec<f64> = percent_gc.iter().map(|&p| band.sd_at(p)).collect();
    let diff: Vec<f64> = curve.iter().zip(&mean).map(|(c, m)| c - m).collect();
    let rms = (diff.iter().map(|d| d * d).sum::<f64>() / n).sqrt();
    let max_abs = diff.iter().fold(0.0_f64, |m, d| m.max(d.abs()));
    let within = |k: f64| {
        100.0
            * diff
                .iter()
                .zip(&sd)
                .filter(|(d, s)| d.abs() <= k * **s)
                .count() as f64
            / n
    };
    let mc = curve.iter().sum::<f64>() / n;
    let mm = mean.iter().sum::<f64>() / n;
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for (c, m) in curve.iter().zip(&mean) {
        sxy += (c - mc) * (m - mm);
        sxx += (c - mc) * (c - mc);
        syy += (m - mm) * (m - mm);
    }
    let correlation = if sxx > 0.0 && syy > 0.0 {
        sxy / (sxx * syy).sqrt()
    } else {
        0.0
    };
    let range = |v: &[f64]| {
        v.iter().cloned().fold(f64::MIN, f64::max) - v.iter().cloned().fold(f64::MAX, f64::min)
    };
    CurveComparison {
        name: name.to_string(),
        rms_deg: rms,
        max_abs_deg: max_abs,
        within_1sd_pct: within(1.0),
        within_2sd_pct: within(2.0),
        correlation,
        range_deg: range(curve),
        normative_range_deg: range(&mean),
    }
}

/// Every curve of `cycles` compared with `bands`.
pub fn compare_all(cycles: &JointAngleCycles, bands: &AngleBands) -> Vec<CurveComparison> {
    let mut out = Vec::new();
    for side in Side::BOTH {
        for joint in JointKind::ALL {
            let name = format!("{}_{}", joint.clinical_name(), side.suffix());
            out.push(compare(
                &name,
                &cycles.percent_gc,
                cycles.curve(side, joint),
                bands.joint(joint),
            ));
        }
    }
    out
}
