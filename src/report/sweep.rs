//! The sweep engine: a grid of runs of one lesson over one or more parameters, run in
//! parallel, each failure a row of its own. `geolab sweep`, the GUI's sweep panel and
//! the lessons' sweep presets all run it, and all write the same CSV
//! ([`super::SweepWriter`]).
//!
//! Determinism: every run is the lesson's own run of its parameters on the same mesh,
//! independent of the others, so a row does not depend on how many workers ran the
//! sweep; rows come out in grid order (the first axis varies slowest) whatever order
//! the workers finish in.

use crate::platform::Instant;
use std::collections::BTreeMap;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, mpsc};

use crate::lessons::{Inputs, Lesson, LessonError, Metric, Params, Progress, Timing};

/// The most runs one sweep may ask for (a typo like 1:2:100000000 fails fast).
pub const MAX_RUNS: usize = 100_000;

/// The most repeats of one run (a timing report needs a handful, not thousands).
pub const MAX_REPEATS: usize = 1_000;

/// A sweep that cannot be planned: the text of a `--vary`, a value the lesson refuses.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// An axis's text is malformed.
    #[error("--vary {spec}: {why}")]
    Axis {
        /// The axis text as given.
        spec: String,
        /// What is wrong and how to write it.
        why: String,
    },
    /// A value of the grid that the lesson refuses.
    #[error(transparent)]
    Param(#[from] crate::lessons::ParamError),
    /// Too many runs, too many repeats, or the same parameter twice.
    #[error("{0}")]
    Plan(String),
}

/// How the values of a `start:stop:count` axis are spaced.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Spacing {
    /// Equal steps.
    Linear,
    /// Equal ratios (`log:` before the range; both ends of one sign, not zero).
    Log,
}

/// One varied parameter and its values, as texts the lesson parses.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    /// The parameter id (`lambda`).
    pub key: String,
    /// Its values in grid order.
    pub values: Vec<String>,
    /// The text after `=` it was parsed from (`0.1:0.5:5`), for reports and commands.
    pub spec: String,
}

impl Axis {
    /// Parses `KEY=v1,v2,…`, `KEY=start:stop:count` or `KEY=log:start:stop:count`.
    pub fn parse(spec: &str) -> Result<Self, SweepError> {
        let fail = |why: String| SweepError::Axis {
            spec: spec.to_owned(),
            why,
        };
        let (key, values) = spec.split_once('=').ok_or_else(|| {
            fail("write KEY=v1,v2,…, KEY=start:stop:count or KEY=log:start:stop:count".into())
        })?;
        let key = key.trim().to_owned();
        if key.is_empty() {
            return Err(fail("the parameter name before `=` is missing".into()));
        }
        let (spacing, range) = match values.trim().strip_prefix("log:") {
            Some(rest) => (Spacing::Log, rest),
            None => (Spacing::Linear, values.trim()),
        };
        if !range.contains(':') {
            if spacing == Spacing::Log {
                return Err(fail(
                    "`log:` takes start:stop:count, e.g. log:0.001:1:4".into(),
                ));
            }
            let values: Vec<String> = values.split(',').map(|v| v.trim().to_owned()).collect();
            if values.iter().any(String::is_empty) {
                return Err(fail("a value between the commas is empty".into()));
            }
            return Ok(Self {
                key,
                values,
                spec: values_text(spec),
            });
        }
        let parts: Vec<&str> = range.split(':').collect();
        let [start, stop, count] = parts[..] else {
            return Err(fail("a range is start:stop:count, e.g. 0.1:0.5:5".into()));
        };
        let number = |t: &str| -> Result<f64, SweepError> {
            t.trim()
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| fail(format!("`{t}` is not a finite number")))
        };
        let (start, stop) = (number(start)?, number(stop)?);
        let count: usize = count
            .trim()
            .parse()
            .ok()
            .filter(|&c| c >= 1)
            .ok_or_else(|| fail(format!("count `{count}` must be a whole number ≥ 1")))?;
        if count > MAX_RUNS {
            return Err(fail(format!("{count} values is more than {MAX_RUNS}")));
        }
        if spacing == Spacing::Log && start * stop <= 0.0 {
            return Err(fail(
                "a log range needs both ends of one sign and neither zero, e.g. log:0.001:1:4"
                    .into(),
            ));
        }
        let values = (0..count)
            .map(|i| range_value(start, stop, count, i, spacing))
            .map(|v| {
                // 12 significant digits: 0.5, not 0.49999999999999994.
                let v: f64 = format!("{v:.11e}").parse().unwrap_or(v);
                super::format_number(v)
            })
            .collect();
        Ok(Self {
            key,
            values,
            spec: values_text(spec),
        })
    }

    /// The axis as `--vary` text, as it was given, for the reproducing command.
    pub fn to_arg(&self) -> String {
        format!("{}={}", self.key, self.spec)
    }

    /// The values as positions on a plot's axis: the numbers themselves, or, for words
    /// (a method), 0, 1, 2 … with the words as their labels.
    pub fn positions(&self) -> (Vec<f64>, Option<Vec<String>>) {
        match self
            .values
            .iter()
            .map(|v| v.parse::<f64>().ok())
            .collect::<Option<Vec<f64>>>()
        {
            Some(numbers) => (numbers, None),
            None => (
                (0..self.values.len()).map(|k| k as f64).collect(),
                Some(self.values.clone()),
            ),
        }
    }

    /// The values for a person: the range as given and the count (`0.05:0.6:20 (20
    /// values)`), or the list.
    pub fn describe(&self) -> String {
        if self.spec.contains(':') {
            format!(
                "{} ({})",
                self.spec,
                crate::lessons::format::count_of(self.values.len(), "value")
            )
        } else {
            self.values.join(", ")
        }
    }
}

