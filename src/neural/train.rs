//! Training a SIREN: the two objectives, their samples, and the Adam loop.
//!
//! Every quantity inside is in network coordinates (see
//! [`Normalization`]): distances there are mesh distances times
//! the scale, and gradients are the same in both.

use std::ops::ControlFlow;
use std::time::Instant;

use candle_core::backprop::GradStore;
use candle_core::{DType, Device, Tensor};
use candle_nn::{AdamW, Optimizer, ParamsAdamW};

use crate::math::{DVec3, UnitRandom};
use crate::mesh::TriMesh;
use crate::sdf::{SdfMethod, Sign, box_queries, signed_distance};

use super::NeuralError;
use super::model::{Architecture, Normalization, Siren};

/// What the network is trained to satisfy.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Objective {
    /// The SIREN paper's loss on an oriented point cloud: |f| and 1 − cos(∇f, n) on
    /// surface points, exp(−100 |f|) off the surface, and the eikonal term everywhere.
    Siren,
    /// Regression on exact signed distances (BVH + pseudonormal) at points near the
    /// surface and uniform in the box, plus the eikonal term.
    Supervised,
}

impl Objective {
    /// Both, in the CLI's order.
    pub const ALL: [Self; 2] = [Self::Siren, Self::Supervised];
    /// Their CLI names.
    pub const IDS: [&'static str; 2] = ["siren", "supervised"];

    /// The CLI name.
    pub const fn id(self) -> &'static str {
        match self {
            Self::Siren => "siren",
            Self::Supervised => "supervised",
        }
    }

