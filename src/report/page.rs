//! Report pages: one per run and one per sweep, as `NAME.md` (with its plots beside
//! it as SVG and PNG files) and a self-contained `NAME.html` (the same content, every
//! image inlined as a `data:` URL, no script or style from the network). A student
//! pastes either into a lab report; the page ends with the exact command that
//! reproduces it.
//!
//! The HTML marks its `<body>` with `data-images="all-decoded"` once every image has
//! loaded with a width (else `some-failed`): the test that opens it in a browser reads
//! that back.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use base64::Engine as _;

use crate::lessons::{Inputs, Lesson, Outcome, Params, Series, SeriesStyle, format};
use crate::mesh::health_report;
use crate::write_atomic;

use super::plot::{self, HeatMap, Line, Plot, PlotContent};
use super::sweep::{RunStatus, SweepPlan, SweepResult};
use super::{GEOLAB_VERSION, ReportError, io_error};

/// One part of a page.
#[derive(Debug, Clone)]
pub enum Block {
    /// A second-level heading.
    Heading(String),
    /// A paragraph of plain text.
    Text(String),
    /// A table with a caption, a header and rows of cells.
    Table {
        /// What it shows.
        caption: String,
        /// Column titles.
        header: Vec<String>,
        /// The rows.
        rows: Vec<Vec<String>>,
    },
    /// A plot, written as `STEM-NAME.svg` and `.png` beside the page.
    Plot {
        /// Its file name part (`volume`).
        name: String,
        /// The plot (boxed: a plot is far larger than the other blocks).
        plot: Box<Plot>,
    },
    /// A picture given as PNG bytes (the viewport), written as `STEM-NAME.png`.
    Picture {
        /// Its file name part (`viewport`).
        name: String,
        /// What it shows.
        caption: String,
        /// The PNG.
        png: Vec<u8>,
    },
    /// A shell command, shown as code.
    Command(String),
}

/// A report page: a title and its blocks.
#[derive(Debug, Clone)]
pub struct Page {
    /// The `#` title.
    pub title: String,
    /// The blocks in order.
    pub blocks: Vec<Block>,
}

