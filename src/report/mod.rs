//! Exports of lesson outcomes: `run.json`, `series-NAME.csv`, `samples.csv`,
//! `mesh.obj`, and the rows of a sweep. All files are written atomically.

use std::path::{Path, PathBuf};

use serde_json::{Map, Value as Json, json};

use crate::lessons::{Inputs, Metric, MetricKind, Outcome, Params, Table};
use crate::mesh::{write_obj, write_ply};
use crate::write_atomic;

pub mod colormap;
pub mod page;
pub mod plot;
pub mod sweep;

pub use sweep::{
    Axis, RunStatus, SweepError, SweepPlan, SweepResult, SweepRow, SweepSteps, Workers, run_sweep,
};

/// A failed export, naming the file.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// A file or folder could not be written.
    #[error("cannot write {path}: {source}")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// What the OS said.
        source: std::io::Error,
    },
    /// The mesh could not be written.
    #[error(transparent)]
    Mesh(#[from] crate::mesh::MeshError),
}

fn io_error(path: &Path) -> impl FnOnce(std::io::Error) -> ReportError + '_ {
    move |source| ReportError::Io {
        path: path.to_owned(),
        source,
    }
}

/// A JSON number, or null when it is not finite.
fn number(v: f64) -> Json {
    serde_json::Number::from_f64(v).map_or(Json::Null, Json::Number)
}

/// This build's version (`0.1.0`), recorded in every export.
pub const GEOLAB_VERSION: &str = env!("CARGO_PKG_VERSION");

/// A metric as JSON: an integer for a count, a number for a real, null when absent.
fn metric_json(m: &Metric) -> Json {
    match (m.value, m.kind) {
        (None, _) => Json::Null,
        (Some(v), MetricKind::Count) if v.abs() < 9e15 => json!(v as i64),
        (Some(v), _) => number(v),
    }
}

/// The run object: `{"geolab_version", "lesson", "mesh", "mesh_hash", "params",
/// "metrics", "timings", "notes"}` (timings in seconds; counts are integers, absent
/// metrics null; `mesh_hash` is [`crate::mesh::TriMesh::content_hash`] in hex).
pub fn run_json(lesson: &str, inputs: &Inputs, params: &Params, outcome: &Outcome) -> Json {
    let mut p = Map::new();
    for (id, value) in params.iter() {
        p.insert(id.to_owned(), json!(value));
    }
    let metrics: Map<String, Json> = outcome
        .metrics
        .iter()
        .map(|m| (m.name.to_owned(), metric_json(m)))
        .collect();
    let timings: Map<String, Json> = outcome
        .timings
        .iter()
        .map(|t| (t.name.to_owned(), number(t.secs)))
        .collect();
    json!({
        "geolab_version": GEOLAB_VERSION,
        "lesson": lesson,
        "mesh": inputs.mesh_name,
        "mesh_hash": inputs.mesh.content_hash_hex(),
        "params": p,
        "metrics": metrics,
        "timings": timings,
        "notes": outcome.notes,
    })
}

/// Writes a table as CSV.
pub fn write_table(path: &Path, table: &Table) -> Result<(), ReportError> {
    write_csv(
        path,
        &table.columns,
        table.rows.iter().map(|r| r.as_slice()),
    )
}

fn write_csv<'a>(
    path: &Path,
    columns: &[&str],
    rows: impl Iterator<Item = &'a [f64]>,
) -> Result<(), ReportError> {
    write_atomic(path, |w| {
        let mut csv = csv::Writer::from_writer(w);
        csv.write_record(columns)?;
        for row in rows {
            csv.write_record(row.iter().map(|v| format_number(*v)))?;
        }
        csv.flush()
    })
    .map_err(io_error(path))
}

