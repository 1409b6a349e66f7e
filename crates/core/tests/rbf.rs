//! The RBF network's gradients and the adaptive laws, checked against finite differences and
//! the descent property the paper's Lyapunov argument rests on.

use proptest::prelude::*;
use supertwist_core::{
    AdaptiveLaws, Controller, Float, Measured, Network, NominalModel, RbfController, Sample,
    Switching,
};

fn network(w: [f64; 4], b: [f64; 4], c0: [f64; 4], c1: [f64; 4]) -> Network<[f64; 4]> {
    Network::try_new(w, b, [c0, c1]).unwrap()
}

fn arr() -> impl Strategy<Value = [f64; 4]> {
    prop::array::uniform4(-1.0f64..1.0)
}

fn widths() -> impl Strategy<Value = [f64; 4]> {
    prop::array::uniform4(0.2f64..3.0)
}

/// The sample that makes a controller see `x = [e, e_dot]`.
fn sample_at(x: [f64; 2]) -> Sample {
    Sample {
        r: x[0],
        r_dot: x[1],
        r_ddot: 0.0,
        y: Measured::default(),
    }
}

proptest! {
    #[test]
    fn width_gradient_equals_central_difference(
        w in arr(), b in widths(), c0 in arr(), c1 in arr(), x in prop::array::uniform2(-1.5f64..1.5), j in 0usize..4
    ) {
        let net = network(w, b, c0, c1);
        let h = 1e-6;
        let (mut up, mut down) = (net.clone(), net.clone());
        up.widths[j] += h;
        down.widths[j] -= h;
        let fd = (up.activation(j, x) - down.activation(j, x)) / (2.0 * h);
        let have = net.dphi_dwidth(j, x);
        prop_assert!((have - fd).abs() <= 1e-7 * (1.0 + fd.abs()), "have {have} want {fd}");
    }

    #[test]
    fn center_gradient_equals_central_difference(
        w in arr(), b in widths(), c0 in arr(), c1 in arr(), x in prop::array::uniform2(-1.5f64..1.5), j in 0usize..4
    ) {
        let net = network(w, b, c0, c1);
        let h = 1e-6;
        let have = net.dphi_dcenter(j, x);
        for i in 0..2 {
            let (mut up, mut down) = (net.clone(), net.clone());
            up.centers[i][j] += h;
            down.centers[i][j] -= h;
            let fd = (up.activation(j, x) - down.activation(j, x)) / (2.0 * h);
            prop_assert!((have[i] - fd).abs() <= 1e-7 * (1.0 + fd.abs()), "input {i}: have {} want {fd}", have[i]);
        }
    }

    #[test]
    fn output_is_weighted_sum_and_each_activation_in_unit_interval(
        w in arr(), b in widths(), c0 in arr(), c1 in arr(), x in prop::array::uniform2(-1.5f64..1.5)
    ) {
        let net = network(w, b, c0, c1);
        let mut phi = [0.0; 4];
        net.activations_into(x, &mut phi);
        prop_assert!(phi.iter().all(|p| (0.0..=1.0).contains(p)));
        let sum: f64 = w.iter().zip(phi).map(|(w, p)| w * p).sum();
        prop_assert!((net.output(x) - sum).abs() < 1e-14);
    }

    /// One small Euler step of any single law changes f_hat against the sign of zeta: the
    /// descent that makes the cross terms of (4.12) vanish.
    #[test]
    fn each_law_moves_f_hat_against_zeta(
        w in arr(), b in widths(), c0 in arr(), c1 in arr(),
        x in prop::array::uniform2(-1.0f64..1.0), law in 0usize..3
    ) {
        let net = network(w, b, c0, c1);
        let mut laws = AdaptiveLaws::frozen();
        match law {
            0 => laws.eta_w = Some(1.0),
            1 => laws.eta_b = Some(1.0),
            _ => laws.eta_c = Some(1.0),
        }
        laws.width_min = 1e-3;
        let k = 2.0;
        let ctrl = RbfController::try_new(
            k, Switching::super_twisting(1.0, 1.0).unwrap(),
            NominalModel::double_integrator(1.0).unwrap(), laws, net.clone(), 1e-6,
        ).unwrap();
        let mut st = ctrl.initial_state();
        let out = ctrl.update(&mut st, &sample_at(x));
        let zeta = x[1] + k * x[0];
        prop_assert_eq!(out.zeta, zeta);
        prop_assert!((out.f_hat - net.output(x)).abs() < 1e-14, "f_hat uses the parameters before the update");
        let change = st.net.output(x) - net.output(x);
        // The first-order prediction: -Ts zeta |gradient|², gradient of f_hat in the law's parameters.
        let grad2: f64 = (0..4).map(|j| match law {
            0 => net.activation(j, x).powi(2),
            1 => (w[j] * net.dphi_dwidth(j, x)).powi(2),
            _ => net.dphi_dcenter(j, x).iter().map(|g| (w[j] * g).powi(2)).sum(),
        }).sum();
        let predicted = -1e-6 * zeta * grad2;
        // `change` is a difference of two outputs, each rounded: it carries a few ulp of
        // their size, which bounds how closely a tiny change can match its prediction.
        let rounding = 8.0 * f64::EPSILON * (net.output(x).abs() + st.net.output(x).abs()) + 1e-18;
        prop_assert!(change * zeta <= rounding * zeta.abs(), "law {law}: zeta {zeta}, f_hat change {change}");
        prop_assert!((change - predicted).abs() <= 1e-3 * predicted.abs() + rounding,
            "law {law}: change {change}, first-order prediction {predicted}");
    }

    /// Whatever the inputs, however hard the width law pulls, no width falls below the floor.
    #[test]
    fn projection_keeps_every_width_above_its_floor(
        w in prop::array::uniform4(-50.0f64..50.0), b in prop::array::uniform4(0.01f64..5.0),
        inputs in prop::collection::vec(prop::array::uniform2(-20.0f64..20.0), 1..40),
        width_min in 1e-4f64..0.5,
    ) {
        let b = b.map(|b| b.max(width_min));
        let net = network(w, b, [0.0; 4], [0.1, -0.1, 0.2, -0.2]);
        let laws = AdaptiveLaws { width_min, ..AdaptiveLaws::paper(1e-3, 1e-4, 1e-4) };
        let ctrl = RbfController::try_new(
            10.0, Switching::first_order(1.0).unwrap(),
            NominalModel::double_integrator(1.0).unwrap(), laws, net, 1e-3,
        ).unwrap();
        let mut st = ctrl.initial_state();
        for x in inputs {
            let out = ctrl.update(&mut st, &sample_at(x));
            prop_assert!(out.u.is_finite());
            prop_assert!(st.net.widths.iter().all(|&b| b >= width_min), "widths {:?}", st.net.widths);
        }
    }
}

