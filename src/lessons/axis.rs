//! Axis ticks for every plot geolab draws: where the labelled ticks go and what they
//! read, so that an axis long enough for three labels shows at least three, in the
//! data's range, at 1-2-5 steps (or decades, and 2 and 5 within them, on a log axis),
//! written by the rules of [`super::format`]. The app's plots call these through their
//! grid spacer and formatter; the report's plots call them too.

use super::format;

/// A tick: where it sits on the axis (for a log axis, log10 of the value), the gap to
/// the next tick of its kind (in the same units), and its label.
#[derive(Debug, Clone, PartialEq)]
pub struct Tick {
    /// Position on the axis.
    pub position: f64,
    /// Distance to the next tick of the same kind.
    pub gap: f64,
    /// What it reads.
    pub label: String,
}

/// The smallest of 1, 2, 5 × 10ⁿ that is ≥ `x` (x > 0).
pub fn nice_ceil(x: f64) -> f64 {
    let base = 10f64.powf(x.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * base)
        .find(|&s| s >= x * (1.0 - 1e-12))
        .unwrap_or(10.0 * base)
}

/// The largest of 1, 2, 5 × 10ⁿ that is ≤ `x` (x > 0).
fn nice_floor(x: f64) -> f64 {
    let base = 10f64.powf(x.log10().floor());
    [5.0, 2.0, 1.0]
        .into_iter()
        .map(|m| m * base)
        .find(|&s| s <= x * (1.0 + 1e-12))
        .unwrap_or(base)
}

/// The multiples of `step` in `[lo, hi]`.
pub fn multiples(lo: f64, hi: f64, step: f64) -> Vec<f64> {
    let first = (lo / step).ceil() as i64;
    let last = (hi / step).floor() as i64;
    (first..=last).map(|k| k as f64 * step).collect()
}

/// The 1-2-5 step of a linear axis over `[lo, hi]` whose labels are at least `min_gap`
/// apart; when that leaves fewer than three in range, the step that gives three (the
/// labels then closer than asked, but there).
pub fn linear_step(lo: f64, hi: f64, min_gap: f64) -> Option<f64> {
    let span = hi - lo;
    if !(span > 0.0 && span.is_finite()) {
        return None;
    }
    let step = nice_ceil(min_gap.max(span * 1e-9));
    if multiples(lo, hi, step).len() >= 3 {
        Some(step)
    } else {
        Some(nice_floor(span / 3.0))
    }
}

/// A linear axis's label for `value` on ticks `step` apart: as many decimals as the
/// step needs, thousands grouped (`0.25`, `1,500`, `-3`).
pub fn linear_label(value: f64, step: f64) -> String {
    if value.abs() < step * 1e-6 {
        return "0".to_owned();
    }
    let decimals = (-(step.log10() + 1e-9).floor()).max(0.0) as usize;
    if decimals == 0 && value.abs() >= 1e4 {
        return format::count(value.round());
    }
    format!("{value:.decimals$}")
}

/// The labelled ticks of a linear axis over `[lo, hi]` (see [`linear_step`]).
pub fn linear_ticks(lo: f64, hi: f64, min_gap: f64) -> Vec<Tick> {
    let Some(step) = linear_step(lo, hi, min_gap) else {
        return Vec::new();
    };
    multiples(lo, hi, step)
        .into_iter()
        .map(|v| Tick {
            position: v,
            gap: step,
            label: linear_label(v, step),
        })
        .collect()
}

/// The 1, 2 or 5 × 10ⁿ nearest `x` (x > 0), in ratio.
fn nice_round(x: f64) -> f64 {
    let (up, down) = (nice_ceil(x), nice_floor(x));
    if (up / x).ln() < (x / down).ln() {
        up
    } else {
        down
    }
}

/// The gap (in decades) below which a log axis's ticks are linear in the values: the
/// gap between 9 and 10.
const FINEST_LOG_GAP: f64 = 0.045;

/// A log axis's label for the tick at 10^`exponent` that is `gap` decades from the next
/// of its kind: for decades and their 2s and 5s, 3 significant digits, plain from 0.001
/// to 99,999 (`0.02`, `500`, `10,000`), else `5e-6`; for ticks linear in the values
/// (`gap` under a twentieth of a decade), the digits their step needs (`0.575`,
/// `0.576`: never the same label twice).
pub fn log_label(exponent: f64, gap: f64) -> String {
    let v = 10f64.powf(exponent);
    if gap < FINEST_LOG_GAP && v.is_finite() && v > 0.0 {
        let step = nice_round(v * (1.0 - 10f64.powf(-gap)));
        return linear_label((v / step).round() * step, step);
    }
    if !v.is_finite() || v <= 0.0 {
        return String::new();
    }
    let k = v.log10().floor() as i32;
    let mantissa = (v / 10f64.powi(k) * 100.0).round() / 100.0;
    let (mantissa, k) = if mantissa >= 10.0 {
        (mantissa / 10.0, k + 1)
    } else {
        (mantissa, k)
    };
    if (-3..5).contains(&k) {
        let rounded = mantissa * 10f64.powi(k);
        if rounded >= 1e4 {
            return format::count(rounded);
        }
        let decimals = (2 - k).max(0) as usize;
        let text = format!("{rounded:.decimals$}");
        // 0.0200 → 0.02: the trailing zeros say nothing on a tick.
        if text.contains('.') {
            return text.trim_end_matches('0').trim_end_matches('.').to_owned();
        }
        return text;
    }
    let m = format!("{mantissa:.2}");
    let m = m.trim_end_matches('0').trim_end_matches('.');
    format!("{m}e{k}")
}

