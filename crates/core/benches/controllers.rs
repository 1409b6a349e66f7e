//! One update of each controller, as a board would run it (`[f64; 9]` networks) and as the
//! lab runs it (`Vec<f64>`), on a varied stream of samples.

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use supertwist_core::{
    AdaptiveLaws, Controller, Measured, ModelController, Network, NominalModel, RbfController,
    Sample, Switching,
};

const WEIGHTS: [f64; 9] = [
    0.08147, 0.09058, 0.01270, 0.09134, 0.06324, 0.00975, 0.02785, 0.05469, 0.09575,
];

fn samples() -> Vec<Sample> {
    (0..1024)
        .map(|k| {
            let t = k as f64 * 1e-3;
            Sample {
                r: 0.35,
                r_dot: 0.0,
                r_ddot: 0.0,
                y: Measured {
                    theta: 0.3 + 0.05 * (7.0 * t).sin(),
                    theta_dot: 0.4 * (7.0 * t).cos(),
                    phi: 0.28 + 0.04 * (5.0 * t).sin(),
                },
            }
        })
        .collect()
}

/// Times 1024 updates (a second of a run at 1 kHz, from the initial state) and reports the
/// time per update; with `simd`, inside a run-time dispatch to the processor's best vector
/// extensions, as the simulator runs it.
fn bench<C: Controller>(c: &mut Criterion, name: &str, ctrl: &C) {
    let samples = samples();
    let mut g = c.benchmark_group("update");
    g.throughput(criterion::Throughput::Elements(1024));
    for simd in [false, true] {
        let label = if simd {
            format!("{name}, dispatched")
        } else {
            name.to_string()
        };
        g.bench_function(label, |b| {
            b.iter(|| {
                let run = || {
                    let mut state = ctrl.initial_state();
                    let mut acc = 0.0;
                    for s in &samples {
                        acc += ctrl.update(&mut state, black_box(s)).u;
                    }
                    acc
                };
                black_box(if simd {
                    pulp::Arch::new().dispatch(run)
                } else {
                    run()
                })
            })
        });
    }
    g.finish();
}

fn controllers(c: &mut Criterion) {
    let model = NominalModel::flexible_joint(0.0637, 4.5, 9.0).unwrap();
    let ts = 1e-3;
    bench(
        c,
        "sta",
        &ModelController::try_new(
            10.0,
            Switching::super_twisting(50.0, 300.0).unwrap(),
            model,
            ts,
        )
        .unwrap(),
    );
    bench(
        c,
        "smc",
        &ModelController::try_new(10.0, Switching::first_order(15.0).unwrap(), model, ts).unwrap(),
    );
    let laws = AdaptiveLaws::paper(0.01, 0.001, 0.001);
    let fixed = Network::try_grid(WEIGHTS, 5.0, 0.4).unwrap();
    let dynamic = Network::try_grid(WEIGHTS.to_vec(), 5.0, 0.4).unwrap();
    let sta = Switching::super_twisting(1.0, 110.0).unwrap();
    let smc = Switching::first_order(15.0).unwrap();
    bench(
        c,
        "rbf-sta [f64; 9]",
        &RbfController::try_new(10.0, sta, model, laws, fixed.clone(), ts).unwrap(),
    );
    bench(
        c,
        "rbf-smc [f64; 9]",
        &RbfController::try_new(10.0, smc, model, laws, fixed, ts).unwrap(),
    );
    bench(
        c,
        "rbf-sta Vec",
        &RbfController::try_new(10.0, sta, model, laws, dynamic.clone(), ts).unwrap(),
    );
    bench(
        c,
        "rbf-smc Vec",
        &RbfController::try_new(10.0, smc, model, laws, dynamic, ts).unwrap(),
    );
}

fn exps(c: &mut Criterion) {
    let xs: Vec<f64> = (0..1024).map(|k| -(k as f64) * 0.01).collect();
    c.bench_function("exp/std x9", |b| {
        b.iter(|| {
            let mut s = 0.0;
            for x in &xs[..9] {
                s += black_box(*x).exp();
            }
            s
        })
    });
    let block: [f64; 16] = core::array::from_fn(|i| -(i as f64) * 0.37);
    c.bench_function("exp/exp_neg block of 16", |b| {
        b.iter(|| {
            let mut v = black_box(block);
            for x in v.iter_mut() {
                *x = supertwist_core::exp_neg(*x);
            }
            v
        })
    });
    c.bench_function("exp/exp_neg block of 16, dispatched", |b| {
        b.iter(|| {
            pulp::Arch::new().dispatch(|| {
                let mut v = black_box(block);
                for x in v.iter_mut() {
                    *x = supertwist_core::exp_neg(*x);
                }
                v
            })
        })
    });
    c.bench_function("exp/exp_neg x9", |b| {
        b.iter(|| {
            let mut s = 0.0;
            for x in &xs[..9] {
                s += supertwist_core::exp_neg(black_box(*x));
            }
            s
        })
    });
}

criterion_group!(benches, controllers, exps);
criterion_main!(benches);
