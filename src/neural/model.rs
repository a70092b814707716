//! The SIREN network (Sitzmann et al. 2020, "Implicit Neural Representations with
//! Periodic Activation Functions"): sine layers, then one linear output, with the
//! normalisation of its inputs kept inside the model.
//!
//! Shapes: a batch of N points is an `[N, 3]` tensor; sine layer i has weight `w{i}`
//! of shape `[in, out]` (so `z = x · w + b`, no transpose in the forward pass) and
//! bias `b{i}` of shape `[out]`; the output layer is `w{L}` `[hidden, 1]`, `b{L}` `[1]`.
//! "3 × 128" (`layers` 3, `hidden` 128) is five linear layers and four sines, as in the
//! reference code's `num_hidden_layers = 3`.

use candle_core::{DType, Device, Tensor, Var};
use rayon::prelude::*;

use crate::math::{DVec3, UnitRandom};
use crate::mesh::TriMesh;
use crate::sdf::DistanceField;

use super::NeuralError;
use super::fused::{ColumnSums, ForwardBack, GradPassBack, Product, SineBias, halves};
use super::sine::{Sine, sine};

/// The SIREN paper's ω0: the first layer sees `sin(30 · (x·w + b))`.
pub const OMEGA0: f64 = 30.0;

/// Points per evaluation chunk (one 262k chunk was twice as slow as 16k ones), for
/// the default network on two threads; [`Architecture::eval_chunk`] shrinks it for
/// wider, deeper networks and more threads, so that what is in flight stays bounded.
pub const EVAL_CHUNK: usize = 16_384;

/// Activations (rows × width × (layers + 2)) in flight at once over all threads while
/// the network is evaluated: two chunks of the default network, about 16 B each
/// measured with gradients (340 MB for 100k validation points, 2 threads).
pub const EVAL_UNITS_IN_FLIGHT: usize = 2 * EVAL_CHUNK * 128 * 5;

/// The largest coordinate, in the network's frame (the training box's longest side
/// spans [−1, 1]), at which the network is evaluated: its sine kernel reduces
/// arguments exactly up to about 6,800 there.
pub const MAX_NET_COORDINATE: f64 = 1000.0;

/// Bytes per activation in flight while evaluating (measured, gradients included).
pub const EVAL_BYTES_PER_UNIT: u64 = 16;

/// Bytes per activation of a training batch (forward, the input gradient, their
/// backward pass, in f32; measured: 0.54 GB for a batch of 16,384 at 128 × 3, 1.1 GB
/// for 4,096 at 512 × 8).
pub const TRAIN_BYTES_PER_UNIT: u64 = 52;

/// The network's shape.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Architecture {
    /// Width of every sine layer.
    pub hidden: usize,
    /// Sine layers after the first (the reference code's `num_hidden_layers`).
    pub layers: usize,
    /// ω0 of every sine layer.
    pub omega0: f64,
}

impl Architecture {
    /// The paper's network for shapes: 3 × 256 there, 3 × 128 by default here.
    pub const DEFAULT: Self = Self {
        hidden: 128,
        layers: 3,
        omega0: OMEGA0,
    };

    /// Checks the sizes a user could mistype.
    pub fn validate(&self) -> Result<(), NeuralError> {
        if !(1..=1024).contains(&self.hidden) {
            return Err(NeuralError::Invalid(format!(
                "hidden width {} is out of range: use 1 to 1024 (the lab used 128 or 256)",
                self.hidden
            )));
        }
        if self.layers > 16 {
            return Err(NeuralError::Invalid(format!(
                "{} hidden layers is out of range: use 0 to 16 (the reference code uses 3)",
                self.layers
            )));
        }
        if !(self.omega0.is_finite() && self.omega0 > 0.0 && self.omega0 <= 1000.0) {
            return Err(NeuralError::Invalid(format!(
                "omega0 {} is out of range: use a number in (0, 1000] (the paper's is 30)",
                self.omega0
            )));
        }
        Ok(())
    }

    /// How many weights and biases the network has.
    pub fn parameter_count(&self) -> usize {
        let h = self.hidden;
        (3 * h + h) + self.layers * (h * h + h) + (h + 1)
    }

    /// Activations one input point costs: its width times its sine layers and the two
    /// ends (the unit of the memory estimates).
    pub fn units_per_point(&self) -> usize {
        self.hidden * (self.layers + 2)
    }

