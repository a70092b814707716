//! The figures the lesson texts quote, once: each is tagged in its `.md` with the
//! metric it is (`2.110<!-- fig: volume_final -->`, see `lessons::figures`), and this
//! test runs every tagged step and compares. The same value may not be typed again in
//! `tests/` or the README: a text's figure is re-measured in one place.

#![expect(
    clippy::unwrap_used,
    reason = "test helpers panic on failure by design"
)]

mod common;

use std::collections::HashMap;
use std::path::Path;

use geolab::lessons::{self, Figure, FigureMesh, Inputs, Lesson, Outcome, Progress, figures};
use geolab::mesh::load_mesh;

/// The key of a run: (lesson, step, mesh, settings apart from the preset).
type RunKey = (String, usize, FigureMesh, Vec<String>);

/// The runs that texts' figures need, each once (None: a shared mesh is absent and its
/// figures are skipped).
type Runs = HashMap<RunKey, Option<Outcome>>;

/// The mesh of `figure`'s run: the step's, its lab mesh or another file from
/// `../shared/meshes`.
fn mesh_of(lesson: &dyn Lesson, figure: &Figure) -> Option<String> {
    match &figure.mesh {
        FigureMesh::Step => Some(lesson.mesh_for_step(Some(figure.step))),
        FigureMesh::File(file) => common::shared_mesh(file).map(|p| p.display().to_string()),
        FigureMesh::Lab => {
            let step = &lesson.text().steps[figure.step - 1];
            let file = step.lab_mesh.clone().unwrap_or_else(|| {
                panic!(
                    "{} line {}: a `lab` figure in a step with no lab_mesh",
                    lesson.id(),
                    figure.line
                )
            });
            common::shared_mesh(&file).map(|p| p.display().to_string())
        }
    }
}

/// Whether this processor has AVX-512 (some trained figures depend on it).
fn avx512() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx512f")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// The key of `figure`'s run in [`Runs`], quoted in `text_of`'s text.
fn run_key(text_of: &str, figure: &Figure) -> RunKey {
    let lesson = figure.lesson.as_deref().unwrap_or(text_of).to_owned();
    (lesson, figure.step, figure.mesh.clone(), figure.set.clone())
}

/// Runs the lesson of `key` for `figure` (None when its shared mesh is absent).
fn run_for(key: &RunKey, figure: &Figure) -> Option<Outcome> {
    let id = key.0.as_str();
    let lesson = lessons::find(id)
        .unwrap_or_else(|| panic!("line {}: no lesson `{id}` (lesson:ID)", figure.line));
    let lesson = lesson.as_ref();
    let steps = lesson.text().steps.len();
    assert!(
        (1..=steps).contains(&figure.step),
        "line {}: step {} of {id}, which has {steps} steps",
        figure.line,
        figure.step
    );
    let spec = mesh_of(lesson, figure)?;
    let input = Inputs::new(load_mesh(&spec).unwrap(), spec);
    let mut params = lesson.params_for_step(Some(figure.step)).unwrap();
    for pair in &figure.set {
        params
            .set_pair(id, lesson.params(), pair)
            .unwrap_or_else(|e| panic!("{id} line {}: {e}", figure.line));
    }
    Some(lesson.run(&input, &params, &Progress::default()).unwrap())
}

