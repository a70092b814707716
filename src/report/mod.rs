//! Exports of lesson outcomes: `run.json`, `series-NAME.csv`, `samples.csv`,
//! `mesh.obj`, and the rows of a sweep. All files are written atomically.

use std::path::{Path, PathBuf};

use serde_json::{Map, Value as Json, json};

use crate::lessons::{Outcome, Params, Table};
use crate::mesh::write_obj;
use crate::write_atomic;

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

/// The run object: `{"lesson", "mesh", "params", "metrics", "timings", "notes"}`
/// (timings in seconds; non-finite metrics are null).
pub fn run_json(lesson: &str, mesh: &str, params: &Params, outcome: &Outcome) -> Json {
    let mut p = Map::new();
    for (id, value) in params.iter() {
        p.insert(id.to_owned(), json!(value));
    }
    let metrics: Map<String, Json> = outcome
        .metrics
        .iter()
        .map(|m| (m.name.to_owned(), number(m.value)))
        .collect();
    let timings: Map<String, Json> = outcome
        .timings
        .iter()
        .map(|t| (t.name.to_owned(), number(t.secs)))
        .collect();
    json!({
        "lesson": lesson,
        "mesh": mesh,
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

/// Shortest round-trip text of a number (integers without `.0`, NaN as empty).
pub fn format_number(v: f64) -> String {
    if v.is_nan() {
        String::new()
    } else if v.fract() == 0.0 && v.abs() < 1e15 {
        format!("{v:.0}")
    } else {
        format!("{v}")
    }
}

/// Writes everything a run produced into `dir` (created if missing): `run.json`,
/// `series-NAME.csv` per series, `samples.csv`, and `mesh.obj` when there is an
/// output mesh. Returns the files written.
pub fn write_run(dir: &Path, run: &Json, outcome: &Outcome) -> Result<Vec<PathBuf>, ReportError> {
    std::fs::create_dir_all(dir).map_err(io_error(dir))?;
    let mut written = Vec::new();
    let path = dir.join("run.json");
    write_atomic(&path, |w| {
        serde_json::to_writer_pretty(&mut *w, run).map_err(std::io::Error::other)?;
        writeln!(w)
    })
    .map_err(io_error(&path))?;
    written.push(path);
    for series in &outcome.series {
        let path = dir.join(format!("series-{}.csv", series.name));
        write_csv(
            &path,
            &[series.x_label, series.y_label],
            series.points.iter().map(|p| p.as_slice()),
        )?;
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
    }
    Ok(written)
}

/// One CSV file of sweep results: a header of parameters, metrics and timings, then
/// one row per run. Rows are appended as runs finish and flushed, so an interrupted
/// sweep keeps the rows it finished.
pub struct SweepWriter {
    path: PathBuf,
    csv: csv::Writer<std::fs::File>,
    metric_names: Vec<String>,
    timing_names: Vec<String>,
}

impl SweepWriter {
    /// Creates the file; the header is written with the first row.
    pub fn create(path: &Path) -> Result<Self, ReportError> {
        if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
            std::fs::create_dir_all(parent).map_err(io_error(parent))?;
        }
        let file = std::fs::File::create(path).map_err(io_error(path))?;
        Ok(Self {
            path: path.to_owned(),
            csv: csv::Writer::from_writer(file),
            metric_names: Vec::new(),
            timing_names: Vec::new(),
        })
    }

    /// Appends one run.
    pub fn push(&mut self, params: &Params, outcome: &Outcome) -> Result<(), ReportError> {
        let path = self.path.clone();
        let first = self.metric_names.is_empty() && self.timing_names.is_empty();
        if first {
            self.metric_names = outcome.metrics.iter().map(|m| m.name.to_owned()).collect();
            self.timing_names = outcome
                .timings
                .iter()
                .map(|t| format!("{}_secs", t.name))
                .collect();
            let header: Vec<String> = params
                .iter()
                .map(|(id, _)| id.to_owned())
                .chain(self.metric_names.iter().cloned())
                .chain(self.timing_names.iter().cloned())
                .collect();
            self.csv
                .write_record(&header)
                .map_err(|e| csv_error(&path, e))?;
        }
        let mut row: Vec<String> = params.iter().map(|(_, v)| v.to_string()).collect();
        for name in &self.metric_names {
            row.push(
                outcome
                    .metric_value(name)
                    .map(format_number)
                    .unwrap_or_default(),
            );
        }
        for name in &self.timing_names {
            let secs = outcome
                .timings
                .iter()
                .find(|t| format!("{}_secs", t.name) == *name)
                .map(|t| format_number(t.secs));
            row.push(secs.unwrap_or_default());
        }
        self.csv
            .write_record(&row)
            .map_err(|e| csv_error(&path, e))?;
        self.csv.flush().map_err(io_error(&path))
    }
}

fn csv_error(path: &Path, e: csv::Error) -> ReportError {
    ReportError::Io {
        path: path.to_owned(),
        source: std::io::Error::other(e),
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
        assert_eq!(number(f64::INFINITY), Json::Null);
    }
}
