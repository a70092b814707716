//! The loss of a batch and its gradients with respect to the weights, in shards run on
//! their own thread pools (a seed gives the same sums on any machine).

use candle_core::backprop::GradStore;
use candle_core::{DType, Device, Tensor};

use crate::neural::NeuralError;
use crate::neural::model::Siren;

use super::sampling::Batch;
use super::*;

/// Rows `[start, start + len)` of a flat `[rows, width]` buffer as a tensor.
pub(super) fn rows(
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
pub(super) struct Shard {
    pub(super) surface: (usize, usize),
    pub(super) off: (usize, usize),
    pub(super) total_rows: usize,
}

/// The input rows of `shard` of `batch`.
pub(super) fn shard_input(
    batch: &Batch,
    dtype: DType,
    shard: Shard,
) -> candle_core::Result<Tensor> {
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
pub(super) fn shard_loss(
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
pub(super) enum Backward {
    /// The fused forward and the hand-written backward (training).
    Manual,
    /// candle's autograd through [`Siren::forward_with_gradient`] (the tests' oracle).
    #[cfg_attr(not(test), expect(dead_code, reason = "the oracle of the tests"))]
    Autograd,
}

/// One shard's weight gradients (in [`Siren::vars`] order) and loss terms
/// `[total, surface, normal, off, eikonal]`.
pub(super) fn shard_gradients(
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

/// Where the shards of a step run: one single-thread pool each, or, in the web page
/// (no threads), one after the other on the calling thread. The shards are the same
/// either way, so a seed trains the same model (up to the rounding of the sine's
/// multiply-adds, fused on the desktop only).
pub(super) enum Shards {
    /// One pool per shard.
    Pools(Vec<rayon::ThreadPool>),
    /// This many shards, in turn, on the calling thread.
    InTurn(usize),
}

/// One single-thread pool per shard: a shard's matrix products then run on its own
/// thread (candle's matmul splits itself over the current pool). In the web page the
/// shards run in turn instead.
pub(super) fn shard_pools(shards: usize) -> Result<Shards, NeuralError> {
    if !crate::platform::THREADS {
        return Ok(Shards::InTurn(shards.max(1)));
    }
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
        .collect::<Result<_, _>>()
        .map(Shards::Pools)
}

/// One step of the objective on `batch`, split into `shards` run in parallel (or in
/// turn): the weight gradients (summed over the shards) and the loss terms. The model
/// is not changed.
pub(super) fn gradients(
    model: &Siren,
    batch: &Batch,
    objective: Objective,
    weights: &LossWeights,
    shards: &Shards,
    how: Backward,
) -> candle_core::Result<(GradStore, LossTerms)> {
    let n_surface = batch.surface;
    let n_off = batch.points.len() / 3 - n_surface;
    let total_rows = n_surface + n_off;
    let (pools, count) = match shards {
        Shards::Pools(pools) => (pools.as_slice(), pools.len()),
        Shards::InTurn(n) => (&[][..], *n),
    };
    let shards = count.clamp(1, n_surface.max(1));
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
    let results: Vec<candle_core::Result<(Vec<Tensor>, [f64; 5])>> = if pools.is_empty() {
        (0..shards).map(work).collect()
    } else if shards == 1 {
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
