//! The Adam loop: steps, the observer's report after each, the time limit and Stop.

use crate::platform::Instant;
use std::ops::ControlFlow;

use candle_nn::{AdamW, Optimizer, ParamsAdamW};

use crate::math::UnitRandom;

use crate::neural::NeuralError;
use crate::neural::model::Siren;

use super::loss::{Backward, gradients, shard_pools};
use super::sampling::draw_batch;
use super::*;

/// What the observer of a training run sees after each step.
#[derive(Debug, Clone, Copy)]
pub struct StepReport {
    /// Steps done (1 after the first).
    pub step: usize,
    /// Steps asked for.
    pub steps: usize,
    /// Seconds of training so far (data preparation not counted).
    pub train_secs: f64,
    /// Seconds the samples took to prepare, before the first step.
    pub data_secs: f64,
    /// This step's loss terms (before its update).
    pub terms: LossTerms,
}

/// Why a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Ending {
    /// All the steps asked for were taken.
    Finished,
    /// The time limit came first.
    TimeLimit,
    /// The observer asked to stop (Stop in the GUI, Ctrl-C in the CLI).
    Stopped,
}

/// A training run's result.
#[derive(Debug, Clone)]
pub struct Trained {
    /// The model as it is after the last step taken.
    pub model: Siren,
    /// Steps taken.
    pub steps: usize,
    /// Seconds in the training loop.
    pub train_secs: f64,
    /// Seconds preparing the samples (the exact distances of `supervised`).
    pub data_secs: f64,
    /// Each step's loss terms.
    pub history: Vec<LossTerms>,
    /// Why it ended.
    pub ending: Ending,
}

impl Trained {
    /// Mean milliseconds per step.
    pub fn ms_per_step(&self) -> f64 {
        1e3 * self.train_secs / self.steps.max(1) as f64
    }
}

/// Refuses a batch whose step would not fit the memory budget (before any sample is
/// drawn).
pub fn check_training_memory(
    architecture: &crate::neural::Architecture,
    batch: usize,
) -> Result<(), crate::MemoryError> {
    crate::check_memory(
        || {
            format!(
                "training a {} × {} network on batches of {batch} points",
                architecture.layers, architecture.hidden
            )
        },
        architecture.training_bytes(batch),
        "use a smaller batch, hidden width or fewer layers",
    )
}

/// Trains `model` on `data` with `settings`, the batch split over
/// `settings.threads` threads. `observe` is called after every step; returning
/// `Break` ends the run there, keeping the model. A loss that stops being a finite
/// number is an error naming the step (lower the learning rate).
pub fn train(
    model: Siren,
    data: &TrainData,
    settings: &TrainSettings,
    data_secs: f64,
    observe: &mut (dyn FnMut(&StepReport, &Siren) -> ControlFlow<()> + Send),
) -> Result<Trained, NeuralError> {
    settings.validate()?;
    check_training_memory(&model.architecture, settings.batch)?;
    let pools = shard_pools(settings.threads)?;
    let params = ParamsAdamW {
        lr: settings.learning_rate,
        beta1: 0.9,
        beta2: 0.999,
        eps: 1e-8,
        // candle's default is 0.01; the paper's Adam has none.
        weight_decay: 0.0,
    };
    let mut adam = AdamW::new(model.vars().to_vec(), params)?;
    let mut random = UnitRandom::new(settings.seed ^ 0x0062_6174_6368);
    let mut history = Vec::with_capacity(settings.steps.min(1 << 20));
    let start = Instant::now();
    let mut ending = Ending::Finished;
    let mut run = || -> Result<(), NeuralError> {
        for step in 1..=settings.steps {
            let batch = draw_batch(data, settings.objective, settings.batch, &mut random);
            let (grads, terms) = gradients(
                &model,
                &batch,
                settings.objective,
                &settings.weights,
                &pools,
                Backward::Manual,
            )?;
            if !terms.total.is_finite() {
                return Err(NeuralError::Diverged(format!(
                    "the loss became {} at step {step}: lower the learning rate (it is {})",
                    terms.total, settings.learning_rate
                )));
            }
            adam.step(&grads)?;
            history.push(terms);
            let report = StepReport {
                step,
                steps: settings.steps,
                train_secs: start.elapsed().as_secs_f64(),
                data_secs,
                terms,
            };
            if observe(&report, &model).is_break() {
                if step < settings.steps {
                    ending = Ending::Stopped;
                }
                break;
            }
            if settings
                .time_limit_secs
                .is_some_and(|t| report.train_secs >= t)
                && step < settings.steps
            {
                ending = Ending::TimeLimit;
                break;
            }
        }
        Ok(())
    };
    run()?;
    let train_secs = start.elapsed().as_secs_f64();
    // Adam holds the same variables; the model's are the trained ones.
    drop(adam);
    let steps = history.len();
    Ok(Trained {
        model,
        steps,
        train_secs,
        data_secs,
        history,
        ending,
    })
}
