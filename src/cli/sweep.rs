//! `geolab sweep`: the cartesian product of parameter values, one CSV row per run.

use std::path::PathBuf;

use anyhow::{Context, anyhow};
use indicatif::{ProgressBar, ProgressStyle};

use crate::lessons::{Lesson, Params};
use crate::report::SweepWriter;

use super::{CliResult, Failure, build_params, ensure_input, find_lesson, load_inputs};

/// The most runs one sweep may ask for (a typo like 1:2:100000000 fails fast).
const MAX_RUNS: usize = 100_000;

/// `geolab sweep`.
#[derive(Debug, clap::Args)]
pub struct SweepArgs {
    /// Lesson id.
    pub lesson: String,
    /// An OBJ path or `builtin:NAME`; default: the lesson's own.
    #[arg(long)]
    pub mesh: Option<String>,
    /// `KEY=v1,v2,…` or `KEY=start:stop:count` (repeatable; the first varies slowest).
    #[arg(long, value_name = "KEY=VALUES", required = true)]
    pub vary: Vec<String>,
    /// Fixed parameters, `KEY=VALUE` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Start from the preset of step N.
    #[arg(long)]
    pub step: Option<usize>,
    /// The CSV file to write.
    #[arg(long, value_name = "FILE.csv")]
    pub out: PathBuf,
}

/// Parses one `--vary` into its key and value texts.
pub(crate) fn parse_vary(spec: &str) -> anyhow::Result<(String, Vec<String>)> {
    let (key, values) = spec
        .split_once('=')
        .ok_or_else(|| anyhow!("--vary `{spec}` is not KEY=v1,v2,… or KEY=start:stop:count"))?;
    let key = key.trim().to_owned();
    if values.contains(':') {
        let parts: Vec<&str> = values.split(':').collect();
        let [start, stop, count] = parts[..] else {
            return Err(anyhow!(
                "--vary {key}: `{values}` should be start:stop:count, e.g. 0.1:0.5:5"
            ));
        };
        let number = |t: &str| -> anyhow::Result<f64> {
            let v: f64 = t
                .trim()
                .parse()
                .with_context(|| format!("--vary {key}: `{t}` is not a number"))?;
            ensure_input(v.is_finite(), || {
                format!("--vary {key}: `{t}` is not finite")
            })?;
            Ok(v)
        };
        let (start, stop) = (number(start)?, number(stop)?);
        let count: usize = count
            .trim()
            .parse()
            .ok()
            .filter(|&c| c >= 1)
            .ok_or_else(|| anyhow!("--vary {key}: count `{count}` must be a whole number ≥ 1"))?;
        ensure_input(count <= MAX_RUNS, || {
            format!("--vary {key}: {count} values is more than {MAX_RUNS}")
        })?;
        let values = (0..count)
            .map(|i| {
                // Exact endpoints: `stop` itself, not start + (stop − start), which can
                // land just outside a parameter's range.
                let value = match i {
                    0 => start,
                    i if i == count - 1 => stop,
                    i => {
                        let t = i as f64 / (count - 1) as f64;
                        start * (1.0 - t) + stop * t
                    }
                };
                // 12 significant digits: 0.5, not 0.49999999999999994.
                let value: f64 = format!("{value:.11e}").parse().unwrap_or(value);
                crate::report::format_number(value)
            })
            .collect();
        Ok((key, values))
    } else {
        let values: Vec<String> = values.split(',').map(|v| v.trim().to_owned()).collect();
        ensure_input(values.iter().all(|v| !v.is_empty()), || {
            format!("--vary {key}: empty value in `{values:?}`")
        })?;
        Ok((key, values))
    }
}

/// Every parameter set of the cartesian product, validated before anything runs.
pub(crate) fn grid(
    lesson: &dyn Lesson,
    base: &Params,
    axes: &[(String, Vec<String>)],
) -> anyhow::Result<Vec<Params>> {
    let total = axes
        .iter()
        .try_fold(1usize, |n, (_, v)| n.checked_mul(v.len()));
    let total = total.filter(|&t| t <= MAX_RUNS).ok_or_else(|| {
        anyhow!("the sweep asks for more than {MAX_RUNS} runs; vary fewer values")
    })?;
    let mut out = Vec::with_capacity(total);
    for index in 0..total {
        let mut params = base.clone();
        let mut rest = index;
        // The last axis varies fastest.
        for (key, values) in axes.iter().rev() {
            let value = &values[rest % values.len()];
            rest /= values.len();
            params.set_text(lesson.id(), lesson.params(), key, value)?;
        }
        out.push(params);
    }
    Ok(out)
}

