//! A3 — Taubin λ|μ smoothing, its transfer function and the spectrum of L.

use crate::geometry::{
    Laplacian, MAX_SPECTRUM_VERTICES, largest_frequency, pass_band, symmetric_spectrum,
    transfer_function,
};
use crate::lessons::smoothing_run::{describe_smoothing, run_smoothing};

use crate::geometry::Weights;

use super::{
    Inputs, Lesson, LessonError, Outcome, ParamError, ParamKind, ParamSpec, Params, Progress,
    Series, WEIGHTS_PARAM, timed,
};

/// The largest frequency a run must stay stable at: 2 for uniform weights (a bound),
/// a power-iteration estimate for cotangent weights ([`largest_frequency`]).
fn k_max(input: &Inputs, weights: Weights) -> f64 {
    match weights {
        Weights::Uniform => 2.0,
        _ => largest_frequency(&Laplacian::new(&input.mesh, weights), K_MAX_ITERATIONS),
    }
}

/// Power iterations for the cotangent Laplacian's largest frequency.
const K_MAX_ITERATIONS: usize = 30;

/// A run amplifies some frequency when its largest gain max |f(k)|^N exceeds 10
/// (log10 > 1). Every Taubin run has f slightly above 1 inside its pass band by design
/// (1.0003 for the lab's λ = 0.29, μ = −0.30: 1.33 after 1,000 iterations); the bound
/// separates that from a blow-up.
pub const AMPLIFY_LOG10: f64 = 1.0;

/// log10 of the largest gain max |f(k)|^N over k ∈ [0, k_max]: f is a quadratic in k,
/// so its largest |f| is at an end (k = 0, f = 1; k = k_max) or at its vertex
/// k = (λ + μ) / (2λμ) when that lies inside. In log10, so that a blow-up stays a
/// finite number.
pub fn largest_gain_log10(lambda: f64, mu: f64, iterations: usize, k_max: f64) -> f64 {
    let vertex = if lambda * mu != 0.0 {
        (lambda + mu) / (2.0 * lambda * mu)
    } else {
        f64::NAN
    };
    let largest = [0.0, k_max, vertex]
        .into_iter()
        .filter(|k| (0.0..=k_max).contains(k))
        .map(|k| transfer_function(lambda, mu, k).abs())
        .fold(1.0f64, f64::max);
    iterations as f64 * largest.log10()
}

/// The (λ, μ) curves where |f(k_max)| = 1, the edges of stability at the top
/// frequency, the line where the pass band's own bump reaches the bound after
/// `iterations`, and the line μ = −λ (no pass band above it): f(k_max) = +1 is
/// μ = −λ / (1 − λ k) (k_PB = k_max: below it, the top frequency grows), f(k_max) = −1
/// is μ = (1 + 1/(1 − λ k)) / k (the top frequency flips sign and grows). The bump's
/// top, at k = (λ + μ)/(2λμ), is f = 1 + (λ + μ)²/(4λ|μ|); it reaches g = 10^(1/N)
/// on μ = −λ (1 + 2h + √((1 + 2h)² − 1)) with h = g − 1.
pub fn stability_curves(k: f64, iterations: usize) -> Vec<(String, Vec<[f64; 2]>)> {
    let lambdas: Vec<f64> = (1..=160).map(|i| i as f64 / 160.0).collect();
    let branch = |f: &dyn Fn(f64) -> f64| -> Vec<[f64; 2]> {
        lambdas
            .iter()
            .map(|&l| [l, f(l)])
            .map(|[l, m]| {
                if m.is_finite() && m < 0.0 {
                    [l, m]
                } else {
                    [l, f64::NAN]
                }
            })
            .collect()
    };
    vec![
        (
            format!(
                "f(k_max) = +1 (k_PB = k_max = {})",
                super::format::number(k)
            ),
            branch(&|l| -l / (1.0 - l * k)),
        ),
        (
            "f(k_max) = −1".to_owned(),
            branch(&|l| (1.0 + 1.0 / (1.0 - l * k)) / k),
        ),
        (format!("pass-band gain^N = 10 (N = {iterations})"), {
            let h = 10f64.powf(AMPLIFY_LOG10 / iterations.max(1) as f64) - 1.0;
            let slope = 1.0 + 2.0 * h + ((1.0 + 2.0 * h).powi(2) - 1.0).sqrt();
            lambdas.iter().map(|&l| [l, -slope * l]).collect()
        }),
        (
            "μ = −λ".to_owned(),
            lambdas.iter().map(|&l| [l, -l]).collect(),
        ),
    ]
}