/// The values' text of a `KEY=VALUES` spec, trimmed.
fn values_text(spec: &str) -> String {
    spec.split_once('=')
        .map_or("", |(_, v)| v)
        .trim()
        .to_owned()
}

/// Value `i` of `count` from `start` to `stop`, with exact endpoints (`stop` itself,
/// not start + (stop − start), which can land just outside a parameter's range).
fn range_value(start: f64, stop: f64, count: usize, i: usize, spacing: Spacing) -> f64 {
    if i == 0 {
        return start;
    }
    if i + 1 == count {
        return stop;
    }
    let t = i as f64 / (count - 1) as f64;
    match spacing {
        Spacing::Linear => start * (1.0 - t) + stop * t,
        Spacing::Log => start.signum() * (start.abs().ln() * (1.0 - t) + stop.abs().ln() * t).exp(),
    }
}

/// A sweep, planned and validated before anything runs.
#[derive(Debug, Clone)]
pub struct SweepPlan {
    /// The varied parameters, the first varying slowest.
    pub axes: Vec<Axis>,
    /// The fixed parameters (defaults, step preset, `--set`).
    pub base: Params,
    /// Every run's parameters, in grid order.
    pub runs: Vec<Params>,
    /// Timed runs per grid point (0: run once, untimed columns only). With repeats the
    /// runs go one at a time, so that they do not time each other's contention.
    pub repeats: usize,
}

