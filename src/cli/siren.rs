//! `geolab siren train`, `geolab bench siren`, and the `siren` method of `geolab sdf`
//! and `geolab bench sdf`.

use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, anyhow, bail};

use crate::math::DVec3;
use crate::mesh::{TriMesh, load_mesh};
use crate::neural::{
    self, Architecture, FitSettings, LossWeights, Normalization, Objective, Siren, TrainData,
    TrainSettings,
};

use super::{CliResult, Failure, interrupt};

/// `geolab siren …`.
#[derive(Debug, clap::Subcommand)]
pub enum SirenCommand {
    /// Train a SIREN on a mesh and save it (safetensors); Ctrl-C saves what is trained.
    Train(TrainArgs),
}

/// The network's and the training's settings, shared by `siren train` and `bench siren`.
#[derive(Debug, Clone, clap::Args)]
pub struct NetArgs {
    /// siren (the paper's loss on an oriented point cloud) or supervised (exact
    /// distances from the BVH engine).
    #[arg(long, default_value = "siren")]
    pub objective: String,
    /// Width of the sine layers.
    #[arg(long, default_value_t = 128)]
    pub hidden: usize,
    /// Sine layers after the first (3: five linear layers, four sines).
    #[arg(long, default_value_t = 3)]
    pub layers: usize,
}

impl NetArgs {
    fn objective(&self) -> anyhow::Result<Objective> {
        Objective::from_id(&self.objective).ok_or_else(|| {
            anyhow!(
                "unknown objective `{}`; use siren or supervised",
                self.objective
            )
        })
    }

    fn architecture(&self) -> anyhow::Result<Architecture> {
        let a = Architecture {
            hidden: self.hidden,
            layers: self.layers,
            omega0: neural::OMEGA0,
        };
        a.validate()?;
        Ok(a)
    }
}

/// `geolab siren train`.
#[derive(Debug, clap::Args)]
pub struct TrainArgs {
    /// An OBJ path or `builtin:NAME`.
    pub mesh: String,
    #[command(flatten)]
    pub net: NetArgs,
    /// Adam steps.
    #[arg(long, default_value_t = 1500)]
    pub steps: usize,
    /// Surface points per step (as many off-surface points join them).
    #[arg(long, default_value_t = 4096)]
    pub batch: usize,
    /// Adam's learning rate (no weight decay).
    #[arg(long, default_value_t = 1e-4)]
    pub lr: f64,
    /// Seeds the initial weights and the samples.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Stop after this many seconds of training and keep the model.
    #[arg(long, value_name = "SECS")]
    pub time_limit: Option<f64>,
    /// Threads: the batch is split in this many shards. The shards fix the order of the
    /// sums, so a seed gives the same model on any machine for the same count.
    #[arg(long, default_value_t = 2)]
    pub threads: usize,
    /// Loss weights `surface,normal,off_surface,eikonal` (the reference's 3e3,1e2,1e2,5e1).
    #[arg(long, value_name = "S,N,O,E")]
    pub weights: Option<String>,
    /// Validation points in each set (near the surface, in the box).
    #[arg(long, default_value_t = 20_000)]
    pub validation_points: usize,
    /// The model file to write.
    #[arg(long, value_name = "MODEL.safetensors")]
    pub out: PathBuf,
    /// Print one JSON object with the figures.
    #[arg(long)]
    pub json: bool,
}

fn default_threads() -> usize {
    std::thread::available_parallelism().map_or(1, usize::from)
}

fn parse_weights(text: &str) -> anyhow::Result<LossWeights> {
    let v: Vec<f64> = text
        .split(',')
        .map(|s| s.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| {
            anyhow!("--weights `{text}` is not four numbers S,N,O,E (e.g. 3e3,1e2,1e2,5e1)")
        })?;
    let [surface, normal, off_surface, eikonal] = v[..] else {
        bail!(
            "--weights `{text}` has {} numbers; give four: surface,normal,off_surface,eikonal",
            v.len()
        );
    };
    Ok(LossWeights {
        surface,
        normal,
        off_surface,
        eikonal,
    })
}

pub(crate) fn siren_command(command: &SirenCommand) -> CliResult {
    match command {
        SirenCommand::Train(args) => train(args),
    }
}

/// `geolab siren train`'s settings from its flags.
fn fit_settings(args: &TrainArgs) -> anyhow::Result<FitSettings> {
    let settings = FitSettings {
        architecture: args.net.architecture()?,
        train: TrainSettings {
            objective: args.net.objective()?,
            steps: args.steps,
            batch: args.batch,
            learning_rate: args.lr,
            seed: args.seed,
            time_limit_secs: args.time_limit,
            threads: args.threads,
            weights: match &args.weights {
                Some(text) => parse_weights(text)?,
                None => LossWeights::REFERENCE,
            },
        },
        validation_points: args.validation_points,
    };
    settings.train.validate()?;
    let range = neural::VALIDATION_POINTS_RANGE;
    if !range.contains(&args.validation_points) {
        bail!(
            "--validation-points must be from {} to {}, got {}",
            range.start(),
            range.end(),
            args.validation_points
        );
    }
    Ok(settings)
}

