//! The SIREN experiment shared by b5 and `geolab siren train`: samples of a mesh, a
//! fresh model, the Adam loop, the model file's record of it, and the errors of the
//! result against the exact field. Both front-ends call [`fit`] and then [`evaluate`]
//! (after saving, in the CLI, so that an interrupted run keeps its model), so the same
//! settings give the same model and the same figures in both.

use crate::platform::Instant;
use std::ops::ControlFlow;

use crate::mesh::TriMesh;

use super::NeuralError;
use super::evaluate::{Validation, validate};
use super::io::ModelInfo;
use super::model::{Architecture, Normalization, Siren};
use super::train::{StepReport, TrainData, TrainSettings, Trained, train, training_metadata};

/// Validation points per set that a run may ask for.
pub const VALIDATION_POINTS_RANGE: std::ops::RangeInclusive<usize> = 100..=10_000_000;

/// Everything a SIREN experiment depends on.
#[derive(Debug, Clone, PartialEq)]
pub struct FitSettings {
    /// The network.
    pub architecture: Architecture,
    /// The training (its seed also seeds the validation sets).
    pub train: TrainSettings,
    /// Points in each validation set (near the surface, in the box).
    pub validation_points: usize,
}

impl FitSettings {
    /// Checks every number a user could mistype, naming it and its range.
    pub fn validate(&self) -> Result<(), NeuralError> {
        self.architecture.validate()?;
        self.train.validate()?;
        if !VALIDATION_POINTS_RANGE.contains(&self.validation_points) {
            return Err(NeuralError::Invalid(format!(
                "validation points {} is out of range: use {} to {}",
                self.validation_points,
                VALIDATION_POINTS_RANGE.start(),
                VALIDATION_POINTS_RANGE.end()
            )));
        }
        super::train::check_training_memory(&self.architecture, self.train.batch)?;
        crate::check_memory(
            || format!("validating on 2 × {} points", self.validation_points),
            self.validation_bytes(rayon::current_num_threads()),
            "use fewer validation points",
        )?;
        Ok(())
    }

    /// The peak bytes of the validation: both sets with their exact distances (as for
    /// any query, [`crate::sdf::QUERY_BYTES`]), the network's outputs, and the chunks in
    /// flight on `threads` threads.
    pub fn validation_bytes(&self, threads: usize) -> u64 {
        crate::bytes_for(2 * self.validation_points, crate::sdf::QUERY_BYTES + 40, 0)
            .saturating_add(self.architecture.eval_bytes(threads))
    }
}

/// A trained model with what its file records of it.
#[derive(Debug, Clone)]
pub struct Fitted {
    /// The model, its loss history, steps and times.
    pub trained: Trained,
    /// The model file's record: the mesh's hash and name, the training settings.
    pub info: ModelInfo,
}

/// Samples `mesh` for `settings.train.objective`, builds a fresh model and trains it;
/// `observe` sees every step (`Break` ends the run there, keeping the model).
/// `mesh_name` is recorded in the model's metadata.
pub fn fit(
    mesh: &TriMesh,
    mesh_name: &str,
    settings: &FitSettings,
    observe: &mut (dyn FnMut(&StepReport, &Siren) -> ControlFlow<()> + Send),
) -> Result<Fitted, NeuralError> {
    settings.validate()?;
    let train_settings = &settings.train;
    let normalization = Normalization::of_mesh(mesh);
    let model = Siren::new_f32(settings.architecture, normalization, train_settings.seed)?;
    let start = Instant::now();
    let data = TrainData::from_mesh(
        mesh,
        &normalization,
        train_settings.objective,
        train_settings.seed,
    )?;
    let data_secs = start.elapsed().as_secs_f64();
    let trained = train(model, &data, train_settings, data_secs, observe)?;
    let info = ModelInfo {
        mesh_hash: Some(mesh.content_hash_hex()),
        mesh_name: mesh_name.to_owned(),
        training: training_metadata(train_settings, &trained),
        geolab_version: String::new(),
    };
    Ok(Fitted { trained, info })
}

/// The errors of `model` against the exact field of `mesh` on the validation sets of
/// `settings` (seeded by the training seed), with the seconds they took.
pub fn evaluate(
    model: &Siren,
    mesh: &TriMesh,
    settings: &FitSettings,
) -> Result<(Validation, f64), NeuralError> {
    let start = Instant::now();
    let validation = validate(model, mesh, settings.validation_points, settings.train.seed)?;
    Ok((validation, start.elapsed().as_secs_f64()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tiny() -> FitSettings {
        FitSettings {
            architecture: Architecture {
                hidden: 8,
                layers: 1,
                omega0: super::super::OMEGA0,
            },
            train: TrainSettings {
                steps: 4,
                batch: 64,
                threads: 2,
                ..TrainSettings::default()
            },
            validation_points: 200,
        }
    }

    #[test]
    fn a_fit_is_reproducible_and_records_its_settings() {
        let mesh = crate::mesh::procedural::cube();
        let settings = tiny();
        let run = || {
            let fitted = fit(&mesh, "builtin:cube", &settings, &mut |_, _| {
                ControlFlow::Continue(())
            })
            .unwrap();
            let (v, _) = evaluate(&fitted.trained.model, &mesh, &settings).unwrap();
            (fitted, v)
        };
        let (a, va) = run();
        let (b, vb) = run();
        assert_eq!(a.trained.steps, 4);
        assert_eq!(va, vb);
        assert_eq!(
            a.trained.history.last().unwrap().total,
            b.trained.history.last().unwrap().total
        );
        assert_eq!(a.info.mesh_name, "builtin:cube");
        assert_eq!(
            a.info.mesh_hash.as_deref(),
            Some(mesh.content_hash_hex().as_str())
        );
        assert!(
            a.info
                .training
                .iter()
                .any(|(k, v)| k == "steps" && v == "4")
        );
    }

    #[test]
    fn bad_validation_points_are_refused() {
        let mesh = crate::mesh::procedural::cube();
        let settings = FitSettings {
            validation_points: 10,
            ..tiny()
        };
        let err = fit(&mesh, "", &settings, &mut |_, _| ControlFlow::Continue(())).unwrap_err();
        assert!(err.to_string().contains("validation points 10"), "{err}");
    }
}
