//! A2 — Laplacian smoothing `p ← p − λ L p`, and the shrinkage it causes.

use crate::lessons::smoothing_run::{describe_smoothing, run_smoothing};

use crate::geometry::Weights;

use super::{
    Inputs, Lesson, LessonError, Outcome, ParamError, ParamKind, ParamSpec, Params, Progress,
    WEIGHTS_PARAM,
};

/// Lesson A2: repeated umbrella smoothing, with volume and size measured per iteration.
#[derive(Debug, Default)]
pub struct LaplacianSmoothing;

/// What an A2 run does, from its parameters (the only place A2 reads them).
#[derive(Debug, Clone, Copy, PartialEq)]
struct LaplacianSettings {
    lambda: f64,
    iterations: usize,
    weights: Weights,
}

impl TryFrom<&Params> for LaplacianSettings {
    type Error = ParamError;
    fn try_from(params: &Params) -> Result<Self, ParamError> {
        Ok(Self {
            lambda: params.float("lambda")?,
            iterations: params.count("iterations")?,
            weights: params.choice("weights")?,
        })
    }
}

const PARAMS: &[ParamSpec] = &[
    ParamSpec {
        id: "lambda",
        label: "λ",
        unit: "",
        kind: ParamKind::Float {
            min: 0.0001,
            max: 1.0,
            default: 0.3,
            log: false,
        },
        help: "step towards the neighbours' mean per iteration (0 < λ ≤ 1)",
        display_only: false,
    },
    ParamSpec {
        id: "iterations",
        label: "iterations",
        unit: "",
        kind: ParamKind::Int {
            min: 0,
            max: 100_000,
            default: 100,
        },
        help: "how many λ passes",
        display_only: false,
    },
    WEIGHTS_PARAM,
];

impl Lesson for LaplacianSmoothing {
    fn id(&self) -> &'static str {
        "a2"
    }
    fn title(&self) -> &'static str {
        "Laplacian smoothing and its shrinkage"
    }
    fn params(&self) -> &'static [ParamSpec] {
        PARAMS
    }
    fn markdown(&self) -> &'static str {
        include_str!("../../lessons/a2_laplacian_smoothing.md")
    }
    fn check_settings(&self, params: &Params) -> Result<(), ParamError> {
        LaplacianSettings::try_from(params).map(drop)
    }
    fn can_stop(&self) -> bool {
        true
    }

    fn estimated_secs(&self, input: &Inputs, params: &Params) -> Option<f64> {
        let settings = LaplacianSettings::try_from(params).ok()?;
        Some(super::smoothing_run::estimated_smoothing_secs(
            input,
            settings.iterations,
            1.0,
        ))
    }

    fn run(
        &self,
        input: &Inputs,
        params: &Params,
        progress: &Progress,
    ) -> Result<Outcome, LessonError> {
        let settings = LaplacianSettings::try_from(params)?;
        let mut outcome = Outcome::default();
        let run = run_smoothing(
            input,
            settings.weights,
            &[settings.lambda],
            settings.iterations,
            progress,
            &mut outcome,
        )?;
        describe_smoothing(input, run, &mut outcome)?;
        Ok(outcome)
    }
}