    /// Parses a CLI name.
    pub fn from_id(id: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|o| o.id() == id)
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
    /// The reference code's weights (`sdf_loss` in `loss_functions.py`).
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

/// What the samples are drawn from.
#[derive(Debug, Clone)]
pub enum TrainData {
    /// A mesh, as an oriented point cloud (`siren`) or with a pool of exact distances
    /// (`supervised`), in network coordinates.
    Mesh(MeshSamples),
    /// The PyTorch peer's benchmark data: a sphere of this radius about the origin in
    /// [−1, 1]³ (its exact distance is |x| − r).
    Sphere {
        /// The radius, in network coordinates.
        radius: f64,
    },
}

/// A mesh's samples in network coordinates.
#[derive(Debug, Clone)]
pub struct MeshSamples {
    triangles: Vec<[DVec3; 3]>,
    normals: Vec<DVec3>,
    /// Cumulative face areas, for area-weighted sampling.
    cumulative_area: Vec<f64>,
    /// `supervised` only: points with their exact signed distance (network units).
    pool: Vec<(DVec3, f64)>,
    /// How many of `pool`'s points are near the surface (the rest are uniform in the box).
    pool_near: usize,
    /// Where off-surface points are drawn: the mesh's box grown by 10 % of its diagonal
    /// on every side (the validation box), in network coordinates, as `(min, max)`.
    off_box: (DVec3, DVec3),
}

/// Pool points for `supervised`, near the surface and in the box alike.
const POOL_POINTS: usize = 200_000;

/// `supervised` draws its near-surface points within ± this fraction of the bounding
/// box's diagonal along the face normal (the validation band is ±2 %).
pub const SUPERVISED_BAND: f64 = 0.025;

impl TrainData {
    /// The samples of `mesh` for `objective`; `supervised` computes its pool of exact
    /// distances here (timed by the caller as data preparation, not training).
    pub fn from_mesh(
        mesh: &TriMesh,
        normalization: &Normalization,
        objective: Objective,
        seed: u64,
    ) -> Result<Self, NeuralError> {
        if mesh.face_count() == 0 {
            return Err(NeuralError::Invalid(
                "the mesh has no faces to sample".into(),
            ));
        }
        let mut triangles = Vec::with_capacity(mesh.face_count());
        let mut normals = Vec::with_capacity(mesh.face_count());
        let mut cumulative_area = Vec::with_capacity(mesh.face_count());
        let mut total = 0.0;
        for f in 0..mesh.face_count() {
            let t = mesh.triangle(f).map(|p| normalization.to_net(p));
            let cross = (t[1] - t[0]).cross(t[2] - t[0]);
            total += 0.5 * cross.length();
            triangles.push(t);
            normals.push(cross.normalize_or_zero());
            cumulative_area.push(total);
        }
        if total.is_nan() || total <= 0.0 {
            return Err(NeuralError::Invalid(
                "the mesh has zero surface area: there is no surface to learn".into(),
            ));
        }
        // Off-surface points fill the validation box (the reference code uses
        // [−1, 1]³, which leaves the margin around the mesh untrained).
        let bounds = mesh.bounding_box();
        let pad = DVec3::splat(0.1 * bounds.diagonal());
        let off_box = (
            normalization.to_net(bounds.min - pad),
            normalization.to_net(bounds.max + pad),
        );
        let mut samples = MeshSamples {
            triangles,
            normals,
            cumulative_area,
            pool: Vec::new(),
            pool_near: 0,
            off_box,
        };
        if objective == Objective::Supervised {
            let mut random = UnitRandom::new(seed ^ 0x706f_6f6c);
            let diag = mesh.bounding_box().diagonal();
            let mut points: Vec<DVec3> = (0..POOL_POINTS)
                .map(|_| {
                    let (p, n) = samples.surface_point(&mut random);
                    let offset = (2.0 * random.next_f64() - 1.0)
                        * SUPERVISED_BAND
                        * diag
                        * normalization.scale;
                    p + n * offset
                })
                .map(|p| p / normalization.scale + normalization.center)
                .collect();
            points.extend(box_queries(
                &mesh.bounding_box(),
                POOL_POINTS,
                seed ^ 0x0062_6f78,
            ));
            let (exact, _) = signed_distance(mesh, &points, SdfMethod::Bvh, Sign::Pseudonormal);
            samples.pool = points
                .iter()
                .zip(&exact)
                .map(|(&p, s)| (normalization.to_net(p), s.sdf * normalization.scale))
                .collect();
            samples.pool_near = POOL_POINTS;
        }
        Ok(Self::Mesh(samples))
    }
}

impl MeshSamples {
    /// An area-weighted point of the surface with its face normal.
    fn surface_point(&self, random: &mut UnitRandom) -> (DVec3, DVec3) {
        let total = *self.cumulative_area.last().expect("a mesh has faces");
        let target = random.next_f64() * total;
        let f = self
            .cumulative_area
            .partition_point(|&a| a <= target)
            .min(self.triangles.len() - 1);
        let [a, b, c] = self.triangles[f];
        let (r1, r2) = (random.next_f64().sqrt(), random.next_f64());
        (
            a * (1.0 - r1) + b * (r1 * (1.0 - r2)) + c * (r1 * r2),
            self.normals[f],
        )
    }
}

/// One step's points: `surface` first, then as many `off` points.
struct Batch {
    points: Vec<f64>,
    /// `siren`: the surface points' normals (`[surface, 3]`).
    normals: Vec<f64>,
    /// `supervised`: every point's exact distance.
    targets: Vec<f64>,
    surface: usize,
}

fn uniform_cube(random: &mut UnitRandom) -> DVec3 {
    DVec3::new(random.next_f64(), random.next_f64(), random.next_f64()) * 2.0 - DVec3::ONE
}

fn draw_batch(data: &TrainData, objective: Objective, n: usize, random: &mut UnitRandom) -> Batch {
    let mut batch = Batch {
        points: Vec::with_capacity(6 * n),
        normals: Vec::with_capacity(3 * n),
        targets: Vec::with_capacity(2 * n),
        surface: n,
    };
    let push = |batch: &mut Batch, p: DVec3| batch.points.extend(p.to_array());
    match (data, objective) {
        (TrainData::Mesh(mesh), Objective::Siren) => {
            for _ in 0..n {
                let (p, normal) = mesh.surface_point(random);
                push(&mut batch, p);
                batch.normals.extend(normal.to_array());
            }
            let (lo, hi) = mesh.off_box;
            for _ in 0..n {
                let t = DVec3::new(random.next_f64(), random.next_f64(), random.next_f64());
                push(&mut batch, lo + (hi - lo) * t);
            }
        }
        (TrainData::Mesh(mesh), Objective::Supervised) => {
            assert!(
                mesh.pool_near > 0 && mesh.pool.len() > mesh.pool_near,
                "supervised training needs the samples built for it (TrainData::from_mesh with Objective::Supervised)"
            );
            let (near, far) = mesh.pool.split_at(mesh.pool_near);
            for part in [near, far] {
                for _ in 0..n {
                    let i = ((random.next_f64() * part.len() as f64) as usize).min(part.len() - 1);
                    push(&mut batch, part[i].0);
                    batch.targets.push(part[i].1);
                }
            }
        }
        (TrainData::Sphere { radius }, _) => {
            for _ in 0..n {
                let d = loop {
                    let d = uniform_cube(random);
                    let l = d.length();
                    if l > 1e-3 && l <= 1.0 {
                        break d / l;
                    }
                };
                push(&mut batch, d * *radius);
                batch.normals.extend(d.to_array());
                batch.targets.push(0.0);
            }
            for _ in 0..n {
                let p = uniform_cube(random);
                push(&mut batch, p);
                batch.targets.push(p.length() - radius);
            }
        }
    }
    batch
}

/// Rows `[start, start + len)` of a flat `[rows, width]` buffer as a tensor.
fn rows(
    flat: &[f64],
    width: usize,
    start: usize,
    len: usize,
    dtype: DType,
) -> candle_core::Result<Tensor> {
    Tensor::from_slice(
        &flat[start * width..(start + len) * width],
        (len, width),
        &Device::Cpu,
    )?
    .to_dtype(dtype)
}

/// One shard of a batch: surface rows `[s0, s0 + ns)` and off rows `[o0, o0 + no)`,
/// and the whole batch's row count (the means divide by it).
#[derive(Debug, Clone, Copy)]
struct Shard {
    surface: (usize, usize),
    off: (usize, usize),
    total_rows: usize,
}

/// The input rows of `shard` of `batch`.
fn shard_input(batch: &Batch, dtype: DType, shard: Shard) -> candle_core::Result<Tensor> {
    let ((s0, ns), (o0, no)) = (shard.surface, shard.off);
    Tensor::cat(
        &[
            rows(&batch.points, 3, s0, ns, dtype)?,
            rows(&batch.points, 3, batch.surface + o0, no, dtype)?,
        ],
        0,
    )
}

/// The loss of one shard from the network's `f` (`[n, 1]`) and `∇f` (`[n, 3]`) at
/// its rows (see [`shard_input`]): each term a sum over the shard divided by the
/// whole batch's size, so that the shards' losses add up to the batch's mean.
fn shard_loss(
    f: &Tensor,
    g: &Tensor,
    batch: &Batch,
    objective: Objective,
    weights: &LossWeights,
    shard: Shard,
) -> candle_core::Result<(Tensor, [Tensor; 4])> {
    let ((s0, ns), (o0, no)) = (shard.surface, shard.off);
    let dtype = f.dtype();
    let per_row = 1.0 / shard.total_rows as f64;
    let grad_norm = (g.sqr()?.sum_keepdim(1)? + 1e-12)?.sqrt()?;
    let eikonal = ((grad_norm.clone() - 1.0)?.abs()?.sum_all()? * (weights.eikonal * per_row))?;
    let zero = Tensor::zeros((), dtype, &Device::Cpu)?;
    let terms = match objective {
        Objective::Siren => {
            let f_surface = f.narrow(0, 0, ns)?;
            let surface = (f_surface.abs()?.sum_all()? * (weights.surface * per_row))?;
            let normals = rows(&batch.normals, 3, s0, ns, dtype)?;
            let cos = (g.narrow(0, 0, ns)?.mul(&normals)?.sum_keepdim(1)?
                / grad_norm.narrow(0, 0, ns)?)?;
            let normal = ((1.0 - cos)?.sum_all()? * (weights.normal * per_row))?;
            let f_off = f.narrow(0, ns, no)?;
            let off =
                ((f_off.abs()? * -100.0)?.exp()?.sum_all()? * (weights.off_surface * per_row))?;
            [surface, normal, off, eikonal]
        }
        Objective::Supervised => {
            let targets = Tensor::cat(
                &[
                    rows(&batch.targets, 1, s0, ns, dtype)?,
                    rows(&batch.targets, 1, batch.surface + o0, no, dtype)?,
                ],
                0,
            )?;
            let distance = ((f - targets)?.abs()?.sum_all()? * (weights.surface * per_row))?;
            [distance, zero.clone(), zero, eikonal]
        }
    };
    let total = (((&terms[0] + &terms[1])? + &terms[2])? + &terms[3])?;
    Ok((total, terms))
}

/// How a shard's weight gradients are found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Backward {
    /// The fused forward and the hand-written backward (training).
    Manual,
    /// candle's autograd through [`Siren::forward_with_gradient`] (the tests' oracle).
    #[cfg_attr(not(test), expect(dead_code, reason = "the oracle of the tests"))]
    Autograd,
}