/// The labelled ticks of a log10 axis whose positions run over `[lo, hi]` (exponents):
/// decades (every 1, 2, 5… of them) when three fit at `min_gap`, else 1, 2 and 5 in
/// each decade, else 1 to 9, else ticks linear in the values.
pub fn log_ticks(lo: f64, hi: f64, min_gap: f64) -> Vec<Tick> {
    if !(hi > lo && (hi - lo).is_finite()) {
        return Vec::new();
    }
    let decades = nice_ceil(min_gap.max(1.0));
    let at_decades = multiples(lo, hi, decades);
    if at_decades.len() >= 3 {
        return at_decades
            .into_iter()
            .map(|e| Tick {
                position: e,
                gap: decades,
                label: log_label(e, decades),
            })
            .collect();
    }
    for (mantissas, gap) in [
        (&[1.0, 2.0, 5.0][..], 2f64.log10()),
        (
            &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0][..],
            (10.0f64 / 9.0).log10(),
        ),
    ] {
        if gap < min_gap {
            continue;
        }
        let ticks: Vec<Tick> = (lo.floor() as i64..=hi.ceil() as i64)
            .flat_map(|k| {
                mantissas
                    .iter()
                    .map(move |m| (m * 10f64.powi(k as i32)).log10())
            })
            .filter(|e| (lo..=hi).contains(e))
            .map(|e| Tick {
                position: e,
                gap,
                label: log_label(e, gap),
            })
            .collect();
        if ticks.len() >= 3 {
            return ticks;
        }
    }
    // Less than a decade at a size where 2 and 5 do not fit: linear in the values.
    let (a, b) = (10f64.powf(lo), 10f64.powf(hi));
    let value_gap = b * (1.0 - 10f64.powf(-min_gap));
    let Some(step) = linear_step(a, b, value_gap) else {
        return Vec::new();
    };
    multiples(a, b, step)
        .into_iter()
        .filter(|&v| v > 0.0)
        .map(|v| Tick {
            position: v.log10(),
            gap: (v.log10() - (v - step).max(v * 1e-9).log10()).abs(),
            label: linear_label(v, step),
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn labels(ticks: &[Tick]) -> Vec<&str> {
        ticks.iter().map(|t| t.label.as_str()).collect()
    }

    #[test]
    fn a_linear_axis_gets_three_labels_or_more() {
        // a2's volume on builtin:bumpy: one labelled tick ("4") with the default grid.
        let t = linear_ticks(2.1, 4.19, 0.4);
        assert_eq!(labels(&t), ["2.5", "3.0", "3.5", "4.0"]);
        // b3's distance plot's x (the TOI near 5): not only "0".
        assert!(linear_ticks(0.0, 5.1, 2.0).len() >= 3);
        // Too short for the asked gap: three anyway.
        let t = linear_ticks(0.0, 1.0, 0.9);
        assert!(t.len() >= 3, "{t:?}");
        assert_eq!(
            labels(&linear_ticks(0.0, 30000.0, 8000.0)),
            ["0", "10,000", "20,000", "30,000"]
        );
        assert_eq!(linear_label(-0.0, 0.5), "0");
        assert!(linear_ticks(1.0, 1.0, 0.1).is_empty());
    }

    #[test]
    fn a_log_axis_gets_three_labels_or_more() {
        // Four decades: decades.
        assert_eq!(
            labels(&log_ticks(-4.0, 0.0, 0.5)),
            ["1e-4", "0.001", "0.01", "0.1", "1"]
        );
        // plane_error over one decade (0.1 to 1): 1, 2, 5 inside it, not only "1e-1".
        let t = log_ticks(-1.2, -0.05, 0.25);
        assert!(t.len() >= 3, "{t:?}");
        assert!(labels(&t).contains(&"0.2"), "{t:?}");
        // A tenth of a decade (a plateaued loss): linear in the values.
        let t = log_ticks(1.0, 1.08, 0.02);
        assert!(t.len() >= 3, "{t:?}");
        assert_eq!(log_label(-6.0, 1.0), "1e-6");
        assert_eq!(log_label(5.0_f64.log10() - 7.0, 0.3), "5e-7");
        assert_eq!(log_label(4.0, 1.0), "10,000");
        // Ticks linear in the values, 0.0005 apart: each its own label.
        let t = log_ticks(0.5739f64.log10(), 0.5762f64.log10(), 0.0003);
        let l = labels(&t);
        assert!(l.len() >= 3, "{t:?}");
        let mut unique = l.clone();
        unique.dedup();
        assert_eq!(unique, l, "{t:?}");
        // As the app's formatter sees them (the position and the gap only).
        for tick in &t {
            assert_eq!(log_label(tick.position, tick.gap), tick.label);
        }
    }
}