fn train(args: &TrainArgs) -> CliResult {
    let fit_settings = fit_settings(args)?;
    let (objective, architecture) = (fit_settings.train.objective, fit_settings.architecture);
    let settings = &fit_settings.train;
    super::check_binary_output(&args.out, "the model (safetensors)")?;
    let mesh = load_mesh(&args.mesh).map_err(anyhow::Error::from)?;
    for note in crate::lessons::orientation_notes(&mesh, true, true) {
        eprintln!("warning: {note}");
    }
    let bar = indicatif::ProgressBar::new(settings.steps as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:40} {pos}/{len} steps  {msg}  (Ctrl-C saves and stops)",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar.set_message(if objective == Objective::Supervised {
        "exact distances for the samples…"
    } else {
        ""
    });
    let (job, progress) = interrupt::Cancellable::new(|cancel| {
        crate::lessons::Progress::new(cancel, std::sync::Arc::new(|_, _| {}))
    });
    let feed = bar.clone();
    let fitted = neural::fit(&mesh, &args.mesh, &fit_settings, &mut |report, _| {
        feed.set_position(report.step as u64);
        if report.step % 10 == 0 || report.step == 1 {
            feed.set_message(format!("loss {:.4e}", report.terms.total));
        }
        if progress.is_cancelled() {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    });
    bar.finish_and_clear();
    let fitted = fitted.map_err(anyhow::Error::from)?;
    let interrupted = interrupt::interrupted();
    // Saved before the validation: an interrupted run keeps its model.
    neural::save(&fitted.trained.model, &fitted.info, &args.out)
        .map_err(|e| Failure::Output(anyhow!("{e}")))?;
    drop(job);
    let trained = &fitted.trained;
    if interrupted {
        return Err(Failure::Interrupted(format!(
            "interrupted (Ctrl-C): saved the model after {} of {} steps to {}",
            trained.steps,
            settings.steps,
            super::shown_path(&args.out)
        )));
    }
    let (v, validation_secs) =
        neural::evaluate(&trained.model, &mesh, &fit_settings).map_err(anyhow::Error::from)?;
    let last = trained.history.last().copied().unwrap_or_default();
    let ending = match trained.ending {
        neural::Ending::Finished => "finished",
        neural::Ending::TimeLimit => "time_limit",
        neural::Ending::Stopped => "stopped",
    };
    if args.json {
        let mut loss = serde_json::Map::new();
        for (name, value) in last.named(objective) {
            loss.insert(name.into(), value.into());
        }
        let report = serde_json::json!({
            "mesh": args.mesh,
            "objective": objective.id(),
            "hidden": architecture.hidden,
            "layers": architecture.layers,
            "threads": settings.threads,
            "batch": settings.batch,
            "steps": trained.steps,
            "ending": ending,
            "train_secs": trained.train_secs,
            "data_secs": trained.data_secs,
            "ms_per_step": trained.ms_per_step(),
            "loss": loss,
            "mae_near": v.mae_near,
            "mae_box": v.mae_box,
            "max_error": v.max_error,
            "sign_error_rate": v.sign_error_rate,
            "eikonal_residual": v.eikonal_residual,
            "diagonal": v.diagonal,
            "validation_points": v.points,
            "validation_secs": validation_secs,
            "model": super::shown_path(&args.out),
        });
        println!(
            "{}",
            serde_json::to_string_pretty(&report).map_err(|e| Failure::Output(e.into()))?
        );
    } else {
        let pct = |x: f64| 100.0 * x / v.diagonal.max(f64::MIN_POSITIVE);
        println!(
            "trained {} steps ({ending}) of {} on {} in {:.1} s ({:.1} ms/step, {} thread(s)); samples {:.2} s",
            trained.steps,
            objective.id(),
            args.mesh,
            trained.train_secs,
            trained.ms_per_step(),
            settings.threads,
            trained.data_secs
        );
        let terms: Vec<String> = last
            .named(objective)
            .iter()
            .map(|(n, v)| format!("{n} {v:.4e}"))
            .collect();
        println!("final loss: {}", terms.join(", "));
        println!(
            "validation ({} points each): mae_near {:.3e} ({:.3} % of the diagonal), mae_box {:.3e} ({:.3} %), max {:.3e}, sign errors {:.2} %, eikonal residual {:.3}",
            v.points,
            v.mae_near,
            pct(v.mae_near),
            v.mae_box,
            pct(v.mae_box),
            v.max_error,
            100.0 * v.sign_error_rate,
            v.eikonal_residual
        );
    }
    eprintln!("wrote {}", super::shown_path(&args.out));
    Ok(())
}

