//! Lesson texts and their steps.
//!
//! A lesson's text (`lessons/<id>_<topic>.md`, embedded in the binary) starts with a
//! `# Title` and an introduction; each `## ` heading starts a step. A step may carry a
//! parameter preset on a line of its own:
//!
//! ```text
//! <!-- preset: lambda=0.8 iterations=100 -->
//! ```
//!
//! (an HTML comment, so Markdown viewers hide it). Steps are numbered from 1.
//!
//! Two keys of a preset are not parameters: `mesh=SPEC` names the mesh the step's
//! figures are for (a shipped `builtin:` mesh, so a fresh install shows what the text
//! says), and `lab_mesh=FILE` the lab's mesh whose figures the text quotes beside them
//! (a file name looked up in the mesh folder, e.g. `armadillo_low_low.obj`). A third,
//! `plot=SERIES`, names the series whose plot the step's text is about. `mesh=any` says
//! that the step's figures do not depend on the mesh (it brings its own data): the
//! mesh on screen stays.
//!
//! A figure the text quotes is tagged right after it, on the same line, with where it
//! comes from: `keeps 50 %<!-- fig: volume_ratio*100 --> of its volume`. The tag
//! names a metric of the step's run (optionally `*K` or `/K`), and may add `lab` (the
//! figure is for the step's `lab_mesh`), `±TOL` or `TOL%` (the tolerance; by default
//! half a unit in the figure's last quoted digit, the rounding of the text) and
//! `timing` (a measured time: only its order of magnitude is checked). The parsed text
//! that viewers and `geolab text` show has the tags removed; [`figures`] lists them,
//! and a test runs every step and compares.
/// One step of a lesson.
#[derive(Debug, Clone, PartialEq)]
pub struct Step {
    /// The heading text.
    pub title: String,
    /// The Markdown body (preset line removed).
    pub body: String,
    /// `KEY=VALUE` parameter pairs to apply before running.
    pub preset: Vec<String>,
    /// The mesh the step loads and quotes its first figures for (`mesh=`), if named.
    pub mesh: Option<String>,
    /// The lab's mesh whose figures the step quotes beside them (`lab_mesh=`), a file
    /// name in the mesh folder.
    pub lab_mesh: Option<String>,
    /// The series the step's text is about (`plot=`), shown when the step is entered.
    pub plot: Option<String>,
}

impl Step {
    /// The `mesh=` value of a step whose figures do not depend on the mesh.
    pub const ANY_MESH: &'static str = "any";

    /// Whether the step's figures hold for any mesh (`mesh=any`).
    pub fn any_mesh(&self) -> bool {
        self.mesh.as_deref() == Some(Self::ANY_MESH)
    }

    /// Whether `spec` (a `builtin:` name or a path) is one of the meshes this step's
    /// figures are for: its own mesh, or a file named as its lab mesh.
    pub fn is_for_mesh(&self, spec: &str) -> bool {
        if self.any_mesh() || self.mesh.as_deref() == Some(spec) {
            return true;
        }
        let file_name = std::path::Path::new(spec)
            .file_name()
            .and_then(|n| n.to_str());
        self.lab_mesh.is_some() && file_name == self.lab_mesh.as_deref()
    }
}

/// A parsed lesson text.
#[derive(Debug, Clone, PartialEq)]
pub struct LessonText {
    /// The `# ` title.
    pub title: String,
    /// The text before the first step.
    pub intro: String,
    /// The steps.
    pub steps: Vec<Step>,
}

const PRESET_OPEN: &str = "<!-- preset:";
const PRESET_CLOSE: &str = "-->";
const FIGURE_OPEN: &str = "<!-- fig:";

/// Which mesh a tagged figure is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum FigureMesh {
    /// The mesh the step loads (`mesh=`, else the lesson's default).
    Step,
    /// The step's `lab_mesh=` (a file in the mesh folder).
    Lab,
}

/// A figure a lesson text quotes, with the tag that says where it comes from (see the
/// module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// The step it is quoted in (1-based).
    pub step: usize,
    /// The number as the text writes it (`11,091`, `0.16`).
    pub quoted: String,
    /// Its value.
    pub value: f64,
    /// The metric it is, by name.
    pub metric: String,
    /// What the metric is multiplied by to give the figure (100 for a percentage).
    pub factor: f64,
    /// The mesh of the run.
    pub mesh: FigureMesh,
    /// How far the measured value may be from the figure.
    pub tolerance: f64,
    /// Whether it is a measured time (checked only for its order of magnitude).
    pub timing: bool,
    /// The line it is on (1-based), for messages.
    pub line: usize,
}

