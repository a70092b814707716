//! Colour maps for scalar data: viridis for magnitudes, a diverging red–white–blue map
//! centred on 0 for signed data (negative red, as the lab drew inside points).

/// A colour map choice.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Colormap {
    /// Perceptually uniform, dark blue → yellow.
    Viridis,
    /// Red (negative) → white (0) → blue (positive).
    Diverging,
}

/// Viridis at t ∈ [0, 1], sRGB in [0, 1] (polynomial fit by Matt Zucker, CC0).
pub fn viridis(t: f32) -> [f32; 3] {
    let t = t.clamp(0.0, 1.0);
    let c0 = [0.277_727_3, 0.005_407_344, 0.334_099_8];
    let c1 = [0.105_093_04, 1.404_613_5, 1.384_590_2];
    let c2 = [-0.330_861_8, 0.214_847_56, 0.095_095_16];
    let c3 = [-4.634_230_5, -5.799_101, -19.332_441];
    let c4 = [6.228_27, 14.179_934, 56.690_55];
    let c5 = [4.776_385, -13.745_146, -65.353_035];
    let c6 = [-5.435_456, 4.645_852_6, 26.312_435];
    std::array::from_fn(|i| {
        let v =
            c0[i] + t * (c1[i] + t * (c2[i] + t * (c3[i] + t * (c4[i] + t * (c5[i] + t * c6[i])))));
        v.clamp(0.0, 1.0)
    })
}

/// Diverging map at s ∈ [−1, 1]: red at −1, white at 0, blue at +1.
pub fn diverging(s: f32) -> [f32; 3] {
    let s = s.clamp(-1.0, 1.0);
    let (red, white, blue) = ([0.78, 0.12, 0.15], [0.97, 0.97, 0.97], [0.16, 0.32, 0.75]);
    let (a, b, t) = if s < 0.0 {
        (white, red, -s)
    } else {
        (white, blue, s)
    };
    std::array::from_fn(|i| a[i] + (b[i] - a[i]) * t)
}

/// The range a colour map spans for `values`: [min, max] for magnitudes; for signed
/// data [min, max] widened to hold 0, each side of 0 scaled to its own extreme (so 0
/// is white, the deepest inside value full red and the farthest outside full blue,
/// however unequal they are). Non-finite values are ignored.
pub fn value_range(values: &[f64], signed: bool) -> (f64, f64) {
    let finite = values.iter().copied().filter(|v| v.is_finite());
    let (lo, hi) = finite.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
        (l.min(v), h.max(v))
    });
    if lo > hi {
        return (0.0, 1.0);
    }
    if signed {
        // 0 belongs to a signed range; a side with no values ends at 0 itself.
        (lo.min(0.0), hi.max(0.0))
    } else if hi > lo {
        (lo, hi)
    } else {
        (lo, lo + 1.0)
    }
}

/// The colour of `value` in `range` under `map` (grey for a non-finite value).
pub fn color(map: Colormap, value: f64, range: (f64, f64)) -> [f32; 3] {
    if !value.is_finite() {
        return [0.5, 0.5, 0.5];
    }
    match map {
        Colormap::Viridis => viridis(((value - range.0) / (range.1 - range.0)) as f32),
        Colormap::Diverging => {
            let side = if value < 0.0 { -range.0 } else { range.1 };
            if side > 0.0 {
                diverging((value / side) as f32)
            } else {
                diverging(0.0)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn endpoints() {
        let dark = viridis(0.0);
        let bright = viridis(1.0);
        assert!(dark[2] > dark[1] && bright[0] > 0.9 && bright[1] > 0.85);
        assert_eq!(diverging(0.0), [0.97, 0.97, 0.97]);
        assert!(diverging(-1.0)[0] > 0.7 && diverging(1.0)[2] > 0.7);
        // Each side to its own extreme: −9.6 is as red as 55.9 is blue.
        let range = value_range(&[-9.6, 55.9], true);
        assert_eq!(range, (-9.6, 55.9));
        assert_eq!(color(Colormap::Diverging, -9.6, range), diverging(-1.0));
        assert_eq!(color(Colormap::Diverging, 55.9, range), diverging(1.0));
        assert_eq!(color(Colormap::Diverging, -4.8, range), diverging(-0.5));
        let only_positive = value_range(&[1.0, 2.0], true);
        assert_eq!(only_positive, (0.0, 2.0));
        assert_eq!(color(Colormap::Diverging, 0.0, (0.0, 0.0)), diverging(0.0));
        assert_eq!(value_range(&[3.0, 3.0], false), (3.0, 4.0));
        assert_eq!(color(Colormap::Viridis, f64::NAN, (0.0, 1.0)), [0.5; 3]);
    }
}