/// Loads a model for `mesh`, warning when it was trained on another mesh.
pub(crate) fn load_model_for(
    path: &Path,
    mesh: &TriMesh,
    mesh_name: &str,
) -> anyhow::Result<Siren> {
    let (model, info) = neural::load(path)?;
    if let Some(hash) = &info.mesh_hash
        && *hash != mesh.content_hash_hex()
    {
        eprintln!(
            "warning: {} was trained on {} (another mesh than {mesh_name}): its distances are that mesh's",
            path.display(),
            if info.mesh_name.is_empty() {
                "an unnamed mesh"
            } else {
                &info.mesh_name
            }
        );
    }
    Ok(model)
}

/// `geolab bench siren`.
#[derive(Debug, clap::Args)]
pub struct BenchSirenArgs {
    #[command(flatten)]
    pub net: NetArgs,
    /// Surface points per step (as many off-surface points join them).
    #[arg(long, default_value_t = 4096)]
    pub batch: usize,
    /// Timed training steps (after 3 untimed ones).
    #[arg(long, default_value_t = 30)]
    pub steps: usize,
    /// Thread counts to time, comma-separated (default: 1 and all cores).
    #[arg(long)]
    pub threads: Option<String>,
    /// The CSV to write: threads,hidden,layers,batch,ms_per_step,inference_points_per_sec.
    #[arg(long, value_name = "FILE.csv")]
    pub out: PathBuf,
}

/// Points timed for inference (16 chunks of [`neural::EVAL_CHUNK`]).
const INFERENCE_POINTS: usize = 16 * neural::EVAL_CHUNK;

pub(crate) fn bench_siren(args: &BenchSirenArgs) -> CliResult {
    let objective = args.net.objective()?;
    let architecture = args.net.architecture()?;
    let threads: Vec<usize> = match &args.threads {
        Some(text) => text
            .split(',')
            .map(|t| {
                t.trim()
                    .parse::<usize>()
                    .ok()
                    .filter(|n| (1..=256).contains(n))
            })
            .collect::<Option<_>>()
            .ok_or_else(|| {
                anyhow!("--threads `{text}` is not a list of counts from 1 to 256 (e.g. 1,2)")
            })?,
        None => {
            let all = default_threads();
            if all > 1 { vec![1, all] } else { vec![1] }
        }
    };
    super::ensure_input((1..=10_000).contains(&args.steps), || {
        format!("--steps must be from 1 to 10000, got {}", args.steps)
    })?;
    super::check_output(&args.out)?;
    let data = TrainData::Sphere { radius: 0.5 };
    let mut rng = crate::math::UnitRandom::new(0x5eed);
    let inference: Vec<DVec3> = (0..INFERENCE_POINTS)
        .map(|_| DVec3::new(rng.next_f64(), rng.next_f64(), rng.next_f64()) * 2.0 - DVec3::ONE)
        .collect();
    let mut text =
        String::from("threads,hidden,layers,batch,ms_per_step,inference_points_per_sec\n");
    for &n in &threads {
        let settings = TrainSettings {
            objective,
            steps: args.steps + 3,
            batch: args.batch,
            threads: n,
            ..TrainSettings::default()
        };
        settings.validate().map_err(anyhow::Error::from)?;
        let model = Siren::new_f32(architecture, Normalization::IDENTITY, 1)
            .map_err(anyhow::Error::from)?;
        let mut warm_end = None;
        let trained = neural::train(model, &data, &settings, 0.0, &mut |report, _| {
            if report.step == 3 {
                warm_end = Some(report.train_secs);
            }
            ControlFlow::Continue(())
        })
        .map_err(anyhow::Error::from)?;
        let ms_per_step = 1e3 * (trained.train_secs - warm_end.unwrap_or(0.0)) / args.steps as f64;
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .context("cannot start the thread pool")?;
        let mut best = f64::INFINITY;
        for _ in 0..3 {
            let start = Instant::now();
            pool.install(|| trained.model.try_distances(&inference))
                .map_err(anyhow::Error::from)?;
            best = best.min(start.elapsed().as_secs_f64());
        }
        let line = format!(
            "{n},{},{},{},{ms_per_step:.2},{:.0}\n",
            architecture.hidden,
            architecture.layers,
            args.batch,
            INFERENCE_POINTS as f64 / best
        );
        eprint!("{line}");
        text.push_str(&line);
    }
    super::write_bench_csv(&args.out, &text)
}