impl SweepPlan {
    /// The cartesian product of `axes` over `base`, each value checked by the lesson.
    pub fn new(
        lesson: &dyn Lesson,
        base: &Params,
        axes: Vec<Axis>,
        repeats: usize,
    ) -> Result<Self, SweepError> {
        let axes = axes
            .into_iter()
            .map(|a| whole_values(lesson, a))
            .collect::<Result<Vec<_>, _>>()?;
        for axis in &axes {
            ordered(axis)?;
        }
        if axes.is_empty() {
            return Err(SweepError::Plan(
                "a sweep varies at least one parameter: give --vary KEY=VALUES".into(),
            ));
        }
        for (i, axis) in axes.iter().enumerate() {
            if axes[..i].iter().any(|a| a.key == axis.key) {
                return Err(SweepError::Plan(format!(
                    "--vary {} is given twice: give one --vary per parameter, with all its values (e.g. --vary {}=0.1,0.2,0.3)",
                    axis.key, axis.key
                )));
            }
        }
        if repeats > MAX_REPEATS {
            return Err(SweepError::Plan(format!(
                "{repeats} repeats is more than {MAX_REPEATS}"
            )));
        }
        let total = axes
            .iter()
            .try_fold(1usize, |n, a| n.checked_mul(a.values.len()))
            .filter(|&t| t <= MAX_RUNS)
            .ok_or_else(|| {
                SweepError::Plan(format!(
                    "the sweep asks for more than {MAX_RUNS} runs; vary fewer values"
                ))
            })?;
        // Each value once per axis (not once per run): a refused value names itself.
        let mut parsed: Vec<Vec<Params>> = Vec::with_capacity(axes.len());
        for axis in &axes {
            let mut column = Vec::with_capacity(axis.values.len());
            for value in &axis.values {
                let mut one = base.clone();
                one.set_text(lesson.id(), lesson.params(), &axis.key, value)?;
                column.push(one);
            }
            parsed.push(column);
        }
        let mut runs = Vec::with_capacity(total);
        for index in 0..total {
            let mut params = base.clone();
            let mut rest = index;
            // The last axis varies fastest.
            for (axis, column) in axes.iter().zip(&parsed).rev() {
                let at = rest % axis.values.len();
                rest /= axis.values.len();
                if let Some(value) = column[at].get(&axis.key) {
                    params.set(lesson.id(), lesson.params(), &axis.key, value.clone())?;
                }
            }
            runs.push(params);
        }
        Ok(Self {
            axes,
            base: base.clone(),
            runs,
            repeats,
        })
    }

    /// The grid position (one index per axis) of run `index`.
    pub fn position(&self, index: usize) -> Vec<usize> {
        let mut rest = index;
        let mut at: Vec<usize> = self
            .axes
            .iter()
            .rev()
            .map(|a| {
                let i = rest % a.values.len();
                rest /= a.values.len();
                i
            })
            .collect();
        at.reverse();
        at
    }

    /// How many runs a worker count runs at once: one when the sweep is timed.
    pub fn workers(&self, asked: usize) -> usize {
        if self.repeats > 0 {
            1
        } else {
            asked.clamp(1, self.runs.len().max(1))
        }
    }

    /// The estimated wall-clock seconds with `workers` workers, before it starts
    /// (the lesson's estimate of each run, repeats counted); None when the lesson
    /// gives none for some run.
    pub fn estimated_secs(
        &self,
        lesson: &dyn Lesson,
        inputs: &Inputs,
        workers: usize,
    ) -> Option<f64> {
        let per_run: Option<f64> = self
            .runs
            .iter()
            .map(|p| lesson.estimated_secs(inputs, p))
            .sum();
        Some(per_run? * self.repeats.max(1) as f64 / self.workers(workers) as f64)
    }
}

/// An integer parameter's range values rounded to whole numbers (`iterations=1:100:5`
/// gives 1, 26, 51, 75, 100: halves round away from zero); a range with fewer whole numbers than values is refused.
fn whole_values(lesson: &dyn Lesson, mut axis: Axis) -> Result<Axis, SweepError> {
    let is_int = lesson
        .params()
        .iter()
        .any(|s| s.id == axis.key && matches!(s.kind, crate::lessons::ParamKind::Int { .. }));
    if !is_int {
        return Ok(axis);
    }
    let rounded: Vec<String> = axis
        .values
        .iter()
        .map(|v| match v.parse::<f64>() {
            Ok(x) if x.is_finite() && x.fract() != 0.0 => super::format_number(x.round()),
            _ => v.clone(),
        })
        .collect();
    let changed = rounded != axis.values;
    let repeated = rounded
        .iter()
        .enumerate()
        .any(|(i, v)| rounded[..i].contains(v));
    if changed && repeated {
        return Err(SweepError::Axis {
            spec: axis.to_arg(),
            why: format!(
                "{} is a whole number, and this range has fewer whole values than the {} asked for: ask for fewer values",
                axis.key,
                axis.values.len()
            ),
        });
    }
    axis.values = rounded;
    Ok(axis)
}