/// The seconds of the dense eigen-solve of an `n`-vertex Laplacian: O(n³), about 10 s
/// for 2,562 vertices on this machine class.
fn spectrum_secs(n: usize) -> f64 {
    10.0 * (n as f64 / 2562.0).powi(3)
}

/// Lesson A3: alternate a shrinking λ pass and an inflating μ pass.
#[derive(Debug, Default)]
pub struct TaubinSmoothing;

/// What an A3 run does, from its parameters (the only place A3 reads them).
#[derive(Debug, Clone, Copy, PartialEq)]
struct TaubinSettings {
    lambda: f64,
    mu: f64,
    iterations: usize,
    weights: Weights,
    /// Also the spectrum of L (a dense eigen-solve).
    spectrum: bool,
}

impl TryFrom<&Params> for TaubinSettings {
    type Error = ParamError;
    fn try_from(params: &Params) -> Result<Self, ParamError> {
        Ok(Self {
            lambda: params.float("lambda")?,
            mu: params.float("mu")?,
            iterations: params.count("iterations")?,
            weights: params.choice("weights")?,
            spectrum: params.flag("spectrum")?,
        })
    }
}

/// Samples of the transfer-function curve over k ∈ [0, 2].
const TRANSFER_SAMPLES: usize = 401;

const PARAMS: &[ParamSpec] = &[
    ParamSpec {
        id: "lambda",
        label: "λ",
        unit: "",
        kind: ParamKind::Float {
            min: 0.0001,
            max: 1.0,
            default: 0.33,
            log: false,
        },
        help: "shrink factor of the first pass (λ > 0)",
        display_only: false,
    },
    ParamSpec {
        id: "mu",
        label: "μ",
        unit: "",
        kind: ParamKind::Float {
            min: -1.0,
            max: -0.0001,
            default: -0.34,
            log: false,
        },
        help: "inflate factor of the second pass (μ < 0; Taubin needs μ < −λ)",
        display_only: false,
    },
    ParamSpec {
        id: "iterations",
        label: "iterations",
        unit: "",
        kind: ParamKind::Int {
            min: 0,
            max: 100_000,
            default: 100,
        },
        help: "how many λ|μ iterations (two passes each)",
        display_only: false,
    },
    WEIGHTS_PARAM,
    ParamSpec {
        id: "spectrum",
        label: "spectrum of L",
        unit: "",
        kind: ParamKind::Bool { default: false },
        help: "compute the eigenvalues of L (meshes up to 3,000 vertices; a dense solve of a few seconds)",
        display_only: false,
    },
];

