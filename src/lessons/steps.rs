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
//! comes from: `keeps 50 %<!-- fig: volume_ratio*100 --> of its volume`. The figure
//! is a decimal (`0.16`, `11,091`, `-37.4`) or a power of ten (`10⁻¹⁰`,
//! `2.8 × 10⁻⁹`). The tag's words:
//!
//! - the metric of the step's run it is, by name (or a timing's name, or
//!   `SERIES@X`, the series' value at x = X); optionally `*K` or `/K` (a factor) or
//!   `/OTHER` (a ratio of two of the run's metrics);
//! - `offset:C`: C is added after the factor (`volume_ratio*100 offset:-100` is a
//!   growth in per cent);
//! - `lab` (the run is on the step's `lab_mesh`) or `mesh:FILE` (on FILE from the mesh
//!   folder); `set:KEY=VALUE` (a parameter of that run set apart from the step's
//!   preset; repeatable); `step:N` (the run is step N's: required for a figure in the
//!   introduction); `lesson:ID` (the run is another lesson's, whose step N that is: a
//!   text may quote a figure another lesson measures);
//! - `±TOL` or `TOL%` (the tolerance; by default half a unit in the figure's last
//!   quoted digit, the rounding of the text); `log` (compared in log10, within ±TOL
//!   decades, by default ½: an order of magnitude); `below` (a bound: the measured
//!   value's size is at most the figure); `cpu:avx512` or `cpu:other` (the figure holds
//!   on processors with AVX-512, or on the others); `timing` (a measured time: checked
//!   within two orders of magnitude only, as the load, the build and the machine change
//!   it tenfold, while a slip of units is a thousandfold).
//!
//! The parsed text that viewers and `geolab text` show has the tags removed;
//! [`figures`] lists them, and a test runs every step and compares.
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
    /// The lesson's own tables and maps as sweeps (`<!-- sweep: … -->` lines).
    pub sweeps: Vec<SweepPreset>,
}

/// One of the lab's tables as a sweep, declared in the lesson text beside the steps:
///
/// ```text
/// <!-- sweep: name=stability mesh=builtin:bumpy vary=lambda=0.05:0.6:20 vary=mu=-0.65:-0.06:20 set=iterations=100 plot=volume_ratio -->
/// ```
///
/// (`repeats=N` makes it a timing report; `colors=LO:HI` the span of a heat map's
/// colours; `plot=` names the metrics to plot, comma
/// separated; `mesh=` the mesh, else the lesson's default.)
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SweepPreset {
    /// Its name (`geolab sweep LESSON --preset NAME`).
    pub name: String,
    /// The mesh it runs on, if named.
    pub mesh: Option<String>,
    /// Its axes, `KEY=VALUES` as `--vary` takes them.
    pub vary: Vec<String>,
    /// Fixed parameters, `KEY=VALUE`.
    pub set: Vec<String>,
    /// Timed repeats per run (0: untimed).
    pub repeats: usize,
    /// The metrics its plots show.
    pub plot: Vec<String>,
    /// The values a heat map's colours span (`colors=0.5:1.5`), else the values' own.
    pub colors: Option<String>,
}

const SWEEP_OPEN: &str = "<!-- sweep:";

/// Parses a sweep line's words (after `<!-- sweep:`); an unknown word is kept in
/// `set` so that the sweep's own checks name it.
fn parse_sweep(rest: &str) -> SweepPreset {
    let mut preset = SweepPreset {
        name: String::new(),
        mesh: None,
        vary: Vec::new(),
        set: Vec::new(),
        repeats: 0,
        plot: Vec::new(),
        colors: None,
    };
    for word in rest.split_whitespace() {
        if let Some(v) = word.strip_prefix("name=") {
            preset.name = v.to_owned();
        } else if let Some(v) = word.strip_prefix("mesh=") {
            preset.mesh = Some(v.to_owned());
        } else if let Some(v) = word.strip_prefix("vary=") {
            preset.vary.push(v.to_owned());
        } else if let Some(v) = word.strip_prefix("set=") {
            preset.set.push(v.to_owned());
        } else if let Some(v) = word.strip_prefix("repeats=") {
            preset.repeats = v.parse().unwrap_or(usize::MAX);
        } else if let Some(v) = word.strip_prefix("colors=") {
            preset.colors = Some(v.to_owned());
        } else if let Some(v) = word.strip_prefix("plot=") {
            preset.plot = v.split(',').map(str::to_owned).collect();
        } else {
            preset.set.push(word.to_owned());
        }
    }
    preset
}