/// Numeric values must run one way (increasing or decreasing): the plots put each
/// value at its place on the axis, and a cell of the heat map between its neighbours.
fn ordered(axis: &Axis) -> Result<(), SweepError> {
    let Some(numbers) = axis
        .values
        .iter()
        .map(|v| v.parse::<f64>().ok())
        .collect::<Option<Vec<f64>>>()
    else {
        return Ok(());
    };
    let up = numbers.windows(2).all(|w| w[1] > w[0]);
    let down = numbers.windows(2).all(|w| w[1] < w[0]);
    if up || down {
        Ok(())
    } else {
        Err(SweepError::Axis {
            spec: axis.to_arg(),
            why: "give the values in increasing (or decreasing) order, each once".into(),
        })
    }
}

/// How one run of a sweep ended.
#[derive(Debug, Clone, PartialEq)]
pub enum RunStatus {
    /// It ran and gave its metrics.
    Ok,
    /// It failed (diverged, no hit, a refused mesh): the message says why.
    Failed(String),
}

impl RunStatus {
    /// `ok` or `failed`: the CSV's `status` column.
    pub fn word(&self) -> &'static str {
        match self {
            Self::Ok => "ok",
            Self::Failed(_) => "failed",
        }
    }

    /// The failure's message, empty for a run that went well.
    pub fn message(&self) -> &str {
        match self {
            Self::Ok => "",
            Self::Failed(m) => m,
        }
    }
}

/// One finished run of a sweep: what its row holds.
#[derive(Debug, Clone)]
pub struct SweepRow {
    /// Its index in grid order.
    pub index: usize,
    /// Its parameters.
    pub params: Params,
    /// How it ended.
    pub status: RunStatus,
    /// Its metrics (none when it failed).
    pub metrics: Vec<Metric>,
    /// Its timings in seconds: the median over the repeats when timed.
    pub timings: Vec<Timing>,
    /// With repeats: each timing's (name, min, max) over the repeats.
    pub timing_spread: Vec<(&'static str, f64, f64)>,
    /// The run's notes (warnings).
    pub notes: Vec<String>,
}

impl SweepRow {
    /// The row of one run's outcome (an export's `metrics.csv`: a sweep of one).
    pub fn of_outcome(params: &Params, outcome: &crate::lessons::Outcome) -> Self {
        Self {
            index: 0,
            params: params.clone(),
            status: RunStatus::Ok,
            metrics: outcome.metrics.clone(),
            timings: outcome.timings.clone(),
            timing_spread: Vec::new(),
            notes: outcome.notes.clone(),
        }
    }
}

/// What a sweep did: its rows (grid order, finished runs only) and whether it was
/// cancelled before the end.
#[derive(Debug, Clone)]
pub struct SweepResult {
    /// Every finished run, in grid order (a cancelled sweep keeps the ones before the
    /// first unfinished run).
    pub rows: Vec<SweepRow>,
    /// Whether Cancel stopped it.
    pub cancelled: bool,
    /// Wall-clock seconds.
    pub secs: f64,
}

impl SweepResult {
    /// How many rows failed.
    pub fn failed(&self) -> usize {
        self.rows
            .iter()
            .filter(|r| r.status != RunStatus::Ok)
            .count()
    }
}

/// How many threads a sweep runs on, and whether it runs beside a window.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Workers {
    /// Threads: as many runs at once (one when the sweep is timed, which then has
    /// them all for its own parallel loops).
    pub count: usize,
    /// Beside a window: the threads run at the lowest priority (nice 19), so that the
    /// window's frames come first and the sweep takes the time they leave.
    pub background: bool,
}

impl Workers {
    /// The command line's: every core, normal priority.
    pub fn all() -> Self {
        Self {
            count: all_workers(),
            background: false,
        }
    }

    /// A window's: every core but one, lowest priority.
    pub fn beside_window() -> Self {
        Self {
            count: workers_beside_window(),
            background: true,
        }
    }
}