/// The `geolab run` command that reproduces a run: the lesson, its mesh, and every
/// parameter that differs from the lesson's default (quoted for a POSIX shell where
/// needed).
pub fn run_command(lesson: &dyn crate::lessons::Lesson, mesh: &str, params: &Params) -> String {
    let mut parts = vec![
        "geolab".to_owned(),
        "run".to_owned(),
        lesson.id().to_owned(),
    ];
    parts.extend(["--mesh".to_owned(), shell_word(mesh)]);
    parts.extend(changed_params(lesson, params, &[]));
    parts.join(" ")
}

/// `--set KEY=VALUE` for every parameter of `params` not at its default and not in
/// `skip`.
pub fn changed_params(
    lesson: &dyn crate::lessons::Lesson,
    params: &Params,
    skip: &[&str],
) -> Vec<String> {
    let defaults = Params::defaults(lesson.params());
    params
        .iter()
        .filter(|(id, v)| !skip.contains(id) && defaults.get(id) != Some(*v))
        .flat_map(|(id, v)| ["--set".to_owned(), shell_word(&format!("{id}={v}"))])
        .collect()
}

/// A word as a POSIX shell reads it back: as it is when it holds only safe
/// characters, else in single quotes.
pub fn shell_word(word: &str) -> String {
    let safe = !word.is_empty()
        && word
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || "-_.,:=/+@%".contains(c));
    if safe {
        word.to_owned()
    } else {
        format!("'{}'", word.replace('\'', "'\\''"))
    }
}

/// The `geolab sweep` command that reproduces a sweep: every axis as its values.
pub fn sweep_command(
    lesson: &dyn crate::lessons::Lesson,
    mesh: &str,
    plan: &sweep::SweepPlan,
    metrics: &[String],
    colors: Option<(f64, f64)>,
    out: &Path,
) -> String {
    let keys: Vec<&str> = plan.axes.iter().map(|a| a.key.as_str()).collect();
    let mut parts = vec![
        "geolab".to_owned(),
        "sweep".to_owned(),
        lesson.id().to_owned(),
        "--mesh".to_owned(),
        shell_word(mesh),
    ];
    for axis in &plan.axes {
        parts.extend(["--vary".to_owned(), shell_word(&axis.to_arg())]);
    }
    parts.extend(changed_params(lesson, &plan.base, &keys));
    if plan.repeats > 0 {
        parts.extend(["--repeats".to_owned(), plan.repeats.to_string()]);
    }
    if !metrics.is_empty() {
        parts.extend(["--plot".to_owned(), shell_word(&metrics.join(","))]);
    }
    if let Some((lo, hi)) = colors {
        parts.extend([
            "--colors".to_owned(),
            format!("{}:{}", format_number(lo), format_number(hi)),
        ]);
    }
    parts.extend(["--out".to_owned(), shell_word(&out.display().to_string())]);
    parts.join(" ")
}

/// Shortest round-trip text of a number (integers without `.0`; NaN and ±inf as an
/// empty cell: a file never holds a non-finite number, see
/// [`Outcome::note_non_finite`]).
pub fn format_number(v: f64) -> String {
    if !v.is_finite() {
        String::new()
    } else if v.fract() == 0.0 && v.abs() < 1e15 {
        format!("{v:.0}")
    } else {
        format!("{v}")
    }
}

/// The per-vertex scalars of the scene that fit a mesh of `vertices` vertices, with
/// their file identifiers as PLY property names.
pub fn ply_scalars(outcome: &Outcome, vertices: usize) -> Vec<(&str, &[f64])> {
    outcome
        .scene
        .meshes
        .iter()
        .filter_map(|m| m.scalars.as_ref())
        .filter(|s| s.values.len() == vertices)
        .take(1)
        // PLY has no empty cell: a scalar with a gap or an overflow is left out.
        .filter(|s| s.values.iter().all(|v| v.is_finite()))
        .map(|s| (s.id, s.values.as_slice()))
        .collect()
}

