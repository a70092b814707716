//! Exports from the GUI, through the same writers as the CLI (`report`): a folder per
//! export with run.json, metrics.csv (parameters, metrics, timings: one row),
//! series-*.csv, samples.csv, mesh.obj and mesh.ply, and viewport.png.

use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

use anyhow::Context as _;

use crate::report::{self, SweepWriter};
use crate::write_atomic;

use super::jobs::ShownRun;

/// Writes everything but the PNG into a new folder under `base`; returns the folder
/// and the number of files written.
pub fn export_run(base: &Path, shown: &ShownRun) -> anyhow::Result<(PathBuf, usize)> {
    let (lesson, params, outcome) = (shown.lesson.id(), &shown.params, &shown.outcome);
    let stamp = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_millis());
    let dir = base.join(format!("{lesson}-{stamp}"));
    let run = report::run_json(lesson, &shown.inputs, params, outcome);
    let mut files = report::write_run(&dir, &run, outcome)
        .with_context(|| format!("exporting to {}", dir.display()))?
        .len();
    let mut metrics = SweepWriter::create(&dir.join("metrics.csv"))?;
    metrics.push(&shown.inputs, params, outcome)?;
    metrics.finish()?;
    files += 1;
    Ok((dir, files))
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
        std::fs::create_dir_all(parent)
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