const PRESET_OPEN: &str = "<!-- preset:";
const PRESET_CLOSE: &str = "-->";
const FIGURE_OPEN: &str = "<!-- fig:";

/// Which mesh a tagged figure is for.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub enum FigureMesh {
    /// The mesh the step loads (`mesh=`, else the lesson's default).
    Step,
    /// The step's `lab_mesh=` (a file in the mesh folder).
    Lab,
    /// Another file in the mesh folder (`mesh:FILE`).
    File(String),
}

/// A figure a lesson text quotes, with the tag that says where it comes from (see the
/// module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// The step whose run gives it (1-based): the one it is quoted in, or `step:N`.
    pub step: usize,
    /// The number as the text writes it (`11,091`, `0.16`, `2.8 × 10⁻⁹`).
    pub quoted: String,
    /// Its value.
    pub value: f64,
    /// The metric it is, by name.
    pub metric: String,
    /// What the metric is multiplied by to give the figure (100 for a percentage).
    pub factor: f64,
    /// Another metric of the run the first is divided by (`a/b`), if any.
    pub divisor: Option<String>,
    /// What is added after the factor.
    pub offset: f64,
    /// The mesh of the run.
    pub mesh: FigureMesh,
    /// Parameters of the run set apart from the step's preset (`KEY=VALUE`).
    pub set: Vec<String>,
    /// The lesson whose run gives it, when not the text's own (`lesson:ID`).
    pub lesson: Option<String>,
    /// How far the measured value may be from the figure (in decades for `log`).
    pub tolerance: f64,
    /// Whether it is compared in log10.
    pub log: bool,
    /// Whether it is a bound the measured value stays under in size (`below 10⁻¹⁵`).
    pub below: bool,
    /// The processors it holds on, when it depends on them: `Some(true)` with AVX-512
    /// (`cpu:avx512`), `Some(false)` without (`cpu:other`); floating-point sums taken in
    /// another order there carry through a long training.
    pub avx512: Option<bool>,
    /// Whether it is a measured time (checked within two orders of magnitude only).
    pub timing: bool,
    /// The line it is on (1-based), for messages.
    pub line: usize,
}

impl Figure {
    /// The figure that the run's metric values give (`metric` looks one up by name);
    /// `None` when the run lacks one of them.
    pub fn measured(&self, metric: impl Fn(&str) -> Option<f64>) -> Option<f64> {
        let mut v = metric(&self.metric)?;
        if let Some(d) = &self.divisor {
            v /= metric(d)?;
        }
        Some(v * self.factor + self.offset)
    }

    /// Whether `got` (from [`Figure::measured`]) is the figure, within its tolerance.
    pub fn agrees(&self, got: f64) -> bool {
        if self.below {
            got.abs() <= self.value
        } else if self.timing {
            // A measured time, within two orders of magnitude: the load, the build
            // profile and the machine change it tenfold; a slip of units is a thousand.
            got > 0.0 && (got / self.value).log10().abs() <= 2.0
        } else if self.log {
            got > 0.0 && (got.log10() - self.value.log10()).abs() <= self.tolerance + 1e-9
        } else {
            (got - self.value).abs() <= self.tolerance * (1.0 + 1e-9)
        }
    }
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
            // The text before the tag, less the tags there: two tags may follow one
            // number (`5.032<!-- fig: a --><!-- fig: b -->`, the same figure twice).
            let before = without_figure_tags(&line[..before_len + at]);
            let tag = &rest[at + FIGURE_OPEN.len()..at + end];
            let figure = parse_figure(&before, tag, step, k + 1)?;
            if figure.step == 0 {
                return Err(format!(
                    "line {}: a figure tag in the introduction names no step (add step:N, the step whose run gives it)",
                    k + 1
                ));
            }
            out.push(figure);
            before_len += at + end + PRESET_CLOSE.len();
            rest = &rest[at + end + PRESET_CLOSE.len()..];
        }
    }
    Ok(out)
}

/// Superscript digits, ⁰ to ⁹.
const SUPERSCRIPTS: [char; 10] = ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'];

