//! Exports from the GUI, through the same writers as the CLI (`report`): a folder per
//! export with run.json, metrics.csv (parameters, metrics, timings: one row),
//! series-*.csv, samples.csv, mesh.obj and mesh.ply, and viewport.png.
//!
//! The web page has no folder to write to: there an export's files are made the same
//! way and handed to the browser as one zip download ([`hand_over`]).

use std::path::{Path, PathBuf};
use std::time::Duration;

use crate::platform::{Instant, SystemTime, UNIX_EPOCH};

use anyhow::Context as _;
use egui::RichText;

use crate::report::{self, SweepWriter};
use crate::write_atomic;

use super::ERROR_COLOR;
use super::jobs::ShownRun;
use super::screenshot::ScreenshotSlot;
use super::viewport::Viewport;

/// The export panel: the folder, the last export's message, and the viewport picture
/// that follows the data files once the window's screenshot arrives.
pub struct Exporter {
    folder_text: String,
    status: Option<Result<String, String>>,
    /// Where the viewport PNG goes, and when its screenshot was requested.
    pending_png: Option<(PathBuf, Instant)>,
    /// The folder of the last export that wrote its files.
    last_folder: Option<PathBuf>,
    /// The last export's report page, written again with the viewport picture once it
    /// arrives.
    pending_page: Option<(PathBuf, report::page::Page)>,
    /// In the web page: a hash of each file a run wrote that was downloaded, by path
    /// (a run that re-draws writes the same model again: it is not downloaded twice).
    handed: std::collections::HashMap<PathBuf, u64>,
}

impl Exporter {
    /// An exporter writing under `folder`.
    pub fn new(folder: &Path) -> Self {
        Self {
            folder_text: folder.display().to_string(),
            status: None,
            pending_png: None,
            last_folder: None,
            pending_page: None,
            handed: std::collections::HashMap::new(),
        }
    }

    /// The export folder as typed (absolute where it can be made so).
    pub fn folder(&self) -> PathBuf {
        let base = PathBuf::from(self.folder_text.trim());
        std::path::absolute(&base).unwrap_or(base)
    }

    /// The last export's message (Ok) or error.
    pub fn status(&self) -> Option<&Result<String, String>> {
        self.status.as_ref()
    }

    /// Exports `shown` (the run on screen) to a new folder under the export folder and
    /// requests the viewport picture.
    pub fn export(
        &mut self,
        ctx: &egui::Context,
        shown: Option<&ShownRun>,
        screenshots: &ScreenshotSlot,
    ) {
        let Some(shown) = shown else {
            self.status = Some(Err("nothing to export yet: run the lesson first".into()));
            return;
        };
        // An export still waiting for its picture goes out without it: its files must
        // not mix with this one's.
        if self.pending_png.take().is_some() {
            self.pending_page = None;
            self.hand_over_last();
        }
        let base = PathBuf::from(self.folder_text.trim());
        // The lesson, parameters and mesh the shown outcome was computed with, not the
        // current (possibly edited, not yet run) ones.
        match export_run(&base, shown) {
            Ok((dir, files, page)) => {
                self.pending_page = Some((dir.clone(), page));
                self.status = Some(Ok(format!(
                    "exported {} files to {} (the viewport PNG follows)",
                    files,
                    dir.display()
                )));
                self.pending_png = Some((dir.join("viewport.png"), Instant::now()));
                self.last_folder = Some(dir);
                screenshots.request(ctx);
            }
            Err(e) => {
                self.last_folder = None;
                self.status = Some(Err(format!("export failed: {e:#}")));
                // In the web page, what the failed export wrote is dropped, not handed
                // over as if a run had written it.
                let _ = crate::take_written(&base);
            }
        }
    }

