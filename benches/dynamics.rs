//! Benchmarks of the generated sagittal7 code (criterion; inputs vary between calls and every
//! output is consumed through `black_box`).

use criterion::{Criterion, criterion_group, criterion_main};
use gaitmpc::model::{NQ, dynamics, eom};
use std::hint::black_box;

fn subject_model() -> eom::Model {
    gaitmpc::model::reference_model()
}

fn bench(c: &mut Criterion) {
    let model = subject_model();
    let states = gaitmpc::model::benchmark_states(0.5);
    assert_eq!(states.len(), 64);
    let mut i = 0;
    let mut next = || {
        i = (i + 1) & 63;
        &states[i]
    };
    c.bench_function("harness_overhead", |b| {
        b.iter(|| {
            let (q, qd, _) = next();
            black_box((q, qd))
        })
    });
    c.bench_function("trig", |b| {
        b.iter(|| {
            let (q, _, _) = next();
            black_box(eom::Trig::new(black_box(q)))
        })
    });
    c.bench_function("mass_matrix_and_bias", |b| {
        b.iter(|| {
            let (q, qd, _) = next();
            let trig = eom::Trig::new(black_box(q));
            let mut m = [[0.0; NQ]; NQ];
            let mut h = [0.0; NQ];
            eom::mass_matrix_and_bias(&model, &trig, black_box(qd), &mut m, &mut h);
            black_box((m, h))
        })
    });
    c.bench_function("forward_dynamics", |b| {
        b.iter(|| {
            let (q, qd, tau) = next();
            black_box(dynamics::forward_dynamics(
                &model,
                black_box(q),
                black_box(qd),
                black_box(tau),
            ))
        })
    });
    c.bench_function("forward_dynamics_jacobian", |b| {
        b.iter(|| {
            let (q, qd, tau) = next();
            black_box(dynamics::forward_dynamics_jacobian(
                &model,
                black_box(q),
                black_box(qd),
                black_box(tau),
            ))
        })
    });
    c.bench_function("contact_points", |b| {
        b.iter(|| {
            let (q, qd, _) = next();
            let trig = eom::Trig::new(black_box(q));
            let mut p = [[0.0; 2]; 4];
            let mut v = [[0.0; 2]; 4];
            let mut j = [[0.0; NQ]; 8];
            let mut jd = [[0.0; 2]; 4];
            eom::contact_points(
                &model,
                &trig,
                q,
                black_box(qd),
                &mut p,
                &mut v,
                &mut j,
                &mut jd,
            );
            black_box((p, v, j, jd))
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