/// One shard's weight gradients (in [`Siren::vars`] order) and loss terms
/// `[total, surface, normal, off, eikonal]`.
fn shard_gradients(
    model: &Siren,
    batch: &Batch,
    objective: Objective,
    weights: &LossWeights,
    shard: Shard,
    how: Backward,
) -> candle_core::Result<(Vec<Tensor>, [f64; 5])> {
    let x = shard_input(batch, model.dtype(), shard)?;
    let values = |total: &Tensor, terms: &[Tensor; 4]| -> candle_core::Result<[f64; 5]> {
        let mut v = [
            total.to_dtype(DType::F64)?.to_scalar::<f64>()?,
            0.0,
            0.0,
            0.0,
            0.0,
        ];
        for (v, t) in v[1..].iter_mut().zip(terms) {
            *v = t.to_dtype(DType::F64)?.to_scalar::<f64>()?;
        }
        Ok(v)
    };
    match how {
        Backward::Autograd => {
            let (f, g) = model.forward_with_gradient(&x)?;
            let (total, terms) = shard_loss(&f, &g, batch, objective, weights, shard)?;
            let grads = total.backward()?;
            let per_var = model
                .vars()
                .iter()
                .map(|v| match grads.get(v.as_tensor()) {
                    Some(g) => Ok(g.clone()),
                    None => v.as_tensor().zeros_like(),
                })
                .collect::<candle_core::Result<Vec<_>>>()?;
            Ok((per_var, values(&total, &terms)?))
        }
        Backward::Manual => {
            let (f, g, acts) = model.forward_for_training(&x)?;
            // The loss head is small ([n, 1] and [n, 3]): candle's autograd gives its
            // gradients with respect to f and ∇f, the seeds of the backward.
            let (f, g) = (
                candle_core::Var::from_tensor(&f)?,
                candle_core::Var::from_tensor(&g)?,
            );
            let (total, terms) = shard_loss(
                f.as_tensor(),
                g.as_tensor(),
                batch,
                objective,
                weights,
                shard,
            )?;
            let grads = total.backward()?;
            let seed = |v: &candle_core::Var| match grads.get(v.as_tensor()) {
                Some(t) => Ok(t.clone()),
                None => v.as_tensor().zeros_like(),
            };
            let per_var = model.backward_for_training(&acts, &seed(&f)?, &seed(&g)?)?;
            Ok((per_var, values(&total, &terms)?))
        }
    }
}

