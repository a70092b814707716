//! The elementwise steps of a SIREN training step as single-pass candle ops, for the
//! hand-written backward of [`super::model::Siren::backward_for_training`].
//!
//! Each op reads its inputs once and writes one new tensor, on the calling thread:
//! candle's own elementwise ops on large tensors go through one process-wide worker
//! pool behind a lock, which made two training shards on two threads no faster than
//! one. None of these ops has a backward: the step's backward is written out, and the
//! autograd version ([`super::model::Siren::forward_with_gradient`]) is its oracle.
//!
//! Shapes: `[N, H]` activations; a `[2, N, H]` pair stacks `h = sin(ω z)` over
//! `c = ω cos(ω z)`; a "row" is `[H]` (or `[1, H]`), repeated for every one of N rows.

use candle_core::{CpuStorage, CustomOp2, CustomOp3, Layout, Shape, Tensor};

use super::sine::{Sine, sine_bias_f32};

fn contiguous<'a, T>(data: &'a [T], layout: &Layout, what: &str) -> candle_core::Result<&'a [T]> {
    layout
        .contiguous_offsets()
        .map(|(start, end)| &data[start..end])
        .ok_or_else(|| candle_core::Error::Msg(format!("{what} must be contiguous")))
}

fn mismatch(what: &str) -> candle_core::Error {
    candle_core::Error::Msg(format!("{what}: the tensors' types or sizes do not match"))
}

/// `sin(ω (z + b))`, and with `with_cos` also `ω cos(ω (z + b))` stacked after it
/// (`[2, N, H]`), for `z` `[N, H]` and the bias row `b` `[H]`.
#[derive(Debug, Clone, Copy)]
pub struct SineBias {
    /// ω0.
    pub omega: f64,
    /// Whether to add the derivative.
    pub with_cos: bool,
}

impl CustomOp2 for SineBias {
    fn name(&self) -> &'static str {
        "geolab-sine-bias"
    }

    fn cpu_fwd(
        &self,
        z: &CpuStorage,
        z_layout: &Layout,
        b: &CpuStorage,
        b_layout: &Layout,
    ) -> candle_core::Result<(CpuStorage, Shape)> {
        let dims = z_layout.shape().dims();
        let h = *dims.last().ok_or_else(|| mismatch("sine-bias"))?;
        let n = z_layout.shape().elem_count();
        let shape: Shape = if self.with_cos {
            let mut d = vec![2];
            d.extend_from_slice(dims);
            d.into()
        } else {
            z_layout.shape().clone()
        };
        let parts = 1 + usize::from(self.with_cos);
        let out = match (z, b) {
            (CpuStorage::F32(z), CpuStorage::F32(b)) => {
                let (z, b) = (contiguous(z, z_layout, "z")?, contiguous(b, b_layout, "b")?);
                if b.len() != h {
                    return Err(mismatch("sine-bias"));
                }
                let mut out = vec![0f32; parts * n];
                let (sin, cos) = out.split_at_mut(n);
                sine_bias_f32(z, b, sin, Sine::new(self.omega));
                if self.with_cos {
                    sine_bias_f32(z, b, cos, Sine::new(self.omega).derivative());
                }
                CpuStorage::F32(out)
            }
            (CpuStorage::F64(z), CpuStorage::F64(b)) => {
                let (z, b) = (contiguous(z, z_layout, "z")?, contiguous(b, b_layout, "b")?);
                if b.len() != h {
                    return Err(mismatch("sine-bias"));
                }
                let w = self.omega;
                let mut out = vec![0f64; parts * n];
                for i in 0..n {
                    let t = w * (z[i] + b[i % h]);
                    out[i] = t.sin();
                    if self.with_cos {
                        out[n + i] = w * t.cos();
                    }
                }
                CpuStorage::F64(out)
            }
            _ => return Err(mismatch("sine-bias")),
        };
        Ok((out, shape))
    }
}

