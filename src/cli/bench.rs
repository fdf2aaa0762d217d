//! `gait bench`: medians on this machine of the generated dynamics, the internal model, one
//! open-loop MPC solve, and a full simulated cycle with its per-part breakdown.
//!
//! Each micro-benchmark times batches of calls on a ring of varied inputs (so that no two
//! consecutive calls see the same state) and reports the median over batches; outputs go
//! through `black_box`. The cycle is the default `gait simulate` (Subject 2, normal).

use super::CliError;
use gaitmpc::internal::InternalModel;
use gaitmpc::model::{NQ, dynamics, eom};
use gaitmpc::run::{self, Inputs};
use gaitmpc::solver::{ElasticQp, NlpDims, QpMethod, QpSettings};
use serde::Serialize;
use std::hint::black_box;
use std::process::ExitCode;
use std::time::Instant;

/// Arguments of `gait bench`.
#[derive(clap::Args, Debug)]
pub struct BenchArgs {
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
    /// Skip the full-cycle simulation (micro-benchmarks only).
    #[arg(long)]
    pub quick: bool,
}

#[derive(Serialize)]
struct Measurement {
    name: &'static str,
    median_ns: f64,
    batches: usize,
    calls_per_batch: usize,
}

#[derive(Serialize)]
struct CycleBreakdown {
    status: &'static str,
    simulated_s: f64,
    wall_s: f64,
    real_time_factor: f64,
    mpc_steps: usize,
    sqp_iterations: usize,
    qp_s: f64,
    prediction_and_sensitivities_s: f64,
    sqp_other_s: f64,
    plant_and_other_s: f64,
    median_mpc_step_ms: f64,
    median_sqp_iteration_ms: f64,
}

#[derive(Serialize)]
struct Report {
    machine: String,
    threads_available: usize,
    measurements: Vec<Measurement>,
    cycle: Option<CycleBreakdown>,
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    if v.is_empty() {
        f64::NAN
    } else {
        v[v.len() / 2]
    }
}

/// Median time per call (ns) over `batches` batches of `calls` calls of `f(i)`.
fn time(name: &'static str, batches: usize, calls: usize, mut f: impl FnMut(usize)) -> Measurement {
    for i in 0..calls {
        f(i);
    }
    let per_call: Vec<f64> = (0..batches)
        .map(|_| {
            let start = Instant::now();
            for i in 0..calls {
                f(i);
            }
            start.elapsed().as_secs_f64() * 1e9 / calls as f64
        })
        .collect();
    Measurement {
        name,
        median_ns: median(per_call),
        batches,
        calls_per_batch: calls,
    }
}

fn machine() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|s| s.trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    format!("{cpu}, {} {}", std::env::consts::OS, std::env::consts::ARCH)
}

