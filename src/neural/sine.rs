//! `scale · sin(omega · x + phase)` as one candle op, with its backward.
//!
//! candle's own `sin` and `cos` are scalar loops (about 0.2 G elements/s here), and a
//! SIREN step evaluates some ten million of them; this op runs a branch-free
//! polynomial that the compiler vectorises (AVX2 with FMA where the CPU has it, chosen
//! at run time through `pulp`), folds the SIREN's ω0 and the derivative's factor into
//! the same pass, and gives its derivative as the same op a quarter period on:
//! `d/dx scale·sin(ωx + φ) = (scale·ω)·sin(ωx + φ + π/2)`.
//!
//! f32 uses the polynomial (absolute error below 3e-7 for |ωx + φ| up to 6000, far
//! beyond what a SIREN meets; past 2·10⁵ the range reduction loses digits); f64 uses the standard
//! library's `sin`, for the finite-difference tests.

use std::f32::consts::{FRAC_PI_2, PI};

use candle_core::{CpuStorage, CustomOp1, Layout, Shape, Tensor};

/// The op `scale · sin(omega · x + phase)`, elementwise.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sine {
    /// The frequency ω (the SIREN's ω0 = 30 in its sine layers).
    pub omega: f64,
    /// The phase φ (π/2 for a cosine).
    pub phase: f64,
    /// The factor in front.
    pub scale: f64,
}

impl Sine {
    /// `sin(omega · x)`.
    pub fn new(omega: f64) -> Self {
        Self {
            omega,
            phase: 0.0,
            scale: 1.0,
        }
    }

    /// The derivative with respect to x: `scale·omega · sin(omega·x + phase + π/2)`.
    pub fn derivative(self) -> Self {
        Self {
            omega: self.omega,
            phase: self.phase + std::f64::consts::FRAC_PI_2,
            scale: self.scale * self.omega,
        }
    }
}

impl CustomOp1 for Sine {
    fn name(&self) -> &'static str {
        "geolab-sine"
    }

    fn cpu_fwd(
        &self,
        storage: &CpuStorage,
        layout: &Layout,
    ) -> candle_core::Result<(CpuStorage, Shape)> {
        let Some((start, end)) = layout.contiguous_offsets() else {
            return Err(candle_core::Error::Msg(
                "geolab-sine needs a contiguous tensor (call .contiguous() first)".into(),
            ));
        };
        let out = match storage {
            CpuStorage::F32(values) => {
                let mut out = vec![0f32; end - start];
                sine_f32(&values[start..end], &mut out, *self);
                CpuStorage::F32(out)
            }
            CpuStorage::F64(values) => CpuStorage::F64(
                values[start..end]
                    .iter()
                    .map(|&x| self.scale * (self.omega * x + self.phase).sin())
                    .collect(),
            ),
            _ => {
                return Err(candle_core::Error::Msg(
                    "geolab-sine works on f32 and f64 tensors only".into(),
                ));
            }
        };
        Ok((out, layout.shape().clone()))
    }

    fn bwd(
        &self,
        arg: &Tensor,
        _res: &Tensor,
        grad_res: &Tensor,
    ) -> candle_core::Result<Option<Tensor>> {
        let slope = arg.contiguous()?.apply_op1(self.derivative())?;
        Ok(Some(grad_res.mul(&slope)?))
    }
}

/// Applies `op` to every element of a tensor (made contiguous first).
pub fn sine(x: &Tensor, op: Sine) -> candle_core::Result<Tensor> {
    x.contiguous()?.apply_op1(op)
}

/// `out[i] = scale · sin(omega · x[i] + phase)` for f32, vectorised.
pub fn sine_f32(x: &[f32], out: &mut [f32], op: Sine) {
    pulp::Arch::new().dispatch(SineKernel {
        x,
        bias: &[],
        out,
        op,
    });
}

/// The same with a bias row added first: `x` is rows of `bias.len()` values, and
/// `out[r·h + j] = scale · sin(omega · (x[r·h + j] + bias[j]) + phase)`.
pub fn sine_bias_f32(x: &[f32], bias: &[f32], out: &mut [f32], op: Sine) {
    pulp::Arch::new().dispatch(SineKernel { x, bias, out, op });
}

struct SineKernel<'a> {
    x: &'a [f32],
    /// Empty, or one row added to every row of `x`.
    bias: &'a [f32],
    out: &'a mut [f32],
    op: Sine,
}