/// What is wrong with the figures of `markdown` (the text of `lesson`): each failed
/// comparison, as a line. Empty when every tagged figure is what the run measures.
fn check_figures(lesson: &dyn Lesson, markdown: &str, runs: &mut Runs) -> Vec<String> {
    use rayon::prelude::*;
    let id = lesson.id();
    let figures = figures(markdown).unwrap_or_else(|e| panic!("{id}: {e}"));
    // The runs not made yet, each once, side by side: most are one-threaded searches.
    let mut missing: Vec<(RunKey, &Figure)> = Vec::new();
    for f in &figures {
        let key = run_key(id, f);
        if !runs.contains_key(&key) && !missing.iter().any(|(k, _)| *k == key) {
            missing.push((key, f));
        }
    }
    let made: Vec<_> = missing
        .into_par_iter()
        .with_max_len(1)
        .map(|(key, f)| {
            let outcome = run_for(&key, f);
            (key, outcome)
        })
        .collect();
    runs.extend(made);
    let mut failures = Vec::new();
    for f in &figures {
        let outcome = &runs[&run_key(id, f)];
        let Some(outcome) = outcome else { continue };
        let (run_lesson, ..) = run_key(id, f);
        let what = format!(
            "{id} line {} (the run: {run_lesson} step {}, {:?} mesh): `{}` ({}{}{}{})",
            f.line,
            f.step,
            f.mesh,
            f.quoted,
            f.metric,
            f.divisor
                .as_ref()
                .map_or(String::new(), |d| format!(" / {d}")),
            if f.factor == 1.0 {
                String::new()
            } else {
                format!(" × {}", f.factor)
            },
            if f.set.is_empty() {
                String::new()
            } else {
                format!(", with {}", f.set.join(" "))
            }
        );
        if f.avx512.is_some_and(|with| with != avx512()) {
            continue;
        }
        // A metric, a timing of that name (in seconds), or a series' value at an x.
        let value = |name: &str| {
            if let Some((series, x)) = name.split_once('@') {
                let x: f64 = x.parse().ok()?;
                let s = outcome.series_named(series)?;
                return s.points.iter().find(|p| p[0] == x).map(|p| p[1]);
            }
            outcome.metric_value(name).or_else(|| {
                let timing = outcome.timings.iter().find(|t| t.name == name);
                timing.map(|t| t.secs)
            })
        };
        let Some(got) = f.measured(value) else {
            failures.push(format!(
                "{what}: the run lacks a metric it names ({}{})",
                f.metric,
                f.divisor
                    .as_ref()
                    .map_or(String::new(), |d| format!(", {d}"))
            ));
            continue;
        };
        if !f.agrees(got) {
            failures.push(format!(
                "{what}: the run gives {got}, the text {} (tolerance {})",
                f.value, f.tolerance
            ));
        }
    }
    failures
}

/// The lesson texts, by lesson.
fn texts() -> Vec<(Box<dyn Lesson>, String)> {
    lessons::all()
        .into_iter()
        .map(|l| {
            let md = l.markdown().to_owned();
            (l, md)
        })
        .collect()
}

