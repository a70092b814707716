//! Training a SIREN: the two objectives, their samples, and the Adam loop.
//!
//! Every quantity inside is in network coordinates (see
//! [`Normalization`](crate::neural::Normalization)): distances there are mesh distances times
//! the scale, and gradients are the same in both.
//!
//! In four files: the samples ([`sampling`]), the sharded loss and its gradients
//! (`loss`), the Adam loop ([`run`]) and what a model file records of it
//! ([`metadata`]).

mod loss;
pub mod metadata;
pub mod run;
pub mod sampling;

pub use metadata::training_metadata;
pub use run::{Ending, StepReport, Trained, check_training_memory, train};
pub use sampling::{MeshSamples, SUPERVISED_BAND, TrainData};

use crate::neural::NeuralError;

crate::id_enum! {
    /// What the network is trained to satisfy.
    #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
    pub enum Objective {
        /// The SIREN paper's loss on an oriented point cloud: |f| and 1 − cos(∇f, n) on
        /// surface points, exp(−100 |f|) off the surface, and the eikonal term everywhere.
        Siren = "siren",
        /// Regression on exact signed distances (BVH + pseudonormal) at points near the
        /// surface and uniform in the box, plus the eikonal term.
        Supervised = "supervised",
    }
}

/// The loss weights. `surface` weighs |f| on the surface (`siren`) or |f − d| at
/// every point (`supervised`); `normal` and `off_surface` are used by `siren` only.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LossWeights {
    /// |f| on the surface, or |f − d| (the reference code's 3e3).
    pub surface: f64,
    /// 1 − cos(∇f, n) on the surface (1e2).
    pub normal: f64,
    /// exp(−100 |f|) off the surface (1e2).
    pub off_surface: f64,
    /// | |∇f| − 1 | everywhere (5e1).
    pub eikonal: f64,
}

impl LossWeights {
    /// The reference code's weights (the function `sdf` in `loss_functions.py`, which
    /// `train_sdf.py` uses as `loss_fn = loss_functions.sdf`: `sdf` × 3e3,
    /// `normal_constraint` × 1e2, `inter` × 1e2, `grad_constraint` × 5e1).
    pub const REFERENCE: Self = Self {
        surface: 3e3,
        normal: 1e2,
        off_surface: 1e2,
        eikonal: 5e1,
    };
}

/// How to train.
#[derive(Debug, Clone, PartialEq)]
pub struct TrainSettings {
    /// The loss.
    pub objective: Objective,
    /// Adam steps.
    pub steps: usize,
    /// Surface (or near-surface) points per step; as many off-surface points join them.
    pub batch: usize,
    /// Adam's learning rate (β 0.9 / 0.999, ε 1e-8, no weight decay).
    pub learning_rate: f64,
    /// Seeds the initial weights and every sample.
    pub seed: u64,
    /// Stop after this many seconds of training (the model so far is kept).
    pub time_limit_secs: Option<f64>,
    /// Threads: the batch is split into this many shards, whose gradients are summed.
    pub threads: usize,
    /// The loss weights.
    pub weights: LossWeights,
}

impl Default for TrainSettings {
    fn default() -> Self {
        Self {
            objective: Objective::Siren,
            steps: 1500,
            batch: 4096,
            learning_rate: 1e-4,
            seed: 1,
            time_limit_secs: None,
            threads: 1,
            weights: LossWeights::REFERENCE,
        }
    }
}

impl TrainSettings {
    /// Checks every number a user could mistype, naming it and its range.
    pub fn validate(&self) -> Result<(), NeuralError> {
        let bad = |what: String| Err(NeuralError::Invalid(what));
        if !(1..=10_000_000).contains(&self.steps) {
            return bad(format!(
                "steps {} is out of range: use 1 to 10,000,000",
                self.steps
            ));
        }
        if !(1..=1_000_000).contains(&self.batch) {
            return bad(format!(
                "batch {} is out of range: use 1 to 1,000,000 points (the reference uses 4096 to 16384)",
                self.batch
            ));
        }
        if !(self.learning_rate.is_finite()
            && self.learning_rate > 0.0
            && self.learning_rate <= 1.0)
        {
            return bad(format!(
                "learning rate {} is out of range: use a number in (0, 1] (the reference uses 1e-4)",
                self.learning_rate
            ));
        }
        if let Some(t) = self.time_limit_secs
            && !(t.is_finite() && t > 0.0)
        {
            return bad(format!(
                "time limit {t} s is not a positive number of seconds"
            ));
        }
        if !(1..=256).contains(&self.threads) {
            return bad(format!(
                "threads {} is out of range: use 1 to 256",
                self.threads
            ));
        }
        let w = self.weights;
        for (name, v) in [
            ("surface", w.surface),
            ("normal", w.normal),
            ("off-surface", w.off_surface),
            ("eikonal", w.eikonal),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return bad(format!(
                    "the {name} loss weight {v} must be a finite number ≥ 0"
                ));
            }
        }
        Ok(())
    }
}

