//! Lesson parameters: their specs (what the GUI draws, the CLI parses, the CSV names)
//! and validated values.

use std::collections::BTreeMap;
use std::fmt;

use serde::Serialize;

use crate::math::IdEnum;

/// What kind of value a parameter takes, with its range and default.
#[derive(Debug, Clone, PartialEq)]
pub enum ParamKind {
    /// A real number in `[min, max]`; `log` asks for a logarithmic slider.
    Float {
        /// Smallest allowed value.
        min: f64,
        /// Largest allowed value.
        max: f64,
        /// The default.
        default: f64,
        /// Whether a slider should be logarithmic.
        log: bool,
    },
    /// A whole number in `[min, max]`.
    Int {
        /// Smallest allowed value.
        min: i64,
        /// Largest allowed value.
        max: i64,
        /// The default.
        default: i64,
    },
    /// One of a fixed set of words: the ids of an [`IdEnum`].
    Choice {
        /// The allowed words, from the enum they name ([`Choices::of`]).
        options: Choices,
        /// The default (one of `options`).
        default: &'static str,
    },
    /// On or off.
    Bool {
        /// The default.
        default: bool,
    },
    /// A line of text: a mesh (`builtin:NAME` or an OBJ path) or a file. The lesson
    /// reads it when it runs and reports a bad one as its error; here it is only
    /// checked to be one line of at most `MAX_TEXT_LEN` (4,096) characters.
    Text {
        /// The default (may be empty: "none").
        default: &'static str,
        /// What it takes, for messages (`builtin:NAME or an OBJ path`).
        hint: &'static str,
    },
}

/// The options of a choice parameter. The only constructor is [`Choices::of`], so every
/// list of choices is an enum's own [`IdEnum::NAMES`], in its order: never a list typed
/// by hand beside the enum (which drifts from it).
#[derive(Debug, Clone, Copy)]
pub struct Choices {
    ids: &'static [&'static str],
    source: &'static str,
    parses: fn(&str) -> bool,
}

impl Choices {
    /// The ids of enum `E`.
    pub const fn of<E: IdEnum>() -> Self {
        Self {
            ids: E::NAMES,
            source: E::NAME,
            parses: parses_as::<E>,
        }
    }

    /// The ids, in the enum's order.
    pub fn ids(&self) -> &'static [&'static str] {
        self.ids
    }

    /// The enum they come from (`ProxyKind`).
    pub fn source(&self) -> &'static str {
        self.source
    }

    /// Whether `id` is one of them.
    pub fn contains(&self, id: &str) -> bool {
        self.ids.contains(&id)
    }

    /// Whether the enum itself parses `id` (true for every id of a list built by
    /// [`Choices::of`]; a test checks it over every lesson).
    pub fn enum_parses(&self, id: &str) -> bool {
        (self.parses)(id)
    }
}

impl PartialEq for Choices {
    fn eq(&self, other: &Self) -> bool {
        self.ids == other.ids && self.source == other.source
    }
}

fn parses_as<E: IdEnum>(id: &str) -> bool {
    E::parse_id(id).is_some()
}

/// The longest text parameter accepted (a path).
pub const MAX_TEXT_LEN: usize = 4096;

/// One parameter of a lesson.
#[derive(Debug, Clone, PartialEq)]
pub struct ParamSpec {
    /// Identifier: `--set ID=VALUE`, CSV column, JSON key (`lambda`).
    pub id: &'static str,
    /// Label for the GUI (`λ`).
    pub label: &'static str,
    /// Unit, or "" for a pure number.
    pub unit: &'static str,
    /// Kind, range and default.
    pub kind: ParamKind,
    /// One line of help.
    pub help: &'static str,
    /// Whether the parameter only changes how the last result is shown (the colouring,
    /// an extra view): a change re-draws from the run's state at once, without the
    /// debounce and without recomputing what the other parameters determine.
    pub display_only: bool,
}

impl ParamSpec {
    /// The default value.
    pub fn default_value(&self) -> Value {
        match &self.kind {
            ParamKind::Float { default, .. } => Value::Float(*default),
            ParamKind::Int { default, .. } => Value::Int(*default),
            ParamKind::Choice { default, .. } => Value::Choice((*default).to_owned()),
            ParamKind::Bool { default } => Value::Bool(*default),
            ParamKind::Text { default, .. } => Value::Text((*default).to_owned()),
        }
    }