/// Writes `page` into `dir` as `STEM.md`, `STEM.html` and one SVG and one PNG per
/// plot (`STEM-NAME.svg`); returns the files written. A plot with nothing to draw is
/// left out with a line that says so.
pub fn write_page(dir: &Path, stem: &str, page: &Page) -> Result<Vec<PathBuf>, ReportError> {
    crate::create_dir_all(dir).map_err(io_error(dir))?;
    let mut written = Vec::new();
    let mut md = format!("# {}\n\n", page.title);
    let mut html = String::new();
    for block in &page.blocks {
        match block {
            Block::Heading(h) => {
                let _ = write!(md, "## {h}\n\n");
                let _ = writeln!(html, "<h2>{}</h2>", escape(h));
            }
            Block::Text(t) => {
                let _ = write!(md, "{t}\n\n");
                let _ = writeln!(html, "<p>{}</p>", escape(t));
            }
            Block::Command(c) => {
                let _ = write!(md, "```sh\n{c}\n```\n\n");
                let _ = writeln!(html, "<pre><code>{}</code></pre>", escape(c));
            }
            Block::Table {
                caption,
                header,
                rows,
            } => {
                md.push_str(&markdown_table(caption, header, rows));
                html.push_str(&html_table(caption, header, rows));
            }
            Block::Plot { name, plot } => {
                let file = format!("{stem}-{name}");
                let plot: &Plot = plot;
                // Without PNG plots (the web page) the Markdown shows the SVG.
                let drawn = plot::to_svg(plot).and_then(|svg| match plot::to_png(plot) {
                    Ok(png) => Ok((svg, Some(png))),
                    Err(plot::PlotError::NoPng) => Ok((svg, None)),
                    Err(e) => Err(e),
                });
                match drawn {
                    Ok((svg, png)) => {
                        let svg_path = dir.join(format!("{file}.svg"));
                        write_atomic(&svg_path, |w| w.write_all(svg.as_bytes()))
                            .map_err(io_error(&svg_path))?;
                        written.push(svg_path);
                        if let Some(png) = png {
                            let png_path = dir.join(format!("{file}.png"));
                            write_atomic(&png_path, |w| w.write_all(&png))
                                .map_err(io_error(&png_path))?;
                            written.push(png_path);
                            let _ = write!(
                                md,
                                "![{}](<{file}.png>)\n\n*{}* ([SVG](<{file}.svg>), [PNG](<{file}.png>))\n\n",
                                plot.title, plot.title
                            );
                        } else {
                            let _ = write!(
                                md,
                                "![{}](<{file}.svg>)\n\n*{}* ([SVG](<{file}.svg>))\n\n",
                                plot.title, plot.title
                            );
                        }
                        let _ = writeln!(
                            html,
                            "<figure><img alt=\"{}\" src=\"data:image/svg+xml;base64,{}\"><figcaption>{}</figcaption></figure>",
                            escape(&plot.title),
                            base64::engine::general_purpose::STANDARD.encode(svg.as_bytes()),
                            escape(&plot.title)
                        );
                    }
                    Err(e) => {
                        let _ = write!(md, "*{}: {e}*\n\n", plot.title);
                        let _ = writeln!(
                            html,
                            "<p><em>{}: {}</em></p>",
                            escape(&plot.title),
                            escape(&e.to_string())
                        );
                    }
                }
            }
            Block::Picture { name, caption, png } => {
                let file = format!("{stem}-{name}.png");
                let path = dir.join(&file);
                write_atomic(&path, |w| w.write_all(png)).map_err(io_error(&path))?;
                written.push(path);
                let _ = write!(md, "![{caption}](<{file}>)\n\n*{caption}*\n\n");
                let _ = writeln!(
                    html,
                    "<figure><img alt=\"{}\" src=\"data:image/png;base64,{}\"><figcaption>{}</figcaption></figure>",
                    escape(caption),
                    base64::engine::general_purpose::STANDARD.encode(png),
                    escape(caption)
                );
            }
        }
    }
    let md_path = dir.join(format!("{stem}.md"));
    write_atomic(&md_path, |w| w.write_all(md.as_bytes())).map_err(io_error(&md_path))?;
    written.push(md_path);
    let html_path = dir.join(format!("{stem}.html"));
    let document = html_document(&page.title, &html);
    write_atomic(&html_path, |w| w.write_all(document.as_bytes())).map_err(io_error(&html_path))?;
    written.push(html_path);
    Ok(written)
}

/// `&`, `<`, `>` and `"` as HTML entities.
fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// A Markdown table (pipes in cells escaped).
fn markdown_table(caption: &str, header: &[String], rows: &[Vec<String>]) -> String {
    let cell = |c: &str| c.replace('|', "\\|").replace('\n', " ");
    let mut out = format!("*{caption}*\n\n| ");
    out.push_str(
        &header
            .iter()
            .map(|h| cell(h))
            .collect::<Vec<_>>()
            .join(" | "),
    );
    out.push_str(" |\n|");
    out.push_str(&header.iter().map(|_| "---").collect::<Vec<_>>().join("|"));
    out.push_str("|\n");
    for row in rows {
        out.push_str("| ");
        out.push_str(&row.iter().map(|c| cell(c)).collect::<Vec<_>>().join(" | "));
        out.push_str(" |\n");
    }
    out.push('\n');
    out
}

fn html_table(caption: &str, header: &[String], rows: &[Vec<String>]) -> String {
    let mut out = format!("<table><caption>{}</caption><thead><tr>", escape(caption));
    for h in header {
        let _ = write!(out, "<th>{}</th>", escape(h));
    }
    out.push_str("</tr></thead><tbody>\n");
    for row in rows {
        out.push_str("<tr>");
        for c in row {
            let _ = write!(out, "<td>{}</td>", escape(c));
        }
        out.push_str("</tr>\n");
    }
    out.push_str("</tbody></table>\n");
    out
}