/// One step's weighted loss terms (each already multiplied by its weight).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct LossTerms {
    /// The sum of the others.
    pub total: f64,
    /// |f| on the surface (`siren`), or |f − d| (`supervised`).
    pub surface: f64,
    /// 1 − cos(∇f, n) (`siren` only; 0 otherwise).
    pub normal: f64,
    /// exp(−100 |f|) off the surface (`siren` only; 0 otherwise).
    pub off_surface: f64,
    /// | |∇f| − 1 |.
    pub eikonal: f64,
}

impl LossTerms {
    /// The terms the objective has, with their names (for plots, logs and JSON).
    pub fn named(&self, objective: Objective) -> Vec<(&'static str, f64)> {
        match objective {
            Objective::Siren => vec![
                ("loss_total", self.total),
                ("loss_surface", self.surface),
                ("loss_normal", self.normal),
                ("loss_off_surface", self.off_surface),
                ("loss_eikonal", self.eikonal),
            ],
            Objective::Supervised => vec![
                ("loss_total", self.total),
                ("loss_distance", self.surface),
                ("loss_eikonal", self.eikonal),
            ],
        }
    }
}

#[cfg(test)]
mod tests {
    use std::ops::ControlFlow;

    use candle_core::{DType, Device, Tensor};

    use super::loss::*;
    use super::sampling::*;
    use super::*;
    use crate::math::{DVec3, UnitRandom};
    use crate::neural::model::{Architecture, Normalization, Siren};

    fn tiny(hidden: usize, layers: usize, dtype: DType, seed: u64) -> Siren {
        let arch = Architecture {
            hidden,
            layers,
            omega0: 30.0,
        };
        Siren::new(arch, Normalization::IDENTITY, seed, dtype).expect("a model")
    }

    /// The loss of `model` on `batch`, in f64.
    fn loss(model: &Siren, batch: &Batch, objective: Objective) -> f64 {
        let pools = shard_pools(1).expect("a pool");
        let (_, terms) = gradients(
            model,
            batch,
            objective,
            &LossWeights::REFERENCE,
            &pools,
            Backward::Manual,
        )
        .expect("a loss");
        terms.total
    }

    #[test]
    fn weight_gradients_of_both_losses_are_finite_differences() -> candle_core::Result<()> {
        let data = TrainData::Sphere { radius: 0.5 };
        for objective in Objective::ALL {
            let model = tiny(6, 2, DType::F64, 3);
            let batch = draw_batch(&data, objective, 5, &mut UnitRandom::new(11));
            let (one, two) = (
                shard_pools(1).expect("a pool"),
                shard_pools(2).expect("pools"),
            );
            let w = &LossWeights::REFERENCE;
            let (grads, _) = gradients(&model, &batch, objective, w, &one, Backward::Manual)?;
            // Two shards give the same summed gradient, and candle's autograd through
            // the unfused network the same as the hand-written backward.
            let (grads2, _) = gradients(&model, &batch, objective, w, &two, Backward::Manual)?;
            let (oracle, _) = gradients(&model, &batch, objective, w, &one, Backward::Autograd)?;
            // The web page's two shards in turn on one thread: the same sums, bit for
            // bit, as two shards on two threads.
            let (in_turn, _) = gradients(
                &model,
                &batch,
                objective,
                w,
                &Shards::InTurn(2),
                Backward::Manual,
            )?;
            // A variable's gradient in `store`, flattened.
            let flat = |store: &candle_core::backprop::GradStore,
                        var: &candle_core::Var|
             -> candle_core::Result<Vec<f64>> {
                store
                    .get(var.as_tensor())
                    .expect("a gradient")
                    .flatten_all()?
                    .to_vec1()
            };
            for var in model.vars() {
                assert_eq!(flat(&grads2, var)?, flat(&in_turn, var)?, "{objective:?}");
            }
            let mut checked = 0;
            for var in model.vars() {
                let g = flat(&grads, var)?;
                let g2 = flat(&grads2, var)?;
                let auto = flat(&oracle, var)?;
                for (m, a) in g.iter().zip(&auto) {
                    assert!(
                        (m - a).abs() < 1e-9 * (1.0 + a.abs()),
                        "{objective:?}: manual {m} vs autograd {a}"
                    );
                }
                let original = var.as_tensor().copy()?;
                let values: Vec<f64> = original.flatten_all()?.to_vec1()?;
                for i in (0..values.len()).step_by(3) {
                    let h = 1e-6;
                    let mut bumped = values.clone();
                    bumped[i] += h;
                    var.set(&Tensor::from_vec(
                        bumped.clone(),
                        original.shape(),
                        &Device::Cpu,
                    )?)?;
                    let up = loss(&model, &batch, objective);
                    bumped[i] -= 2.0 * h;
                    var.set(&Tensor::from_vec(bumped, original.shape(), &Device::Cpu)?)?;
                    let down = loss(&model, &batch, objective);
                    var.set(&original)?;
                    let fd = (up - down) / (2.0 * h);
                    let tol = 1e-5 * (1.0 + fd.abs());
                    assert!(
                        (fd - g[i]).abs() < tol,
                        "{objective:?} element {i}: fd {fd} vs {}",
                        g[i]
                    );
                    assert!((g2[i] - g[i]).abs() < 1e-9 * (1.0 + g[i].abs()));
                    checked += 1;
                }
            }
            assert!(checked > 20, "{checked} weights checked");
        }
        Ok(())
    }

