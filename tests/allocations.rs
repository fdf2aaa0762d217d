//! The hot paths allocate nothing: the generated dynamics and their derivatives, the internal
//! model's constrained dynamics with sensitivities, the closest-point map after every RK4
//! step of a prediction, a whole prediction with its sensitivities in a reused workspace,
//! and the dense interior point, counted by a global allocator on this test's thread.

mod common;

use gaitmpc::actuation::JointVector;
use gaitmpc::internal::{Evaluation, InternalModel, NX, SensitivityColumns, join};
use gaitmpc::model::{NQ, eom, eom::Topology};
use gaitmpc::mpc::rollout::Rollout;
use gaitmpc::solver::{ElasticQp, NlpDims, QpMethod, QpSettings};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

/// The system allocator, counting this thread's allocations.
struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.with(|c| c.set(c.get() + 1));
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Allocations made by `f` on this thread.
fn allocations(f: impl FnOnce()) -> usize {
    let before = ALLOCATIONS.with(Cell::get);
    f();
    ALLOCATIONS.with(Cell::get) - before
}

#[test]
fn generated_dynamics_allocate_nothing() {
    let (model, _, _) = common::subject2();
    let mut rng = common::Rng::new(5);
    let q: [f64; NQ] = rng.array(-0.5, 0.5);
    let qd: [f64; NQ] = rng.array(-1.0, 1.0);
    let a: [f64; NQ] = rng.array(-3.0, 3.0);
    let force: [f64; 8] = rng.array(-200.0, 200.0);
    let count = allocations(|| {
        let trig = eom::Trig::new(&q);
        let mut mass = [[0.0; NQ]; NQ];
        eom::mass_matrix(&model, &trig, &mut mass);
        let mut tau = [0.0; NQ];
        eom::inverse_dynamics(&model, &trig, &qd, &a, &mut tau);
        let (mut dq, mut dqd) = ([[0.0; NQ]; NQ], [[0.0; NQ]; NQ]);
        eom::inverse_dynamics_derivatives(&model, &trig, &qd, &a, &mut dq, &mut dqd);
        let (mut dvel, mut djtf) = ([[0.0; NQ]; 8], [[0.0; NQ]; NQ]);
        eom::contact_point_derivatives(&model, &trig, &qd, &force, &mut dvel, &mut djtf);
        std::hint::black_box((mass, tau, dq, dqd, dvel, djtf));
    });
    assert_eq!(count, 0, "the generated dynamics allocated {count} times");
}

/// Every contact topology (2 to 6 constraints): dynamics with derivatives, and the
/// closest-point map with and without sensitivities from a state off the manifold (the
/// same state to the bit either way).
#[test]
fn internal_model_steps_allocate_nothing() {
    let (model, actuation, _) = common::subject2();
    let base = common::standing_pose(&model);
    let mut rng = common::Rng::new(9);
    let mut sizes = std::collections::BTreeSet::new();
    for topology in Topology::ALL {
        let internal = InternalModel::new(model.clone(), actuation.clone(), topology, &base);
        let mut q = base;
        for angle in q.iter_mut().skip(2) {
            *angle += rng.uniform(-0.05, 0.05);
        }
        let qd: [f64; NQ] = rng.array(-0.5, 0.5);
        let mut x = join(&q, &qd);
        let tau: JointVector = rng.array(-50.0, 50.0);
        let columns = 12;
        let mut sensitivity: Vec<f64> = (0..NX * columns).map(|_| rng.uniform(-1.0, 1.0)).collect();
        let mut evaluation = Evaluation::default();
        let mut values_only = x;
        let count = allocations(|| {
            assert!(internal.evaluate(&x, &tau, true, &mut evaluation));
            internal.transition_with_sensitivity(
                &mut x,
                Some(SensitivityColumns {
                    values: &mut sensitivity,
                    stride: columns,
                    columns,
                }),
            );
            internal.transition_with_sensitivity(&mut values_only, None);
        });
        // Without sensitivities the map stops earlier (no factor at q⁺), at the same state.
        for (with, without) in x.iter().zip(&values_only) {
            assert_eq!(with.to_bits(), without.to_bits(), "{topology:?}");
        }
        assert_eq!(
            count,
            0,
            "{topology:?} ({} constraints) allocated {count} times",
            internal.constraint_count()
        );
        assert!(x.iter().chain(&sensitivity).all(|v| v.is_finite()));
        sizes.insert(internal.constraint_count());
    }
    assert_eq!(sizes.into_iter().collect::<Vec<_>>(), vec![2, 3, 4, 5, 6]);
}

