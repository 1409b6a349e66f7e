//! The loader never panics: random edits of valid scenario files, and random values at random
//! key paths, are either accepted or refused with an error.

use proptest::prelude::*;
use supertwist_lab::{BUILTINS, apply_overrides, build, parse_scenario};

const TOKENS: &[&str] = &[
    "=",
    "[",
    "]",
    "[[",
    "]]",
    "\"",
    "\n",
    ".",
    ",",
    "nan",
    "inf",
    "-inf",
    "-1",
    "0",
    "1e400",
    "1e-400",
    "-0.0",
    "18446744073709551616",
    "true",
    "kind",
    "rbf",
    "\"sta\"",
    "{",
    "}",
    "[joints.plant]",
    "[[joints.controllers]]",
    "neurons = 100000",
    "weights = []",
];

const VALUES: &[&str] = &[
    "0",
    "-1",
    "1e308",
    "-1e308",
    "nan",
    "inf",
    "1e-320",
    "\"x\"",
    "[]",
    "[1, 2]",
    "true",
    "{ random = 0.1 }",
    "4294967296",
    "4294967295",
    "-4294967296",
    "[[1.0], [2.0]]",
];

const PATHS: &[&str] = &[
    "ts",
    "duration",
    "seed",
    "integrator.substeps",
    "integrator.kind",
    "reference.kind",
    "reference.frequency_hz",
    "joints[0].plant.kind",
    "joints[0].plant.stiffness",
    "joints[1].plant.motor_inertia",
    "joints[0].variation.link_inertia",
    "joints[0].disturbance.kind",
    "joints[0].disturbance.amplitudes",
    "joints[0].sensor.kind",
    "joints[0].sensor.counts_per_rev",
    "joints[0].sensor.velocity.kind",
    "joints[0].controllers[0].kind",
    "joints[0].controllers[0].lambda1",
    "joints[0].controllers[1].rbf.neurons",
    "joints[0].controllers[1].rbf.weights",
    "joints[0].controllers[1].rbf.centers",
    "joints[0].controllers[1].rbf.widths",
    "joints[1].controllers[2].rbf.width_min",
    "joints[1].controllers[2].rbf.center_bound",
    "joints[0].torque_limit",
    "joints[0].delay_samples",
    "joints[0].controllers[0].input.kind",
];

#[derive(Debug, Clone)]
enum Edit {
    Delete(usize, usize),
    Insert(usize, usize),
}

fn edits() -> impl Strategy<Value = Vec<Edit>> {
    prop::collection::vec(
        prop_oneof![
            (any::<usize>(), 1usize..20).prop_map(|(a, n)| Edit::Delete(a, n)),
            (any::<usize>(), 0..TOKENS.len()).prop_map(|(a, t)| Edit::Insert(a, t)),
        ],
        1..6,
    )
}

fn apply(text: &str, edits: &[Edit]) -> String {
    let mut s: Vec<char> = text.chars().collect();
    for e in edits {
        match *e {
            Edit::Delete(at, n) => {
                let at = at % s.len().max(1);
                let end = (at + n).min(s.len());
                s.drain(at..end);
            }
            Edit::Insert(at, t) => {
                let at = at % (s.len() + 1);
                for (i, c) in TOKENS[t].chars().enumerate() {
                    s.insert(at + i, c);
                }
            }
        }
    }
    s.into_iter().collect()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, ..ProptestConfig::default() })]

    #[test]
    fn random_edits_never_panic(which in 0..BUILTINS.len(), edits in edits()) {
        let text = apply(BUILTINS[which].toml, &edits);
        if let Ok(s) = parse_scenario(&text, "mutated.toml") {
            let _ = build(&s, "mutated.toml", 0, &[]);
        }
    }

    #[test]
    fn random_values_at_key_paths_never_panic(
        which in 0..2usize,
        sets in prop::collection::vec((0..PATHS.len(), 0..VALUES.len()), 1..4),
    ) {
        let sets: Vec<String> = sets.iter().map(|&(p, v)| format!("{}={}", PATHS[p], VALUES[v])).collect();
        if let Ok(text) = apply_overrides(BUILTINS[which].toml, "x.toml", &sets)
            && let Ok(s) = parse_scenario(&text, "x.toml")
            && let Ok(jobs) = build(&s, "x.toml", 0, &[])
        {
            // What builds must be runnable: every value has been checked.
            for j in &jobs {
                j.setup().validate_with(j.law()).unwrap();
            }
        }
    }
}