/// The tagged figures of a lesson text, in order; a malformed tag is an error that
/// names its line.
pub fn figures(markdown: &str) -> Result<Vec<Figure>, String> {
    let mut out = Vec::new();
    let mut step = 0;
    for (k, line) in markdown.lines().enumerate() {
        if line.starts_with("## ") {
            step += 1;
            continue;
        }
        let mut rest = line;
        let mut before_len = 0;
        while let Some(at) = rest.find(FIGURE_OPEN) {
            let end = rest[at..]
                .find(PRESET_CLOSE)
                .ok_or_else(|| format!("line {}: a figure tag without its `-->`", k + 1))?;
            let before = &line[..before_len + at];
            let tag = &rest[at + FIGURE_OPEN.len()..at + end];
            if step == 0 {
                return Err(format!(
                    "line {}: a figure tag in the introduction (tag figures in the step whose run gives them)",
                    k + 1
                ));
            }
            out.push(parse_figure(before, tag, step, k + 1)?);
            before_len += at + end + PRESET_CLOSE.len();
            rest = &rest[at + end + PRESET_CLOSE.len()..];
        }
    }
    Ok(out)
}

/// The figure that `before` ends with (a number, perhaps with `%` or a unit of one
/// word after it is not allowed: the tag follows the number), and its tag's words.
fn parse_figure(before: &str, tag: &str, step: usize, line: usize) -> Result<Figure, String> {
    let bad = |why: &str| format!("line {line}: {why} (tag `{}`)", tag.trim());
    let text = before.trim_end().trim_end_matches('%').trim_end();
    let start = text
        .char_indices()
        .rev()
        .take_while(|(_, c)| c.is_ascii_digit() || *c == '.' || *c == ',')
        .last()
        .map(|(i, _)| i)
        .ok_or_else(|| bad("no number right before the tag"))?;
    let mut quoted = text[start..].trim_start_matches([',', '.']).to_owned();
    let start = text.len() - quoted.len();
    if text[..start].ends_with(['-', '−']) {
        quoted.insert(0, '-');
    }
    let value: f64 = quoted
        .replace(',', "")
        .parse()
        .map_err(|_| bad("the number before the tag does not parse"))?;
    // Half a unit in the last quoted digit.
    let decimals = quoted.split_once('.').map_or(0, |(_, d)| d.len());
    let mut figure = Figure {
        step,
        quoted,
        value,
        metric: String::new(),
        factor: 1.0,
        mesh: FigureMesh::Step,
        tolerance: 0.5 * 10f64.powi(-(decimals as i32)),
        timing: false,
        line,
    };
    for word in tag.split_whitespace() {
        if word == "lab" {
            figure.mesh = FigureMesh::Lab;
        } else if word == "timing" {
            figure.timing = true;
        } else if let Some(t) = word.strip_prefix('±') {
            figure.tolerance = t
                .parse()
                .map_err(|_| bad("a tolerance ±X needs a number"))?;
        } else if let Some(t) = word.strip_suffix('%') {
            let percent: f64 = t
                .parse()
                .map_err(|_| bad("a tolerance X% needs a number"))?;
            figure.tolerance = percent / 100.0 * value.abs();
        } else if figure.metric.is_empty() {
            let (name, factor) = match word.split_once(['*', '/']) {
                Some((name, k)) => {
                    let k: f64 = k.parse().map_err(|_| bad("a factor must be a number"))?;
                    (name, if word.contains('/') { 1.0 / k } else { k })
                }
                None => (word, 1.0),
            };
            figure.metric = name.to_owned();
            figure.factor = factor;
        } else {
            return Err(bad("more than one metric"));
        }
    }
    if figure.metric.is_empty() {
        return Err(bad("no metric named"));
    }
    Ok(figure)
}

/// `line` without its figure tags (what a reader sees).
fn without_figure_tags(line: &str) -> std::borrow::Cow<'_, str> {
    if !line.contains(FIGURE_OPEN) {
        return std::borrow::Cow::Borrowed(line);
    }
    let mut out = String::with_capacity(line.len());
    let mut rest = line;
    while let Some(at) = rest.find(FIGURE_OPEN) {
        out.push_str(&rest[..at]);
        match rest[at..].find(PRESET_CLOSE) {
            Some(end) => rest = &rest[at + end + PRESET_CLOSE.len()..],
            None => {
                rest = "";
                break;
            }
        }
    }
    out.push_str(rest);
    std::borrow::Cow::Owned(out)
}