    /// What values are allowed, in words (`a number from 0.0001 to 1`).
    pub fn allowed(&self) -> String {
        match &self.kind {
            ParamKind::Float { min, max, .. } => format!("a number from {min} to {max}"),
            ParamKind::Int { min, max, .. } => format!("a whole number from {min} to {max}"),
            ParamKind::Choice { options, .. } => format!("one of {}", options.ids().join(", ")),
            ParamKind::Bool { .. } => "true or false".to_owned(),
            ParamKind::Text { hint, .. } => {
                format!("{hint} (one line, at most {MAX_TEXT_LEN} characters)")
            }
        }
    }

    /// Parses and validates a value given as text.
    pub fn parse(&self, text: &str) -> Result<Value, ParamError> {
        let bad = || ParamError::Invalid {
            id: self.id.to_owned(),
            value: text.to_owned(),
            allowed: self.allowed(),
        };
        let text = text.trim();
        let value = match &self.kind {
            ParamKind::Float { .. } => Value::Float(text.parse::<f64>().map_err(|_| bad())?),
            ParamKind::Int { .. } => Value::Int(parse_whole(text).ok_or_else(bad)?),
            ParamKind::Choice { .. } => Value::Choice(text.to_owned()),
            ParamKind::Text { .. } => Value::Text(text.to_owned()),
            ParamKind::Bool { .. } => Value::Bool(match text {
                "true" | "1" | "yes" | "on" => true,
                "false" | "0" | "no" | "off" => false,
                _ => return Err(bad()),
            }),
        };
        self.validate(&value).map(|()| value).map_err(|_| bad())
    }

    /// Checks that a value has the right kind and lies in range (finite for floats).
    pub fn validate(&self, value: &Value) -> Result<(), ParamError> {
        let ok = match (&self.kind, value) {
            (ParamKind::Float { min, max, .. }, Value::Float(v)) => {
                v.is_finite() && (*min..=*max).contains(v)
            }
            (ParamKind::Int { min, max, .. }, Value::Int(v)) => (*min..=*max).contains(v),
            (ParamKind::Choice { options, .. }, Value::Choice(v)) => options.contains(v.as_str()),
            (ParamKind::Bool { .. }, Value::Bool(_)) => true,
            (ParamKind::Text { .. }, Value::Text(t)) => {
                t.chars().count() <= MAX_TEXT_LEN && !t.chars().any(char::is_control)
            }
            _ => false,
        };
        if ok {
            Ok(())
        } else {
            Err(ParamError::Invalid {
                id: self.id.to_owned(),
                value: value.to_string(),
                allowed: self.allowed(),
            })
        }
    }
}

/// Whole numbers may be written `100`, `1e3` or `1000.0`, but not `2.5`.
fn parse_whole(text: &str) -> Option<i64> {
    if let Ok(v) = text.parse::<i64>() {
        return Some(v);
    }
    let f = text.parse::<f64>().ok()?;
    (f.is_finite() && f.fract() == 0.0 && f.abs() < 9.0e15).then_some(f as i64)
}

/// A parameter value.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum Value {
    /// A real number.
    Float(f64),
    /// A whole number.
    Int(i64),
    /// A choice.
    Choice(String),
    /// A flag.
    Bool(bool),
    /// A line of text.
    Text(String),
}

impl fmt::Display for Value {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Float(v) => write!(f, "{v}"),
            Self::Int(v) => write!(f, "{v}"),
            Self::Choice(v) => write!(f, "{v}"),
            Self::Bool(v) => write!(f, "{v}"),
            Self::Text(v) => write!(f, "{v}"),
        }
    }
}

/// A bad parameter: which one, what was given, and what is allowed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParamError {
    /// No parameter of that name.
    #[error("unknown parameter `{id}` for lesson {lesson}; its parameters are: {known}")]
    Unknown {
        /// The lesson.
        lesson: String,
        /// What was asked.
        id: String,
        /// The parameters there are.
        known: String,
    },
    /// A value of the wrong kind or out of range.
    #[error("parameter `{id}`: `{value}` is not allowed; expected {allowed}")]
    Invalid {
        /// The parameter.
        id: String,
        /// What was given.
        value: String,
        /// What is allowed.
        allowed: String,
    },
    /// A lesson read a parameter that its spec does not declare, or as another kind
    /// (a bug in the lesson; a test runs every lesson's settings).
    #[error(
        "parameter `{id}` was read as {wanted}, but the lesson declares no {wanted} parameter of that name (a bug in the lesson: please report it)"
    )]
    Undeclared {
        /// The id read.
        id: String,
        /// The kind it was read as (`a number`).
        wanted: &'static str,
    },
    /// `KEY=VALUE` was malformed.
    #[error("`{0}` is not KEY=VALUE (for example lambda=0.33)")]
    Syntax(String),
}

