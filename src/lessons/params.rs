//! Lesson parameters: their specs (what the GUI draws, the CLI parses, the CSV names)
//! and validated values.

use std::collections::BTreeMap;
use std::fmt;

use serde::Serialize;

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
    /// One of a fixed set of words.
    Choice {
        /// The allowed words.
        options: &'static [&'static str],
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
            ParamKind::Choice { options, .. } => format!("one of {}", options.join(", ")),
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
            (ParamKind::Choice { options, .. }, Value::Choice(v)) => options.contains(&v.as_str()),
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

    /// A float parameter (also reads an int).
    pub fn float(&self, id: &str) -> f64 {
        match self.values.get(id) {
            Some(Value::Float(v)) => *v,
            Some(Value::Int(v)) => *v as f64,
            _ => f64::NAN,
        }
    }

    /// An integer parameter.
    pub fn int(&self, id: &str) -> i64 {
        match self.values.get(id) {
            Some(Value::Int(v)) => *v,
            _ => 0,
        }
    }

    /// A choice parameter.
    pub fn choice(&self, id: &str) -> &str {
        match self.values.get(id) {
            Some(Value::Choice(v)) => v,
            _ => "",
        }
    }

    /// A choice as the enum it names, through `parse` (an enum's `from_id`). A choice
    /// that `parse` refuses means the option list and the enum drifted apart (the
    /// options are built from the enum, and a test runs every option of every lesson):
    /// an error, never a silent fallback.
    pub fn choice_as<T>(
        &self,
        id: &str,
        parse: impl FnOnce(&str) -> Option<T>,
    ) -> Result<T, ParamError> {
        let value = self.choice(id);
        parse(value).ok_or_else(|| ParamError::Invalid {
            id: id.to_owned(),
            value: value.to_owned(),
            allowed: "an option that this lesson handles (its option list and its code disagree: please report it)".to_owned(),
        })
    }

    /// A text parameter (trimmed; empty when unset).
    pub fn text(&self, id: &str) -> &str {
        match self.values.get(id) {
            Some(Value::Text(v)) => v.trim(),
            _ => "",
        }
    }

    /// A flag.
    pub fn flag(&self, id: &str) -> bool {
        matches!(self.values.get(id), Some(Value::Bool(true)))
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
                options: &["uniform", "cotangent"],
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
        assert_eq!(p.float("lambda"), 0.3);
        assert_eq!(p.int("iterations"), 100);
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
    }
}