/// Parses a lesson text (see the module docs).
pub fn parse_lesson_text(markdown: &str) -> LessonText {
    let mut title = String::new();
    let mut intro = String::new();
    let mut steps: Vec<Step> = Vec::new();
    for line in markdown.lines() {
        if let Some(t) = line.strip_prefix("# ")
            && title.is_empty()
        {
            title = t.trim().to_owned();
            continue;
        }
        if let Some(t) = line.strip_prefix("## ") {
            steps.push(Step {
                title: t.trim().to_owned(),
                body: String::new(),
                preset: Vec::new(),
                mesh: None,
                lab_mesh: None,
                plot: None,
            });
            continue;
        }
        let trimmed = line.trim();
        if let (Some(step), Some(rest)) = (steps.last_mut(), trimmed.strip_prefix(PRESET_OPEN)) {
            let rest = rest.strip_suffix(PRESET_CLOSE).unwrap_or(rest);
            for pair in rest.split_whitespace() {
                if let Some(spec) = pair.strip_prefix("mesh=") {
                    step.mesh = Some(spec.to_owned());
                } else if let Some(file) = pair.strip_prefix("lab_mesh=") {
                    step.lab_mesh = Some(file.to_owned());
                } else if let Some(series) = pair.strip_prefix("plot=") {
                    step.plot = Some(series.to_owned());
                } else {
                    step.preset.push(pair.to_owned());
                }
            }
            continue;
        }
        let target = match steps.last_mut() {
            Some(step) => &mut step.body,
            None => &mut intro,
        };
        target.push_str(&without_figure_tags(line));
        target.push('\n');
    }
    for step in &mut steps {
        step.body = step.body.trim().to_owned();
    }
    LessonText {
        title,
        intro: intro.trim().to_owned(),
        steps,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_title_intro_steps_and_presets() {
        let t = parse_lesson_text(
            "# A2 — smoothing\n\nIntro.\n\n## Step one\n<!-- preset: lambda=0.8 iterations=100 -->\nBody **1**.\n\n## Two\nBody 2.\n",
        );
        assert_eq!(t.title, "A2 — smoothing");
        assert_eq!(t.intro, "Intro.");
        assert_eq!(t.steps.len(), 2);
        assert_eq!(t.steps[0].preset, ["lambda=0.8", "iterations=100"]);
        assert_eq!(t.steps[0].body, "Body **1**.");
        assert!(t.steps[1].preset.is_empty());
        assert_eq!(t.steps[0].mesh, None);
    }

    #[test]
    fn figure_tags_are_read_and_hidden() {
        let md = "# T\nIntro.\n## S\nkeeps 50 %<!-- fig: volume_ratio*100 --> of it (11,091<!-- fig: volume_final lab -->), −0.34<!-- fig: mu ±0.01 -->.\n## U\nin 3.7<!-- fig: ms_per_step timing 50% --> ms\n";
        let f = figures(md).unwrap();
        assert_eq!(f.len(), 4);
        assert_eq!(
            (f[0].step, f[0].quoted.as_str(), f[0].value),
            (1, "50", 50.0)
        );
        assert_eq!(
            (f[0].metric.as_str(), f[0].factor, f[0].tolerance),
            ("volume_ratio", 100.0, 0.5)
        );
        assert_eq!(
            (f[1].value, f[1].mesh, f[1].tolerance),
            (11091.0, FigureMesh::Lab, 0.5)
        );
        assert_eq!((f[2].value, f[2].tolerance), (-0.34, 0.01));
        assert!(f[3].timing && f[3].step == 2 && (f[3].tolerance - 1.85).abs() < 1e-12);
        let t = parse_lesson_text(md);
        assert_eq!(t.steps[0].body, "keeps 50 % of it (11,091), −0.34.");
        assert_eq!(t.steps[1].body, "in 3.7 ms");
        for bad in [
            "# T\n## S\nno number <!-- fig: x -->\n",
            "# T\n## S\n5 <!-- fig: -->\n",
            "# T\n## S\n5 <!-- fig: x\n",
            "# T\nintro 5<!-- fig: x -->\n",
            "# T\n## S\n5<!-- fig: x*y -->\n",
        ] {
            assert!(figures(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn mesh_keys_are_not_parameters() {
        let t = parse_lesson_text(
            "# T\n## S\n<!-- preset: mesh=builtin:bumpy lambda=0.3 lab_mesh=armadillo_low_low.obj plot=volume -->\n",
        );
        let step = &t.steps[0];
        assert_eq!(step.preset, ["lambda=0.3"]);
        assert_eq!(step.mesh.as_deref(), Some("builtin:bumpy"));
        assert_eq!(step.lab_mesh.as_deref(), Some("armadillo_low_low.obj"));
        assert_eq!(step.plot.as_deref(), Some("volume"));
        assert!(step.is_for_mesh("builtin:bumpy"));
        assert!(step.is_for_mesh("/somewhere/meshes/armadillo_low_low.obj"));
        assert!(!step.is_for_mesh("builtin:torus"));
        assert!(!step.is_for_mesh("/somewhere/armadillo.obj"));
    }
}