/// The number `text` ends with: where it starts (a byte index into `text`), its value,
/// and the place value of its last quoted digit (half of which is the default
/// tolerance). A power of ten is `10⁻¹⁰` or `2.8 × 10⁻⁹`; a decimal may have thousands
/// commas and a sign (`-` or `−`). Anything else that ends in a power (`110²`,
/// `2.8·10⁻⁹`) is no number: the tag's author hears of it.
fn trailing_number(text: &str) -> Option<(usize, f64, f64)> {
    let text = text.trim_end();
    // A power of ten: superscript digits, perhaps a superscript minus, then `10`.
    let exponent_digits: String = text
        .chars()
        .rev()
        .take_while(|c| SUPERSCRIPTS.contains(c))
        .collect::<Vec<char>>()
        .into_iter()
        .rev()
        .collect();
    if !exponent_digits.is_empty() {
        let rest = &text[..text.len() - exponent_digits.len()];
        let (negative, rest) = match rest.strip_suffix('⁻') {
            Some(r) => (true, r),
            None => (false, rest),
        };
        let rest = rest.strip_suffix("10")?;
        if rest.ends_with(|c: char| c.is_ascii_digit() || matches!(c, '.' | ',' | '·' | 'x' | '*'))
        {
            return None;
        }
        let mut exponent: i32 = exponent_digits
            .chars()
            .map(|c| SUPERSCRIPTS.iter().position(|&s| s == c).unwrap_or(0) as i32)
            .fold(0, |e, d| 10 * e + d);
        if negative {
            exponent = -exponent;
        }
        let power = 10f64.powi(exponent);
        // A mantissa: `2.8 × ` before the `10`.
        if let Some(m) = rest.trim_end().strip_suffix('×')
            && let Some((start, value, place)) = trailing_number(m)
        {
            return Some((start, value * power, place * power));
        }
        return Some((rest.len(), power, power));
    }
    let text = text.trim_end_matches('%').trim_end();
    let mut start = text
        .char_indices()
        .rev()
        .take_while(|(_, c)| c.is_ascii_digit() || *c == '.' || *c == ',')
        .last()
        .map(|(i, _)| i)?;
    // A comma before the number is the sentence's; so is a full stop after a word.
    while text[start..].starts_with(',')
        || (text[start..].starts_with('.')
            && text[..start].ends_with(|c: char| c.is_alphanumeric()))
    {
        start += 1;
    }
    let digits = &text[start..];
    if !digits.starts_with(|c: char| c.is_ascii_digit() || c == '.') {
        return None;
    }
    let negative = text[..start].ends_with(['-', '−']);
    if negative {
        start -= text[..start].chars().next_back().map_or(0, char::len_utf8);
    }
    let value: f64 = digits.replace(',', "").parse().ok()?;
    let decimals = digits.split_once('.').map_or(0, |(_, d)| d.len());
    let value = if negative { -value } else { value };
    Some((start, value, 10f64.powi(-(decimals as i32))))
}