/// The page around `body`: inline style, and the script that marks the body once the
/// images have decoded (no network: everything is in the file).
fn html_document(title: &str, body: &str) -> String {
    format!(
        r#"<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{title}</title>
<style>
body {{ font-family: sans-serif; max-width: 60em; margin: 2em auto; padding: 0 1em; color: #222; }}
table {{ border-collapse: collapse; margin: 1em 0; }}
caption {{ text-align: left; font-style: italic; padding-bottom: .3em; }}
th, td {{ border: 1px solid #ccc; padding: .25em .6em; text-align: right; font-variant-numeric: tabular-nums; }}
th:first-child, td:first-child {{ text-align: left; }}
figure {{ margin: 1em 0; }} img {{ max-width: 100%; border: 1px solid #ddd; }}
pre {{ background: #f4f4f4; padding: .6em; overflow-x: auto; }}
</style></head>
<body data-images="pending">
<h1>{title}</h1>
{body}
<script>
window.addEventListener('load', function () {{
  var all = Array.prototype.every.call(document.images, function (i) {{ return i.complete && i.naturalWidth > 0; }});
  document.body.setAttribute('data-images', all ? 'all-decoded' : 'some-failed');
}});
</script>
</body></html>
"#,
        title = escape(title),
    )
}

/// The facts at the top of every page: lesson, mesh, its hash and health, version.
fn header_table(lesson: &dyn Lesson, step: Option<usize>, inputs: &Inputs) -> Block {
    let h = health_report(&inputs.mesh);
    let health = format!(
        "{}, {}; {}, {}{}",
        format::count_of(h.vertices, "vertex"),
        format::count_of(h.faces, "face"),
        if h.is_closed { "closed" } else { "open" },
        if h.is_oriented {
            "oriented"
        } else {
            "not oriented"
        },
        match h.genus {
            Some(g) => format!(", genus {g}"),
            None => String::new(),
        }
    );
    let mut rows = vec![vec![
        "lesson".to_owned(),
        format!("{} — {}", lesson.id(), lesson.title()),
    ]];
    if let Some(step) = step {
        let title = lesson
            .text()
            .steps
            .get(step.wrapping_sub(1))
            .map(|s| s.title.clone())
            .unwrap_or_default();
        rows.push(vec!["step".to_owned(), format!("{step}: {title}")]);
    }
    rows.extend([
        vec!["mesh".to_owned(), inputs.mesh_name.clone()],
        vec!["mesh hash".to_owned(), inputs.mesh.content_hash_hex()],
        vec!["mesh health".to_owned(), health],
        vec!["geolab".to_owned(), GEOLAB_VERSION.to_owned()],
    ]);
    Block::Table {
        caption: "what ran".into(),
        header: vec!["".into(), "".into()],
        rows,
    }
}

/// The parameters as a table (id, label, value with unit).
fn params_table(lesson: &dyn Lesson, params: &Params, caption: &str, skip: &[&str]) -> Block {
    let rows = params
        .iter()
        .filter(|(id, _)| !skip.contains(id))
        .map(|(id, v)| {
            let spec = lesson.params().iter().find(|s| s.id == id);
            let unit = spec.map_or("", |s| s.unit);
            let value = match v {
                crate::lessons::Value::Float(f) => format::quantity(*f, unit),
                other => other.to_string(),
            };
            vec![
                id.to_owned(),
                spec.map_or("", |s| s.label).to_owned(),
                value,
            ]
        })
        .collect();
    Block::Table {
        caption: caption.into(),
        header: vec!["parameter".into(), "".into(), "value".into()],
        rows,
    }
}

/// The run's timings as a bar chart, one bar per phase (seconds).
pub fn timing_chart(timings: &[crate::lessons::Timing]) -> Plot {
    Plot {
        title: "timings".into(),
        x_label: "phase".into(),
        y_label: "wall-clock time (s)".into(),
        log_x: false,
        log_y: false,
        x_categories: Some(
            timings
                .iter()
                .enumerate()
                .map(|(i, t)| (i as f64, t.name.to_owned()))
                .collect(),
        ),
        y_categories: None,
        content: PlotContent::Timings(timings.iter().map(|t| t.secs).collect()),
    }
}

/// A lesson series as a plot (its companions as more lines, its markers kept).
pub fn series_plot(series: &Series) -> Plot {
    let mut lines = vec![Line {
        name: series.y_label.to_owned(),
        points: series.points.clone(),
        points_only: series.style == SeriesStyle::Points,
    }];
    for (label, ys) in &series.companions {
        lines.push(Line {
            name: (*label).to_owned(),
            points: series
                .points
                .iter()
                .zip(ys)
                .map(|(p, &y)| [p[0], y])
                .collect(),
            points_only: series.style == SeriesStyle::Points,
        });
    }
    Plot {
        title: match series.axis_label.unwrap_or(series.y_label) {
            y if y == series.name => y.to_owned(),
            y => format!("{} ({y})", series.name),
        },
        x_label: series.x_label.to_owned(),
        y_label: series.axis_label.unwrap_or(series.y_label).to_owned(),
        log_x: false,
        log_y: series.log_y,
        x_categories: None,
        y_categories: None,
        content: PlotContent::Lines {
            lines,
            failed_x: Vec::new(),
            markers: series
                .markers
                .iter()
                .map(|m| (m.x, m.label.clone()))
                .collect(),
        },
    }
}

/// The page of one run: what ran, parameters, metrics with units, the lesson's
/// tables, timings, the viewport picture (GUI exports), every series plot, notes, and
/// the command that reproduces it.
pub fn run_page(
    lesson: &dyn Lesson,
    step: Option<usize>,
    inputs: &Inputs,
    params: &Params,
    outcome: &Outcome,
    command: &str,
    viewport_png: Option<Vec<u8>>,
) -> Page {
    let mut blocks = vec![
        header_table(lesson, step, inputs),
        params_table(lesson, params, "parameters", &[]),
    ];
    blocks.push(Block::Table {
        caption: "metrics".into(),
        header: vec!["metric".into(), "value".into()],
        rows: outcome
            .metrics
            .iter()
            .map(|m| vec![m.name.to_owned(), m.display_with_unit()])
            .collect(),
    });
    for grid in &outcome.grids {
        let mut header = vec![grid.corner.clone()];
        header.extend(grid.columns.iter().cloned());
        let rows = grid
            .rows
            .iter()
            .map(|(label, cells)| {
                let mut row = vec![label.clone()];
                row.extend(cells.iter().map(|c| {
                    c.and_then(|name| outcome.metrics.iter().find(|m| m.name == name))
                        .map_or_else(|| "—".to_owned(), |m| m.display_with_unit())
                }));
                row
            })
            .collect();
        blocks.push(Block::Table {
            caption: grid.title.clone(),
            header,
            rows,
        });
    }
    if !outcome.timings.is_empty() {
        blocks.push(Block::Table {
            caption: "timings".into(),
            header: vec!["phase".into(), "wall-clock time".into()],
            rows: outcome
                .timings
                .iter()
                .map(|t| vec![t.name.to_owned(), format::seconds(t.secs)])
                .collect(),
        });
    }
    if outcome.timings.len() > 1 {
        blocks.push(Block::Plot {
            name: "timings".into(),
            plot: Box::new(timing_chart(&outcome.timings)),
        });
    }
    if let Some(png) = viewport_png {
        blocks.push(Block::Picture {
            name: "viewport".into(),
            caption: "the 3D view when exported".into(),
            png,
        });
    }
    for series in &outcome.series {
        blocks.push(Block::Plot {
            name: series.name.to_owned(),
            plot: Box::new(series_plot(series)),
        });
    }
    if !outcome.notes.is_empty() {
        blocks.push(Block::Heading("notes".into()));
        blocks.extend(outcome.notes.iter().map(|n| Block::Text(n.clone())));
    }
    blocks.push(Block::Heading("reproduce".into()));
    blocks.push(Block::Command(command.to_owned()));
    Page {
        title: format!("{} — {}", lesson.id(), lesson.title()),
        blocks,
    }
}

/// Parses a colour span `LO:HI` (`0.5:1.5`): two finite numbers, LO < HI.
pub fn parse_colors(text: &str) -> Result<(f64, f64), String> {
    let parsed = text
        .split_once(':')
        .and_then(|(a, b)| Some((a.trim().parse::<f64>().ok()?, b.trim().parse::<f64>().ok()?)))
        .filter(|(a, b)| a.is_finite() && b.is_finite() && a < b);
    parsed.ok_or_else(|| format!("colours `{text}`: write LO:HI with LO < HI, e.g. 0.5:1.5"))
}

/// A row's value of `name`: its metric of that name, else its timing (seconds).
pub fn sweep_value(row: &super::SweepRow, name: &str) -> Option<f64> {
    match row.metrics.iter().find(|m| m.name == name) {
        Some(m) => m.value,
        None => row.timings.iter().find(|t| t.name == name).map(|t| t.secs),
    }
}

/// A parameter's axis title: its label, id and unit (`λ (lambda)`, `dt (dt, s)`).
fn param_title(lesson: &dyn Lesson, id: &str) -> String {
    match lesson.params().iter().find(|s| s.id == id) {
        Some(s) if !s.unit.is_empty() => format!("{} ({}, {})", s.label, s.id, s.unit),
        Some(s) if s.label != s.id => format!("{} ({})", s.label, s.id),
        _ => id.to_owned(),
    }
}

/// A metric's axis title with its unit (`volume_ratio`, `toi (s)`).
fn metric_title(result: &SweepResult, name: &str) -> String {
    let is_timing = result
        .rows
        .iter()
        .any(|r| r.timings.iter().any(|t| t.name == name));
    let unit = result
        .rows
        .iter()
        .flat_map(|r| &r.metrics)
        .find(|m| m.name == name)
        .map_or(if is_timing { "s" } else { "" }, |m| m.unit);
    if unit.is_empty() {
        name.to_owned()
    } else {
        format!("{name} ({unit})")
    }
}

/// The plots of a sweep for `metrics`: against the one parameter (every metric a
/// line, failed runs as crosses), or a heat map per metric over two (failed cells
/// crossed, the lesson's overlays drawn); a numeric axis only.
pub fn sweep_plots(
    lesson: &dyn Lesson,
    inputs: &Inputs,
    plan: &SweepPlan,
    result: &SweepResult,
    metrics: &[String],
    colors: Option<(f64, f64)>,
) -> Vec<(String, Plot)> {
    // A numeric axis at its values; a word axis (a method) at 0, 1, 2 … with its
    // words as the tick labels.
    let positions = |i: usize| -> (Vec<f64>, Option<Vec<(f64, String)>>) {
        let (at, words) = plan.axes[i].positions();
        let labels = words.map(|w| at.iter().copied().zip(w).collect());
        (at, labels)
    };
    let value_at = |row: &super::SweepRow, name: &str| sweep_value(row, name);
    let mut out = Vec::new();
    match plan.axes.len() {
        1 => {
            let (xs, x_categories) = positions(0);
            let key = &plan.axes[0].key;
            let lines = metrics
                .iter()
                .map(|name| Line {
                    name: metric_title(result, name),
                    points: result
                        .rows
                        .iter()
                        .map(|r| [xs[r.index], value_at(r, name).unwrap_or(f64::NAN)])
                        .collect(),
                    points_only: false,
                })
                .collect();
            let failed_x = result
                .rows
                .iter()
                .filter(|r| r.status != RunStatus::Ok)
                .map(|r| xs[r.index])
                .collect();
            let y_label = match metrics {
                [one] => metric_title(result, one),
                _ => "value".to_owned(),
            };
            out.push((
                metrics.join("-"),
                Plot {
                    title: format!("{} against {}", metrics.join(", "), key),
                    x_label: param_title(lesson, key),
                    y_label,
                    log_x: false,
                    log_y: false,
                    x_categories,
                    y_categories: None,
                    content: PlotContent::Lines {
                        lines,
                        failed_x,
                        markers: Vec::new(),
                    },
                },
            ));
        }
        2 => {
            let ((xs, x_categories), (ys, y_categories)) = (positions(0), positions(1));
            let (xk, yk) = (&plan.axes[0].key, &plan.axes[1].key);
            let cells = xs.len() * ys.len();
            let overlays = lesson
                .sweep_overlays(inputs, &plan.base, xk, yk)
                .into_iter()
                .map(|(name, points)| Line {
                    name,
                    points,
                    points_only: false,
                })
                .collect::<Vec<_>>();
            for name in metrics {
                let mut values = vec![None; cells];
                let mut failed = vec![false; cells];
                for r in &result.rows {
                    // Grid order has y (the second axis) fastest: index = ix·ny + iy.
                    values[r.index] = value_at(r, name);
                    failed[r.index] = r.status != RunStatus::Ok;
                }
                out.push((
                    name.clone(),
                    Plot {
                        title: format!("{name} over {xk} × {yk}"),
                        x_label: param_title(lesson, xk),
                        y_label: param_title(lesson, yk),
                        log_x: false,
                        log_y: false,
                        x_categories: x_categories.clone(),
                        y_categories: y_categories.clone(),
                        content: PlotContent::Heat(HeatMap {
                            xs: xs.clone(),
                            ys: ys.clone(),
                            values,
                            failed,
                            value_label: metric_title(result, name),
                            overlays: overlays.clone(),
                            color_range: colors,
                        }),
                    },
                ));
            }
        }
        _ => {}
    }
    out
}

/// The page of a sweep: what ran, the axes and fixed parameters, a summary (runs,
/// failures, time), the plots, a table of the failed runs, the timing report when
/// timed, the CSV's name, and the command that reproduces it.
#[expect(
    clippy::too_many_arguments,
    reason = "the page's parts, each named at the call: a struct would only repeat them"
)]
pub fn sweep_page(
    lesson: &dyn Lesson,
    inputs: &Inputs,
    plan: &SweepPlan,
    result: &SweepResult,
    metrics: &[String],
    colors: Option<(f64, f64)>,
    csv_name: &str,
    title: &str,
    command: &str,
) -> Page {
    let mut blocks = vec![header_table(lesson, None, inputs)];
    blocks.push(Block::Table {
        caption: "varied parameters (the first varies slowest)".into(),
        header: vec!["parameter".into(), "values".into()],
        rows: plan
            .axes
            .iter()
            .map(|a| vec![param_title(lesson, &a.key), a.describe()])
            .collect(),
    });
    let varied: Vec<&str> = plan.axes.iter().map(|a| a.key.as_str()).collect();
    blocks.push(params_table(
        lesson,
        &plan.base,
        "fixed parameters",
        &varied,
    ));
    let summary = format!(
        "{} of {} finished{}, {} failed, in {}{}. Every row is in {csv_name}.",
        format::count_of(result.rows.len(), "run"),
        format::count(plan.runs.len() as f64),
        if result.cancelled {
            " (the sweep was cancelled)"
        } else {
            ""
        },
        format::count(result.failed() as f64),
        format::seconds(result.secs),
        if plan.repeats > 0 {
            format!(
                ", each timed {} (median, min and max in the CSV)",
                format::count_of(plan.repeats, "time")
            )
        } else {
            String::new()
        },
    );
    blocks.push(Block::Text(summary));
    for (name, plot) in sweep_plots(lesson, inputs, plan, result, metrics, colors) {
        blocks.push(Block::Plot {
            name,
            plot: Box::new(plot),
        });
    }
    // Over two axes, each plotted value also as a table (the lab's tables read so).
    if let [xa, ya] = plan.axes.as_slice() {
        for name in metrics {
            let unit_title = metric_title(result, name);
            let mut header = vec![format!("{} \\ {}", xa.key, ya.key)];
            header.extend(ya.values.iter().cloned());
            let rows = xa
                .values
                .iter()
                .enumerate()
                .map(|(ix, xv)| {
                    let mut row = vec![xv.clone()];
                    row.extend((0..ya.values.len()).map(|iy| {
                        let index = ix * ya.values.len() + iy;
                        match result.rows.iter().find(|r| r.index == index) {
                            None => "not run".to_owned(),
                            Some(r) if r.status != RunStatus::Ok => "failed".to_owned(),
                            Some(r) => sweep_value(r, name).map_or_else(
                                || "—".to_owned(),
                                |v| {
                                    if unit_title.ends_with("(s)") {
                                        format::seconds(v)
                                    } else {
                                        format::number(v)
                                    }
                                },
                            ),
                        }
                    }));
                    row
                })
                .collect();
            if xa.values.len() <= MAX_TABLE_SIDE && ya.values.len() <= MAX_TABLE_SIDE {
                blocks.push(Block::Table {
                    caption: unit_title,
                    header,
                    rows,
                });
            }
        }
    }
    let keys: Vec<&str> = plan.axes.iter().map(|a| a.key.as_str()).collect();
    let cells_of = |r: &super::SweepRow| -> Vec<String> {
        keys.iter()
            .map(|k| r.params.get(k).map(ToString::to_string).unwrap_or_default())
            .collect()
    };
    let failed: Vec<Vec<String>> = result
        .rows
        .iter()
        .filter(|r| r.status != RunStatus::Ok)
        .take(MAX_FAILED_ROWS)
        .map(|r| {
            let mut row = cells_of(r);
            row.push(r.status.message().to_owned());
            row
        })
        .collect();
    if !failed.is_empty() {
        let mut header: Vec<String> = keys.iter().map(|k| (*k).to_owned()).collect();
        header.push("why it failed".into());
        let shown = if result.failed() > MAX_FAILED_ROWS {
            format!(
                "failed runs (the first {MAX_FAILED_ROWS} of {}; all are in the CSV)",
                result.failed()
            )
        } else {
            "failed runs".to_owned()
        };
        blocks.push(Block::Table {
            caption: shown,
            header,
            rows: failed,
        });
    }
    if plan.repeats > 0 {
        let names: Vec<&'static str> = result
            .rows
            .iter()
            .flat_map(|r| r.timings.iter().map(|t| t.name))
            .fold(Vec::new(), |mut v, n| {
                if !v.contains(&n) {
                    v.push(n);
                }
                v
            });
        let mut header: Vec<String> = keys.iter().map(|k| (*k).to_owned()).collect();
        header.extend(names.iter().map(|n| format!("{n} (median [min, max])")));
        let rows = result
            .rows
            .iter()
            .map(|r| {
                let mut row = cells_of(r);
                for n in &names {
                    let median = r.timings.iter().find(|t| t.name == *n).map(|t| t.secs);
                    let spread = r.timing_spread.iter().find(|s| s.0 == *n);
                    row.push(match (median, spread) {
                        (Some(m), Some(s)) => format!(
                            "{} [{}, {}]",
                            format::seconds(m),
                            format::seconds(s.1),
                            format::seconds(s.2)
                        ),
                        (Some(m), None) => format::seconds(m),
                        _ => "—".to_owned(),
                    });
                }
                row
            })
            .collect();
        blocks.push(Block::Table {
            caption: "timing report".into(),
            header,
            rows,
        });
    }
    blocks.push(Block::Heading("reproduce".into()));
    blocks.push(Block::Command(command.to_owned()));
    Page {
        title: format!("{} — {}: {title}", lesson.id(), lesson.title()),
        blocks,
    }
}

/// The longest side of a two-axis sweep that the page also shows as a table (a
/// 20 × 20 map is a picture, not a table).
const MAX_TABLE_SIDE: usize = 8;

/// The most failed runs a sweep page lists (the CSV has them all).
const MAX_FAILED_ROWS: usize = 30;