/// The files a run writes into its folder, by name.
fn run_files(outcome: &Outcome) -> Vec<String> {
    let mut names = vec!["run.json".to_owned()];
    names.extend(
        outcome
            .series
            .iter()
            .map(|s| format!("series-{}.csv", s.name)),
    );
    if outcome.samples.is_some() {
        names.push("samples.csv".to_owned());
    }
    if outcome.output_mesh.is_some() {
        names.extend(["mesh.obj".to_owned(), "mesh.ply".to_owned()]);
    }
    names
}

/// Removes from `dir` what an earlier geolab run wrote there (the `files` its
/// `run.json` lists) and this run does not write again, so that the folder holds this
/// run's files only. Only plain file names are touched: a listed name with a path
/// separator or `..`, or one that is a link or a folder, is refused, and nothing that
/// run.json does not list is ever removed.
fn remove_stale_outputs(dir: &Path, keep: &[String]) -> Result<(), ReportError> {
    for name in listed_outputs(dir)? {
        let path = dir.join(&name);
        if std::fs::symlink_metadata(&path).is_ok() && !keep.contains(&name) {
            std::fs::remove_file(&path).map_err(io_error(&path))?;
        }
    }
    Ok(())
}

/// Checks a run folder before the run: a folder or a new path, and an earlier
/// geolab run's `run.json` there lists only files geolab may remove.
pub fn check_run_dir(dir: &Path) -> Result<(), ReportError> {
    if std::fs::metadata(dir).is_ok_and(|m| !m.is_dir()) {
        return Err(ReportError::Io {
            path: dir.to_owned(),
            source: std::io::Error::other(
                "it is a file, not a folder: name a folder for the run's files",
            ),
        });
    }
    listed_outputs(dir).map(|_| ())
}

/// The files an earlier geolab run in `dir` listed in its `run.json`, each checked to
/// be a plain file of a name a run writes (an error names any other).
fn listed_outputs(dir: &Path) -> Result<Vec<String>, ReportError> {
    let listing = dir.join("run.json");
    // Only a regular, reasonably small run.json written by geolab (it carries
    // `geolab_version`) is read; a link, a pipe or another tool's file is left alone.
    let regular = std::fs::symlink_metadata(&listing)
        .is_ok_and(|m| m.file_type().is_file() && m.len() < 16 << 20);
    let Some(previous) = regular
        .then(|| std::fs::read_to_string(&listing).ok())
        .flatten()
        .and_then(|text| serde_json::from_str::<Json>(&text).ok())
        .filter(|run| run.get("geolab_version").is_some())
    else {
        return Ok(Vec::new());
    };
    let Some(files) = previous.get("files").and_then(Json::as_array) else {
        return Ok(Vec::new());
    };
    let mut names = Vec::new();
    for name in files.iter().filter_map(Json::as_str) {
        // One plain component, and one of the names a run writes.
        let one_component = matches!(
            Path::new(name).components().collect::<Vec<_>>().as_slice(),
            [std::path::Component::Normal(_)]
        ) && !name.contains(['/', '\\', ':']);
        let ours = name == "run.json"
            || name == "samples.csv"
            || name == "mesh.obj"
            || name == "mesh.ply"
            || (name.starts_with("series-") && name.ends_with(".csv"))
            || name == "report.md"
            || name == "report.html"
            || (name.starts_with("report-") && (name.ends_with(".svg") || name.ends_with(".png")));
        let plain = one_component && ours;
        let path = dir.join(name);
        // Absent is fine (nothing to remove); present must be a plain file, not a link.
        let kind = std::fs::symlink_metadata(&path).map(|m| m.file_type());
        if !plain || kind.is_ok_and(|t| !t.is_file()) {
            return Err(ReportError::Io {
                path: listing.clone(),
                source: std::io::Error::other(format!(
                    "it lists `{name}` as an earlier run's file, which is not a plain file of a name a run writes; remove it by hand or choose another folder"
                )),
            });
        }
        names.push(name.to_owned());
    }
    Ok(names)
}

