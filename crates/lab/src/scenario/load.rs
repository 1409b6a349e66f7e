//! Reading scenario files: TOML errors as one line with the key path, the line and column,
//! and the nearest valid name; `--set key.path=value` overrides.

use crate::error::LabError;
use crate::scenario::Scenario;

/// Parses a scenario from TOML text; `origin` names the file in errors.
pub fn parse_scenario(text: &str, origin: &str) -> Result<Scenario, LabError> {
    let parse_error = |message: String| LabError::Parse {
        origin: origin.to_string(),
        message,
    };
    let de = toml::Deserializer::parse(text).map_err(|e| parse_error(one_line(&e, text)))?;
    serde_path_to_error::deserialize(de).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner();
        let message = one_line(&inner, text);
        match path.as_str() {
            "" | "." => parse_error(message),
            _ => LabError::Invalid {
                origin: origin.to_string(),
                path,
                message,
            },
        }
    })
}

/// A TOML error as one line: the message, a suggestion for a misspelt name, line and column.
fn one_line(e: &toml::de::Error, text: &str) -> String {
    let message = e.message().trim().replace('\n', " ");
    let mut out = message.clone();
    if let Some(s) = suggestion(&message) {
        out.push_str(&format!(" (did you mean `{s}`?)"));
    }
    if let Some(span) = e.span() {
        let before = &text[..span.start.min(text.len())];
        let line = before.matches('\n').count() + 1;
        let col = before.chars().rev().take_while(|&c| c != '\n').count() + 1;
        out.push_str(&format!(" at line {line}, column {col}"));
    }
    out
}

/// For serde's "unknown field `x`, expected one of `a`, `b`" (or variant), the closest name.
fn suggestion(message: &str) -> Option<String> {
    let unknown = ["unknown field `", "unknown variant `"]
        .iter()
        .find_map(|p| message.strip_prefix(p))?;
    let (given, rest) = unknown.split_once('`')?;
    let expected: Vec<&str> = rest.split('`').skip(1).step_by(2).collect();
    nearest(given, &expected)
}

/// The name of `names` closest to `given` (a prefix, or within a few edits), if any.
pub fn nearest(given: &str, names: &[&str]) -> Option<String> {
    names
        .iter()
        .map(|name| {
            let prefix = name.starts_with(given) || given.starts_with(name);
            (
                if prefix {
                    0
                } else {
                    strsim::damerau_levenshtein(given, name)
                },
                *name,
            )
        })
        .filter(|(d, name)| *d <= 2.max(name.len() / 3))
        .min()
        .map(|(_, name)| name.to_string())
}

/// Applies `key.path=value` overrides to TOML text and returns the new text.
///
/// Paths use dots and indices (`joints[0].controllers[1].lambda2`); missing tables on the way
/// are created, array indices must exist. A value is read as TOML (`90`, `"x"`, `[1, 2]`,
/// `true`), or as a plain string if it is not valid TOML (`kind=rbf-sta`).
pub fn apply_overrides(text: &str, origin: &str, sets: &[String]) -> Result<String, LabError> {
    if sets.is_empty() {
        return Ok(text.to_string());
    }
    let mut doc: toml::Table = text.parse().map_err(|e: toml::de::Error| LabError::Parse {
        origin: origin.to_string(),
        message: one_line(&e, text),
    })?;
    for set in sets {
        let bad = |message: String| LabError::Invalid {
            origin: "--set".into(),
            path: set.escape_debug().to_string(),
            message,
        };
        if set.contains(char::is_control) {
            return Err(bad(
                "holds a line break or another control character: one --set assigns one \
                 key.path=value (give each its own --set)"
                    .into(),
            ));
        }
        let (path, raw) = set
            .split_once('=')
            .ok_or_else(|| bad("expected key.path=value".into()))?;
        let raw = raw.trim();
        let steps = parse_path(path.trim()).map_err(bad)?;
        if raw.is_empty() {
            // `key.path=` with nothing after it takes the key out.
            remove_key(&mut doc, &steps).map_err(bad)?;
            continue;
        }
        let value = parse_value(raw);
        set_value(&mut doc, &steps, value).map_err(bad)?;
    }
    let mut out = toml::to_string(&doc).expect("a TOML table always serializes");
    // Integers above i64::MAX (a seed may be up to 2^64 - 1) are written back as they were.
    while let Some(at) = out.find(&format!("\"{BIG}")) {
        let end = at + 1 + out[at + 1..].find('"').expect("the token is quoted");
        let digits = out[at + 1 + BIG.len()..end].to_string();
        out.replace_range(at..=end, &digits);
    }
    Ok(out)
}

/// `--precision`: the number type every controller of a scenario computes in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PrecisionChoice {
    /// Every controller in `f64` (a `precision` key in the file is dropped).
    F64,
    /// Every controller in `f32`.
    F32,
    /// Each `f64` controller as given and again in `f32`, after the joint's own controllers
    /// and in their order, labelled "… (f32)".
    Both,
}

impl PrecisionChoice {
    /// `f64`, `f32` or `both`.
    pub fn name(self) -> &'static str {
        match self {
            PrecisionChoice::F64 => "f64",
            PrecisionChoice::F32 => "f32",
            PrecisionChoice::Both => "both",
        }
    }
}