    /// Points per evaluation chunk on `threads` threads: [`EVAL_CHUNK`] for the default
    /// network on two, fewer (at least 256) where that would hold more than
    /// [`EVAL_UNITS_IN_FLIGHT`] activations at once (a 512 × 8 network held 2.5 GB).
    pub fn eval_chunk(&self, threads: usize) -> usize {
        (EVAL_UNITS_IN_FLIGHT / (threads.max(1) * self.units_per_point().max(1)))
            .clamp(256, EVAL_CHUNK)
    }

    /// The peak bytes of evaluating the network (chunks in flight), whatever the
    /// number of points.
    pub fn eval_bytes(&self, threads: usize) -> u64 {
        let rows = self.eval_chunk(threads) * threads.max(1);
        crate::bytes_for(rows * self.units_per_point(), EVAL_BYTES_PER_UNIT, 0)
    }

    /// The peak bytes of one training step on `batch` surface points (as many
    /// off-surface points join them), with the weights, their gradients and Adam's two
    /// moments.
    pub fn training_bytes(&self, batch: usize) -> u64 {
        crate::bytes_for(
            batch.saturating_mul(self.units_per_point()),
            TRAIN_BYTES_PER_UNIT,
            0,
        )
        .saturating_add(16 * self.parameter_count() as u64)
    }

    /// The `(in, out)` sizes of each linear layer, input first, output last.
    pub fn layer_sizes(&self) -> Vec<(usize, usize)> {
        let mut sizes = vec![(3, self.hidden)];
        sizes.extend(std::iter::repeat_n((self.hidden, self.hidden), self.layers));
        sizes.push((self.hidden, 1));
        sizes
    }
}

/// Where the network's inputs come from: `x_net = (x − center) · scale`, and
/// distances go back as `d = f_net / scale`. Gradients need no conversion: the two
/// factors cancel, so `∇_x d = ∇ f_net`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Normalization {
    /// Subtracted from a point (mesh units).
    pub center: DVec3,
    /// Multiplies the centred point (1 / mesh units).
    pub scale: f64,
}

impl Normalization {
    /// The reference code's normalisation of a mesh: vertices mean-centred, then all
    /// coordinates together shifted and scaled into [−1, 1] (the longest side spans it).
    pub fn of_mesh(mesh: &TriMesh) -> Self {
        let n = mesh.vertex_count().max(1) as f64;
        let mean = mesh.positions().iter().copied().sum::<DVec3>() / n;
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for p in mesh.positions() {
            let c = *p - mean;
            lo = lo.min(c.min_element());
            hi = hi.max(c.max_element());
        }
        let span = (hi - lo).max(f64::MIN_POSITIVE);
        Self {
            center: mean + DVec3::splat(0.5 * (lo + hi)),
            scale: 2.0 / span,
        }
    }

    /// No change (the bench's data is already in [−1, 1]).
    pub const IDENTITY: Self = Self {
        center: DVec3::ZERO,
        scale: 1.0,
    };

    /// A point in network coordinates.
    pub fn to_net(&self, p: DVec3) -> DVec3 {
        (p - self.center) * self.scale
    }
}

/// What [`Siren::backward_for_training`] needs from the forward pass: the input, the
/// weights, per sine layer the pair `[h, c]` (`h = sin(ω z)`, `c = ω cos(ω z)`) and
/// the gradient pass's `g` and `a`.
#[derive(Debug)]
pub struct Activations {
    x: Tensor,
    weights: Vec<Tensor>,
    pairs: Vec<Tensor>,
    hs: Vec<Tensor>,
    gs: Vec<Tensor>,
    a_s: Vec<Tensor>,
}

/// A SIREN: architecture, normalisation and its weights (candle variables, f32 for
/// training and use, f64 for the finite-difference tests).
#[derive(Debug)]
pub struct Siren {
    /// The shape.
    pub architecture: Architecture,
    /// The input normalisation.
    pub normalization: Normalization,
    /// `w0, b0, w1, b1, …, wL, bL` (see the module docs for shapes).
    vars: Vec<Var>,
}

impl Clone for Siren {
    /// A deep copy: its weights are new variables, which training the copy leaves
    /// the original alone.
    fn clone(&self) -> Self {
        let vars = self
            .vars
            .iter()
            .map(|v| Var::from_tensor(&v.as_tensor().copy().expect("a CPU tensor copies")))
            .collect::<Result<Vec<_>, _>>()
            .expect("a copied tensor becomes a variable");
        Self {
            architecture: self.architecture,
            normalization: self.normalization,
            vars,
        }
    }
}

