//! The sagittal7 model: the generated equations of motion with a subject's parameters, and
//! forward dynamics on them.
//!
//! `M(q)·q̈ + h(q, q̇) = τ`; the free forward dynamics `q̈ = M⁻¹(τ − h)` use the generated
//! sparse LᵀDL factorisation of M. Everything here is allocation-free.

pub mod dynamics;

pub use generated::sagittal7 as eom;

/// Number of generalised coordinates of sagittal7.
pub const NQ: usize = eom::NQ;

/// A vector over the coordinates.
pub type Vector = [f64; NQ];

/// A matrix over the coordinates, row-major.
pub type Matrix = [[f64; NQ]; NQ];

/// Total mass of the model (kg): the sum of its seven segment masses.
pub fn total_mass(params: &eom::Params) -> f64 {
    params.hat_mass
        + params.thigh_r_mass
        + params.thigh_l_mass
        + params.shank_r_mass
        + params.shank_l_mass
        + params.foot_r_mass
        + params.foot_l_mass
}

/// The model of a subject in a condition, with the subject module's parameters
/// (thesis Appendix B script, Winter's COM locations).
pub fn subject_model(
    subject: &crate::subject::Subject,
    condition: &crate::subject::Condition,
    options: &crate::subject::ParameterOptions,
) -> Result<eom::Model, crate::subject::InputError> {
    let parameters = crate::subject::model_parameters(subject, condition, options)?;
    let params = eom::Params::from_fn(|name| parameters.get(name)).unwrap_or_else(|missing| {
        panic!("subject parameters lack {missing}, which sagittal7 needs")
    });
    Ok(eom::Model::new(params))
}

/// The built-in reference model: Subject 2 of the thesis, normal condition, as its Appendix B
/// script computes the parameters. Used by benchmarks and tests that need a realistic body.
pub fn reference_model() -> eom::Model {
    let subject = crate::subject::builtin_subject("subject2").expect("built-in subject 2");
    let condition = crate::subject::builtin_condition("normal").expect("built-in normal condition");
    subject_model(
        &subject,
        &condition,
        &crate::subject::ParameterOptions::default(),
    )
    .expect("subject 2 resolves")
}

/// A ring of 64 seeded, varied inputs (q, q̇, τ) for benchmarks, so that no two consecutive
/// calls see the same input: joint angles uniform in ±`scale` rad (pelvis height 0.95 ± 0.05 m),
/// velocities in ±4·`scale` (m/s, rad/s), joint torques in ±100·`scale` N·m. The same seed
/// gives the same ring in `gait bench` and the criterion benches.
pub fn benchmark_states(scale: f64) -> Vec<(Vector, Vector, Vector)> {
    let mut seed = 0x2545_F491_4F6C_DD1Du64;
    // xorshift64: uniform in [−0.5, 0.5).
    let mut next = || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    (0..64)
        .map(|_| {
            let q = std::array::from_fn(|i| {
                if i == 1 {
                    0.95 + 0.1 * next()
                } else {
                    2.0 * scale * next()
                }
            });
            let qd = std::array::from_fn(|_| 8.0 * scale * next());
            let tau = std::array::from_fn(|i| if i < 3 { 0.0 } else { 200.0 * scale * next() });
            (q, qd, tau)
        })
        .collect()
}
