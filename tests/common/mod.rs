//! Shared helpers for the integration tests: a seeded random source and numeric comparisons.
#![allow(dead_code)]

/// SplitMix64: a tiny, seeded, reproducible random source (Steele, Lea & Flood 2014).
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng(seed)
    }
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [lo, hi).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * ((self.next_u64() >> 11) as f64 / (1u64 << 53) as f64)
    }
    pub fn array<const N: usize>(&mut self, lo: f64, hi: f64) -> [f64; N] {
        std::array::from_fn(|_| self.uniform(lo, hi))
    }
}

/// Largest absolute entry.
pub fn max_abs(values: impl IntoIterator<Item = f64>) -> f64 {
    values.into_iter().fold(0.0, |m, v| m.max(v.abs()))
}

/// Relative error of `approx` against `exact`: max |Δ| over the entries divided by
/// max(max |exact|, floor).
pub fn relative_error(exact: &[f64], approx: &[f64], floor: f64) -> f64 {
    assert_eq!(exact.len(), approx.len());
    let scale = max_abs(exact.iter().copied()).max(floor);
    max_abs(exact.iter().zip(approx).map(|(a, b)| a - b)) / scale
}

use gaitmpc::actuation::Actuation;
use gaitmpc::contact::GroundContact;
use gaitmpc::model::{NQ, eom};

/// Subject 2, normal condition: the model, its actuation and ground contact.
pub fn subject2() -> (eom::Model, Actuation, GroundContact) {
    let subject = gaitmpc::subject::builtin_subject("subject2").unwrap();
    let condition = gaitmpc::subject::builtin_condition("normal").unwrap();
    let model = gaitmpc::model::subject_model(&subject, &condition, &Default::default()).unwrap();
    let defaults = gaitmpc::subject::load_defaults().unwrap();
    let resolved = defaults.resolve(&subject, &condition).unwrap();
    (
        model,
        Actuation::new(&resolved),
        GroundContact::new(&resolved.contact),
    )
}

/// Standing upright with straight legs and both soles on the ground (y = 0).
pub fn standing_pose(model: &eom::Model) -> [f64; NQ] {
    let p = &model.params;
    let mut q = [0.0; NQ];
    q[1] = p.foot_r_ankle_height + p.shank_r_length + p.thigh_r_length;
    q
}

/// Single support on the left foot from standing, with a gently moving swing leg: the
/// internal model and its projected initial state.
pub fn single_support() -> (gaitmpc::internal::InternalModel, gaitmpc::internal::State) {
    let (model, actuation, _) = subject2();
    let q = standing_pose(&model);
    let internal = gaitmpc::internal::InternalModel::new(
        model,
        actuation,
        eom::Topology::SingleSupportLeft,
        &q,
    );
    let mut rng = Rng::new(11);
    let mut qd = [0.0; NQ];
    for v in qd.iter_mut().skip(6) {
        *v = rng.uniform(-0.5, 0.5);
    }
    let mut x = gaitmpc::internal::join(&q, &qd);
    internal.project(&mut x);
    (internal, x)
}

/// A 0.3 s single-support prediction: B-spline torques (8 functions) on the four MPC joints
/// (thesis Table 3.1 split) with seeded coefficients, PD on the stance hip and knee, the end
/// time a decision variable (the last of 33).
pub struct SingleSupportPrediction {
    pub internal: gaitmpc::internal::InternalModel,
    pub x0: gaitmpc::internal::State,
    pub law: gaitmpc::mpc::ControlLaw,
    pub coefficients: Vec<f64>,
    pub active: Vec<usize>,
}

/// Functions per MPC joint of [`SingleSupportPrediction`].
pub const PREDICTION_FUNCTIONS: usize = 8;

impl SingleSupportPrediction {
    pub fn new() -> Self {
        use gaitmpc::basis::{BSplineBasis, BSplineKnots};
        use gaitmpc::mpc::{JointRoles, MpcConfig, Plan, law::BaseTorques};
        let (internal, x0) = single_support();
        let config = MpcConfig::default_preset();
        let n = PREDICTION_FUNCTIONS;
        let basis = BSplineBasis::new(0.0, 0.3, n, BSplineKnots::Clamped).expect("a basis");
        let mut rng = Rng::new(5);
        let coefficients: Vec<f64> = (0..4 * n).map(|_| rng.uniform(-15.0, 15.0)).collect();
        let law = gaitmpc::mpc::ControlLaw {
            roles: JointRoles::single_support(gaitmpc::subject::Side::Left, &config.pd),
            base: std::sync::Arc::new(BaseTorques::zero()),
            plan: Plan {
                basis: std::sync::Arc::new(basis),
                coefficients: coefficients.clone(),
                end_time: 0.3,
                path: None,
            },
        };
        SingleSupportPrediction {
            internal,
            x0,
            law,
            coefficients,
            active: (0..4 * n).collect(),
        }
    }

    /// The prediction's input: 60 RK4 steps of 5 ms.
    pub fn input(&self) -> gaitmpc::mpc::rollout::RolloutInput<'_> {
        let n = PREDICTION_FUNCTIONS;
        gaitmpc::mpc::rollout::RolloutInput {
            law: &self.law,
            coefficients: &self.coefficients,
            active: &self.active,
            variables: 4 * n + 1,
            t0: 0.0,
            x0: self.x0,
            segments: vec![gaitmpc::mpc::rollout::SegmentInput {
                model: &self.internal,
                steps: 60,
                end_time: 0.3,
                end_column: Some(4 * n),
            }],
        }
    }
}
