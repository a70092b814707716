//! `geolab sweep`: a grid of runs (the sweep engine of `report::sweep`), one CSV row
//! per run, failures included, and the sweep's report page beside the CSV.

use std::path::{Path, PathBuf};

use anyhow::anyhow;
use indicatif::{ProgressBar, ProgressStyle};

use crate::lessons::{Lesson, SweepPreset};
use crate::report::page::{self, write_page};
use crate::report::sweep::{self as engine, Axis, SweepPlan};
use crate::report::{SweepWriter, sweep_command};

use super::{CliResult, Failure, build_params, ensure_input, find_lesson, load_inputs};

/// `geolab sweep`.
#[derive(Debug, clap::Args)]
pub struct SweepArgs {
    /// Lesson id.
    pub lesson: String,
    /// An OBJ path or `builtin:NAME`; default: the preset's, else the lesson's own.
    #[arg(long)]
    pub mesh: Option<String>,
    /// `KEY=v1,v2,…`, `KEY=start:stop:count` or `KEY=log:start:stop:count`
    /// (repeatable; the first varies slowest).
    #[arg(long, value_name = "KEY=VALUES")]
    pub vary: Vec<String>,
    /// Fixed parameters, `KEY=VALUE` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Start from the preset of step N.
    #[arg(long)]
    pub step: Option<usize>,
    /// One of the lesson's own sweeps (its tables and maps; `--preset list` lists them).
    #[arg(long, value_name = "NAME")]
    pub preset: Option<String>,
    /// Time every run N times, one at a time (median, min and max columns).
    #[arg(long, value_name = "N")]
    pub repeats: Option<usize>,
    /// Runs at once (default: every core; a timed sweep runs one at a time).
    #[arg(long, value_name = "N")]
    pub workers: Option<usize>,
    /// The metrics the report page plots (comma separated; default: the preset's, else
    /// the first metric).
    #[arg(long, value_name = "M1,M2")]
    pub plot: Option<String>,
    /// The values a heat map's colours span, LO:HI (beyond them: the end colours;
    /// default: the preset's, else the values' own range).
    #[arg(long, value_name = "LO:HI")]
    pub colors: Option<String>,
    /// The CSV file to write; the report page (`STEM-report.md`, `.html`, plots) goes
    /// beside it.
    #[arg(long, value_name = "FILE.csv")]
    pub out: PathBuf,
}

/// The preset `name` of `lesson`, or an error listing them.
fn find_preset(lesson: &dyn Lesson, name: &str) -> anyhow::Result<SweepPreset> {
    let presets = lesson.text().sweeps;
    let names: Vec<&str> = presets.iter().map(|p| p.name.as_str()).collect();
    presets
        .iter()
        .find(|p| p.name == name)
        .cloned()
        .ok_or_else(|| {
            if names.is_empty() {
                anyhow!("lesson {} has no sweep presets", lesson.id())
            } else {
                anyhow!(
                    "lesson {} has no sweep preset `{name}`; its presets are {}",
                    lesson.id(),
                    names.join(", ")
                )
            }
        })
}