/// A full, validated set of parameter values for one lesson, in spec order.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(transparent)]
pub struct Params {
    values: BTreeMap<&'static str, Value>,
    #[serde(skip)]
    order: Vec<&'static str>,
}

impl Params {
    /// Every parameter at its default.
    pub fn defaults(specs: &[ParamSpec]) -> Self {
        Self {
            values: specs.iter().map(|s| (s.id, s.default_value())).collect(),
            order: specs.iter().map(|s| s.id).collect(),
        }
    }

    /// Sets `id` from text, validated against `specs` (`lesson` names the lesson in
    /// errors).
    pub fn set_text(
        &mut self,
        lesson: &str,
        specs: &[ParamSpec],
        id: &str,
        text: &str,
    ) -> Result<(), ParamError> {
        let spec = find_spec(lesson, specs, id)?;
        let value = spec.parse(text)?;
        self.values.insert(spec.id, value);
        Ok(())
    }

    /// Sets `id` to a value, validated against `specs`.
    pub fn set(
        &mut self,
        lesson: &str,
        specs: &[ParamSpec],
        id: &str,
        value: Value,
    ) -> Result<(), ParamError> {
        let spec = find_spec(lesson, specs, id)?;
        // Accept a whole-valued float for an integer parameter (sweeps, presets).
        let value = match (&spec.kind, value) {
            (ParamKind::Int { .. }, Value::Float(f)) if f.fract() == 0.0 && f.abs() < 9.0e15 => {
                Value::Int(f as i64)
            }
            (ParamKind::Float { .. }, Value::Int(i)) => Value::Float(i as f64),
            (_, v) => v,
        };
        spec.validate(&value)?;
        self.values.insert(spec.id, value);
        Ok(())
    }

    /// Applies `KEY=VALUE` text.
    pub fn set_pair(
        &mut self,
        lesson: &str,
        specs: &[ParamSpec],
        pair: &str,
    ) -> Result<(), ParamError> {
        let (id, text) = pair
            .split_once('=')
            .ok_or_else(|| ParamError::Syntax(pair.to_owned()))?;
        self.set_text(lesson, specs, id.trim(), text)
    }

    /// The value of `id`.
    pub fn get(&self, id: &str) -> Option<&Value> {
        self.values.get(id)
    }

    /// The value of `id`, when it is declared and of the kind `wanted` names.
    fn read<'a, T>(
        &'a self,
        id: &str,
        wanted: &'static str,
        pick: impl FnOnce(&'a Value) -> Option<T>,
    ) -> Result<T, ParamError> {
        self.values
            .get(id)
            .and_then(pick)
            .ok_or_else(|| ParamError::Undeclared {
                id: id.to_owned(),
                wanted,
            })
    }

    /// A float parameter (also reads an int parameter).
    pub fn float(&self, id: &str) -> Result<f64, ParamError> {
        self.read(id, "a number", |v| match v {
            Value::Float(x) => Some(*x),
            Value::Int(x) => Some(*x as f64),
            _ => None,
        })
    }

    /// An integer parameter.
    pub fn int(&self, id: &str) -> Result<i64, ParamError> {
        self.read(id, "a whole number", |v| match v {
            Value::Int(x) => Some(*x),
            _ => None,
        })
    }

    /// An integer parameter that counts things (its spec's range starts at 0 or
    /// above): as a `usize`.
    pub fn count(&self, id: &str) -> Result<usize, ParamError> {
        self.read(id, "a count", |v| match v {
            Value::Int(x) => usize::try_from(*x).ok(),
            _ => None,
        })
    }

    /// A choice parameter's id as text.
    pub fn choice_id(&self, id: &str) -> Result<&str, ParamError> {
        self.read(id, "a choice", |v| match v {
            Value::Choice(x) => Some(x.as_str()),
            _ => None,
        })
    }

    /// A choice parameter as the enum its options come from. A value that the enum
    /// refuses means the option list and the enum drifted apart, which
    /// [`Choices::of`] rules out: an error all the same, never a silent fallback.
    pub fn choice<E: IdEnum>(&self, id: &str) -> Result<E, ParamError> {
        let value = self.choice_id(id)?;
        E::parse_id(value).ok_or_else(|| ParamError::Invalid {
            id: id.to_owned(),
            value: value.to_owned(),
            allowed: format!("one of {}", E::NAMES.join(", ")),
        })
    }

    /// A text parameter (trimmed; empty when unset).
    pub fn text(&self, id: &str) -> Result<&str, ParamError> {
        self.read(id, "text", |v| match v {
            Value::Text(x) => Some(x.trim()),
            _ => None,
        })
    }