pub(crate) fn sweep(args: &SweepArgs) -> CliResult {
    let lesson = find_lesson(&args.lesson)?;
    let base = build_params(lesson.as_ref(), args.step, &args.set)?;
    let axes = args
        .vary
        .iter()
        .map(|v| parse_vary(v))
        .collect::<anyhow::Result<Vec<_>>>()?;
    for (i, (key, _)) in axes.iter().enumerate() {
        ensure_input(!axes[..i].iter().any(|(k, _)| k == key), || {
            format!(
                "--vary {key} is given twice: give one --vary per parameter, with all its values (e.g. --vary {key}=0.1,0.2,0.3)"
            )
        })?;
    }
    let runs = grid(lesson.as_ref(), &base, &axes)?;
    super::check_output(&args.out)?;
    let inputs = load_inputs(lesson.as_ref(), args.mesh.as_deref(), args.step)?;
    let mut writer = SweepWriter::create(&args.out).map_err(|e| Failure::Output(e.into()))?;

    let bar = ProgressBar::new(runs.len() as u64);
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} runs  {elapsed_precise} (eta {eta})")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    // Ctrl-C cancels the run in progress; the finished rows are kept.
    let (_job, progress) = super::interrupt::Cancellable::new(|cancel| {
        crate::lessons::Progress::new(cancel, std::sync::Arc::new(|_, _: &str| {}))
    });
    for params in &runs {
        let outcome = match super::run_lesson_with(lesson.as_ref(), &inputs, params, &progress) {
            Ok(o) => o,
            Err(e) => {
                // Keep the rows that finished, then report the failing run.
                bar.finish_and_clear();
                let kept = writer.finish().map_err(|w| Failure::Output(w.into()))?;
                let rows = match kept {
                    1 => "1 finished row is".to_owned(),
                    n => format!("{n} finished rows are"),
                };
                let shown = super::shown_path(&args.out);
                if super::interrupt::interrupted() {
                    return Err(Failure::Interrupted(format!(
                        "interrupted (Ctrl-C): the sweep stopped; {rows} in {shown}"
                    )));
                }
                return Err(Failure::Input(
                    e.context(format!("sweep stopped; {rows} in {shown}")),
                ));
            }
        };
        writer
            .push(&inputs, params, &outcome)
            .map_err(|e| Failure::Output(e.into()))?;
        bar.inc(1);
    }
    bar.finish_and_clear();
    writer.finish().map_err(|e| Failure::Output(e.into()))?;
    eprintln!(
        "wrote {} to {}",
        super::count_of(runs.len(), "row"),
        super::shown_path(&args.out)
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vary_forms() {
        assert_eq!(
            parse_vary("lambda=0.1,0.2").unwrap(),
            ("lambda".into(), vec!["0.1".into(), "0.2".into()])
        );
        let (_, v) = parse_vary("iterations=10:50:5").unwrap();
        assert_eq!(v, ["10", "20", "30", "40", "50"]);
        let (_, v) = parse_vary("mu=-1:-0.0001:5").unwrap();
        assert_eq!(v.last().map(String::as_str), Some("-0.0001"));
        let (_, v) = parse_vary("lambda=0.3:0.9:4").unwrap();
        assert_eq!(v, ["0.3", "0.5", "0.7", "0.9"]);
        assert!(parse_vary("lambda").is_err());
        assert!(parse_vary("lambda=1:2").is_err());
        assert!(parse_vary("lambda=1:2:0").is_err());
        assert!(parse_vary("lambda=a:2:3").is_err());
        assert!(parse_vary("lambda=0.1,,0.2").is_err());
    }

    #[test]
    fn grid_is_the_cartesian_product_validated() {
        let lesson = crate::lessons::find("a3").unwrap();
        let base = Params::defaults(lesson.params());
        let axes = vec![
            parse_vary("lambda=0.1,0.2").unwrap(),
            parse_vary("iterations=1:3:3").unwrap(),
        ];
        let g = grid(lesson.as_ref(), &base, &axes).unwrap();
        assert_eq!(g.len(), 6);
        assert_eq!(
            (
                g[0].float("lambda").unwrap(),
                g[0].int("iterations").unwrap()
            ),
            (0.1, 1)
        );
        assert_eq!(
            (
                g[1].float("lambda").unwrap(),
                g[1].int("iterations").unwrap()
            ),
            (0.1, 2)
        );
        assert_eq!(
            (
                g[5].float("lambda").unwrap(),
                g[5].int("iterations").unwrap()
            ),
            (0.2, 3)
        );
        let bad = vec![parse_vary("lambda=0.1,7").unwrap()];
        let e = grid(lesson.as_ref(), &base, &bad).unwrap_err().to_string();
        assert!(e.contains("lambda") && e.contains("`7`"), "{e}");
    }
}