    #[test]
    fn a_tiny_model_learns_a_sphere() -> Result<(), NeuralError> {
        let model = tiny(32, 1, DType::F32, 5);
        let settings = TrainSettings {
            objective: Objective::Supervised,
            steps: 500,
            batch: 256,
            learning_rate: 1e-3,
            ..TrainSettings::default()
        };
        let data = TrainData::Sphere { radius: 0.5 };
        let trained = train(model, &data, &settings, 0.0, &mut |_, _| {
            ControlFlow::Continue(())
        })?;
        assert_eq!((trained.steps, trained.ending), (500, Ending::Finished));
        let mut random = UnitRandom::new(99);
        let points: Vec<DVec3> = (0..2000).map(|_| uniform_cube(&mut random) * 0.8).collect();
        let f = trained.model.try_distances(&points)?;
        let mae = points
            .iter()
            .zip(&f)
            .map(|(p, f)| (f - (p.length() - 0.5)).abs())
            .sum::<f64>()
            / 2000.0;
        assert!(mae < 0.01, "mean error {mae} after 500 steps");
        let first = trained.history[0].total;
        assert!(
            trained.history[499].total < 0.1 * first,
            "the loss went from {first} to {}",
            trained.history[499].total
        );
        Ok(())
    }

    #[test]
    fn the_same_seed_trains_the_same_model() -> Result<(), NeuralError> {
        let settings = TrainSettings {
            steps: 20,
            batch: 64,
            threads: 2,
            ..TrainSettings::default()
        };
        let data = TrainData::Sphere { radius: 0.5 };
        let run = |seed| -> Result<Vec<f64>, NeuralError> {
            let trained = train(
                tiny(8, 1, DType::F32, seed),
                &data,
                &TrainSettings {
                    seed,
                    ..settings.clone()
                },
                0.0,
                &mut |_, _| ControlFlow::Continue(()),
            )?;
            trained
                .model
                .try_distances(&[DVec3::new(0.1, 0.2, 0.3), DVec3::new(-0.5, 0.0, 0.4)])
        };
        assert_eq!(run(3)?, run(3)?);
        assert_ne!(run(3)?, run(4)?);
        Ok(())
    }

    #[test]
    fn stop_keeps_the_steps_taken_and_bad_settings_are_refused() -> Result<(), NeuralError> {
        let settings = TrainSettings {
            steps: 50,
            batch: 16,
            ..TrainSettings::default()
        };
        let data = TrainData::Sphere { radius: 0.5 };
        let trained = train(
            tiny(8, 1, DType::F32, 1),
            &data,
            &settings,
            0.0,
            &mut |r, _| {
                if r.step == 7 {
                    ControlFlow::Break(())
                } else {
                    ControlFlow::Continue(())
                }
            },
        )?;
        assert_eq!((trained.steps, trained.ending), (7, Ending::Stopped));
        for bad in [
            TrainSettings {
                learning_rate: 0.0,
                ..settings.clone()
            },
            TrainSettings {
                batch: 0,
                ..settings.clone()
            },
            TrainSettings {
                threads: 0,
                ..settings.clone()
            },
            TrainSettings {
                time_limit_secs: Some(f64::NAN),
                ..settings.clone()
            },
        ] {
            let e = train(tiny(8, 1, DType::F32, 1), &data, &bad, 0.0, &mut |_, _| {
                ControlFlow::Continue(())
            });
            assert!(matches!(e, Err(NeuralError::Invalid(_))), "{bad:?}");
        }
        Ok(())
    }
}