/// The scenario `text` with its closed-loop controllers in `choice`'s precision (open-loop
/// signals have no arithmetic and stay as they are).
pub fn apply_precision(
    text: &str,
    origin: &str,
    choice: PrecisionChoice,
) -> Result<String, LabError> {
    let mut doc: toml::Table = text.parse().map_err(|e: toml::de::Error| LabError::Parse {
        origin: origin.to_string(),
        message: one_line(&e, text),
    })?;
    let closed_loop = |c: &toml::Value| c.get("kind").and_then(|k| k.as_str()) != Some("open-loop");
    let single = |c: &toml::Value| c.get("precision").and_then(|p| p.as_str()) == Some("f32");
    let joints = doc.get_mut("joints").and_then(|j| j.as_array_mut());
    for joint in joints.into_iter().flatten() {
        let Some(ctrls) = joint.get_mut("controllers").and_then(|c| c.as_array_mut()) else {
            continue;
        };
        let mut copies = Vec::new();
        for c in ctrls.iter_mut().filter(|c| closed_loop(c)) {
            let was_single = single(c);
            let Some(table) = c.as_table_mut() else {
                continue;
            };
            match choice {
                PrecisionChoice::F64 => {
                    table.remove("precision");
                }
                PrecisionChoice::F32 => {
                    table.insert("precision".into(), "f32".into());
                }
                PrecisionChoice::Both if !was_single => {
                    let mut copy = table.clone();
                    copy.insert("precision".into(), "f32".into());
                    if let Some(label) = copy.get("label").and_then(|l| l.as_str()) {
                        let label = format!("{label} (f32)");
                        copy.insert("label".into(), label.into());
                    }
                    copies.push(toml::Value::Table(copy));
                }
                PrecisionChoice::Both => {}
            }
        }
        ctrls.extend(copies);
    }
    Ok(toml::to_string(&doc).expect("a TOML table always serializes"))
}

/// Stands for an integer `toml::Value` cannot hold (above i64::MAX, up to u64::MAX), which the
/// file format itself allows, until the text is written.
const BIG: &str = "supertwist-u64:";

#[derive(Debug, PartialEq)]
enum Step {
    Key(String),
    Index(usize),
}

/// The deepest key path `--set` takes: far deeper than any scenario key, shallow enough that
/// walking it can never exhaust the stack.
const MAX_PATH_STEPS: usize = 64;

fn parse_path(path: &str) -> Result<Vec<Step>, String> {
    let parts = path.split('.').count() + path.matches('[').count();
    if parts > MAX_PATH_STEPS {
        return Err(format!(
            "the key path has {parts} levels; scenario keys have at most {MAX_PATH_STEPS}"
        ));
    }
    let mut steps = Vec::new();
    for part in path.split('.') {
        let (name, mut rest) = part.split_once('[').map_or((part, ""), |(n, r)| (n, r));
        if name.is_empty() {
            return Err(format!("empty key in '{path}'"));
        }
        steps.push(Step::Key(name.to_string()));
        while !rest.is_empty() {
            let (index, after) = rest
                .split_once(']')
                .ok_or_else(|| format!("unclosed '[' in '{path}'"))?;
            let i = index
                .parse()
                .map_err(|_| format!("'{index}' is not an index in '{path}'"))?;
            steps.push(Step::Index(i));
            rest = after.strip_prefix('[').unwrap_or(after);
            if !after.is_empty() && !after.starts_with('[') {
                return Err(format!("unexpected '{after}' in '{path}'"));
            }
        }
    }
    Ok(steps)
}

fn parse_value(raw: &str) -> toml::Value {
    if raw.parse::<i64>().is_err() && raw.parse::<u64>().is_ok() {
        return toml::Value::String(format!("{BIG}{raw}"));
    }
    match format!("v = {raw}").parse::<toml::Table>() {
        Ok(mut t) => t.remove("v").expect("the key was just written"),
        Err(_) => toml::Value::String(raw.to_string()),
    }
}

/// Takes the key at `steps` out of `doc` (a table's key; an array's entries are kept, since
/// removing one would renumber the others). A key that is not there is an error: a misspelt
/// path never passes for a removal.
fn remove_key(doc: &mut toml::Table, steps: &[Step]) -> Result<(), String> {
    let (last, parents) = steps.split_last().ok_or("empty key path")?;
    let Step::Key(key) = last else {
        return Err("an array's entry cannot be removed, only a table's key".into());
    };
    let missing = || "has no such key to remove".to_string();
    let mut here = doc;
    let mut steps = parents.iter().peekable();
    while let Some(step) = steps.next() {
        let Step::Key(k) = step else {
            return Err(missing());
        };
        let mut value = here.get_mut(k).ok_or_else(missing)?;
        while let Some(Step::Index(n)) = steps.peek() {
            value = value
                .as_array_mut()
                .and_then(|a| a.get_mut(*n))
                .ok_or_else(missing)?;
            steps.next();
        }
        here = value.as_table_mut().ok_or_else(missing)?;
    }
    here.remove(key).map(drop).ok_or_else(missing)
}