/// Runs every run of `plan` on `workers.count` threads (one when timed) and hands each
/// row to `on_row` in grid order as soon as it and every row before it are done.
/// Progress is the share of runs done; Cancel (through `progress`) stops starting
/// runs, cancels the ones going, and keeps the rows finished in grid order before them.
pub fn run_sweep(
    lesson: &dyn Lesson,
    inputs: &Inputs,
    plan: &SweepPlan,
    workers: Workers,
    progress: &Progress,
    mut on_row: impl FnMut(&SweepRow),
) -> SweepResult {
    if !crate::platform::THREADS {
        // The web page: its one thread runs the grid points in turn.
        let mut steps = SweepSteps::default();
        return loop {
            if let Some(result) = steps.step(lesson, inputs, plan, progress, &mut on_row) {
                break result;
            }
        };
    }
    let background = workers.background;
    let threads = workers.count.max(1);
    let start = Instant::now();
    let total = plan.runs.len();
    // Grid points at once (one when timed), and the threads their runs, and the
    // parallel loops inside them, share: a pool of their own, so that a sweep beside
    // the window leaves the window its core whatever a lesson parallelises, and a
    // timed run keeps every thread the command line gives it.
    let at_once = plan.workers(threads);
    let next = AtomicUsize::new(0);
    let (send, receive) = mpsc::channel::<SweepRow>();
    let mut rows: Vec<SweepRow> = Vec::with_capacity(total);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .thread_name(|i| format!("geolab-sweep-{i}"))
        .start_handler(move |_| {
            if background {
                crate::platform::lowest_thread_priority();
            }
        })
        .build()
        .ok();
    std::thread::scope(|scope| {
        // Plain threads take the grid points, each run entering the pool by itself
        // (not one pool job per worker loop, which a thread waiting inside a run
        // could take up and run to the sweep's end before that run finishes).
        for _ in 0..at_once {
            let (send, next, pool) = (send.clone(), &next, pool.as_ref());
            scope.spawn(move || {
                loop {
                    let index = next.fetch_add(1, Ordering::Relaxed);
                    if index >= total || progress.is_cancelled() {
                        break;
                    }
                    let run = || run_one(lesson, inputs, plan, index, progress);
                    let row = match pool {
                        Some(pool) => pool.install(run),
                        None => run(),
                    };
                    let Some(row) = row else { break };
                    if send.send(row).is_err() {
                        break;
                    }
                }
            });
        }
        drop(send);
        // Rows that finished ahead of an earlier one wait here for it.
        let mut waiting: BTreeMap<usize, SweepRow> = BTreeMap::new();
        for row in receive {
            waiting.insert(row.index, row);
            while let Some(row) = waiting.remove(&rows.len()) {
                on_row(&row);
                rows.push(row);
            }
            progress.report(
                (rows.len() + waiting.len()) as f64 / total.max(1) as f64,
                &runs_done(rows.len() + waiting.len(), total),
            );
        }
    });
    SweepResult {
        cancelled: rows.len() < total,
        rows,
        secs: start.elapsed().as_secs_f64(),
    }
}

/// The progress message of a sweep with `done` of its `total` runs finished.
fn runs_done(done: usize, total: usize) -> String {
    format!("{done} of {total} runs")
}

/// A sweep run one grid point at a time on the calling thread, for a caller that
/// cannot wait for the whole (the web page, which has one thread and draws between
/// steps): [`SweepSteps::step`] runs the next point. The rows are those
/// [`run_sweep`] gives, in grid order.
#[derive(Debug)]
pub struct SweepSteps {
    next: usize,
    rows: Vec<SweepRow>,
    start: Instant,
}

impl Default for SweepSteps {
    fn default() -> Self {
        Self {
            next: 0,
            rows: Vec::new(),
            start: Instant::now(),
        }
    }
}