/// `a ⊙ b` for `[N, H]` tensors, `b` possibly a row.
#[derive(Debug, Clone, Copy)]
pub struct Product;

impl CustomOp2 for Product {
    fn name(&self) -> &'static str {
        "geolab-product"
    }

    fn cpu_fwd(
        &self,
        a: &CpuStorage,
        a_layout: &Layout,
        b: &CpuStorage,
        b_layout: &Layout,
    ) -> candle_core::Result<(CpuStorage, Shape)> {
        let h = *a_layout
            .shape()
            .dims()
            .last()
            .ok_or_else(|| mismatch("product"))?;
        macro_rules! product {
            ($a:expr, $b:expr, $variant:ident) => {{
                let (a, b) = (
                    contiguous($a, a_layout, "a")?,
                    contiguous($b, b_layout, "b")?,
                );
                if b.len() != a.len() && b.len() != h {
                    return Err(mismatch("product"));
                }
                let out = if b.len() == h {
                    a.chunks_exact(h)
                        .flat_map(|row| row.iter().zip(b).map(|(x, y)| x * y))
                        .collect()
                } else {
                    a.iter().zip(b).map(|(x, y)| x * y).collect()
                };
                CpuStorage::$variant(out)
            }};
        }
        let out = match (a, b) {
            (CpuStorage::F32(a), CpuStorage::F32(b)) => product!(a, b, F32),
            (CpuStorage::F64(a), CpuStorage::F64(b)) => product!(a, b, F64),
            _ => return Err(mismatch("product")),
        };
        Ok((out, a_layout.shape().clone()))
    }
}

/// The backward of the gradient pass at one sine layer: from the pair `hc`
/// (`h`, `c`), the incoming `ā` and the layer's `g` (possibly a row), the pair
/// `[ā ⊙ c, −ω² ā ⊙ g ⊙ h]` (`[2, N, H]`): what flows on to the next weight, and
/// what `c`'s dependence on `z` adds to `z̄` (`∂c/∂z = −ω² h`).
#[derive(Debug, Clone, Copy)]
pub struct GradPassBack {
    /// ω0.
    pub omega: f64,
}

impl CustomOp3 for GradPassBack {
    fn name(&self) -> &'static str {
        "geolab-grad-pass-back"
    }

    fn cpu_fwd(
        &self,
        hc: &CpuStorage,
        hc_layout: &Layout,
        a: &CpuStorage,
        a_layout: &Layout,
        g: &CpuStorage,
        g_layout: &Layout,
    ) -> candle_core::Result<(CpuStorage, Shape)> {
        let h_dim = *a_layout
            .shape()
            .dims()
            .last()
            .ok_or_else(|| mismatch("grad-pass-back"))?;
        let n = a_layout.shape().elem_count();
        macro_rules! back {
            ($hc:expr, $a:expr, $g:expr, $variant:ident, $t:ty) => {{
                let hc = contiguous($hc, hc_layout, "hc")?;
                let (a, g) = (
                    contiguous($a, a_layout, "ā")?,
                    contiguous($g, g_layout, "g")?,
                );
                if hc.len() != 2 * n || (g.len() != n && g.len() != h_dim) {
                    return Err(mismatch("grad-pass-back"));
                }
                let (h, c) = hc.split_at(n);
                let k = -(self.omega * self.omega) as $t;
                let mut out: Vec<$t> = Vec::with_capacity(2 * n);
                out.extend(a.iter().zip(c).map(|(a, c)| a * c));
                if g.len() == n {
                    out.extend(a.iter().zip(g).zip(h).map(|((a, g), h)| k * a * g * h));
                } else {
                    for (a, h) in a.chunks_exact(h_dim).zip(h.chunks_exact(h_dim)) {
                        out.extend(a.iter().zip(g).zip(h).map(|((a, g), h)| k * a * g * h));
                    }
                }
                CpuStorage::$variant(out)
            }};
        }
        let out = match (hc, a, g) {
            (CpuStorage::F32(hc), CpuStorage::F32(a), CpuStorage::F32(g)) => {
                back!(hc, a, g, F32, f32)
            }
            (CpuStorage::F64(hc), CpuStorage::F64(a), CpuStorage::F64(g)) => {
                back!(hc, a, g, F64, f64)
            }
            _ => return Err(mismatch("grad-pass-back")),
        };
        let mut dims = vec![2];
        dims.extend_from_slice(a_layout.shape().dims());
        Ok((out, dims.into()))
    }
}

