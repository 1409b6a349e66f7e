//! `modelDescription.xml` of an FMU, FMI 2.0 or 3.0 (co-simulation).

use super::{Causality, Description, Variability, Variable};
use std::fmt::Write;

/// The FMI standard an FMU follows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Fmi {
    /// FMI 2.0.
    V2,
    /// FMI 3.0.
    V3,
}

impl Fmi {
    /// Both.
    pub const ALL: [Fmi; 2] = [Fmi::V2, Fmi::V3];

    /// `fmi2` or `fmi3`: the folder an export puts its FMUs in.
    pub fn folder(self) -> &'static str {
        match self {
            Fmi::V2 => "fmi2",
            Fmi::V3 => "fmi3",
        }
    }

    /// Where the standard puts this platform's binary inside an FMU, if it names one for it.
    pub fn platform_folder(self) -> Option<&'static str> {
        let (os, arch) = (std::env::consts::OS, std::env::consts::ARCH);
        match self {
            Fmi::V2 => match (os, arch) {
                ("linux", "x86_64") => Some("linux64"),
                ("linux", "x86") => Some("linux32"),
                ("windows", "x86_64") => Some("win64"),
                ("windows", "x86") => Some("win32"),
                ("macos", _) => Some("darwin64"),
                _ => None,
            },
            Fmi::V3 => match (os, arch) {
                ("linux", "x86_64") => Some("x86_64-linux"),
                ("linux", "aarch64") => Some("aarch64-linux"),
                ("linux", "x86") => Some("x86-linux"),
                ("windows", "x86_64") => Some("x86_64-windows"),
                ("windows", "x86") => Some("x86-windows"),
                ("macos", "x86_64") => Some("x86_64-darwin"),
                ("macos", "aarch64") => Some("aarch64-darwin"),
                _ => None,
            },
        }
    }
}

/// The units the FMUs use, with their SI base units (exponents of kg, m, s, rad).
pub const UNITS: [(&str, [i32; 4]); 11] = [
    ("s", [0, 0, 1, 0]),
    ("1/s", [0, 0, -1, 0]),
    ("rad", [0, 0, 0, 1]),
    ("rad/s", [0, 0, -1, 1]),
    ("rad/s2", [0, 0, -2, 1]),
    ("N.m", [1, 2, -2, 0]),
    ("kg", [1, 0, 0, 0]),
    ("kg.m2", [1, 2, 0, 0]),
    ("N.m.s/rad", [1, 2, -1, -1]),
    ("N.m/rad", [1, 2, -2, -1]),
    ("N.s/m", [1, 0, -1, 0]),
];

/// The FMU's log categories: name and what it logs.
pub const LOG_CATEGORIES: [(&str, &str); 2] = [
    (
        "logStatusError",
        "why a call failed: a value refused, a step that cannot be taken, a run that diverged",
    ),
    ("logEvents", "initialization, resets and saved states"),
];

/// `s` with XML's five special characters escaped.
pub fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c => out.push(c),
        }
    }
    out
}

/// A number as XML's `xs:double` reads it back exactly.
fn number(x: f64) -> String {
    format!("{x:?}")
}

fn causality(v: &Variable) -> &'static str {
    match v.causality {
        Causality::Parameter => "parameter",
        Causality::Input => "input",
        Causality::Output => "output",
    }
}

fn variability(v: &Variable) -> &'static str {
    match v.variability {
        Variability::Fixed => "fixed",
        Variability::Tunable => "tunable",
        Variability::Discrete => "discrete",
        Variability::Continuous => "continuous",
    }
}