impl SweepSteps {
    /// Runs the next grid point of `plan`, hands its row to `on_row`, and reports the
    /// share done; the result once every point has run or Cancel (through `progress`)
    /// was asked for (then with the rows finished so far).
    pub fn step(
        &mut self,
        lesson: &dyn Lesson,
        inputs: &Inputs,
        plan: &SweepPlan,
        progress: &Progress,
        on_row: impl FnOnce(&SweepRow),
    ) -> Option<SweepResult> {
        let total = plan.runs.len();
        let row = (self.next < total && !progress.is_cancelled())
            .then(|| run_one(lesson, inputs, plan, self.next, progress))
            .flatten();
        let Some(row) = row else {
            return Some(SweepResult {
                cancelled: self.rows.len() < total,
                rows: std::mem::take(&mut self.rows),
                secs: self.start.elapsed().as_secs_f64(),
            });
        };
        self.next += 1;
        on_row(&row);
        self.rows.push(row);
        progress.report(
            self.rows.len() as f64 / total.max(1) as f64,
            &runs_done(self.rows.len(), total),
        );
        None
    }
}

/// One grid point: its run (or `repeats` timed runs), or None when the sweep was
/// cancelled. A run that fails, panics, or ends itself as cancelled without the sweep
/// being cancelled is a failed row.
fn run_one(
    lesson: &dyn Lesson,
    inputs: &Inputs,
    plan: &SweepPlan,
    index: usize,
    progress: &Progress,
) -> Option<SweepRow> {
    let params = &plan.runs[index];
    let part = progress.quiet_part();
    let failed = |message: String| SweepRow {
        index,
        params: params.clone(),
        status: RunStatus::Failed(message),
        metrics: Vec::new(),
        timings: Vec::new(),
        timing_spread: Vec::new(),
        notes: Vec::new(),
    };
    let mut outcomes = Vec::with_capacity(plan.repeats.max(1));
    for _ in 0..plan.repeats.max(1) {
        let ran = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            crate::lessons::run_experiment(lesson, inputs, params, &part)
        }));
        if progress.is_cancelled() {
            return None;
        }
        match ran {
            Ok(Ok(outcome)) => outcomes.push(outcome),
            Ok(Err(LessonError::Cancelled)) => {
                return Some(failed("the run stopped itself as cancelled".into()));
            }
            Ok(Err(e)) => return Some(failed(e.to_string())),
            Err(panic) => {
                let what = panic
                    .downcast_ref::<&str>()
                    .map(|s| (*s).to_owned())
                    .or_else(|| panic.downcast_ref::<String>().cloned())
                    .unwrap_or_else(|| "no message".to_owned());
                return Some(failed(format!(
                    "the run stopped on an internal error ({what}); please report it"
                )));
            }
        }
    }
    let mut outcomes = outcomes.into_iter();
    let first = outcomes.next()?;
    let rest: Vec<_> = outcomes.collect();
    let (timings, timing_spread) = if plan.repeats == 0 {
        (first.timings.clone(), Vec::new())
    } else {
        timing_statistics(&first.timings, rest.iter().map(|o| o.timings.as_slice()))
    };
    Some(SweepRow {
        index,
        params: params.clone(),
        status: RunStatus::Ok,
        metrics: first.metrics,
        timings,
        timing_spread,
        notes: first.notes,
    })
}