impl pulp::WithSimd for SineKernel<'_> {
    type Output = ();

    // Inlined into pulp's target-feature function, so that the loop below is compiled
    // (and vectorised) for the instruction set found at run time.
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) -> Self::Output {
        let (omega, phase, scale) = (
            self.op.omega as f32,
            self.op.phase as f32,
            self.op.scale as f32,
        );
        if self.bias.is_empty() {
            for (o, &x) in self.out.iter_mut().zip(self.x) {
                *o = scale * sin_poly(omega * x + phase);
            }
            return;
        }
        let h = self.bias.len();
        for (out, x) in self.out.chunks_exact_mut(h).zip(self.x.chunks_exact(h)) {
            for ((o, &x), &b) in out.iter_mut().zip(x).zip(self.bias) {
                *o = scale * sin_poly(omega * (x + b) + phase);
            }
        }
    }
}

/// `a·b + c`: one fused instruction where the CPU has FMA (the x86 paths pulp
/// dispatches to), a multiply and an add in the web page. wasm has no FMA instruction,
/// so there `mul_add` is a call to a software `fmaf` that also keeps the loop from
/// being vectorised (SIMD128): the SIREN trained 1.8× slower in the browser with it.
#[inline(always)]
fn mul_add(a: f32, b: f32, c: f32) -> f32 {
    if cfg!(target_arch = "wasm32") {
        a * b + c
    } else {
        a.mul_add(b, c)
    }
}

/// sin(t) without branches: t reduced to [−π, π] by the nearest multiple of 2π
/// (rounded with the 1.5·2²³ trick, which needs no rounding instruction), folded to
/// [−π/2, π/2] by sin(t) = sin(±π − t), then the Taylor polynomial of degree 13
/// (its remainder there is below 6e-8).
#[inline(always)]
fn sin_poly(t: f32) -> f32 {
    const INV_TWO_PI: f32 = 0.159_154_94;
    // 2π split in two: the high part has few bits, so k · HI is exact for |k| < 2¹⁵.
    const TWO_PI_HI: f32 = 6.281_25;
    const TWO_PI_LO: f32 = 0.001_935_307_2;
    const ROUND: f32 = 12_582_912.0;
    let k = (t * INV_TWO_PI + ROUND) - ROUND;
    let r = (t - k * TWO_PI_HI) - k * TWO_PI_LO;
    let r = if r > FRAC_PI_2 { PI - r } else { r };
    let r = if r < -FRAC_PI_2 { -PI - r } else { r };
    let r2 = r * r;
    let p = 1.0 / 6_227_020_800.0;
    let p = mul_add(r2, p, -1.0 / 39_916_800.0);
    let p = mul_add(r2, p, 1.0 / 362_880.0);
    let p = mul_add(r2, p, -1.0 / 5040.0);
    let p = mul_add(r2, p, 1.0 / 120.0);
    let p = mul_add(r2, p, -1.0 / 6.0);
    let p = mul_add(r2, p, 1.0);
    r * p
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_polynomial_is_sine_to_f32_precision() {
        let xs: Vec<f32> = (-200_000..=200_000).map(|i| i as f32 * 1e-3).collect();
        let mut out = vec![0.0; xs.len()];
        sine_f32(&xs, &mut out, Sine::new(1.0));
        let worst = xs
            .iter()
            .zip(&out)
            .map(|(&x, &y)| (f64::from(x).sin() - f64::from(y)).abs())
            .fold(0.0, f64::max);
        assert!(worst < 3e-7, "worst error {worst}");
        // The derivative op is the cosine, scaled.
        let mut cos = vec![0.0; xs.len()];
        sine_f32(&xs, &mut cos, Sine::new(30.0).derivative());
        for (&x, &c) in xs.iter().zip(&cos).step_by(997) {
            // The argument is rounded to f32 as the kernel rounds it.
            let t = 30.0f32 * x + std::f32::consts::FRAC_PI_2;
            let want = 30.0 * f64::from(t).sin();
            assert!(
                (want - f64::from(c)).abs() < 30.0 * 3e-7,
                "{x}: {c} vs {want}"
            );
        }
    }

    #[test]
    fn the_op_and_its_backward_on_tensors() -> candle_core::Result<()> {
        use candle_core::{Device, Var};
        let x = Var::from_vec(vec![0.1f64, -0.7, 2.0], 3, &Device::Cpu)?;
        let y = sine(x.as_tensor(), Sine::new(3.0))?;
        let grad = y.sum_all()?.backward()?;
        let g: Vec<f64> = grad.get(x.as_tensor()).expect("a gradient").to_vec1()?;
        for (x, g) in [0.1f64, -0.7, 2.0].iter().zip(g) {
            assert!((g - 3.0 * (3.0 * x).cos()).abs() < 1e-12);
        }
        Ok(())
    }
}