/// `z̄ = h̄ ⊙ c + t` at one sine layer, from the pair `hc`, the incoming `h̄` and the
/// gradient pass's contribution `t`.
#[derive(Debug, Clone, Copy)]
pub struct ForwardBack;

impl CustomOp3 for ForwardBack {
    fn name(&self) -> &'static str {
        "geolab-forward-back"
    }

    fn cpu_fwd(
        &self,
        hc: &CpuStorage,
        hc_layout: &Layout,
        hbar: &CpuStorage,
        hbar_layout: &Layout,
        t: &CpuStorage,
        t_layout: &Layout,
    ) -> candle_core::Result<(CpuStorage, Shape)> {
        let n = hbar_layout.shape().elem_count();
        macro_rules! back {
            ($hc:expr, $hb:expr, $t:expr, $variant:ident) => {{
                let hc = contiguous($hc, hc_layout, "hc")?;
                let (hb, t) = (
                    contiguous($hb, hbar_layout, "h̄")?,
                    contiguous($t, t_layout, "t")?,
                );
                if hc.len() != 2 * n || t.len() != n {
                    return Err(mismatch("forward-back"));
                }
                let c = &hc[n..];
                CpuStorage::$variant(
                    hb.iter()
                        .zip(c)
                        .zip(t)
                        .map(|((hb, c), t)| hb * c + t)
                        .collect(),
                )
            }};
        }
        let out = match (hc, hbar, t) {
            (CpuStorage::F32(hc), CpuStorage::F32(hb), CpuStorage::F32(t)) => back!(hc, hb, t, F32),
            (CpuStorage::F64(hc), CpuStorage::F64(hb), CpuStorage::F64(t)) => back!(hc, hb, t, F64),
            _ => return Err(mismatch("forward-back")),
        };
        Ok((out, hbar_layout.shape().clone()))
    }
}

/// The sums of the columns of an `[N, H]` tensor, as `[H]` (a bias's gradient):
/// one pass over the rows (candle's sum over the first axis walks it strided).
#[derive(Debug, Clone, Copy)]
pub struct ColumnSums;

impl candle_core::CustomOp1 for ColumnSums {
    fn name(&self) -> &'static str {
        "geolab-column-sums"
    }

    fn cpu_fwd(&self, x: &CpuStorage, layout: &Layout) -> candle_core::Result<(CpuStorage, Shape)> {
        let dims = layout.shape().dims();
        let h = *dims.last().ok_or_else(|| mismatch("column-sums"))?;
        macro_rules! sums {
            ($x:expr, $variant:ident, $t:ty) => {{
                let x = contiguous($x, layout, "x")?;
                let mut out = vec![0 as $t; h];
                for row in x.chunks_exact(h.max(1)) {
                    for (o, v) in out.iter_mut().zip(row) {
                        *o += v;
                    }
                }
                CpuStorage::$variant(out)
            }};
        }
        let out = match x {
            CpuStorage::F32(x) => sums!(x, F32, f32),
            CpuStorage::F64(x) => sums!(x, F64, f64),
            _ => return Err(mismatch("column-sums")),
        };
        Ok((out, Shape::from(h)))
    }
}

/// The pair's halves: `h` and `c` as `[N, H]` views of a `[2, N, H]` tensor.
pub fn halves(pair: &Tensor) -> candle_core::Result<(Tensor, Tensor)> {
    Ok((pair.get(0)?, pair.get(1)?))
}
