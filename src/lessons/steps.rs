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

/// One step of a lesson.
#[derive(Debug, Clone, PartialEq)]
pub struct Step {
    /// The heading text.
    pub title: String,
    /// The Markdown body (preset line removed).
    pub body: String,
    /// `KEY=VALUE` pairs to apply before running.
    pub preset: Vec<String>,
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
            });
            continue;
        }
        let trimmed = line.trim();
        if let (Some(step), Some(rest)) = (steps.last_mut(), trimmed.strip_prefix(PRESET_OPEN)) {
            let rest = rest.strip_suffix(PRESET_CLOSE).unwrap_or(rest);
            step.preset
                .extend(rest.split_whitespace().map(str::to_owned));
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
    }
}