#[test]
fn grid_is_the_papers_layout() {
    let net = Network::try_grid([0.0; 9], 5.0, 0.4).unwrap();
    let want = [-0.4, -0.3, -0.2, -0.1, 0.0, 0.1, 0.2, 0.3, 0.4];
    for (have, want) in net.centers[0].iter().zip(want) {
        assert!((have - want).abs() < 1e-15, "have {have} want {want}");
    }
    assert_eq!(net.centers[0], net.centers[1]);
    assert_eq!(net.widths, [5.0; 9]);
}

#[test]
fn bad_networks_name_the_parameter() {
    use supertwist_core::ConfigError;
    let empty: Result<Network<[f64; 0]>, _> = Network::try_grid([], 5.0, 0.4);
    assert_eq!(empty.unwrap_err(), ConfigError::NoNeurons);
    assert_eq!(
        Network::try_grid([0.0; 3], 0.0, 0.4).unwrap_err(),
        ConfigError::NotPositive("widths")
    );
    assert_eq!(
        Network::try_grid([f64::NAN; 3], 1.0, 0.4).unwrap_err(),
        ConfigError::NonFinite("weights")
    );
    let v = vec![0.0; 3];
    assert_eq!(
        Network::try_new(v.clone(), vec![1.0; 2], [v.clone(), v]).unwrap_err(),
        ConfigError::LengthMismatch("widths")
    );
    let net = Network::try_grid([0.0; 3], 1.0, 0.4).unwrap();
    let bad_eta = AdaptiveLaws::paper(0.0, 1.0, 1.0);
    let r = RbfController::try_new(
        10.0,
        Switching::super_twisting(1.0, 1.0).unwrap(),
        NominalModel::double_integrator(1.0).unwrap(),
        bad_eta,
        net,
        1e-3,
    );
    assert_eq!(r.unwrap_err(), ConfigError::NotPositive("eta_w"));
}

