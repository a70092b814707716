//! What a model file records of its training (`train.*` metadata).

use super::*;

/// The training settings a model file records (its `train.*` metadata): what was
/// asked and what was done.
pub fn training_metadata(settings: &TrainSettings, trained: &Trained) -> Vec<(String, String)> {
    let w = settings.weights;
    vec![
        ("objective".into(), settings.objective.id().into()),
        ("steps".into(), trained.steps.to_string()),
        ("steps_asked".into(), settings.steps.to_string()),
        ("batch".into(), settings.batch.to_string()),
        (
            "learning_rate".into(),
            format!("{:?}", settings.learning_rate),
        ),
        ("seed".into(), settings.seed.to_string()),
        ("threads".into(), settings.threads.to_string()),
        (
            "weights".into(),
            format!(
                "{:?},{:?},{:?},{:?}",
                w.surface, w.normal, w.off_surface, w.eikonal
            ),
        ),
        ("train_secs".into(), format!("{:.3}", trained.train_secs)),
    ]
}