/// The `modelDescription.xml` of `d` for `fmi`, `token` its GUID or instantiation token,
/// `model_identifier` its binary's name.
pub fn model_description(d: &Description, token: &str, model_identifier: &str, fmi: Fmi) -> String {
    let mut x = String::new();
    let version = match fmi {
        Fmi::V2 => "2.0",
        Fmi::V3 => "3.0",
    };
    let token_attr = match fmi {
        Fmi::V2 => "guid",
        Fmi::V3 => "instantiationToken",
    };
    let _ = writeln!(x, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    let _ = writeln!(
        x,
        r#"<fmiModelDescription fmiVersion="{version}" modelName="{}" {token_attr}="{token}" description="{}" generationTool="supertwist {}" variableNamingConvention="structured"{}>"#,
        escape(&d.model_name),
        escape(&d.description),
        env!("CARGO_PKG_VERSION"),
        if fmi == Fmi::V2 {
            r#" numberOfEventIndicators="0""#
        } else {
            ""
        }
    );
    // A controller takes one sample per step; a plant or a loop any whole number.
    let variable_step = !d.variables.iter().any(|v| v.depends_on_inputs);
    match fmi {
        Fmi::V2 => {
            let _ = writeln!(
                x,
                r#"  <CoSimulation modelIdentifier="{model_identifier}" canHandleVariableCommunicationStepSize="{variable_step}" canGetAndSetFMUstate="true" canSerializeFMUstate="false" canNotUseMemoryManagementFunctions="true" canBeInstantiatedOnlyOncePerProcess="false"/>"#
            );
        }
        Fmi::V3 => {
            let _ = writeln!(
                x,
                r#"  <CoSimulation modelIdentifier="{model_identifier}" canHandleVariableCommunicationStepSize="{variable_step}" fixedInternalStepSize="{}" canGetAndSetFMUState="true" canSerializeFMUState="false" canBeInstantiatedOnlyOncePerProcess="false" hasEventMode="false"/>"#,
                number(d.ts)
            );
        }
    }
    let used: Vec<&str> = UNITS
        .iter()
        .map(|u| u.0)
        .filter(|u| d.variables.iter().any(|v| v.unit == Some(*u)) || *u == "s")
        .collect();
    let _ = writeln!(x, "  <UnitDefinitions>");
    for (name, exps) in UNITS.iter().filter(|u| used.contains(&u.0)) {
        let mut base = String::new();
        for (e, sym) in exps.iter().zip(["kg", "m", "s", "rad"]) {
            if *e != 0 {
                let _ = write!(base, r#" {sym}="{e}""#);
            }
        }
        let _ = writeln!(
            x,
            r#"    <Unit name="{}"><BaseUnit{base}/></Unit>"#,
            escape(name)
        );
    }
    let _ = writeln!(x, "  </UnitDefinitions>");
    let _ = writeln!(x, "  <LogCategories>");
    for (name, what) in LOG_CATEGORIES {
        let _ = writeln!(
            x,
            r#"    <Category name="{name}" description="{}"/>"#,
            escape(what)
        );
    }
    let _ = writeln!(x, "  </LogCategories>");
    let _ = writeln!(
        x,
        r#"  <DefaultExperiment startTime="0.0" stopTime="{}" stepSize="{}"/>"#,
        number((d.samples - 1) as f64 * d.ts),
        number(d.ts)
    );
    let _ = writeln!(x, "  <ModelVariables>");
    if fmi == Fmi::V3 {
        let _ = writeln!(
            x,
            r#"    <Float64 name="time" valueReference="0" causality="independent" variability="continuous" unit="s" description="simulation time"/>"#
        );
    }
    for v in &d.variables {
        let unit = v
            .unit
            .map(|u| format!(r#" unit="{}""#, escape(u)))
            .unwrap_or_default();
        let start = v
            .start
            .map(|s| format!(r#" start="{}""#, number(s)))
            .unwrap_or_default();
        let head = format!(
            r#"name="{}" valueReference="{}" causality="{}" variability="{}" description="{}""#,
            escape(&v.name),
            v.vr,
            causality(v),
            variability(v),
            escape(&v.description)
        );
        match fmi {
            Fmi::V2 => {
                let _ = writeln!(
                    x,
                    "    <ScalarVariable {head}><Real{start}{unit}/></ScalarVariable>"
                );
            }
            Fmi::V3 => {
                let _ = writeln!(x, "    <Float64 {head}{start}{unit}/>");
            }
        }
    }
    let _ = writeln!(x, "  </ModelVariables>");
    let _ = writeln!(x, "  <ModelStructure>");
    // FMI 2 names variables by their index in ModelVariables (from 1), FMI 3 by value
    // reference; here both are the same numbers.
    let inputs: Vec<String> = d
        .variables
        .iter()
        .filter(|v| v.causality == Causality::Input)
        .map(|v| v.vr.to_string())
        .collect();
    let outputs: Vec<&Variable> = d
        .variables
        .iter()
        .filter(|v| v.causality == Causality::Output)
        .collect();
    let deps = |v: &Variable| {
        if v.depends_on_inputs {
            inputs.join(" ")
        } else {
            String::new()
        }
    };
    match fmi {
        Fmi::V2 => {
            let _ = writeln!(x, "    <Outputs>");
            for v in &outputs {
                let _ = writeln!(
                    x,
                    r#"      <Unknown index="{}" dependencies="{}"/>"#,
                    v.vr,
                    deps(v)
                );
            }
            let _ = writeln!(x, "    </Outputs>");
            let _ = writeln!(x, "    <InitialUnknowns>");
            for v in &outputs {
                let _ = writeln!(x, r#"      <Unknown index="{}"/>"#, v.vr);
            }
            let _ = writeln!(x, "    </InitialUnknowns>");
        }
        Fmi::V3 => {
            for v in &outputs {
                let _ = writeln!(
                    x,
                    r#"    <Output valueReference="{}" dependencies="{}"/>"#,
                    v.vr,
                    deps(v)
                );
            }
            for v in &outputs {
                let _ = writeln!(x, r#"    <InitialUnknown valueReference="{}"/>"#, v.vr);
            }
        }
    }
    let _ = writeln!(x, "  </ModelStructure>");
    let _ = writeln!(x, "</fmiModelDescription>");
    x
}