/// One single-thread pool per shard: a shard's matrix products then run on its own
/// thread (candle's matmul splits itself over the current pool).
fn shard_pools(shards: usize) -> Result<Vec<rayon::ThreadPool>, NeuralError> {
    (0..shards)
        .map(|k| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(1)
                .thread_name(move |_| format!("geolab-siren-{k}"))
                .build()
                .map_err(|e| {
                    NeuralError::Invalid(format!("cannot start {shards} training threads: {e}"))
                })
        })
        .collect()
}

/// One step of the objective on `batch`, split into one shard per pool of `pools`,
/// run in parallel: the weight gradients (summed over the shards) and the loss
/// terms. The model is not changed.
fn gradients(
    model: &Siren,
    batch: &Batch,
    objective: Objective,
    weights: &LossWeights,
    pools: &[rayon::ThreadPool],
    how: Backward,
) -> candle_core::Result<(GradStore, LossTerms)> {
    let n_surface = batch.surface;
    let n_off = batch.points.len() / 3 - n_surface;
    let total_rows = n_surface + n_off;
    let shards = pools.len().clamp(1, n_surface.max(1));
    let split = |n: usize, k: usize| (n * k / shards, n * (k + 1) / shards - n * k / shards);
    let work = |k: usize| {
        shard_gradients(
            model,
            batch,
            objective,
            weights,
            Shard {
                surface: split(n_surface, k),
                off: split(n_off, k),
                total_rows,
            },
            how,
        )
    };
    let results: Vec<candle_core::Result<(Vec<Tensor>, [f64; 5])>> = if shards == 1 {
        vec![pools[0].install(|| work(0))]
    } else {
        std::thread::scope(|scope| {
            let handles: Vec<_> = (0..shards)
                .map(|k| {
                    let (pool, work) = (&pools[k], &work);
                    scope.spawn(move || pool.install(|| work(k)))
                })
                .collect();
            handles
                .into_iter()
                .map(|h| {
                    h.join().unwrap_or_else(|_| {
                        Err(candle_core::Error::Msg("a training thread panicked".into()))
                    })
                })
                .collect()
        })
    };
    let mut sums = [0.0; 5];
    let mut combined: Option<Vec<Tensor>> = None;
    for result in results {
        let (grads, values) = result?;
        for (s, v) in sums.iter_mut().zip(values) {
            *s += v;
        }
        combined = Some(match combined {
            None => grads,
            Some(acc) => acc
                .iter()
                .zip(&grads)
                .map(|(a, b)| a + b)
                .collect::<candle_core::Result<_>>()?,
        });
    }
    let mut store = GradStore::default();
    for (var, grad) in model.vars().iter().zip(combined.unwrap_or_default()) {
        store.insert(var.as_tensor(), grad);
    }
    let terms = LossTerms {
        total: sums[0],
        surface: sums[1],
        normal: sums[2],
        off_surface: sums[3],
        eikonal: sums[4],
    };
    Ok((store, terms))
}