/// Every tagged figure of every text (`GEOLAB_FIGURES_ONLY=a1,b2` checks only those
/// lessons', while a text is being written).
#[test]
fn every_tagged_figure_is_what_its_step_measures() {
    let only = std::env::var("GEOLAB_FIGURES_ONLY").ok();
    // One map for every text: a run another lesson's text quotes is made once.
    let mut runs = Runs::new();
    let mut count = 0;
    let mut failures = Vec::new();
    for (lesson, md) in texts() {
        if only
            .as_deref()
            .is_some_and(|o| !o.split(',').any(|id| id == lesson.id()))
        {
            continue;
        }
        count += figures(&md).unwrap().len();
        failures.extend(check_figures(lesson.as_ref(), &md, &mut runs));
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    assert!(
        only.is_some() || count >= 300,
        "only {count} tagged figures"
    );
    eprintln!("{count} tagged figures checked");
}

/// The test reads the `.md`: change a tagged figure in a copy of a text and it fails.
#[test]
fn an_edited_figure_fails() {
    let lesson = lessons::find("a2").unwrap();
    let md = lesson.markdown();
    let first = figures(md)
        .unwrap()
        .into_iter()
        .find(|f| {
            f.mesh == FigureMesh::Step
                && f.lesson.is_none()
                && f.set.is_empty()
                && !f.timing
                && md.contains(&format!("{}<!-- fig:", f.quoted))
        })
        .unwrap();
    // Three more in the last digit is past the rounding tolerance.
    let mut edited = first.quoted.clone();
    let last = edited.pop().unwrap().to_digit(10).unwrap();
    edited.push(char::from_digit((last + 3) % 10, 10).unwrap());
    let tagged = format!("{}<!-- fig:", first.quoted);
    assert!(md.contains(&tagged), "{tagged}");
    let copy = md.replacen(&tagged, &format!("{edited}<!-- fig:"), 1);
    let mut runs = Runs::new();
    let failures = check_figures(lesson.as_ref(), &copy, &mut runs);
    assert_eq!(failures.len(), 1, "{failures:?}");
    assert!(failures[0].contains(&edited), "{failures:?}");
    assert!(check_figures(lesson.as_ref(), md, &mut runs).is_empty());
}

/// The ways a figure may be typed again (`11,091`, `11091`, `11_091`).
fn spellings(quoted: &str) -> Vec<String> {
    let quoted = quoted.replace('−', "-");
    let quoted = quoted.as_str();
    let plain = quoted.replace(',', "");
    let mut out = vec![quoted.to_owned(), plain.clone()];
    if quoted.contains(',') {
        out.push(quoted.replace(',', "_"));
    }
    out.sort();
    out.dedup();
    out
}

/// Whether `text` holds `needle` as a number of its own (not inside a longer one).
fn holds_number(text: &str, needle: &str) -> bool {
    let part = |c: char| c.is_ascii_digit() || c == '.' || c == '_' || c == ',';
    text.match_indices(needle).any(|(at, _)| {
        let before = text[..at].chars().next_back();
        let after = text[at + needle.len()..].chars().next();
        !before.is_some_and(part) && !after.is_some_and(|c| c.is_ascii_digit() || c == '_')
    })
}

/// A tagged figure is quoted once: not typed again in `tests/` or the README (which
/// link to the lesson texts and `geolab text` instead). Only figures distinctive
/// enough to search for are: four significant digits or more, or a thousands separator
/// (`2.110`, `11,091`); shorter ones (`3.53`, `140`) turn up in unrelated tables.
#[test]
fn tagged_figures_are_not_copied() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut places = vec![root.join("README.md")];
    for entry in std::fs::read_dir(root.join("tests")).unwrap() {
        let path = entry.unwrap().path();
        // This file is the checker: its examples are not copies.
        if path.extension().is_some_and(|e| e == "rs") && !path.ends_with("figures.rs") {
            places.push(path);
        }
    }
    let texts: Vec<(String, String)> = places
        .iter()
        .map(|p| (p.display().to_string(), std::fs::read_to_string(p).unwrap()))
        .collect();
    let mut copies = Vec::new();
    for (lesson, md) in self::texts() {
        for f in figures(&md).unwrap() {
            let digits = f.quoted.trim_start_matches(['-', '−', '0', '.', ',']);
            let significant = digits.chars().filter(char::is_ascii_digit).count();
            if significant < 4 && !f.quoted.contains(',') {
                continue;
            }
            for spelling in spellings(&f.quoted) {
                for (name, text) in &texts {
                    if holds_number(text, &spelling) {
                        copies.push(format!(
                            "{} step {} line {}: `{spelling}` is typed again in {name}",
                            lesson.id(),
                            f.step,
                            f.line
                        ));
                    }
                }
            }
        }
    }
    assert!(copies.is_empty(), "{}", copies.join("\n"));
}

#[test]
fn number_search_sees_whole_numbers_only() {
    assert!(holds_number("volume 11,091 left", "11,091"));
    assert!(!holds_number("volume 111,091 left", "11,091"));
    assert!(!holds_number("0.1623", "623"));
    assert!(holds_number("(2.110)", "2.110"));
    assert!(!holds_number("2.1105", "2.110"));
    assert_eq!(spellings("11,091"), ["11,091", "11091", "11_091"]);
}