impl Siren {
    /// [`Siren::new`] in single precision, as the lessons and the CLI train: what
    /// they need of the tensor library stays here.
    pub fn new_f32(
        architecture: Architecture,
        normalization: Normalization,
        seed: u64,
    ) -> Result<Self, NeuralError> {
        Self::new(architecture, normalization, seed, DType::F32)
    }

    /// The SIREN initialisation, drawn from geolab's seeded generator (candle's CPU
    /// generator cannot be seeded): the first layer's weights U(−1/n, 1/n), the
    /// others' U(±√(6/n)/ω0) with n the layer's input width; biases U(±1/√n), PyTorch's
    /// default for `nn.Linear`, which the reference code keeps.
    pub fn new(
        architecture: Architecture,
        normalization: Normalization,
        seed: u64,
        dtype: DType,
    ) -> Result<Self, NeuralError> {
        architecture.validate()?;
        let mut random = UnitRandom::new(seed ^ 0x5152_454e_2d47_454f);
        let mut uniform = |n: usize, bound: f64| -> Vec<f64> {
            (0..n)
                .map(|_| (2.0 * random.next_f64() - 1.0) * bound)
                .collect()
        };
        let mut vars = Vec::new();
        for (i, (fan_in, out)) in architecture.layer_sizes().into_iter().enumerate() {
            let n = fan_in as f64;
            let w_bound = if i == 0 {
                1.0 / n
            } else {
                (6.0 / n).sqrt() / architecture.omega0
            };
            let w = uniform(fan_in * out, w_bound);
            let b = uniform(out, 1.0 / n.sqrt());
            vars.push(Var::from_tensor(
                &Tensor::from_vec(w, (fan_in, out), &Device::Cpu)?.to_dtype(dtype)?,
            )?);
            vars.push(Var::from_tensor(
                &Tensor::from_vec(b, out, &Device::Cpu)?.to_dtype(dtype)?,
            )?);
        }
        Ok(Self {
            architecture,
            normalization,
            vars,
        })
    }