/// Writes everything a run produced into `dir` (created if missing): `run.json` (which
/// lists the files in `files`), `series-NAME.csv` per series, `samples.csv`, and
/// `mesh.obj` plus `mesh.ply` (with the scene's per-vertex scalar) when the lesson
/// produced a mesh, and the run's report page (`report.md`, `report.html` and its
/// plots, [`page::write_page`]) when given. Files an earlier run wrote there and this
/// one does not are removed (only plain file names its run.json listed). Returns the
/// files written.
pub fn write_run(
    dir: &Path,
    run: &Json,
    outcome: &Outcome,
    report_page: Option<&page::Page>,
) -> Result<Vec<PathBuf>, ReportError> {
    crate::create_dir_all(dir).map_err(io_error(dir))?;
    // An earlier run's listing that geolab may not act on stops the export before
    // anything new lands beside it.
    listed_outputs(dir)?;
    let mut names = run_files(outcome);
    // Every file this run writes is checked before the first is written: a folder
    // (or anything but a file) in the way fails now, not after half the files.
    let known = names.iter().map(String::as_str).chain(["run.json"]).chain(
        report_page
            .map_or(&[][..], |_| &["report.md", "report.html"][..])
            .iter()
            .copied(),
    );
    for name in known {
        let path = dir.join(name);
        let output = crate::output_kind(&path).map_err(io_error(&path))?;
        if output.is_stream() {
            return Err(io_error(&path)(std::io::Error::new(
                std::io::ErrorKind::InvalidInput,
                "it is not a regular file (a device or a pipe): a run's folder holds its own files",
            )));
        }
    }
    let mut page_files = Vec::new();
    if let Some(p) = report_page {
        page_files = page::write_page(dir, "report", p)?;
        names.extend(
            page_files
                .iter()
                .filter_map(|f| f.file_name())
                .map(|n| n.to_string_lossy().into_owned()),
        );
    }
    remove_stale_outputs(dir, &names)?;
    let mut run = run.clone();
    if let Some(object) = run.as_object_mut() {
        object.insert("files".to_owned(), json!(names));
    }
    let mut written = Vec::new();
    let path = dir.join("run.json");
    write_atomic(&path, |w| {
        serde_json::to_writer_pretty(&mut *w, &run).map_err(std::io::Error::other)?;
        writeln!(w)
    })
    .map_err(io_error(&path))?;
    written.push(path);
    written.extend(page_files);
    for series in &outcome.series {
        let path = dir.join(format!("series-{}.csv", series.name));
        // Companion curves are more columns beside y (empty where one is short).
        let mut columns = vec![series.x_label, series.y_label];
        columns.extend(series.companions.iter().map(|(label, _)| *label));
        let rows: Vec<Vec<f64>> = series
            .points
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let mut row = p.to_vec();
                row.extend(
                    series
                        .companions
                        .iter()
                        .map(|(_, y)| y.get(i).copied().unwrap_or(f64::NAN)),
                );
                row
            })
            .collect();
        write_csv(&path, &columns, rows.iter().map(Vec::as_slice))?;
        written.push(path);
    }
    if let Some(samples) = &outcome.samples {
        let path = dir.join("samples.csv");
        write_table(&path, samples)?;
        written.push(path);
    }
    if let Some(mesh) = &outcome.output_mesh {
        let path = dir.join("mesh.obj");
        write_obj(&path, mesh)?;
        written.push(path);
        let path = dir.join("mesh.ply");
        write_ply(&path, mesh, &ply_scalars(outcome, mesh.vertex_count()))?;
        written.push(path);
    }
    Ok(written)
}

