//! The whole `nominal` scenario (2 joints × 3 controllers, 20 s at 1 kHz, 10 RK4 substeps:
//! 1.2 million plant substeps and 120 000 controller updates), metrics and no files, on one
//! thread and on two, with RK4 and with `exact`; `paper` (encoder, disturbance); and
//! `paper-coupled`, the paper's experiment on the coupled robot.

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use supertwist_lab::run::{Workers, run_all_in};
use supertwist_lab::scenario::IntegratorKind;
use supertwist_lab::{build, builtin};

fn scenario(c: &mut Criterion) {
    let mut g = c.benchmark_group("scenario");
    g.sample_size(20);
    for (name, kind, threads) in [
        ("nominal rk4, 1 thread", IntegratorKind::Rk4, 1),
        ("nominal rk4, 2 threads", IntegratorKind::Rk4, 2),
        ("nominal exact, 2 threads", IntegratorKind::Exact, 2),
    ] {
        let mut s = builtin("nominal").unwrap();
        s.integrator.kind = kind;
        if kind == IntegratorKind::Exact {
            s.integrator.substeps = 1;
        }
        let jobs = build(&s, "nominal", 0, &[]).unwrap();
        // One pool for every iteration, as a workflow keeps one: its workspaces are reused.
        let pool = Workers::new(threads);
        g.bench_function(name, |b| {
            b.iter(|| black_box(run_all_in(&pool, &jobs, false, &|| {})))
        });
    }
    let jobs = build(&builtin("paper").unwrap(), "paper", 0, &[]).unwrap();
    let pool = Workers::new(2);
    g.bench_function("paper rk4, 2 threads", |b| {
        b.iter(|| black_box(run_all_in(&pool, &jobs, false, &|| {})))
    });
    // The coupled robot: 3 controllers × both joints, 20 s at 1 kHz, 10 RK4 substeps, the
    // three coupled runs side by side in lanes (one batch, so one thread does it all).
    let jobs = build(&builtin("paper-coupled").unwrap(), "paper-coupled", 0, &[]).unwrap();
    let pool = Workers::new(1);
    g.bench_function("paper-coupled, 1 thread", |b| {
        b.iter(|| black_box(run_all_in(&pool, &jobs, false, &|| {})))
    });
    g.finish();
    // paper-robustness: each run is 2 joints × 3 controllers × 20 s at 1 kHz, 10 RK4 substeps.
    let mut g = c.benchmark_group("study");
    g.sample_size(10);
    g.throughput(criterion::Throughput::Elements(16));
    let s = builtin("paper-robustness").unwrap();
    let mut st =
        supertwist_lab::study::Study::new(&s, "paper-robustness", Some(16), None, false).unwrap();
    let runs: Vec<u64> = (0..16).collect();
    for batched in [true, false] {
        st.batched = batched;
        for threads in [1, 2] {
            let mode = if batched { "in lanes" } else { "one by one" };
            g.bench_function(
                format!("paper-robustness, 16 runs {mode}, {threads} thread(s)"),
                |b| b.iter(|| black_box(st.execute(&runs, threads, &|| {}, &|| false).unwrap())),
            );
        }
    }
    g.finish();
}

criterion_group!(benches, scenario);
criterion_main!(benches);