/// Runs `gait bench`.
pub fn run(args: &BenchArgs) -> Result<ExitCode, CliError> {
    let model = gaitmpc::model::reference_model();
    let states = gaitmpc::model::benchmark_states(0.25);
    let mut measurements = Vec::new();
    measurements.push(time("mass_matrix_and_bias", 31, 20_000, |i| {
        let (q, qd, _) = &states[i & 63];
        let trig = eom::Trig::new(q);
        let (mut m, mut h) = ([[0.0; NQ]; NQ], [0.0; NQ]);
        eom::mass_matrix_and_bias(&model, &trig, qd, &mut m, &mut h);
        black_box((&m, &h));
    }));
    measurements.push(time("forward_dynamics", 31, 20_000, |i| {
        let (q, qd, tau) = &states[i & 63];
        black_box(dynamics::forward_dynamics(&model, q, qd, tau));
    }));
    measurements.push(time("forward_dynamics_jacobian", 31, 5_000, |i| {
        let (q, qd, tau) = &states[i & 63];
        black_box(dynamics::forward_dynamics_jacobian(&model, q, qd, tau));
    }));
    measurements.push(time("contact_points", 31, 20_000, |i| {
        let (q, qd, _) = &states[i & 63];
        let trig = eom::Trig::new(q);
        let (mut p, mut v, mut j, mut jd) =
            ([[0.0; 2]; 4], [[0.0; 2]; 4], [[0.0; NQ]; 8], [[0.0; 2]; 4]);
        eom::contact_points(&model, &trig, q, qd, &mut p, &mut v, &mut j, &mut jd);
        black_box((&p, &v, &j, &jd));
    }));
    let subject = gaitmpc::subject::builtin_subject("subject2")?;
    let condition = gaitmpc::subject::builtin_condition("normal")?;
    let prepared = run::prepare(Inputs::new(
        subject,
        condition,
        gaitmpc::mpc::MpcConfig::default_preset(),
        1,
    ))?;
    let internal = InternalModel::new(
        prepared.plant.model().clone(),
        prepared.plant.actuation.clone(),
        eom::Topology::SingleSupportLeft,
        &prepared.initial.q,
    );
    let mut x0 = gaitmpc::internal::join(&prepared.initial.q, &prepared.initial.qd);
    internal.project(&mut x0);
    let mut evaluation = gaitmpc::internal::Evaluation::default();
    measurements.push(time("internal_model_ss_with_derivatives", 31, 2_000, |i| {
        let tau = states[i & 63].2;
        let tau6 = std::array::from_fn(|j| 0.2 * tau[3 + j]);
        black_box(internal.evaluate(&x0, &tau6, true, &mut evaluation));
        black_box(&evaluation);
    }));
    // One plant step (0.1 ms, compliant contact, both feet down, passive torques only).
    let plant = &prepared.plant;
    let mut events = Vec::new();
    measurements.push(time("plant_step_double_support", 31, 2_000, |_| {
        let mut state = prepared.initial.clone();
        events.clear();
        black_box(plant.step(&mut state, &gaitmpc::plant::NoTorque, &mut events)).ok();
        black_box(&state);
    }));
    // One internal-model RK4 step (5 ms) with projection, values only.
    measurements.push(time("internal_model_ss_rk4_step", 31, 500, |i| {
        let mut x = x0;
        let scale = 0.01 * (i & 7) as f64;
        black_box(internal.step(&mut x, 0.0, 0.005, &|_, _| [scale; 6]));
        black_box(&x);
    }));
    measurements.extend(single_support_evaluation(&prepared));
    for (name, method) in [
        ("elastic_qp_clarabel", QpMethod::Clarabel),
        (
            "elastic_qp_dense_interior_point",
            QpMethod::DenseInteriorPoint,
        ),
    ] {
        let (mut qp, gradient) = elastic_qp(method);
        let mut shifted = gradient.clone();
        measurements.push(time(name, 31, 20, |i| {
            // A new gradient per call (as in an SQP iteration), from a ring of eight.
            for (g, g0) in shifted.iter_mut().zip(&gradient) {
                *g = g0 * (1.0 + 0.01 * (i & 7) as f64);
            }
            qp.set_gradient(&shifted);
            black_box(qp.solve());
        }));
    }
    let cycle = if args.quick {
        None
    } else {
        let outcome = run::execute(&prepared, &mut |_, _| {});
        let steps: Vec<_> = outcome
            .result
            .periods
            .iter()
            .flat_map(|p| &p.steps)
            .filter(|s| s.sqp_iterations > 0)
            .collect();
        let qp_s: f64 = steps.iter().map(|s| s.qp_time_s).sum();
        let prediction: f64 = steps.iter().map(|s| s.evaluation_time_s).sum();
        let solve: f64 = steps.iter().map(|s| s.wall_time_s).sum();
        let simulated = outcome.result.last.t - outcome.result.initial.t;
        Some(CycleBreakdown {
            status: outcome.status.name(),
            simulated_s: simulated,
            wall_s: outcome.wall_time_s,
            real_time_factor: outcome.wall_time_s / simulated,
            mpc_steps: outcome.result.periods.iter().map(|p| p.steps.len()).sum(),
            sqp_iterations: steps.iter().map(|s| s.sqp_iterations).sum(),
            qp_s,
            prediction_and_sensitivities_s: prediction,
            sqp_other_s: (solve - qp_s - prediction).max(0.0),
            plant_and_other_s: (outcome.wall_time_s - solve).max(0.0),
            median_mpc_step_ms: 1e3 * median(steps.iter().map(|s| s.wall_time_s).collect()),
            median_sqp_iteration_ms: 1e3
                * median(
                    steps
                        .iter()
                        .map(|s| s.wall_time_s / s.sqp_iterations as f64)
                        .collect(),
                ),
        })
    };
    let report = Report {
        machine: machine(),
        threads_available: std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1),
        measurements,
        cycle,
    };
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&report).expect("serialisable")
        );
        return Ok(ExitCode::SUCCESS);
    }
    println!(
        "machine: {} ({} threads; every number below is single-threaded)",
        report.machine, report.threads_available
    );
    println!("{:<40} {:>12}", "median per call", "ns");
    for m in &report.measurements {
        println!("{:<40} {:>12.1}", m.name, m.median_ns);
    }
    if let Some(c) = &report.cycle {
        println!(
            "\nfull cycle (Subject 2, normal, default configuration): status {}",
            c.status
        );
        println!(
            "  simulated {:.3} s in {:.2} s wall: {:.1}× real time",
            c.simulated_s, c.wall_s, c.real_time_factor
        );
        println!(
            "  {} MPC steps, {} SQP iterations; median step {:.1} ms, median iteration {:.2} ms",
            c.mpc_steps, c.sqp_iterations, c.median_mpc_step_ms, c.median_sqp_iteration_ms
        );
        println!(
            "  QP {:.2} s, predictions and sensitivities {:.2} s, rest of SQP {:.2} s, plant and other {:.2} s",
            c.qp_s, c.prediction_and_sensitivities_s, c.sqp_other_s, c.plant_and_other_s
        );
    }
    Ok(ExitCode::SUCCESS)
}