/// One CSV file of sweep results: a header of parameters, `status` (`ok`, `failed`)
/// and `message` (why a run failed), then every metric and every timing that any run
/// produced (a run that lacks one leaves its cell empty; a timed sweep adds each
/// timing's `_min` and `_max` over the repeats beside its median), then one row per
/// run in grid order, ending with its `notes` (the run's warnings, ` | ` between
/// them), `geolab_version` and `mesh_hash`.
///
/// The file is rewritten atomically with all rows so far at most every
/// [`SWEEP_CHECKPOINT_SECS`] and by [`SweepWriter::finish`], so an interrupted
/// sweep keeps the rows it finished, and a late run that adds a metric (say
/// `spectrum=true`) adds its column to every row.
pub struct SweepWriter {
    path: PathBuf,
    param_names: Vec<&'static str>,
    metric_names: Vec<&'static str>,
    timing_names: Vec<&'static str>,
    spread: bool,
    rows: Vec<WrittenRow>,
    last_write: Option<crate::platform::Instant>,
    mesh_hash: String,
    /// Whether the output is a stream (`-`, a pipe): rewriting it would repeat the
    /// rows, so it is written once, at the end.
    is_stream: bool,
}

/// Seconds between checkpoints of a running sweep.
pub const SWEEP_CHECKPOINT_SECS: f64 = 2.0;

