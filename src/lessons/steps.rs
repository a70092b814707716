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
        target.push_str(line);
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