    /// A flag.
    pub fn flag(&self, id: &str) -> Result<bool, ParamError> {
        self.read(id, "a flag", |v| match v {
            Value::Bool(x) => Some(*x),
            _ => None,
        })
    }

    /// `(id, value)` in the lesson's spec order.
    pub fn iter(&self) -> impl Iterator<Item = (&'static str, &Value)> {
        self.order
            .iter()
            .filter_map(|id| self.values.get(id).map(|v| (*id, v)))
    }
}

fn find_spec<'a>(
    lesson: &str,
    specs: &'a [ParamSpec],
    id: &str,
) -> Result<&'a ParamSpec, ParamError> {
    specs
        .iter()
        .find(|s| s.id == id)
        .ok_or_else(|| ParamError::Unknown {
            lesson: lesson.to_owned(),
            id: id.to_owned(),
            known: specs
                .iter()
                .map(|s| format!("{} ({})", s.id, s.allowed()))
                .collect::<Vec<_>>()
                .join("; "),
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    const SPECS: &[ParamSpec] = &[
        ParamSpec {
            id: "lambda",
            label: "λ",
            unit: "",
            kind: ParamKind::Float {
                min: 0.0001,
                max: 1.0,
                default: 0.5,
                log: false,
            },
            help: "",
            display_only: false,
        },
        ParamSpec {
            id: "iterations",
            label: "iterations",
            unit: "",
            kind: ParamKind::Int {
                min: 0,
                max: 100,
                default: 10,
            },
            help: "",
            display_only: false,
        },
        ParamSpec {
            id: "weights",
            label: "weights",
            unit: "",
            kind: ParamKind::Choice {
                options: Choices::of::<crate::geometry::Weights>(),
                default: "uniform",
            },
            help: "",
            display_only: false,
        },
    ];

    #[test]
    fn parses_and_validates() {
        let mut p = Params::defaults(SPECS);
        p.set_pair("a2", SPECS, "lambda=0.3").unwrap();
        p.set_pair("a2", SPECS, "iterations=1e2").unwrap();
        assert_eq!(p.float("lambda"), Ok(0.3));
        assert_eq!(p.int("iterations"), Ok(100));
        let e = p.set_pair("a2", SPECS, "lambda=2").unwrap_err().to_string();
        assert!(e.contains("lambda") && e.contains("0.0001 to 1"), "{e}");
        let e = p
            .set_pair("a2", SPECS, "lambda=abc")
            .unwrap_err()
            .to_string();
        assert!(e.contains("`abc`"), "{e}");
        let e = p
            .set_pair("a2", SPECS, "lambda=nan")
            .unwrap_err()
            .to_string();
        assert!(e.contains("lambda"), "{e}");
        assert!(p.set_pair("a2", SPECS, "iterations=2.5").is_err());
        let e = p.set_pair("a2", SPECS, "mu=1").unwrap_err().to_string();
        assert!(
            e.contains("unknown parameter `mu`") && e.contains("lambda"),
            "{e}"
        );
        assert!(p.set_pair("a2", SPECS, "weights=cotangent").is_ok());
        assert!(p.set_pair("a2", SPECS, "weights=foo").is_err());
        assert!(matches!(
            p.set_pair("a2", SPECS, "lambda"),
            Err(ParamError::Syntax(_))
        ));
        let order: Vec<_> = p.iter().map(|(k, _)| k).collect();
        assert_eq!(order, ["lambda", "iterations", "weights"]);
        assert_eq!(
            p.choice::<crate::geometry::Weights>("weights"),
            Ok(crate::geometry::Weights::Cotangent)
        );
    }

    #[test]
    fn reading_an_undeclared_parameter_is_an_error() {
        let p = Params::defaults(SPECS);
        // Never NaN, 0, "" or false: an error that names the id.
        for e in [
            p.float("mu").unwrap_err(),
            p.int("mu").unwrap_err(),
            p.count("mu").unwrap_err(),
            p.flag("mu").unwrap_err(),
            p.text("mu").unwrap_err(),
            p.choice_id("mu").unwrap_err(),
            // Declared, but of another kind.
            p.int("lambda").unwrap_err(),
            p.flag("weights").unwrap_err(),
            p.choice::<crate::geometry::Weights>("iterations")
                .unwrap_err(),
        ] {
            assert!(matches!(e, ParamError::Undeclared { .. }), "{e}");
            assert!(e.to_string().contains("declares no"), "{e}");
        }
        assert_eq!(p.count("iterations"), Ok(10));
        assert_eq!(p.float("iterations"), Ok(10.0));
    }
}