struct WrittenRow {
    params: Vec<String>,
    status: &'static str,
    message: String,
    metrics: Vec<(&'static str, Option<f64>)>,
    timings: Vec<(&'static str, Option<f64>)>,
    spread: Vec<(&'static str, f64, f64)>,
    notes: String,
}

impl SweepWriter {
    /// Prepares `path` (creating its folder) for a sweep on `inputs`' mesh; nothing is
    /// written before the first row.
    pub fn create(path: &Path, inputs: &Inputs) -> Result<Self, ReportError> {
        let is_stream = crate::output_kind(path).is_ok_and(|k| k.is_stream());
        if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty())
            && !is_stream
        {
            crate::create_dir_all(parent).map_err(io_error(parent))?;
        }
        Ok(Self {
            path: path.to_owned(),
            param_names: Vec::new(),
            metric_names: Vec::new(),
            timing_names: Vec::new(),
            spread: false,
            rows: Vec::new(),
            last_write: None,
            mesh_hash: inputs.mesh.content_hash_hex(),
            is_stream,
        })
    }

    /// Adds one row; checkpoints the file when the last write is old enough.
    pub fn push(&mut self, row: &SweepRow) -> Result<(), ReportError> {
        if self.param_names.is_empty() {
            self.param_names = row.params.iter().map(|(id, _)| id).collect();
        }
        for m in &row.metrics {
            if !self.metric_names.contains(&m.name) {
                self.metric_names.push(m.name);
            }
        }
        for t in &row.timings {
            if !self.timing_names.contains(&t.name) {
                self.timing_names.push(t.name);
            }
        }
        self.spread |= !row.timing_spread.is_empty();
        self.rows.push(WrittenRow {
            params: row.params.iter().map(|(_, v)| v.to_string()).collect(),
            status: row.status.word(),
            message: row.status.message().to_owned(),
            metrics: row.metrics.iter().map(|m| (m.name, m.value)).collect(),
            timings: row.timings.iter().map(|t| (t.name, Some(t.secs))).collect(),
            spread: row.timing_spread.clone(),
            notes: row.notes.join(" | "),
        });
        let due = !self.is_stream
            && self
                .last_write
                .is_none_or(|t| t.elapsed().as_secs_f64() >= SWEEP_CHECKPOINT_SECS);
        if due { self.write() } else { Ok(()) }
    }

    /// Writes every row so far; returns how many. With none, nothing is written: a
    /// file already at the path keeps what it holds (a sweep that finished no row
    /// has nothing to replace it with).
    pub fn finish(mut self) -> Result<usize, ReportError> {
        if !self.rows.is_empty() {
            self.write()?;
        }
        Ok(self.rows.len())
    }

    fn write(&mut self) -> Result<(), ReportError> {
        let mut header: Vec<String> = self
            .param_names
            .iter()
            .map(|s| (*s).to_owned())
            .chain(["status".to_owned(), "message".to_owned()])
            .chain(self.metric_names.iter().map(|s| (*s).to_owned()))
            .collect();
        for t in &self.timing_names {
            header.push(format!("{t}_secs"));
            if self.spread {
                header.push(format!("{t}_secs_min"));
                header.push(format!("{t}_secs_max"));
            }
        }
        header.extend([
            "notes".to_owned(),
            "geolab_version".to_owned(),
            "mesh_hash".to_owned(),
        ]);
        // An absent value, or a metric a run did not produce, is an empty cell.
        let cell = |pairs: &[(&'static str, Option<f64>)], name: &str| {
            pairs
                .iter()
                .find(|(n, _)| *n == name)
                .and_then(|(_, v)| v.map(format_number))
                .unwrap_or_default()
        };
        let (rows, spread, hash) = (&self.rows, self.spread, &self.mesh_hash);
        let (metric_names, timing_names) = (&self.metric_names, &self.timing_names);
        write_atomic(&self.path, |w| {
            let mut csv = csv::Writer::from_writer(w);
            csv.write_record(&header)?;
            for row in rows {
                let mut record: Vec<String> = row.params.clone();
                record.push(row.status.to_owned());
                record.push(row.message.clone());
                record.extend(metric_names.iter().map(|n| cell(&row.metrics, n)));
                for name in timing_names {
                    record.push(cell(&row.timings, name));
                    if spread {
                        let found = row.spread.iter().find(|(n, _, _)| n == name);
                        record.push(found.map(|s| format_number(s.1)).unwrap_or_default());
                        record.push(found.map(|s| format_number(s.2)).unwrap_or_default());
                    }
                }
                record.extend([row.notes.clone(), GEOLAB_VERSION.to_owned(), hash.clone()]);
                csv.write_record(&record)?;
            }
            csv.flush()
        })
        .map_err(io_error(&self.path))?;
        self.last_write = Some(crate::platform::Instant::now());
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_print_shortest() {
        assert_eq!(format_number(100.0), "100");
        assert_eq!(format_number(0.1), "0.1");
        assert_eq!(format_number(f64::NAN), "");
        assert_eq!(format_number(f64::INFINITY), "");
        assert_eq!(format_number(f64::NEG_INFINITY), "");
        assert_eq!(number(f64::INFINITY), Json::Null);
    }

    #[test]
    fn run_json_writes_counts_as_integers_and_absent_values_as_null() {
        let inputs = Inputs::new(crate::mesh::procedural::cube(), "builtin:cube");
        let mut outcome = Outcome::default();
        outcome.count("faces", 12, "");
        outcome.metric("ratio", 0.5, "");
        outcome.metric("undefined", f64::NAN, "");
        let specs: &[crate::lessons::ParamSpec] = &[];
        let run = run_json("x", &inputs, &Params::defaults(specs), &outcome);
        assert_eq!(run["metrics"]["faces"], json!(12));
        assert!(run["metrics"]["faces"].is_u64());
        assert_eq!(run["metrics"]["ratio"], json!(0.5));
        assert_eq!(run["metrics"]["undefined"], Json::Null);
        assert_eq!(run["geolab_version"], json!(GEOLAB_VERSION));
        assert_eq!(run["mesh_hash"], json!(inputs.mesh.content_hash_hex()));
    }

    /// A sweep that finished no row leaves a file already at its path as it was (a
    /// Ctrl-C before the first row, or no run done): nothing replaces it.
    #[test]
    fn a_sweep_with_no_row_keeps_the_file_it_was_given() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("s.csv");
        std::fs::write(&path, "keep\n").unwrap();
        let inputs = Inputs::new(crate::mesh::procedural::cube(), "builtin:cube");
        let writer = SweepWriter::create(&path, &inputs).unwrap();
        assert_eq!(writer.finish().unwrap(), 0);
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "keep\n");
    }
}