/// The figure that `before` ends with (a number, perhaps with `%` after it: the tag
/// follows the number), and its tag's words.
fn parse_figure(before: &str, tag: &str, step: usize, line: usize) -> Result<Figure, String> {
    let bad = |why: &str| format!("line {line}: {why} (tag `{}`)", tag.trim());
    let trimmed = before.trim_end();
    let (start, value, place) =
        trailing_number(trimmed).ok_or_else(|| bad("no number right before the tag"))?;
    let quoted = trimmed[start..].trim_end_matches('%').trim_end().to_owned();
    let mut figure = Figure {
        step,
        quoted,
        value,
        metric: String::new(),
        factor: 1.0,
        divisor: None,
        offset: 0.0,
        mesh: FigureMesh::Step,
        set: Vec::new(),
        lesson: None,
        // Half a unit in the last quoted digit.
        tolerance: 0.5 * place,
        log: false,
        below: false,
        avx512: None,
        timing: false,
        line,
    };
    let mut tolerance = None;
    for word in tag.split_whitespace() {
        let number = |t: &str, what: &str| -> Result<f64, String> {
            t.parse()
                .map_err(|_| bad(&format!("{what} needs a number")))
        };
        if word == "lab" {
            figure.mesh = FigureMesh::Lab;
        } else if word == "timing" {
            figure.timing = true;
        } else if word == "log" {
            figure.log = true;
        } else if word == "below" {
            figure.below = true;
        } else if let Some(cpu) = word.strip_prefix("cpu:") {
            figure.avx512 = Some(match cpu {
                "avx512" => true,
                "other" => false,
                _ => return Err(bad("cpu: is avx512 or other")),
            });
        } else if let Some(file) = word.strip_prefix("mesh:") {
            figure.mesh = FigureMesh::File(file.to_owned());
        } else if let Some(id) = word.strip_prefix("lesson:") {
            figure.lesson = Some(id.to_owned());
        } else if let Some(pair) = word.strip_prefix("set:") {
            if !pair.contains('=') {
                return Err(bad("set: needs KEY=VALUE"));
            }
            figure.set.push(pair.to_owned());
        } else if let Some(n) = word.strip_prefix("step:") {
            figure.step = n
                .parse()
                .ok()
                .filter(|&n| n >= 1)
                .ok_or_else(|| bad("step: needs a step number from 1"))?;
        } else if let Some(c) = word.strip_prefix("offset:") {
            figure.offset = number(c, "offset:")?;
        } else if let Some(t) = word.strip_prefix('±') {
            tolerance = Some(number(t, "a tolerance ±X")?);
        } else if let Some(t) = word.strip_suffix('%') {
            tolerance = Some(number(t, "a tolerance X%")? / 100.0 * value.abs());
        } else if figure.metric.is_empty() {
            match word.split_once(['*', '/']) {
                Some((name, k)) => {
                    figure.metric = name.to_owned();
                    match k.parse::<f64>() {
                        Ok(k) => figure.factor = if word.contains('/') { 1.0 / k } else { k },
                        Err(_) if word.contains('/') => figure.divisor = Some(k.to_owned()),
                        Err(_) => return Err(bad("a factor must be a number")),
                    }
                }
                None => figure.metric = word.to_owned(),
            }
        } else {
            return Err(bad("more than one metric"));
        }
    }
    if figure.metric.is_empty() {
        return Err(bad("no metric named"));
    }
    if figure.timing && tolerance.is_some() {
        return Err(bad(
            "a timing is checked within two orders of magnitude: it takes no tolerance",
        ));
    }
    if figure.lesson.is_some() && !tag.split_whitespace().any(|w| w.starts_with("step:")) {
        return Err(bad("lesson:ID needs step:N, the other lesson's step"));
    }
    figure.tolerance = match tolerance {
        Some(t) => t,
        None if figure.log => 0.5,
        None => figure.tolerance,
    };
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
    let mut sweeps = Vec::new();
    for line in markdown.lines() {
        if let Some(rest) = line.trim().strip_prefix(SWEEP_OPEN) {
            sweeps.push(parse_sweep(
                rest.strip_suffix(PRESET_CLOSE)
                    .unwrap_or(rest)
                    .trim_end()
                    .trim_end_matches("-->"),
            ));
            continue;
        }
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
        sweeps,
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
        let md = "# T\nIntro.\n## S\nkeeps 50 %<!-- fig: volume_ratio*100 --> of it (11,091<!-- fig: volume_final lab -->), −0.34<!-- fig: mu ±0.01 -->.\n## U\nin 3.7<!-- fig: ms_per_step timing --> ms\n";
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
            (f[1].value, f[1].mesh.clone(), f[1].tolerance),
            (11091.0, FigureMesh::Lab, 0.5)
        );
        assert_eq!((f[2].value, f[2].tolerance), (-0.34, 0.01));
        assert_eq!(f[2].quoted, "−0.34");
        assert!(f[3].timing && f[3].step == 2);
        assert!(f[3].agrees(300.0) && !f[3].agrees(400.0) && !f[3].agrees(0.03));
        assert!(f[2].agrees(-0.35) && !f[2].agrees(-0.36));
        let t = parse_lesson_text(md);
        assert_eq!(t.steps[0].body, "keeps 50 % of it (11,091), −0.34.");
        assert_eq!(t.steps[1].body, "in 3.7 ms");
        for bad in [
            "# T\n## S\n5<!-- fig: x timing 50% -->\n",
            "# T\n## S\n5<!-- fig: x lesson:a3 -->\n",
            "# T\n## S\n110²<!-- fig: x -->\n",
            "# T\n## S\n2.8·10⁻⁹<!-- fig: x -->\n",
            "# T\n## S\n5<!-- fig: x step:0 -->\n",
            "# T\n## S\n5<!-- fig: x set:y -->\n",
            "# T\n## S\n5<!-- fig: x offset:z -->\n",
            "# T\n## S\n10²<!-- fig: x y -->\n",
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
    fn powers_of_ten_ratios_and_runs_apart_from_the_preset() {
        let md = "# T\nIntro: 4.185<!-- fig: volume step:2 -->.\n## S\nabout 10⁻¹⁰<!-- fig: err log --> and 2.8 × 10⁻⁹<!-- fig: err lab -->; 10³<!-- fig: n ±1 -->\n## U\n0.163<!-- fig: d_final/d_initial lab -->, grown by 1.3 %<!-- fig: ratio*100 offset:-100 set:iterations=1000 set:spectrum=true --> and 402<!-- fig: k mesh:cube_no_bottom.obj -->\n";
        let f = figures(md).unwrap();
        assert_eq!(f.len(), 7);
        assert_eq!((f[0].step, f[0].value), (2, 4.185));
        assert_eq!(f[1].quoted, "10⁻¹⁰");
        assert!(f[1].log && f[1].tolerance == 0.5);
        assert!((f[1].value - 1e-10).abs() < 1e-24);
        assert!(f[1].agrees(3e-10) && !f[1].agrees(4e-10) && !f[1].agrees(0.0));
        assert_eq!(f[2].quoted, "2.8 × 10⁻⁹");
        assert!((f[2].value - 2.8e-9).abs() < 1e-22);
        assert!((f[2].tolerance - 0.05e-9).abs() < 1e-22);
        assert_eq!((f[3].value, f[3].tolerance), (1000.0, 1.0));
        assert_eq!(f[4].divisor.as_deref(), Some("d_initial"));
        let metric = |name: &str| match name {
            "d_final" => Some(24.45),
            "d_initial" => Some(150.0),
            "ratio" => Some(1.0131),
            _ => None,
        };
        assert!(f[4].agrees(f[4].measured(metric).unwrap()));
        assert_eq!(f[5].set, ["iterations=1000", "spectrum=true"]);
        let growth = f[5].measured(metric).unwrap();
        assert!((growth - 1.31).abs() < 1e-9 && f[5].agrees(growth));
        assert_eq!(f[6].mesh, FigureMesh::File("cube_no_bottom.obj".into()));
        assert_eq!(f[6].measured(metric), None);
        let other =
            figures("# T\n## S\n1.50<!-- fig: eigenvalue_max lesson:a3 step:5 -->\n").unwrap();
        assert_eq!((other[0].lesson.as_deref(), other[0].step), (Some("a3"), 5));
        let t = parse_lesson_text(md);
        assert_eq!(t.intro, "Intro: 4.185.");
        let signed = figures(
            "# T\n## S\nat −2.8 × 10⁻⁹<!-- fig: a --> and .5<!-- fig: b --> (x.5<!-- fig: c -->)\n",
        )
        .unwrap();
        assert_eq!(signed[0].quoted, "−2.8 × 10⁻⁹");
        assert!((signed[0].value + 2.8e-9).abs() < 1e-22);
        assert_eq!((signed[1].quoted.as_str(), signed[1].value), (".5", 0.5));
        assert_eq!((signed[2].quoted.as_str(), signed[2].value), ("5", 5.0));
        let two = figures("# T\n## S\n5.032<!-- fig: a --><!-- fig: b below --> s\n").unwrap();
        assert_eq!((two[0].value, two[1].value), (5.032, 5.032));
        assert_eq!((two[0].metric.as_str(), two[1].metric.as_str()), ("a", "b"));
        assert!(two[1].agrees(-5.0) && !two[1].agrees(5.04) && !two[0].agrees(5.0));
        let cpu =
            figures("# T\n## S\n0.22<!-- fig: a cpu:other --> 0.17<!-- fig: a cpu:avx512 -->\n")
                .unwrap();
        assert_eq!((cpu[0].avx512, cpu[1].avx512), (Some(false), Some(true)));
        assert!(figures("# T\n## S\n1<!-- fig: a cpu:arm -->\n").is_err());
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