    /// A model from its parts; the tensors must have the shapes of `architecture`.
    pub(crate) fn from_tensors(
        architecture: Architecture,
        normalization: Normalization,
        tensors: Vec<Tensor>,
    ) -> Result<Self, NeuralError> {
        let vars = tensors
            .iter()
            .map(Var::from_tensor)
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Self {
            architecture,
            normalization,
            vars,
        })
    }

    /// The variables, for the optimiser.
    pub fn vars(&self) -> &[Var] {
        &self.vars
    }

    /// The element type of the weights.
    pub fn dtype(&self) -> DType {
        self.vars[0].dtype()
    }

    /// The tensor names, in [`Siren::vars`] order (`w0`, `b0`, …).
    pub fn tensor_names(&self) -> Vec<String> {
        (0..self.vars.len() / 2)
            .flat_map(|i| [format!("w{i}"), format!("b{i}")])
            .collect()
    }

    fn weight(&self, layer: usize) -> &Tensor {
        self.vars[2 * layer].as_tensor()
    }

    fn bias(&self, layer: usize) -> &Tensor {
        self.vars[2 * layer + 1].as_tensor()
    }

    fn sine_layers(&self) -> usize {
        self.architecture.layers + 1
    }

    /// `f` at `x` (`[N, 3]` network coordinates) as `[N, 1]`, for inference: no
    /// gradient is tracked, and bias and sine are one pass.
    pub fn forward(&self, x: &Tensor) -> candle_core::Result<Tensor> {
        let mut h = x.clone();
        let op = SineBias {
            omega: self.architecture.omega0,
            with_cos: false,
        };
        for i in 0..self.sine_layers() {
            let w = self.weight(i).detach();
            h = h
                .matmul(&w)?
                .apply_op2_no_bwd(&self.bias(i).detach(), &op)?;
        }
        let last = self.sine_layers();
        h.matmul(&self.weight(last).detach())?
            .broadcast_add(&self.bias(last).detach())
    }

    /// `f` (`[N, 1]`), its input gradient (`[N, 3]`) and what the hand-written
    /// backward needs, with no gradient tracked by candle: the same numbers as
    /// [`Siren::forward_with_gradient`], in fused single-pass ops.
    pub fn forward_for_training(
        &self,
        x: &Tensor,
    ) -> candle_core::Result<(Tensor, Tensor, Activations)> {
        let layers = self.sine_layers();
        let weights: Vec<Tensor> = (0..=layers).map(|i| self.weight(i).detach()).collect();
        let op = SineBias {
            omega: self.architecture.omega0,
            with_cos: true,
        };
        let mut pairs = Vec::with_capacity(layers);
        let mut hs: Vec<Tensor> = Vec::with_capacity(layers);
        let mut cs: Vec<Tensor> = Vec::with_capacity(layers);
        let mut h = x.clone();
        for (i, w) in weights.iter().enumerate().take(layers) {
            let pair = h.matmul(w)?.apply_op2_no_bwd(&self.bias(i).detach(), &op)?;
            let (hh, cc) = halves(&pair)?;
            pairs.push(pair);
            hs.push(hh.clone());
            cs.push(cc);
            h = hh;
        }
        let w_out = &weights[layers];
        let f = h
            .matmul(w_out)?
            .broadcast_add(&self.bias(layers).detach())?;
        // The gradient pass: g_{L-1} = w_outᵀ (a row), a_i = g_i ⊙ c_i,
        // g_{i-1} = a_i w_iᵀ, ∇f = a_0 w_0ᵀ.
        let mut gs = vec![w_out.flatten_all()?; layers];
        let mut a_s = vec![cs[layers - 1].apply_op2_no_bwd(&gs[layers - 1], &Product)?; layers];
        for i in (0..layers - 1).rev() {
            gs[i] = a_s[i + 1].matmul(&weights[i + 1].t()?)?;
            a_s[i] = gs[i].apply_op2_no_bwd(&cs[i], &Product)?;
        }
        let grad = a_s[0].matmul(&weights[0].t()?)?;
        Ok((
            f,
            grad,
            Activations {
                x: x.clone(),
                weights,
                pairs,
                hs,
                gs,
                a_s,
            },
        ))
    }

    /// The weight gradients (in [`Siren::vars`] order) of a loss whose gradients with
    /// respect to `f` and `∇f` are `f_bar` (`[N, 1]`) and `grad_bar` (`[N, 3]`): the
    /// chain rule back through the gradient pass (ascending) and then through the
    /// forward pass (descending), where `∂c/∂z = −ω² h` joins the two.
    pub fn backward_for_training(
        &self,
        acts: &Activations,
        f_bar: &Tensor,
        grad_bar: &Tensor,
    ) -> candle_core::Result<Vec<Tensor>> {
        let layers = self.sine_layers();
        let w = &acts.weights;
        let mut w_bar: Vec<Option<Tensor>> = vec![None; layers + 1];
        let mut b_bar: Vec<Option<Tensor>> = vec![None; layers + 1];
        let add = |slot: &mut Option<Tensor>, t: Tensor| -> candle_core::Result<()> {
            *slot = Some(match slot.take() {
                None => t,
                Some(s) => (s + t)?,
            });
            Ok(())
        };
        // Back through ∇f = a_0 w_0ᵀ, then a_i = g_i ⊙ c_i and g_i = a_{i+1} w_{i+1}ᵀ.
        add(&mut w_bar[0], grad_bar.t()?.matmul(&acts.a_s[0])?)?;
        let mut a_bar = grad_bar.matmul(&w[0])?;
        let op = GradPassBack {
            omega: self.architecture.omega0,
        };
        let mut dz_from_c = Vec::with_capacity(layers);
        for i in 0..layers {
            let out = acts.pairs[i].apply_op3_no_bwd(&a_bar, &acts.gs[i], &op)?;
            let (flow, dz) = halves(&out)?;
            dz_from_c.push(dz);
            if i + 1 < layers {
                add(&mut w_bar[i + 1], flow.t()?.matmul(&acts.a_s[i + 1])?)?;
                a_bar = flow.matmul(&w[i + 1])?;
            } else {
                // g_{L-1} = w_outᵀ: its gradient is the column sums of ā ⊙ c.
                add(
                    &mut w_bar[layers],
                    flow.apply_op1_no_bwd(&ColumnSums)?
                        .reshape((self.architecture.hidden, 1))?,
                )?;
            }
        }
        // Back through f = h_{L-1} w_out + b_out and the sine layers.
        add(&mut w_bar[layers], acts.hs[layers - 1].t()?.matmul(f_bar)?)?;
        add(&mut b_bar[layers], f_bar.sum_keepdim(0)?.flatten_all()?)?;
        let mut h_bar = f_bar.matmul(&w[layers].t()?)?;
        for i in (0..layers).rev() {
            let z_bar = acts.pairs[i].apply_op3_no_bwd(&h_bar, &dz_from_c[i], &ForwardBack)?;
            let input = if i == 0 { &acts.x } else { &acts.hs[i - 1] };
            add(&mut w_bar[i], input.t()?.matmul(&z_bar)?)?;
            add(&mut b_bar[i], z_bar.apply_op1_no_bwd(&ColumnSums)?)?;
            if i > 0 {
                h_bar = z_bar.matmul(&w[i].t()?)?;
            }
        }
        w_bar
            .into_iter()
            .zip(b_bar)
            .flat_map(|(a, b)| [a, b])
            .map(|t| t.ok_or_else(|| candle_core::Error::Msg("a weight got no gradient".into())))
            .collect()
    }

    /// `f` (`[N, 1]`) and its gradient with respect to the input (`[N, 3]`), both as
    /// expressions of the weights, so that one ordinary backward of a loss on either
    /// gives exact weight gradients (no gradient of a gradient is asked of candle).
    /// Training uses the fused [`Siren::forward_for_training`] and its hand-written
    /// backward instead (twice as fast); this is their oracle in the tests.
    ///
    /// The input gradient is the chain rule written out in reverse: with
    /// `h_i = sin(ω z_i)`, `z_i = h_{i−1} w_i + b_i` and `f = h_L w_out + b_out`,
    /// `g_L = w_outᵀ`, `∂f/∂z_i = g_i ⊙ ω cos(ω z_i)`, `g_{i−1} = (∂f/∂z_i) w_iᵀ`, and
    /// `∇f = (∂f/∂z_0) w_0ᵀ`: one `[N, H] × [H, H]` product per layer (carrying three
    /// tangent columns forward instead would take three).
    pub fn forward_with_gradient(&self, x: &Tensor) -> candle_core::Result<(Tensor, Tensor)> {
        let omega = self.architecture.omega0;
        let mut h = x.clone();
        let mut pre = Vec::with_capacity(self.sine_layers());
        for i in 0..self.sine_layers() {
            let z = h.matmul(self.weight(i))?.broadcast_add(self.bias(i))?;
            h = sine(&z, Sine::new(omega))?;
            pre.push(z);
        }
        let last = self.sine_layers();
        let w_out = self.weight(last);
        let f = h.matmul(w_out)?.broadcast_add(self.bias(last))?;
        let mut g: Option<Tensor> = None;
        for (i, z) in pre.iter().enumerate().rev() {
            let slope = sine(z, Sine::new(omega).derivative())?;
            let dz = match g {
                None => slope.broadcast_mul(&w_out.t()?)?,
                Some(g) => g.mul(&slope)?,
            };
            g = Some(dz.matmul(&self.weight(i).t()?)?);
        }
        let grad = g.expect("a SIREN has at least one sine layer");
        Ok((f, grad))
    }

    /// Network coordinates of `points` as an `[N, 3]` tensor of the model's type.
    pub fn input_tensor(&self, points: &[DVec3]) -> candle_core::Result<Tensor> {
        let flat: Vec<f64> = points
            .iter()
            .flat_map(|&p| self.normalization.to_net(p).to_array())
            .collect();
        Tensor::from_vec(flat, (points.len(), 3), &Device::Cpu)?.to_dtype(self.dtype())
    }

    /// Refuses a point beyond [`MAX_NET_COORDINATE`] in the network's frame: a SIREN is
    /// a function of points near the box it was trained on, and far beyond it the sine
    /// kernel's range reduction no longer holds (NaN from about 10⁶ box half-sizes,
    /// which was blamed on the model's weights).
    pub fn check_domain(&self, points: &[DVec3]) -> Result<(), NeuralError> {
        let Some((i, p)) = points.iter().enumerate().find(|(_, p)| {
            let x = self.normalization.to_net(**p).abs().max_element();
            x.is_nan() || x > MAX_NET_COORDINATE
        }) else {
            return Ok(());
        };
        let reach = MAX_NET_COORDINATE / self.normalization.scale;
        Err(NeuralError::Invalid(format!(
            "query {} ({}, {}, {}) is too far from the mesh for the network: a SIREN is a function of points near the box it was trained on, and is evaluated within {MAX_NET_COORDINATE} half-sizes of it (here {reach:.4e} mesh units from the box's centre); use an exact method (bvh) for points that far",
            i + 1,
            p.x,
            p.y,
            p.z,
        )))
    }

    /// Signed distances (mesh units) at `points`, evaluated in chunks of
    /// [`Architecture::eval_chunk`] on rayon's current pool.
    pub fn try_distances(&self, points: &[DVec3]) -> Result<Vec<f64>, NeuralError> {
        self.check_domain(points)?;
        let chunk = self.architecture.eval_chunk(rayon::current_num_threads());
        let chunks: Vec<Vec<f64>> = points
            .par_chunks(chunk)
            .map(|chunk| -> Result<Vec<f64>, NeuralError> {
                let f = self.forward(&self.input_tensor(chunk)?)?;
                let f: Vec<f64> = f.flatten_all()?.to_dtype(DType::F64)?.to_vec1()?;
                Ok(f.into_iter()
                    .map(|v| v / self.normalization.scale)
                    .collect())
            })
            .collect::<Result<_, _>>()?;
        Ok(chunks.concat())
    }

    /// Signed distances and gradients (the gradient of the distance in mesh units,
    /// which is the network's gradient) at `points`.
    pub fn distances_and_gradients(
        &self,
        points: &[DVec3],
    ) -> Result<Vec<(f64, DVec3)>, NeuralError> {
        self.check_domain(points)?;
        let chunk = self.architecture.eval_chunk(rayon::current_num_threads());
        let chunks: Vec<Vec<(f64, DVec3)>> = points
            .par_chunks(chunk)
            .map(|chunk| -> Result<Vec<(f64, DVec3)>, NeuralError> {
                let (f, g, _) = self.forward_for_training(&self.input_tensor(chunk)?)?;
                let f: Vec<f64> = f.flatten_all()?.to_dtype(DType::F64)?.to_vec1()?;
                let g: Vec<f64> = g.flatten_all()?.to_dtype(DType::F64)?.to_vec1()?;
                Ok(f.iter()
                    .zip(g.chunks_exact(3))
                    .map(|(v, g)| (v / self.normalization.scale, DVec3::new(g[0], g[1], g[2])))
                    .collect())
            })
            .collect::<Result<_, _>>()?;
        Ok(chunks.concat())
    }
}