    /// In the web page, hands any file a run wrote (a model saved by B5's `save model
    /// to`) to the browser as a download, once no export is being put together (whose
    /// files wait for their picture): a file by its own name, several as one zip.
    pub fn hand_over_loose_files(&mut self) {
        if crate::platform::FILE_SYSTEM || self.pending_png.is_some() {
            return;
        }
        let mut files = crate::take_written(Path::new(""));
        // A fixed hasher: the hashes are compared across calls.
        let hasher = std::hash::BuildHasherDefault::<std::hash::DefaultHasher>::default();
        files.retain(|(path, bytes)| {
            let hash = std::hash::BuildHasher::hash_one(&hasher, bytes);
            self.handed.insert(path.clone(), hash) != Some(hash)
        });
        let (name, bytes) = match files.as_slice() {
            [] => return,
            [(path, bytes)] => (
                path.file_name().map_or_else(
                    || "geolab-file".into(),
                    |n| n.to_string_lossy().into_owned(),
                ),
                Ok(bytes.clone()),
            ),
            _ => ("geolab-files.zip".to_owned(), zip_files(&files)),
        };
        self.status = Some(bytes.and_then(|b| {
            download(Path::new(&name), &b)?;
            Ok(format!(
                "the run wrote {}: downloaded as {name}",
                crate::lessons::format::count_of(files.len(), "file")
            ))
        }));
        self.last_folder = None;
    }

    /// Whether an export waits for its viewport picture.
    pub fn is_waiting_for_png(&self) -> bool {
        self.pending_png.is_some()
    }

    /// Saves the viewport picture of the last export once the screenshot arrived (the
    /// view's part of it), or gives up after 10 s.
    pub fn finish_png(&mut self, screenshots: &ScreenshotSlot, viewport: &Viewport) {
        let Some((path, requested_at)) = self.pending_png.take() else {
            return;
        };
        let Some(image) = screenshots.take() else {
            if requested_at.elapsed() > Duration::from_secs(10) {
                self.status = Some(Err(
                    "the data files were exported, but the viewport picture did not arrive (no renderer?)".into(),
                ));
                self.hand_over_last();
            } else {
                self.pending_png = Some((path, requested_at));
            }
            return;
        };
        let crop = viewport.rect.map(|r| (r, viewport.pixels_per_point));
        self.status = Some(match save_png(&path, &image, crop) {
            Ok(()) => self.add_picture_to_page(&path),
            Err(e) => Err(format!("cannot write {}: {e}", path.display())),
        });
        self.hand_over_last();
    }

    /// In the web page, hands the last export's files to the browser (one zip), and
    /// says so after what the export said.
    fn hand_over_last(&mut self) {
        let Some(dir) = &self.last_folder else { return };
        if let Some(handed) = hand_over(dir) {
            let said = self.status.take().unwrap_or(Ok(String::new()));
            self.status = Some(match (said, handed) {
                (Ok(_), Ok(download)) => Ok(download),
                (Err(e), Ok(download)) => Err(format!("{e}; {download}")),
                (_, Err(e)) => Err(e),
            });
            self.last_folder = None;
        }
    }

    /// Writes the last export's report page again with the viewport picture at `png`,
    /// before its plots.
    fn add_picture_to_page(&mut self, png: &Path) -> Result<String, String> {
        let done = format!("exported the run and {}", png.display());
        let Some((dir, mut page)) = self.pending_page.take() else {
            return Ok(done);
        };
        let bytes =
            crate::read_written(png).map_err(|e| format!("cannot read {}: {e}", png.display()))?;
        let at = page
            .blocks
            .iter()
            .position(|b| matches!(b, report::page::Block::Plot { .. }))
            .unwrap_or(page.blocks.len());
        page.blocks.insert(
            at,
            report::page::Block::Picture {
                name: "viewport".into(),
                caption: "the 3D view when exported".into(),
                png: bytes,
            },
        );
        report::page::write_page(&dir, "report", &page)
            .map_err(|e| format!("the report page could not take the viewport picture: {e}"))?;
        Ok(done)
    }