/// What the observer of a training run sees after each step.
#[derive(Debug, Clone, Copy)]
pub struct StepReport {
    /// Steps done (1 after the first).
    pub step: usize,
    /// Steps asked for.
    pub steps: usize,
    /// Seconds of training so far (data preparation not counted).
    pub train_secs: f64,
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

/// Builds the samples of `mesh` and a fresh model, and trains it: the whole of
/// `geolab siren train`.
pub fn train_on_mesh(
    mesh: &TriMesh,
    architecture: Architecture,
    settings: &TrainSettings,
    observe: &mut (dyn FnMut(&StepReport, &Siren) -> ControlFlow<()> + Send),
) -> Result<Trained, NeuralError> {
    settings.validate()?;
    let normalization = Normalization::of_mesh(mesh);
    let model = Siren::new(architecture, normalization, settings.seed, DType::F32)?;
    let start = Instant::now();
    let data = TrainData::from_mesh(mesh, &normalization, settings.objective, settings.seed)?;
    let data_secs = start.elapsed().as_secs_f64();
    train(model, &data, settings, data_secs, observe)
}

#[cfg(test)]
mod tests {
    use super::*;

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
            let mut checked = 0;
            for var in model.vars() {
                let g: Vec<f64> = grads
                    .get(var.as_tensor())
                    .expect("a gradient")
                    .flatten_all()?
                    .to_vec1()?;
                let g2: Vec<f64> = grads2
                    .get(var.as_tensor())
                    .expect("a gradient")
                    .flatten_all()?
                    .to_vec1()?;
                let auto: Vec<f64> = oracle
                    .get(var.as_tensor())
                    .expect("a gradient")
                    .flatten_all()?
                    .to_vec1()?;
                for (m, a) in g.iter().zip(&auto) {
                    assert!(
                        (m - a).abs() < 1e-9 * (1.0 + a.abs()),
                        "{objective:?}: manual {m} vs autograd {a}"
                    );
                }
                let original = var.as_tensor().copy()?;
                let flat: Vec<f64> = original.flatten_all()?.to_vec1()?;
                for i in (0..flat.len()).step_by(3) {
                    let h = 1e-6;
                    let mut bumped = flat.clone();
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