impl Lesson for TaubinSmoothing {
    fn id(&self) -> &'static str {
        "a3"
    }
    fn title(&self) -> &'static str {
        "Taubin λ|μ smoothing"
    }
    fn params(&self) -> &'static [ParamSpec] {
        PARAMS
    }
    fn markdown(&self) -> &'static str {
        include_str!("../../lessons/a3_taubin_smoothing.md")
    }
    fn check_settings(&self, params: &Params) -> Result<(), ParamError> {
        TaubinSettings::try_from(params).map(drop)
    }
    fn can_stop(&self) -> bool {
        true
    }

    fn estimated_secs(&self, input: &Inputs, params: &Params) -> Option<f64> {
        let settings = TaubinSettings::try_from(params).ok()?;
        let smoothing =
            super::smoothing_run::estimated_smoothing_secs(input, settings.iterations, 2.0);
        let n = input.mesh.vertex_count();
        let spectrum = if settings.spectrum && n <= MAX_SPECTRUM_VERTICES {
            spectrum_secs(n)
        } else {
            0.0
        };
        Some(smoothing + spectrum)
    }

    fn sweep_overlays(
        &self,
        input: &Inputs,
        params: &Params,
        x: &str,
        y: &str,
    ) -> Vec<(String, Vec<[f64; 2]>)> {
        let Ok(settings) = TaubinSettings::try_from(params) else {
            return Vec::new();
        };
        let k = k_max(input, settings.weights);
        stability_curves(k, settings.iterations)
            .into_iter()
            .map(|(name, points)| {
                let points = match (x, y) {
                    ("lambda", "mu") => points,
                    ("mu", "lambda") => points.into_iter().map(|[l, m]| [m, l]).collect(),
                    _ => return None,
                };
                Some((name, points))
            })
            .collect::<Option<Vec<_>>>()
            .unwrap_or_default()
    }

    fn run(
        &self,
        input: &Inputs,
        params: &Params,
        progress: &Progress,
    ) -> Result<Outcome, LessonError> {
        let settings = TaubinSettings::try_from(params)?;
        let mut outcome = Outcome::default();
        let TaubinSettings {
            lambda,
            mu,
            iterations,
            weights,
            spectrum,
        } = settings;
        let k_pb = pass_band(lambda, mu);
        if k_pb <= 0.0 {
            outcome.notes.push(format!(
                "k_PB = 1/λ + 1/μ = {k_pb:.4} ≤ 0: with μ ≥ −λ there is no pass band and the filter shrinks like Laplacian smoothing; choose μ < −λ"
            ));
        }
        let f2 = transfer_function(lambda, mu, 2.0);
        if f2 < -1.0 {
            outcome.notes.push(format!(
                "unstable: f(2) = {f2:.3}, so the highest frequencies grow by |f| > 1 every iteration (the mesh will roughen and eventually blow up); keep (1 − 2λ)(1 − 2μ) ≥ −1"
            ));
        }
        let run = run_smoothing(
            input,
            weights,
            &[lambda, mu],
            iterations,
            progress,
            &mut outcome,
        )?;
        describe_smoothing(input, run, &mut outcome)?;
        outcome.metric("pass_band", k_pb, "");
        outcome.metric("transfer_at_2", transfer_function(lambda, mu, 2.0), "");
        let k_max = k_max(input, weights);
        let gain = largest_gain_log10(lambda, mu, iterations, k_max);
        outcome.metric("k_max", k_max, "");
        outcome.metric("gain_max_log10", gain, "");
        outcome.count("amplifies", usize::from(gain > AMPLIFY_LOG10), "");
        if gain > AMPLIFY_LOG10 {
            outcome.notes.push(format!(
                "amplifies: some frequency in [0, k_max = {}] grows by max |f(k)|^N = 10^{} over the {} iterations (the bound is 10): the mesh blows up or roughens",
                super::format::number(k_max),
                super::format::number(gain),
                iterations
            ));
        }

        let curve = |power: i32| -> Vec<[f64; 2]> {
            (0..TRANSFER_SAMPLES)
                .map(|s| {
                    let k = 2.0 * s as f64 / (TRANSFER_SAMPLES - 1) as f64;
                    [k, transfer_function(lambda, mu, k).powi(power)]
                })
                .collect()
        };
        // k_PB is marked where it means something: inside the plotted [0, 2].
        let mark = |series: Series| {
            if k_pb > 0.0 && k_pb <= 2.0 {
                series.with_marker(k_pb, format!("k_PB = {k_pb:.4}"))
            } else {
                series
            }
        };
        outcome
            .series
            .push(mark(Series::line("transfer", "k", "f(k)", curve(1))));
        outcome.series.push(mark(Series::line(
            "transfer_iterated",
            "k",
            "f(k)^N",
            curve(i32::try_from(iterations).unwrap_or(i32::MAX)),
        )));

        if spectrum {
            let n = input.mesh.vertex_count();
            if n > MAX_SPECTRUM_VERTICES {
                outcome.notes.push(format!(
                    "spectrum skipped: {n} vertices is more than the {MAX_SPECTRUM_VERTICES} a dense eigen-solve handles here"
                ));
            } else {
                let laplacian = Laplacian::new(&input.mesh, weights);
                // The eigen-solve cannot report: its bar follows its estimate.
                let (spectrum, secs) =
                    progress.estimated((0.0, 1.0), spectrum_secs(n), "spectrum of L", || {
                        timed(|| symmetric_spectrum(&laplacian))
                    });
                outcome.timing("spectrum", secs);
                match spectrum {
                    Ok(values) => {
                        let below = values.iter().filter(|&&k| k > 1e-9 && k < k_pb).count();
                        outcome.count("eigenvalues_below_pass_band", below, "");
                        outcome.metric(
                            "eigenvalue_max",
                            values.last().copied().unwrap_or(f64::NAN),
                            "",
                        );
                        // Each eigenvalue as a mark along k, against its rank: the marks
                        // left of k_PB are the frequencies kept (and counted).
                        let points = values
                            .iter()
                            .enumerate()
                            .map(|(i, &k)| [k, (i + 1) as f64])
                            .collect();
                        outcome.series.push(mark(
                            Series::line("spectrum", "k", "rank", points).as_points(),
                        ));
                    }
                    Err(e) => outcome.notes.push(format!("spectrum skipped: {e}")),
                }
            }
        }
        Ok(outcome)
    }
}