/// An elastic QP of the MPC's double-support size (41 variables, 2 equalities, 150
/// inequalities, trust-region box 0.2) with seeded data: H = GᵀG/n + diag(0.5…1.5), rows of
/// which a seventh are violated at d = 0 (the elastic slacks are used), penalty 1e3. Returns
/// the QP with its data set and the gradient.
fn elastic_qp(method: QpMethod) -> (ElasticQp, Vec<f64>) {
    let (n, me, mi) = (41, 2, 150);
    let mut seed: u64 = 17;
    let mut uniform = move || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    };
    let factor: Vec<f64> = (0..n * n).map(|_| uniform()).collect();
    let mut hessian = vec![0.0; n * n];
    for i in 0..n {
        for j in 0..n {
            hessian[i * n + j] = (0..n)
                .map(|k| factor[k * n + i] * factor[k * n + j])
                .sum::<f64>()
                / n as f64;
        }
        hessian[i * n + i] += 1.0 + 0.5 * uniform();
    }
    let gradient: Vec<f64> = (0..n).map(|_| uniform()).collect();
    let jac_eq: Vec<f64> = (0..me * n).map(|_| uniform()).collect();
    let jac_ineq: Vec<f64> = (0..mi * n).map(|_| uniform()).collect();
    let c_eq: Vec<f64> = (0..me).map(|_| 0.1 * uniform()).collect();
    let c_ineq: Vec<f64> = (0..mi)
        .map(|i| {
            if i % 7 == 0 {
                0.5
            } else {
                -0.5 + 0.4 * uniform()
            }
        })
        .collect();
    let settings = QpSettings {
        method,
        ..QpSettings::default()
    };
    let mut qp = ElasticQp::new(NlpDims::new(n, me, mi), settings);
    qp.set_hessian(&hessian, 0.0);
    qp.set_gradient(&gradient);
    qp.set_jacobians(&jac_eq, &jac_ineq);
    qp.set_constraint_values(&c_eq, &c_ineq);
    qp.set_step_box(&vec![-0.2; n], &vec![0.2; n]);
    qp.set_penalty(1e3);
    (qp, gradient)
}

/// The MPC's NLP of a first single-support step (Subject 2, stance foot flat at a Table 4.1
/// toe-off pose): one evaluation of values only (a line-search trial) and one of values and
/// exact derivatives (prediction over the horizon with forward sensitivities, costs,
/// constraints), each also per prediction node. Every timed evaluation runs its prediction
/// (the points alternate, so the problem's cache of its last prediction never serves one).
fn single_support_evaluation(prepared: &run::Prepared) -> Vec<Measurement> {
    let Some(state) = gaitmpc::study::first_table_4_1_toe_off(prepared) else {
        return Vec::new();
    };
    let mut controller = prepared.period_controller(1, &state);
    let (nodes, _variables, values, derivatives) = controller.time_evaluations(&state, 31);
    let per_node = |ns: f64| ns / nodes.max(1) as f64;
    let values = 1e9 * median(values);
    let derivatives = 1e9 * median(derivatives);
    let measurement = |name, median_ns| Measurement {
        name,
        median_ns,
        batches: 31,
        calls_per_batch: 1,
    };
    vec![
        measurement("mpc_ss_nlp_evaluation_values", values),
        measurement(
            "  per prediction node (RK4 step + projection)",
            per_node(values),
        ),
        measurement("mpc_ss_nlp_evaluation_with_sensitivities", derivatives),
        measurement(
            "  per prediction node (RK4 step + sensitivities)",
            per_node(derivatives),
        ),
    ]
}