    /// Draws the panel; returns whether Export was clicked.
    pub fn ui(&mut self, ui: &mut egui::Ui) -> bool {
        ui.heading("Export");
        // The folder on a line of its own, the panel's whole width: a long path reads
        // from its end (the field scrolls), not cut at a fixed 170 points.
        let label = ui.label("folder");
        ui.add(egui::TextEdit::singleline(&mut self.folder_text).desired_width(f32::INFINITY))
            .labelled_by(label.id)
            .on_hover_text(self.folder_text.clone());
        let clicked = ui.button("Export (Ctrl+E)").clicked();
        match (&self.status, &self.last_folder) {
            // The new folder's own name on its line (never broken inside it), the
            // whole path on hover.
            (Some(Ok(_)), Some(dir)) => {
                let done = self.pending_png.is_none();
                ui.label(if done {
                    "exported the run and its viewport PNG to the folder"
                } else {
                    "exported the run to the folder (the viewport PNG follows)"
                });
                let name = dir.file_name().map_or_else(
                    || dir.display().to_string(),
                    |n| n.to_string_lossy().into_owned(),
                );
                ui.add(egui::Label::new(RichText::new(name).monospace()).truncate())
                    .on_hover_text(dir.display().to_string());
            }
            (Some(Ok(m)), None) => {
                ui.label(m);
            }
            (Some(Err(e)), _) => {
                ui.label(RichText::new(e).color(ERROR_COLOR));
            }
            (None, _) => {}
        }
        clicked
    }
}

/// Writes everything but the PNG into a new folder under `base` (the report page
/// without the viewport picture, which follows); returns the folder, the number of
/// files written and the page.
pub fn export_run(
    base: &Path,
    shown: &ShownRun,
) -> anyhow::Result<(PathBuf, usize, report::page::Page)> {
    let (lesson, params, outcome) = (shown.lesson.id(), &shown.params, &shown.outcome);
    let base = std::path::absolute(base).unwrap_or_else(|_| base.to_owned());
    let dir = new_export_dir(&base, lesson);
    let run = report::run_json(lesson, &shown.inputs, params, outcome);
    let command = report::run_command(shown.lesson.as_ref(), &shown.inputs.mesh_name, params);
    let page = report::page::run_page(
        shown.lesson.as_ref(),
        None,
        &shown.inputs,
        params,
        outcome,
        &command,
        None,
    );
    let mut files = report::write_run(&dir, &run, outcome, Some(&page))
        .with_context(|| format!("exporting to {}", dir.display()))?
        .len();
    let mut metrics = SweepWriter::create(&dir.join("metrics.csv"), &shown.inputs)?;
    metrics.push(&report::SweepRow::of_outcome(params, outcome))?;
    metrics.finish()?;
    files += 1;
    Ok((dir, files, page))
}

/// A folder under `base` named by the UTC time and `name` that does not exist yet
/// (two exports in the same second get -2, -3 …).
pub fn new_export_dir(base: &Path, name: &str) -> PathBuf {
    let stamp = utc_stamp(
        SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map_or(0, |d| d.as_secs()),
    );
    let mut dir = base.join(format!("{stamp}_{name}"));
    for k in 2.. {
        if !dir.exists() {
            break;
        }
        dir = base.join(format!("{stamp}_{name}-{k}"));
    }
    dir
}

/// Where there is no file system (the web page): takes the files written under `dir`
/// and hands them to the browser as one download, `DIR-NAME.zip`; what to tell the
/// student, or why it failed. None on the desktop, whose files are in the folder.
pub fn hand_over(dir: &Path) -> Option<Result<String, String>> {
    if crate::platform::FILE_SYSTEM {
        return None;
    }
    let files = crate::take_written(dir);
    let name = format!(
        "{}.zip",
        dir.file_name()
            .map_or_else(|| "geolab-export".into(), |n| n.to_string_lossy())
    );
    Some(zip_files(&files).and_then(|bytes| {
        download(Path::new(&name), &bytes)?;
        Ok(format!(
            "downloaded {name} ({})",
            crate::lessons::format::count_of(files.len(), "file")
        ))
    }))
}

/// `files` (paths relative to the zip's root, and their bytes) as one zip archive,
/// stored uncompressed (CSVs and PNGs: the download is local).
pub fn zip_files(files: &[(PathBuf, Vec<u8>)]) -> Result<Vec<u8>, String> {
    use std::io::Write as _;
    let fail = |e: &dyn std::fmt::Display| format!("cannot make the export's zip: {e}");
    let mut zip = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    let options =
        zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Stored);
    for (path, bytes) in files {
        // Forward slashes whatever the platform (the zip format's separator).
        let name: Vec<String> = path
            .components()
            .map(|c| c.as_os_str().to_string_lossy().into_owned())
            .collect();
        zip.start_file(name.join("/"), options)
            .map_err(|e| fail(&e))?;
        zip.write_all(bytes).map_err(|e| fail(&e))?;
    }
    let cursor = zip.finish().map_err(|e| fail(&e))?;
    Ok(cursor.into_inner())
}