/// A prediction over a 0.3 s single-support horizon with every sensitivity (B-spline torques
/// on the four MPC joints, PD on the stance hip and knee, the end time a decision variable):
/// once its workspace has the horizon's size, running it again, with or without
/// sensitivities, allocates nothing (the RK4 stages, the closest-point maps, the recursion's
/// row updates).
#[test]
fn predictions_with_sensitivities_allocate_nothing() {
    let prediction = common::SingleSupportPrediction::new();
    let input = prediction.input();
    let mut rollout = Rollout::default();
    rollout.run(&input, true).expect("the prediction runs");
    let count = allocations(|| {
        rollout
            .run(&input, true)
            .expect("the prediction runs again");
        rollout
            .run(&input, false)
            .expect("the values-only prediction runs");
        rollout
            .run(&input, true)
            .expect("and with sensitivities again");
    });
    assert_eq!(count, 0, "the prediction allocated {count} times");
    assert_eq!(rollout.nodes(), 61);
    let nonzero = rollout.dstates.iter().filter(|v| **v != 0.0).count();
    assert!(
        nonzero > rollout.dstates.len() / 4,
        "{nonzero} non-zero sensitivities"
    );
}

/// The dense interior point solves an elastic QP of the MPC's size (41 variables, 2
/// equalities, 150 inequalities, screening on) without allocating once its buffers exist.
#[test]
fn dense_interior_point_solves_allocate_nothing() {
    let dims = NlpDims::new(41, 2, 150);
    let settings = QpSettings {
        method: QpMethod::DenseInteriorPoint,
        screen_inactive_rows: true,
        ..QpSettings::default()
    };
    let mut qp = ElasticQp::new(dims, settings);
    let mut rng = common::Rng::new(11);
    let n = dims.variables;
    let mut hessian = vec![0.0; n * n];
    for i in 0..n {
        hessian[i * n + i] = rng.uniform(0.5, 2.0);
    }
    let jac_eq: Vec<f64> = (0..2 * n).map(|_| rng.uniform(-1.0, 1.0)).collect();
    let jac_ineq: Vec<f64> = (0..150 * n).map(|_| rng.uniform(-1.0, 1.0)).collect();
    let mut c_ineq: Vec<f64> = (0..150).map(|_| rng.uniform(-3.0, 0.5)).collect();
    let gradient: Vec<f64> = (0..n).map(|_| rng.uniform(-1.0, 1.0)).collect();
    qp.set_hessian(&hessian, 0.0);
    qp.set_gradient(&gradient);
    qp.set_jacobians(&jac_eq, &jac_ineq);
    qp.set_constraint_values(&[0.1, -0.2], &c_ineq);
    qp.set_step_box(&vec![-0.2; n], &vec![0.2; n]);
    qp.set_penalty(1e3);
    let first = qp.solve();
    assert!(first.status.is_solved(), "{first:?}");
    for c in &mut c_ineq {
        *c += 0.05;
    }
    let count = allocations(|| {
        qp.set_constraint_values(&[0.0, 0.1], &c_ineq);
        assert!(qp.solve().status.is_solved());
        assert!(qp.solve_feasibility().status.is_solved());
    });
    assert_eq!(count, 0, "the dense interior point allocated {count} times");
}