pub(crate) fn sweep(args: &SweepArgs) -> CliResult {
    let lesson = find_lesson(&args.lesson)?;
    if args.preset.as_deref() == Some("list") {
        for p in lesson.text().sweeps {
            println!("{:<14} {}", p.name, p.vary.join(" × "));
        }
        return Ok(());
    }
    let preset = args
        .preset
        .as_deref()
        .map(|n| find_preset(lesson.as_ref(), n))
        .transpose()?;
    // The preset first, then the command line's own --set and --vary on top.
    let mut set: Vec<String> = preset.iter().flat_map(|p| p.set.clone()).collect();
    set.extend(args.set.iter().cloned());
    let base = build_params(lesson.as_ref(), args.step, &set)?;
    // The preset's axes, less those the command line varies itself, then the command
    // line's (a key it gives twice is refused by the plan).
    let key_of = |v: &str| v.split_once('=').map_or(v, |(k, _)| k).trim().to_owned();
    let given: Vec<String> = args.vary.iter().map(|v| key_of(v)).collect();
    let mut vary_texts: Vec<String> = preset
        .iter()
        .flat_map(|p| p.vary.clone())
        .filter(|v| !given.contains(&key_of(v)))
        .collect();
    vary_texts.extend(args.vary.iter().cloned());
    ensure_input(!vary_texts.is_empty(), || {
        "give --vary KEY=VALUES (e.g. --vary lambda=0.1:0.5:5) or --preset NAME (--preset list lists them)".into()
    })?;
    let axes = vary_texts
        .iter()
        .map(|v| Axis::parse(v))
        .collect::<Result<Vec<_>, _>>()
        .map_err(anyhow::Error::from)?;
    let repeats = args
        .repeats
        .or(preset.as_ref().map(|p| p.repeats))
        .unwrap_or(0);
    let plan =
        SweepPlan::new(lesson.as_ref(), &base, axes, repeats).map_err(anyhow::Error::from)?;
    if let Some(w) = args.workers {
        ensure_input(w >= 1, || "--workers must be at least 1".into())?;
    }
    let colors = args
        .colors
        .clone()
        .or_else(|| preset.as_ref().and_then(|p| p.colors.clone()))
        .map(|c| page::parse_colors(&c))
        .transpose()
        .map_err(|e| Failure::Input(anyhow!("--colors: {e}")))?;
    let out_kind = super::check_output(&args.out)?;
    let mesh = args
        .mesh
        .clone()
        .or_else(|| preset.as_ref().and_then(|p| p.mesh.clone()));
    let inputs = load_inputs(lesson.as_ref(), mesh.as_deref(), args.step)?;
    let workers = plan.workers(args.workers.unwrap_or_else(engine::all_workers));
    let estimate = plan.estimated_secs(lesson.as_ref(), &inputs, workers);
    let mut writer =
        SweepWriter::create(&args.out, &inputs).map_err(|e| Failure::Output(e.into()))?;

    let bar = ProgressBar::new(plan.runs.len() as u64);
    let about = estimate.map_or_else(String::new, |e| {
        format!(
            " of about {}",
            crate::lessons::format::seconds_rounded(e.max(1.0))
        )
    });
    bar.set_style(
        ProgressStyle::with_template(&format!(
            "{{bar:40}} {{pos}}/{{len}} runs  {{elapsed}}{about}  {{msg}}"
        ))
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    // Ctrl-C cancels the runs in progress; the finished rows are kept.
    let (job, progress) = super::interrupt::Cancellable::new(|cancel| {
        crate::lessons::Progress::new(cancel, std::sync::Arc::new(|_, _: &str| {}))
    });
    let mut write_error = None;
    let mut failed = 0usize;
    let threads = engine::Workers {
        count: workers,
        background: false,
    };
    let result = engine::run_sweep(lesson.as_ref(), &inputs, &plan, threads, &progress, |row| {
        failed += usize::from(row.status != engine::RunStatus::Ok);
        bar.inc(1);
        if failed > 0 {
            bar.set_message(format!("{failed} failed"));
        }
        if write_error.is_none()
            && let Err(e) = writer.push(row)
        {
            // No point running on when the rows cannot be kept.
            write_error = Some(e);
            progress.cancel();
        }
    });
    bar.finish_and_clear();
    drop(job);
    if let Some(e) = write_error {
        return Err(Failure::Output(e.into()));
    }
    let kept = writer.finish().map_err(|e| Failure::Output(e.into()))?;
    let shown = super::shown_path(&args.out);
    if kept == 0 {
        // Nothing to write: a file already there keeps its content.
        let why = if result.cancelled {
            "interrupted (Ctrl-C) before any run finished"
        } else {
            "no run finished"
        };
        return Err(Failure::Interrupted(format!(
            "the sweep stopped: {why}; {shown} was not written (a file already there keeps its content)"
        )));
    }
    if result.cancelled {
        return Err(Failure::Interrupted(format!(
            "interrupted (Ctrl-C): the sweep stopped; {} in {shown}",
            match kept {
                1 => "1 finished row is".to_owned(),
                n => format!(
                    "{} finished rows are",
                    crate::lessons::format::count(n as f64)
                ),
            }
        )));
    }
    eprintln!(
        "wrote {} to {shown} ({} failed) in {}",
        super::count_of(kept, "row"),
        crate::lessons::format::count(result.failed() as f64),
        crate::lessons::format::seconds(result.secs)
    );
    if out_kind.is_stream() {
        return Ok(());
    }
    // The report page beside the CSV.
    let metrics = plot_metrics(args.plot.as_deref(), preset.as_ref(), &result)
        .map_err(|e| Failure::Input(anyhow!("{e}; the rows are in {shown}")))?;
    let command = sweep_command(
        lesson.as_ref(),
        &inputs.mesh_name,
        &plan,
        &metrics,
        colors,
        &args.out,
    );
    let title = preset.as_ref().map_or_else(
        || "sweep".to_owned(),
        |p| format!("sweep preset {}", p.name),
    );
    let csv_name = args
        .out
        .file_name()
        .map_or_else(|| shown.clone(), |n| n.to_string_lossy().into_owned());
    let page = page::sweep_page(
        lesson.as_ref(),
        &inputs,
        &plan,
        &result,
        &metrics,
        colors,
        &csv_name,
        &title,
        &command,
    );
    let (dir, stem) = report_place(&args.out);
    let written = write_page(&dir, &format!("{stem}-report"), &page)
        .map_err(|e| Failure::Output(e.into()))?;
    if let Some(html) = written
        .iter()
        .find(|p| p.extension().is_some_and(|e| e == "html"))
    {
        eprintln!("wrote the report page {}", html.display());
    }
    Ok(())
}

/// The metrics to plot: `--plot`, else the preset's, else the first metric a run
/// gave; each must be a metric or a timing of some row (none when every run failed).
fn plot_metrics(
    asked: Option<&str>,
    preset: Option<&SweepPreset>,
    result: &engine::SweepResult,
) -> Result<Vec<String>, String> {
    let known: Vec<&str> = result
        .rows
        .iter()
        .flat_map(|r| {
            r.metrics
                .iter()
                .map(|m| m.name)
                .chain(r.timings.iter().map(|t| t.name))
        })
        .fold(Vec::new(), |mut v, n| {
            if !v.contains(&n) {
                v.push(n);
            }
            v
        });
    let chosen: Vec<String> = match (asked, preset.filter(|p| !p.plot.is_empty())) {
        (Some(list), _) => list
            .split(',')
            .map(|s| s.trim().to_owned())
            .filter(|s| !s.is_empty())
            .collect(),
        (None, Some(p)) => p.plot.clone(),
        (None, None) => known
            .first()
            .map(|m| vec![(*m).to_owned()])
            .unwrap_or_default(),
    };
    if known.is_empty() {
        return Ok(Vec::new());
    }
    match chosen.iter().find(|m| !known.contains(&m.as_str())) {
        Some(m) => Err(format!(
            "--plot {m}: no run gave a metric or timing of that name; they are {}",
            known.join(", ")
        )),
        None => Ok(chosen),
    }
}

/// The folder and file stem of the report beside `csv`.
fn report_place(csv: &Path) -> (PathBuf, String) {
    let dir = csv
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .map_or_else(|| PathBuf::from("."), Path::to_path_buf);
    let stem = csv
        .file_stem()
        .map_or_else(|| "sweep".to_owned(), |s| s.to_string_lossy().into_owned());
    (dir, stem)
}