/// The median of each timing over the repeats (the first run's names, in order), and
/// its minimum and maximum.
fn timing_statistics<'a>(
    first: &[Timing],
    rest: impl Iterator<Item = &'a [Timing]>,
) -> (Vec<Timing>, Vec<(&'static str, f64, f64)>) {
    let rest: Vec<&[Timing]> = rest.collect();
    let mut medians = Vec::with_capacity(first.len());
    let mut spread = Vec::with_capacity(first.len());
    for t in first {
        let mut all: Vec<f64> = std::iter::once(t.secs)
            .chain(
                rest.iter()
                    .filter_map(|ts| ts.iter().find(|o| o.name == t.name).map(|o| o.secs)),
            )
            .collect();
        all.sort_by(f64::total_cmp);
        let n = all.len();
        let median = if n % 2 == 1 {
            all[n / 2]
        } else {
            0.5 * (all[n / 2 - 1] + all[n / 2])
        };
        medians.push(Timing {
            name: t.name,
            secs: median,
        });
        spread.push((t.name, all[0], all[n - 1]));
    }
    (medians, spread)
}

/// The cores a sweep may use beside a window that keeps one for itself.
pub fn workers_beside_window() -> usize {
    crate::platform::threads_available()
        .saturating_sub(1)
        .max(1)
}

/// The cores a sweep may use on the command line: all of them.
pub fn all_workers() -> usize {
    crate::platform::threads_available()
}

/// A shared, cloneable handle to a sweep's rows as they arrive (the GUI's panel reads
/// it while the sweep runs).
pub type SharedRows = Arc<std::sync::Mutex<Vec<SweepRow>>>;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axis_forms() {
        let a = Axis::parse("lambda=0.1,0.2").unwrap();
        assert_eq!(
            (a.key.as_str(), a.values.as_slice()),
            ("lambda", &["0.1".to_owned(), "0.2".to_owned()][..])
        );
        assert_eq!(
            Axis::parse("mu = -0.6:-0.1:6").unwrap().to_arg(),
            "mu=-0.6:-0.1:6"
        );
        assert_eq!(
            Axis::parse("iterations=10:50:5").unwrap().values,
            ["10", "20", "30", "40", "50"]
        );
        assert_eq!(
            Axis::parse("mu=-1:-0.0001:5")
                .unwrap()
                .values
                .last()
                .map(String::as_str),
            Some("-0.0001")
        );
        assert_eq!(
            Axis::parse("lambda=0.3:0.9:4").unwrap().values,
            ["0.3", "0.5", "0.7", "0.9"]
        );
        assert_eq!(
            Axis::parse("tol=log:0.001:1:4").unwrap().values,
            ["0.001", "0.01", "0.1", "1"]
        );
        for bad in [
            "lambda",
            "lambda=1:2",
            "lambda=1:2:0",
            "lambda=a:2:3",
            "lambda=0.1,,0.2",
            "x=log:0:1:3",
            "x=log:-1:1:3",
            "=1,2",
            "x=log:1,2",
        ] {
            assert!(Axis::parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn plan_is_the_cartesian_product_validated_and_positions_invert_it() {
        let lesson = crate::lessons::find("a3").unwrap();
        let base = Params::defaults(lesson.params());
        let axes = vec![
            Axis::parse("lambda=0.1,0.2").unwrap(),
            Axis::parse("iterations=1:3:3").unwrap(),
        ];
        let plan = SweepPlan::new(lesson.as_ref(), &base, axes, 0).unwrap();
        let pick = |i: usize| {
            (
                plan.runs[i].float("lambda").unwrap(),
                plan.runs[i].int("iterations").unwrap(),
            )
        };
        assert_eq!(plan.runs.len(), 6);
        assert_eq!([pick(0), pick(1), pick(5)], [(0.1, 1), (0.1, 2), (0.2, 3)]);
        assert_eq!(plan.position(4), [1, 1]);
        // An integer range is rounded; an unordered list is refused.
        let rounded = SweepPlan::new(
            lesson.as_ref(),
            &base,
            vec![Axis::parse("iterations=1:100:5").unwrap()],
            0,
        )
        .unwrap();
        assert_eq!(rounded.axes[0].values, ["1", "26", "51", "75", "100"]);
        assert!(
            SweepPlan::new(
                lesson.as_ref(),
                &base,
                vec![Axis::parse("iterations=1:3:5").unwrap()],
                0
            )
            .is_err()
        );
        assert!(
            SweepPlan::new(
                lesson.as_ref(),
                &base,
                vec![Axis::parse("lambda=0.3,0.1,0.2").unwrap()],
                0
            )
            .is_err()
        );
        let bad = vec![Axis::parse("lambda=0.1,7").unwrap()];
        let e = SweepPlan::new(lesson.as_ref(), &base, bad, 0)
            .unwrap_err()
            .to_string();
        assert!(e.contains("lambda") && e.contains('7'), "{e}");
        let twice = vec![
            Axis::parse("lambda=0.1").unwrap(),
            Axis::parse("lambda=0.2").unwrap(),
        ];
        assert!(SweepPlan::new(lesson.as_ref(), &base, twice, 0).is_err());
    }

    /// A divergent run is a failed row and the sweep goes on; the rows are the same,
    /// in the same order, on one worker and on three.
    #[test]
    fn failures_are_rows_and_rows_do_not_depend_on_the_worker_count() {
        let lesson = crate::lessons::find("a3").unwrap();
        let inputs = Inputs::new(crate::mesh::procedural::icosphere(2), "builtin:test");
        let mut base = Params::defaults(lesson.params());
        base.set_text("a3", lesson.params(), "iterations", "200")
            .unwrap();
        let axes = vec![
            Axis::parse("lambda=0.1,0.6").unwrap(),
            Axis::parse("mu=-0.9,-0.62,-0.3").unwrap(),
        ];
        let plan = SweepPlan::new(lesson.as_ref(), &base, axes, 0).unwrap();
        let rows_with = |workers: usize| {
            let mut seen = Vec::new();
            let result = run_sweep(
                lesson.as_ref(),
                &inputs,
                &plan,
                Workers {
                    count: workers,
                    background: workers > 1,
                },
                &Progress::default(),
                |r| seen.push(r.index),
            );
            assert_eq!(seen, (0..6).collect::<Vec<_>>());
            assert!(!result.cancelled);
            result
        };
        let (one, three) = (rows_with(1), rows_with(3));
        // One point a step (the web page's sweep) gives the same rows, and Cancel
        // between two steps keeps the ones before it.
        let mut steps = SweepSteps::default();
        let mut seen = Vec::new();
        let progress = Progress::default();
        let stepped = loop {
            if let Some(done) = steps.step(lesson.as_ref(), &inputs, &plan, &progress, |r| {
                seen.push(r.index);
            }) {
                break done;
            }
        };
        assert_eq!(seen, (0..6).collect::<Vec<_>>());
        assert!(!stepped.cancelled);
        let mut cancelled = SweepSteps::default();
        for _ in 0..2 {
            assert!(
                cancelled
                    .step(lesson.as_ref(), &inputs, &plan, &progress, |_| {})
                    .is_none()
            );
        }
        progress.cancel();
        let kept = cancelled
            .step(lesson.as_ref(), &inputs, &plan, &progress, |_| {})
            .unwrap();
        assert!(kept.cancelled && kept.rows.len() == 2);
        assert!(
            one.failed() >= 1,
            "{:?}",
            one.rows.iter().map(|r| &r.status).collect::<Vec<_>>()
        );
        assert!(one.failed() < 6);
        for (a, b) in one
            .rows
            .iter()
            .zip(&three.rows)
            .chain(one.rows.iter().zip(&stepped.rows))
        {
            assert_eq!(a.status, b.status);
            let values = |r: &SweepRow| {
                r.metrics
                    .iter()
                    .map(|m| (m.name, m.value))
                    .collect::<Vec<_>>()
            };
            assert_eq!(values(a), values(b));
        }
        let failed = one.rows.iter().find(|r| r.status != RunStatus::Ok).unwrap();
        assert!(!failed.status.message().is_empty());
    }

    #[test]
    fn a_cancelled_sweep_keeps_no_row_it_did_not_finish() {
        let lesson = crate::lessons::find("a3").unwrap();
        let inputs = Inputs::new(crate::mesh::procedural::icosphere(1), "builtin:test");
        let base = Params::defaults(lesson.params());
        let plan = SweepPlan::new(
            lesson.as_ref(),
            &base,
            vec![Axis::parse("lambda=0.1:0.3:8").unwrap()],
            0,
        )
        .unwrap();
        let progress = Progress::default();
        progress.cancel();
        let result = run_sweep(
            lesson.as_ref(),
            &inputs,
            &plan,
            Workers::all(),
            &progress,
            |_| {},
        );
        assert!(result.cancelled && result.rows.is_empty());
    }

    #[test]
    fn repeats_give_median_min_max() {
        let first = [Timing {
            name: "a",
            secs: 3.0,
        }];
        let others = [
            [Timing {
                name: "a",
                secs: 1.0,
            }],
            [Timing {
                name: "a",
                secs: 2.0,
            }],
        ];
        let (median, spread) = timing_statistics(&first, others.iter().map(|t| t.as_slice()));
        assert_eq!(median[0].secs, 2.0);
        assert_eq!(spread, [("a", 1.0, 3.0)]);
    }
}