fn set_value(doc: &mut toml::Table, steps: &[Step], value: toml::Value) -> Result<(), String> {
    let mut root = toml::Value::Table(std::mem::take(doc));
    let result = set_in(&mut root, steps, value);
    if let toml::Value::Table(t) = root {
        *doc = t;
    }
    result
}

fn set_in(here: &mut toml::Value, steps: &[Step], value: toml::Value) -> Result<(), String> {
    let (step, rest) = steps.split_first().ok_or("empty key path")?;
    let child = match (step, here) {
        (Step::Key(k), toml::Value::Table(t)) => {
            if rest.is_empty() {
                t.insert(k.clone(), value);
                return Ok(());
            }
            t.entry(k.clone()).or_insert_with(|| match rest[0] {
                Step::Index(_) => toml::Value::Array(vec![]),
                Step::Key(_) => toml::Value::Table(toml::Table::new()),
            })
        }
        (Step::Index(n), toml::Value::Array(a)) => {
            let len = a.len();
            let slot = a
                .get_mut(*n)
                .ok_or_else(|| format!("index {n} is out of range (the array has {len})"))?;
            if rest.is_empty() {
                *slot = value;
                return Ok(());
            }
            slot
        }
        (Step::Key(k), other) => {
            return Err(format!(
                "'{k}' is looked up in a {}, not a table",
                other.type_str()
            ));
        }
        (Step::Index(n), other) => {
            return Err(format!(
                "[{n}] is looked up in a {}, not an array",
                other.type_str()
            ));
        }
    };
    set_in(child, rest, value)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `key.path=` with nothing after it takes a key out, also inside arrays of tables; a
    /// key that is not there is refused, naming the path.
    #[test]
    fn an_empty_value_removes_the_key() {
        let text =
            "a = 1\n[r]\nkind = \"square\"\nfrequency_hz = 0.1\n[[j]]\n[[j.c]]\nk = 1\nm = 2\n";
        let out = apply_overrides(
            text,
            "f",
            &[
                "r.frequency_hz=".into(),
                "r.kind=step".into(),
                "j[0].c[0].m=".into(),
            ],
        )
        .unwrap();
        let doc: toml::Table = out.parse().unwrap();
        assert!(doc["r"].get("frequency_hz").is_none());
        assert_eq!(doc["r"]["kind"].as_str(), Some("step"));
        assert!(doc["j"][0]["c"][0].get("m").is_none() && doc["j"][0]["c"][0].get("k").is_some());
        for bad in ["r.frequncy_hz=", "j[3].c[0].m=", "a.b="] {
            let e = apply_overrides(text, "f", &[bad.into()])
                .unwrap_err()
                .to_string();
            assert!(e.contains("has no such key to remove"), "{bad}: {e}");
        }
    }

    #[test]
    fn integers_up_to_u64_max_pass_through() {
        let out =
            apply_overrides("seed = 0\n", "t", &["seed=18446744073709551615".into()]).unwrap();
        assert_eq!(out.trim(), "seed = 18446744073709551615");
        let out = apply_overrides("seed = 0\n", "t", &["seed=9223372036854775807".into()]).unwrap();
        assert_eq!(out.trim(), "seed = 9223372036854775807");
    }

    #[test]
    fn overrides_reach_nested_keys() {
        let text = "a = 1\n[[j]]\n[j.c]\nx = 2\n[[j.d]]\ny = 3\n";
        let out = apply_overrides(
            text,
            "t",
            &[
                "j[0].d[0].y=90".into(),
                "j[0].c.z=rbf-sta".into(),
                "b.c=[1, 2]".into(),
            ],
        )
        .unwrap();
        let t: toml::Table = out.parse().unwrap();
        assert_eq!(t["j"][0]["d"][0]["y"].as_integer(), Some(90));
        assert_eq!(t["j"][0]["c"]["z"].as_str(), Some("rbf-sta"));
        assert_eq!(t["b"]["c"].as_array().unwrap().len(), 2);
        let e = apply_overrides(text, "t", &["j[3].x=1".into()])
            .unwrap_err()
            .to_string();
        assert!(e.contains("out of range"), "{e}");
        let e = apply_overrides(text, "t", &["a.b=1".into()])
            .unwrap_err()
            .to_string();
        assert!(e.contains("not a table"), "{e}");
        assert!(apply_overrides(text, "t", &["novalue".into()]).is_err());
    }

    #[test]
    fn suggestions_find_the_nearest_name() {
        assert_eq!(
            suggestion("unknown field `lamda2`, expected one of `kind`, `lambda1`, `lambda2`"),
            Some("lambda2".into())
        );
        assert_eq!(
            suggestion(
                "unknown variant `rbf-st`, expected one of `sta`, `smc`, `rbf-sta`, `rbf-smc`"
            ),
            Some("rbf-sta".into())
        );
        assert_eq!(suggestion("unknown field `zzzzzz`, expected `kind`"), None);
        assert_eq!(
            suggestion("unknown variant `flexible`, expected `flexible-joint` or `second-order`"),
            Some("flexible-joint".into())
        );
    }
}