#[test]
fn runtime_sized_network_matches_const_generic_one() {
    let w = [
        0.08147, 0.09058, 0.01270, 0.09134, 0.06324, 0.00975, 0.02785, 0.05469, 0.09575,
    ];
    let fixed = Network::try_grid(w, 5.0, 0.4).unwrap();
    let dynamic = Network::try_grid(w.to_vec(), 5.0, 0.4).unwrap();
    let make = |ts| AdaptiveLaws::paper(0.01, 0.001, ts);
    let a = RbfController::try_new(
        10.0,
        Switching::super_twisting(1.0, 110.0).unwrap(),
        NominalModel::flexible_joint(0.0637, 4.5, 9.0).unwrap(),
        make(0.001),
        fixed,
        1e-3,
    )
    .unwrap();
    let b = RbfController::try_new(
        10.0,
        Switching::super_twisting(1.0, 110.0).unwrap(),
        NominalModel::flexible_joint(0.0637, 4.5, 9.0).unwrap(),
        make(0.001),
        dynamic,
        1e-3,
    )
    .unwrap();
    let (mut sa, mut sb) = (a.initial_state(), b.initial_state());
    for k in 0..500 {
        let x = [0.3 * (k as f64 * 0.01).sin(), (k as f64 * 0.02).cos()];
        let (oa, ob) = (
            a.update(&mut sa, &sample_at(x)),
            b.update(&mut sb, &sample_at(x)),
        );
        assert_eq!(oa, ob);
    }
    assert_eq!(sa.net.weights.to_vec(), sb.net.weights);
}

/// The update goes through the neurons in vector-wide chunks and the one to three after them
/// one by one; for every network size it gives bit for bit the numbers of the readable
/// neuron-by-neuron form, `RbfLaw::step_by_neuron`, projections, clamps and silent samples
/// included, in `f64` and in `f32`.
#[test]
fn chunked_update_is_the_neuron_by_neuron_one_for_every_size() {
    let ts = 1e-3;
    let (eta_w, eta_b, eta_c, sigma, width_min, bound) = (0.01, 0.001, 0.002, 0.5, 0.35, 0.45);
    let laws = AdaptiveLaws {
        sigma,
        width_min,
        center_bound: Some(bound),
        ..AdaptiveLaws::paper(eta_w, eta_b, eta_c)
    };
    for n in 1..=13 {
        let weights: Vec<f64> = (0..n).map(|j| 0.1 * ((j as f64) * 1.7).sin()).collect();
        let mut net = Network::try_grid(weights, 0.4, 0.4).unwrap();
        // Widths just above the floor, so that some projections act.
        for (j, b) in net.widths.iter_mut().enumerate() {
            *b = width_min + 1e-4 * (j % 3) as f64;
        }
        let ctrl = RbfController::try_new(
            10.0,
            Switching::first_order(15.0).unwrap(),
            NominalModel::flexible_joint(0.0637, 4.5, 9.0).unwrap(),
            laws,
            net.clone(),
            ts,
        )
        .unwrap();
        chunked_against_by_neuron(&ctrl, net.clone(), n);
        chunked_against_by_neuron(&ctrl.to_f32().unwrap(), net.to_f32().unwrap(), n);
    }
}