impl DistanceField for Siren {
    fn name(&self) -> String {
        "siren".into()
    }

    /// Distances in mesh units; NaN for every point if candle fails (it does not on
    /// the CPU for a well-formed model, which [`Siren::try_distances`] reports).
    fn distances(&self, queries: &[DVec3]) -> Vec<f64> {
        self.try_distances(queries)
            .unwrap_or_else(|_| vec![f64::NAN; queries.len()])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tiny(dtype: DType) -> Siren {
        let arch = Architecture {
            hidden: 8,
            layers: 2,
            omega0: 30.0,
        };
        Siren::new(arch, Normalization::IDENTITY, 7, dtype).expect("a model")
    }

    #[test]
    fn the_input_gradient_is_the_finite_difference_gradient() -> Result<(), NeuralError> {
        let model = tiny(DType::F64);
        let points = [DVec3::new(0.1, -0.3, 0.25), DVec3::new(-0.6, 0.4, 0.05)];
        let analytic = model.distances_and_gradients(&points)?;
        let h = 1e-6;
        for (p, (_, g)) in points.iter().zip(&analytic) {
            for axis in 0..3 {
                let e = DVec3::AXES[axis] * h;
                let d = model.try_distances(&[*p + e, *p - e])?;
                let fd = (d[0] - d[1]) / (2.0 * h);
                assert!(
                    (fd - g[axis]).abs() < 1e-6 * (1.0 + fd.abs()),
                    "axis {axis}: {fd} vs {}",
                    g[axis]
                );
            }
        }
        Ok(())
    }

    #[test]
    fn the_same_seed_gives_the_same_model() -> Result<(), NeuralError> {
        let (a, b) = (tiny(DType::F32), tiny(DType::F32));
        let p = [DVec3::new(0.2, 0.1, -0.4)];
        assert_eq!(a.try_distances(&p)?, b.try_distances(&p)?);
        let c = Siren::new(a.architecture, Normalization::IDENTITY, 8, DType::F32)?;
        assert_ne!(a.try_distances(&p)?, c.try_distances(&p)?);
        assert_eq!(
            a.architecture.parameter_count(),
            3 * 8 + 8 + 2 * (64 + 8) + 9
        );
        Ok(())
    }

    #[test]
    fn normalisation_maps_the_longest_side_onto_minus_one_to_one() {
        let mesh = crate::mesh::procedural::cube();
        let n = Normalization::of_mesh(&mesh);
        let b = mesh.bounding_box();
        let (lo, hi) = (n.to_net(b.min), n.to_net(b.max));
        assert!((lo.min_element() + 1.0).abs() < 1e-12 && (hi.max_element() - 1.0).abs() < 1e-12);
    }
}