#[cfg(target_arch = "wasm32")]
fn download(name: &Path, bytes: &[u8]) -> Result<(), String> {
    let zip = name.extension().is_some_and(|e| e == "zip");
    super::web::download(
        name,
        bytes,
        if zip {
            "application/zip"
        } else {
            "application/octet-stream"
        },
    )
}

#[cfg(not(target_arch = "wasm32"))]
fn download(name: &Path, _: &[u8]) -> Result<(), String> {
    Err(format!(
        "{}: downloads are the web page's; the desktop writes its exports to a folder",
        name.display()
    ))
}

/// The default export folder: `exports` in the platform's data folder for geolab
/// (`~/.local/share/geolab/exports` on Linux), or `geolab-export` in the working
/// folder where the platform has none (the web page's exports are downloads named
/// after it).
pub fn default_export_folder() -> PathBuf {
    if !crate::platform::FILE_SYSTEM {
        return PathBuf::from("geolab-export");
    }
    data_folder().map_or_else(
        || {
            let local = PathBuf::from("geolab-export");
            std::path::absolute(&local).unwrap_or(local)
        },
        |d| d.join("exports"),
    )
}

/// The platform's data folder for geolab (none in the web page).
#[cfg(not(target_arch = "wasm32"))]
fn data_folder() -> Option<PathBuf> {
    eframe::storage_dir("geolab")
}

#[cfg(target_arch = "wasm32")]
fn data_folder() -> Option<PathBuf> {
    None
}

/// `YYYY-MM-DD_HHMMSS` (UTC) of `secs` since the Unix epoch, for folder names that
/// sort by time.
fn utc_stamp(secs: u64) -> String {
    let days = (secs / 86_400) as i64;
    let rest = secs % 86_400;
    // Civil date from days since 1970-01-01 (H. Hinnant's `civil_from_days`).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}-{month:02}-{day:02}_{:02}{:02}{:02}",
        rest / 3600,
        rest / 60 % 60,
        rest % 60
    )
}

/// Saves `image` as PNG (atomically), cropped to `crop` (in points, with `ppp`
/// pixels per point) when given.
pub fn save_png(
    path: &Path,
    image: &egui::ColorImage,
    crop: Option<(egui::Rect, f32)>,
) -> anyhow::Result<()> {
    let [w, h] = image.size;
    let (x0, y0, x1, y1) = match crop {
        Some((rect, ppp)) => {
            let clamp = |v: f32, max: usize| (v * ppp).round().clamp(0.0, max as f32) as usize;
            (
                clamp(rect.left(), w),
                clamp(rect.top(), h),
                clamp(rect.right(), w),
                clamp(rect.bottom(), h),
            )
        }
        None => (0, 0, w, h),
    };
    anyhow::ensure!(x1 > x0 && y1 > y0, "the area to save is empty");
    let mut rgba = Vec::with_capacity((x1 - x0) * (y1 - y0) * 4);
    for y in y0..y1 {
        for x in x0..x1 {
            rgba.extend_from_slice(&image.pixels[y * w + x].to_srgba_unmultiplied());
        }
    }
    let buffer = image::RgbaImage::from_raw((x1 - x0) as u32, (y1 - y0) as u32, rgba)
        .context("image size mismatch")?;
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        crate::create_dir_all(parent)
            .with_context(|| format!("cannot create {}", parent.display()))?;
    }
    write_atomic(path, |w| {
        let mut cursor = std::io::Cursor::new(Vec::new());
        buffer
            .write_to(&mut cursor, image::ImageFormat::Png)
            .map_err(std::io::Error::other)?;
        w.write_all(cursor.get_ref())
    })
    .with_context(|| format!("cannot write {}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn export_folders_are_named_by_utc_time() {
        assert_eq!(utc_stamp(0), "1970-01-01_000000");
        // 2026-12-15 13:46:17 UTC, and a leap day.
        assert_eq!(utc_stamp(1_797_342_377), "2026-12-15_134617");
        assert_eq!(utc_stamp(951_782_400 + 3_661), "2000-02-29_010101");
        assert!(default_export_folder().is_absolute());
    }
}