fn chunked_against_by_neuron<T: Float>(
    ctrl: &RbfController<Vec<T>>,
    mut net: Network<Vec<T>>,
    n: usize,
) {
    let mut state = ctrl.initial_state();
    let mut v = state.v;
    let (mut projections, mut silent_samples) = (0, 0);
    let bits = |x: T| x.lane(0).to_bits();
    for step in 0..200 {
        let t = step as f64 * 0.01;
        let x = [0.5 * (3.0 * t).sin(), 4.0 * (2.0 * t).cos()];
        let sample = sample_at(x).cast::<T>();
        let out = ctrl.update(&mut state, &sample);
        let [c0, c1] = &mut net.centers;
        let params = [
            &mut net.weights[..],
            &mut net.widths[..],
            &mut c0[..],
            &mut c1[..],
        ];
        let by_neuron = ctrl.law().step_by_neuron(&mut v, params, &sample.input());
        let at = format!(
            "{n} neurons in {}, step {step}",
            core::any::type_name::<T>()
        );
        assert_eq!(
            (bits(out.u), bits(out.f_hat)),
            (bits(by_neuron.u), bits(by_neuron.f_hat)),
            "{at}"
        );
        let p = by_neuron.width_projections.lane(0) as u32;
        let silent = by_neuron.silent.lane(0) == 1.0;
        assert_eq!(out.width_projections, p, "{at}");
        assert_eq!(out.silent, silent, "{at}");
        assert_eq!((bits(state.v), &state.net), (bits(v), &net), "{at}");
        silent_samples += u32::from(silent);
        projections += p;
    }
    assert!(projections > 0, "{n} neurons: the floor never acted");
    assert!(
        (1..200).contains(&silent_samples),
        "{n} neurons: {silent_samples} silent samples"
    );
}

/// The divergence test looks at every parameter, whatever the network's size and wherever
/// the bad value sits (it goes four at a time, the rest one by one); values that add up past
/// the limit, each within it, pass.
#[test]
fn a_network_out_of_bounds_anywhere_is_caught() {
    for n in 1..=13 {
        let net = Network::try_grid(vec![0.1; n], 2.0, 0.4).unwrap();
        assert!(net.is_bounded(1e6), "{n} neurons");
        let large = Network::try_grid(vec![1e6; n], 1e6, 1e6).unwrap();
        assert!(large.is_bounded(1e6), "{n} neurons of 1e6");
        for kind in 0..4 {
            for j in 0..n {
                for bad in [f64::NAN, f64::INFINITY, -2e6] {
                    let mut net = net.clone();
                    let slot = match kind {
                        0 => &mut net.weights[j],
                        1 => &mut net.widths[j],
                        2 => &mut net.centers[0][j],
                        _ => &mut net.centers[1][j],
                    };
                    *slot = bad;
                    assert!(
                        !net.is_bounded(1e6),
                        "{n} neurons, kind {kind}, neuron {j}: {bad}"
                    );
                }
            }
        }
    }
}

/// `update` runs in the processor's best instructions (one `vfmadd` per fused multiply-add
/// on x86-64 with FMA); `update_inline`, compiled here for baseline x86-64, calls the library's
/// correctly rounded `fma`. The two give the same bits, sample after sample.
#[test]
fn dispatched_and_inline_updates_give_the_same_bits() {
    let weights: Vec<f64> = (0..9).map(|j| 0.1 * ((j as f64) * 1.3).cos()).collect();
    let ctrl = RbfController::try_new(
        10.0,
        Switching::super_twisting(1.0, 110.0).unwrap(),
        NominalModel::flexible_joint(0.0637, 4.5, 9.0).unwrap(),
        AdaptiveLaws::paper(0.01, 0.001, 0.002),
        Network::try_grid(weights, 0.5, 0.4).unwrap(),
        1e-3,
    )
    .unwrap();
    let (mut a, mut b) = (ctrl.initial_state(), ctrl.initial_state());
    for k in 0..2000 {
        let t = k as f64 * 1e-3;
        let s = sample_at([0.4 * (5.0 * t).sin(), 3.0 * (4.0 * t).cos()]);
        let (oa, ob) = (ctrl.update(&mut a, &s), ctrl.update_inline(&mut b, &s));
        assert_eq!(oa.u.to_bits(), ob.u.to_bits(), "sample {k}");
        assert_eq!(oa, ob, "sample {k}");
    }
    assert_eq!(a, b);
    assert_ne!(
        a.net,
        ctrl.initial_network().clone(),
        "the network did adapt"
    );
}
