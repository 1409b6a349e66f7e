//! The scenarios that ship with supertwist: the files under `scenarios/`, compiled in.

use super::Scenario;
use super::load::parse_scenario;

/// A scenario that ships with supertwist.
#[derive(Clone, Copy, Debug)]
pub struct Builtin {
    /// Its name (`supertwist paper --scenario NAME`).
    pub name: &'static str,
    /// The TOML text, as in `scenarios/NAME.toml`.
    pub toml: &'static str,
}

/// The built-in scenarios: the files under `scenarios/`, compiled in. `paper` and `nominal`
/// are docs/spec.md §6's; the others are examples to learn from.
pub const BUILTINS: [Builtin; 14] = [
    Builtin {
        name: "paper",
        toml: include_str!("../../../../scenarios/paper.toml"),
    },
    Builtin {
        name: "nominal",
        toml: include_str!("../../../../scenarios/nominal.toml"),
    },
    Builtin {
        name: "double-integrator",
        toml: include_str!("../../../../scenarios/double-integrator.toml"),
    },
    Builtin {
        name: "model-free-sta",
        toml: include_str!("../../../../scenarios/model-free-sta.toml"),
    },
    Builtin {
        name: "encoder-levant",
        toml: include_str!("../../../../scenarios/encoder-levant.toml"),
    },
    Builtin {
        name: "torque-limited",
        toml: include_str!("../../../../scenarios/torque-limited.toml"),
    },
    Builtin {
        name: "paper-printed-plant",
        toml: include_str!("../../../../scenarios/paper-printed-plant.toml"),
    },
    Builtin {
        name: "open-loop-chirp",
        toml: include_str!("../../../../scenarios/open-loop-chirp.toml"),
    },
    Builtin {
        name: "paper-robustness",
        toml: include_str!("../../../../scenarios/paper-robustness.toml"),
    },
    Builtin {
        name: "paper-fair",
        toml: include_str!("../../../../scenarios/paper-fair.toml"),
    },
    Builtin {
        name: "open-loop-csv",
        toml: include_str!("../../../../scenarios/open-loop-csv.toml"),
    },
    Builtin {
        name: "paper-coupled",
        toml: include_str!("../../../../scenarios/paper-coupled.toml"),
    },
    Builtin {
        name: "paper-coupled-robustness",
        toml: include_str!("../../../../scenarios/paper-coupled-robustness.toml"),
    },
    Builtin {
        name: "three-inertia-chain",
        toml: include_str!("../../../../scenarios/three-inertia-chain.toml"),
    },
];

/// A built-in scenario by name.
pub fn builtin(name: &str) -> Option<Scenario> {
    BUILTINS.iter().find(|b| b.name == name).map(|b| {
        parse_scenario(b.toml, &format!("scenarios/{name}.toml")).expect("built-in scenarios parse")
    })
}
