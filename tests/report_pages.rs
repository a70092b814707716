//! Report pages end to end: every lesson's sweep presets and a run's page, written by
//! the `geolab` command, opened in a real browser (headless Chromium): every image
//! decoded, the plots' SVGs well-formed, a screenshot taken. Without Chromium the
//! browser half skips with a message, and fails under `GEOLAB_REQUIRE_GUI=1`.

#![expect(
    clippy::unwrap_used,
    reason = "test helpers panic on failure by design"
)]

use std::path::{Path, PathBuf};
use std::process::Command;

fn geolab(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_geolab"))
        .args(args)
        .output()
        .unwrap()
}

/// Chromium's binary, if installed.
fn chromium() -> Option<PathBuf> {
    ["chromium", "chromium-browser", "google-chrome"]
        .iter()
        .find_map(|name| {
            let found = Command::new("sh")
                .arg("-c")
                .arg(format!("command -v {name}"))
                .output()
                .ok()?;
            let path = String::from_utf8_lossy(&found.stdout).trim().to_owned();
            (found.status.success() && !path.is_empty()).then(|| PathBuf::from(path))
        })
}

/// Headless Chromium on `file` with `mode` (`--dump-dom`, `--screenshot=…`): its
/// own profile, no sandbox or GPU, 5 s of page time for the load event.
fn headless(browser: &Path, file: &Path, profile: &Path, mode: &[&str]) -> std::process::Output {
    Command::new(browser)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--no-first-run",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .arg("--virtual-time-budget=5000")
        .args(mode)
        .arg(format!("file://{}", file.display()))
        .output()
        .unwrap()
}

/// The DOM of `file` after its load event, as headless Chromium serialises it.
fn dump_dom(browser: &Path, file: &Path, profile: &Path) -> String {
    let out = headless(browser, file, profile, &["--dump-dom"]);
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn screenshot(browser: &Path, file: &Path, png: &Path, profile: &Path) {
    let shot = format!("--screenshot={}", png.display());
    let out = headless(browser, file, profile, &["--window-size=1280,2400", &shot]);
    assert!(
        png.exists(),
        "no screenshot of {}: {}",
        file.display(),
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Each preset with what keeps it short here (the timing presets' repeats and
/// training steps), the page it writes, and the checks on its files.
#[test]
fn every_preset_page_and_a_run_page_open_in_a_browser_with_every_image_decoded() {
    let dir = tempfile::tempdir().unwrap();
    let mut pages: Vec<PathBuf> = Vec::new();
    let mut presets = 0;
    for lesson in geolab::lessons::all() {
        for preset in lesson.text().sweeps {
            presets += 1;
            let csv = dir
                .path()
                .join(format!("{}-{}.csv", lesson.id(), preset.name));
            let csv_text = csv.display().to_string();
            let mut args = vec![
                "sweep",
                lesson.id(),
                "--preset",
                &preset.name,
                "--out",
                &csv_text,
            ];
            // Short versions of the slow presets: the page is the same kind.
            match lesson.id() {
                "b1" => args.extend(["--repeats", "1", "--mesh", "builtin:icosphere"]),
                "b5" => args.extend(["--set", "steps=20", "--vary", "hidden=16,32"]),
                "b3" => args.extend(["--vary", "proxy=sphere,obb"]),
                _ => {}
            }
            let o = geolab(&args);
            assert!(
                o.status.success(),
                "{args:?}: {}",
                String::from_utf8_lossy(&o.stderr)
            );
            let text = std::fs::read_to_string(&csv).unwrap();
            let header = text.lines().next().unwrap();
            assert!(header.contains(",status,message,"), "{header}");
            let html = dir
                .path()
                .join(format!("{}-{}-report.html", lesson.id(), preset.name));
            let md = std::fs::read_to_string(html.with_extension("md")).unwrap();
            assert!(md.contains("geolab sweep") && md.contains(".png>)"), "{md}");
            // Every plot: an SVG with its axis titles, a PNG that decodes.
            let stem = format!("{}-{}-report-", lesson.id(), preset.name);
            let mut plots = 0;
            for entry in std::fs::read_dir(dir.path()).unwrap() {
                let path = entry.unwrap().path();
                let name = path.file_name().unwrap().to_string_lossy().into_owned();
                if name.starts_with(&stem) && name.ends_with(".svg") {
                    plots += 1;
                    let svg = std::fs::read_to_string(&path).unwrap();
                    assert!(
                        svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"),
                        "{name}"
                    );
                    assert!(svg.matches("<text").count() >= 6, "{name}: too few labels");
                    let png = std::fs::read(path.with_extension("png")).unwrap();
                    assert!(png.starts_with(b"\x89PNG"), "{name}: the PNG is not one");
                }
            }
            assert!(
                plots >= 1,
                "{}'s preset {} wrote no plot",
                lesson.id(),
                preset.name
            );
            pages.push(html);
        }
    }
    assert!(presets >= 5, "only {presets} presets");
    // a3's stability map: the failed runs are rows, marked.
    let a3 = std::fs::read_to_string(dir.path().join("a3-stability.csv")).unwrap();
    assert_eq!(a3.lines().count(), 401);
    assert!(
        a3.lines().any(|l| l.contains(",failed,")),
        "no failed row in a3's map"
    );
    // A run's page, from `run --out`.
    let run_dir = dir.path().join("run");
    let o = geolab(&[
        "run",
        "a3",
        "--step",
        "1",
        "--out",
        &run_dir.display().to_string(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let run_md = std::fs::read_to_string(run_dir.join("report.md")).unwrap();
    assert!(
        run_md.contains("geolab run a3") && run_md.contains("volume_ratio"),
        "{run_md}"
    );
    pages.push(run_dir.join("report.html"));

    let Some(browser) = chromium() else {
        assert!(
            std::env::var("GEOLAB_REQUIRE_GUI").as_deref() != Ok("1"),
            "GEOLAB_REQUIRE_GUI=1 but no Chromium: install Debian's `chromium` package"
        );
        eprintln!("SKIPPED the browser half: no chromium (install Debian's `chromium` package)");
        return;
    };
    let profile = dir.path().join("chromium-profile");
    for page in &pages {
        let dom = dump_dom(&browser, page, &profile);
        assert!(
            dom.contains("data-images=\"all-decoded\""),
            "{}: not every image decoded:\n{}",
            page.display(),
            &dom[..dom.len().min(600)]
        );
        assert!(dom.contains("<img"), "{}: no image", page.display());
        let png = page.with_extension("screenshot.png");
        screenshot(&browser, page, &png, &profile);
        if let Ok(keep) = std::env::var("GEOLAB_KEEP_PAGES") {
            let name = page.file_name().unwrap();
            std::fs::create_dir_all(&keep).unwrap();
            std::fs::copy(&png, Path::new(&keep).join(name).with_extension("png")).unwrap();
        }
    }
    // An SVG a browser cannot parse shows its parser's error.
    let svg = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.extension().is_some_and(|e| e == "svg"))
        .unwrap();
    let dom = dump_dom(&browser, &svg, &profile);
    assert!(
        !dom.contains("parsererror") && dom.contains("<svg"),
        "{}: {}",
        svg.display(),
        &dom[..dom.len().min(400)]
    );
}
