//! One plant step of the flexible joint: an RK4 substep (as the general path computes it),
//! a whole 1 ms sample of 10 RK4 substeps, and one `exact` step; and one 1 ms sample of the
//! coupled robot.

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use supertwist_sim::{Disturbance, FlexibleJointParams, Integrator, Plant, PlantVariant, Tone};

fn plant(c: &mut Criterion) {
    let p = Plant::flexible_joint(
        FlexibleJointParams::PAPER_JOINT1,
        PlantVariant::Corrected,
        0.0,
    )
    .unwrap();
    let none = Disturbance::None;
    let multisine = Disturbance::Multisine(vec![
        Tone {
            amplitude: 0.2,
            frequency: 0.5,
            phase: 0.0,
        },
        Tone {
            amplitude: 0.05,
            frequency: 3.7,
            phase: 0.0,
        },
    ]);
    for (name, integrator, ts, dist) in [
        ("plant/rk4 substep", Integrator::rk4(1), 1e-4, &none),
        (
            "plant/rk4 sample (10 substeps)",
            Integrator::rk4(10),
            1e-3,
            &none,
        ),
        (
            "plant/rk4 sample (10 substeps), multisine",
            Integrator::rk4(10),
            1e-3,
            &multisine,
        ),
        ("plant/exact step", Integrator::exact(1), 1e-3, &none),
    ] {
        let mut d = dist.signal(ts);
        let mut st = integrator.start_for(&p, ts, dist).unwrap();
        let mut x = [0.1, 0.0, -0.05, 0.0];
        let mut k = 0usize;
        c.bench_function(name, |b| {
            b.iter(|| {
                k += 1;
                d.begin_sample(k);
                st.advance(&p, &mut x, k as f64 * ts, black_box(0.3), &d);
                if x[0].abs() > 1e3 {
                    x = [0.1, 0.0, -0.05, 0.0];
                }
                black_box(x)
            })
        });
    }
}

/// One 1 ms sample of the coupled two-link robot, 10 RK4 substeps of its nonlinear
/// right-hand side (`sin`/`cos` of `q2`, `M_s⁻¹`), one run, torques held.
fn robot(c: &mut Criterion) {
    use supertwist_sim::{TwoLink, TwoLinkParams, rk4};
    let robot = TwoLink::new(TwoLinkParams::paper(0.01875, 1.0)).unwrap();
    let start = [0.1, 0.0, 0.05, 0.0, 1.2, 0.0, 1.1, 0.0];
    let mut x = start;
    c.bench_function("plant/two-link robot, rk4 sample (10 substeps)", |b| {
        b.iter(|| {
            rk4(&robot, &mut x, black_box(&[0.3, -0.1]), 1e-4, 10);
            if x.iter().any(|v| v.abs() > 1e3) {
                x = start;
            }
            black_box(x)
        })
    });
}

criterion_group!(benches, plant, robot);
criterion_main!(benches);
