//! The web page end to end: `scripts/web.sh` builds the site (geolab for wasm32), a
//! local static server serves it, and headless Chromium opens it (`web/check.mjs`,
//! driven by Playwright): lesson a1 on `builtin:bumpy`, every lesson's first step and a
//! sweep preset must run and be shown, the canvas must not be blank, and the console
//! must have no error; on a1 the export must come as a zip of the desktop's files, and
//! an OBJ dropped on the page must become the mesh. The screenshots and `web.json` (each page's seconds to its first frame and
//! to its shown run, and the run's timings) are left in `target/web-check/`.
//!
//! Where the wasm32 target, Chromium, Node.js or the web tools cannot be had, the test
//! says SKIPPED loudly; under `GEOLAB_REQUIRE_WEB=1` (as `.ci/run` sets) it fails.

#![expect(
    clippy::unwrap_used,
    clippy::expect_used,
    reason = "test helpers panic on failure by design"
)]

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};

/// The repository's root.
fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// The cargo target directory this test was built in (its `tmp/`'s parent).
fn target_dir() -> PathBuf {
    Path::new(env!("CARGO_TARGET_TMPDIR"))
        .parent()
        .expect("a target directory")
        .to_path_buf()
}

/// Fails under `GEOLAB_REQUIRE_WEB=1`, else says SKIPPED loudly.
fn skip(why: &str) {
    assert!(
        std::env::var_os("GEOLAB_REQUIRE_WEB").is_none(),
        "GEOLAB_REQUIRE_WEB is set but the web page cannot be tested: {why}"
    );
    eprintln!(
        "\n*** SKIPPED: the web page test: {why} (GEOLAB_REQUIRE_WEB=1 makes this a failure) ***\n"
    );
}

/// Whether `program` runs (`--version`).
fn runs(program: &str) -> bool {
    Command::new(program)
        .arg("--version")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

/// A static server of `dir` on a free local port (Python's http.server, as the README
/// tells a user to serve the site), killed when dropped.
struct Server {
    child: Child,
    url: String,
}

impl Server {
    fn start(dir: &Path) -> Self {
        let port = std::net::TcpListener::bind("127.0.0.1:0")
            .unwrap()
            .local_addr()
            .unwrap()
            .port();
        let child = Command::new("python3")
            .args(["-m", "http.server", "--bind", "127.0.0.1", "--directory"])
            .arg(dir)
            .arg(port.to_string())
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("python3 for the static server");
        for _ in 0..100 {
            if std::net::TcpStream::connect(("127.0.0.1", port)).is_ok() {
                break;
            }
            std::thread::sleep(std::time::Duration::from_millis(50));
        }
        Self {
            child,
            url: format!("http://127.0.0.1:{port}/"),
        }
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// The share of the pixels that differ from their most common colour in the 3D view
/// (x 240–780, y 140–540 of the 1280×800 page: below its legends, left of its colour
/// bar): 0 when nothing is drawn there, the clear colour everywhere. (With the Sweep
/// view open its left part is the 3D view's.)
fn canvas_variety(png: &Path) -> f64 {
    let image = image::open(png).expect("a screenshot").to_rgb8();
    let mut counts = std::collections::HashMap::new();
    let mut total = 0_usize;
    for (x, y, p) in image.enumerate_pixels() {
        if (240..780).contains(&x) && (140..540).contains(&y) {
            *counts.entry(p.0).or_insert(0_usize) += 1;
            total += 1;
        }
    }
    let most = counts.values().copied().max().unwrap_or(0);
    1.0 - most as f64 / total.max(1) as f64
}

#[test]
fn the_web_page_runs_every_lesson_in_chromium() {
    if !runs("rustup") {
        return skip("no rustup to install the wasm32-unknown-unknown target with");
    }
    // check.mjs drives $CHROMIUM, by default Debian's.
    let chromium = std::env::var_os("CHROMIUM")
        .map_or_else(|| PathBuf::from("/usr/bin/chromium"), PathBuf::from);
    if !chromium.exists() {
        return skip(&format!(
            "no Chromium at {} (apt install chromium, or set CHROMIUM)",
            chromium.display()
        ));
    }
    if !runs("node") || !runs("npm") {
        return skip("no Node.js and npm for the browser driver (web/package.json)");
    }
    let site = target_dir().join("site");
    let build = Command::new(root().join("scripts/web.sh"))
        .env("CARGO_TARGET_DIR", target_dir().join("web"))
        .env("GEOLAB_SITE_DIR", &site)
        .output()
        .unwrap();
    let said = String::from_utf8_lossy(&build.stdout).into_owned()
        + &String::from_utf8_lossy(&build.stderr);
    if !build.status.success() {
        // No wasm32 target (rustup could not reach its server) is a skip; any other
        // failure of the build is the project's.
        if said.contains("rustup target add") && !said.contains("Compiling") {
            return skip(&format!(
                "the wasm32 target could not be installed:\n{said}"
            ));
        }
        panic!("scripts/web.sh failed:\n{said}");
    }
    let size_line = said.lines().find(|l| l.starts_with("site:")).unwrap_or("");
    eprintln!("{size_line}");
    if !root().join("web/node_modules/playwright-core").exists() {
        return skip("web/node_modules has no playwright-core (npm ci in web/ failed)");
    }

    let server = Server::start(&site);
    let out = target_dir().join("web-check");
    let _ = std::fs::remove_dir_all(&out);
    std::fs::create_dir_all(&out).unwrap();
    let ids: Vec<&str> = geolab::lessons::all().iter().map(|l| l.id()).collect();
    let check = Command::new("node")
        .arg(root().join("web/check.mjs"))
        .arg(&server.url)
        .arg(&out)
        .args(&ids)
        .output()
        .unwrap();
    let log = String::from_utf8_lossy(&check.stdout).into_owned()
        + &String::from_utf8_lossy(&check.stderr);
    eprintln!("{log}");
    assert!(check.status.success(), "web/check.mjs failed:\n{log}");
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("web.json")).unwrap()).unwrap();
    let pages = report.as_array().expect("a list of pages");
    // a1 on builtin:bumpy, every lesson's first step, and a2's sweep preset.
    assert_eq!(pages.len(), ids.len() + 2, "{report}");
    for page in pages {
        let id = page["id"].as_str().unwrap();
        let state = page["state"].as_str().unwrap_or("");
        let errors = page["errors"].as_array().unwrap();
        assert!(
            errors.is_empty(),
            "{id}: the console has errors: {errors:?}"
        );
        let lesson = id.split('-').next().unwrap();
        assert!(
            state.starts_with(&format!("shown {lesson} ")),
            "{id}: the page says `{state}`, not that the run is shown"
        );
        // How long it took is reported, not asserted (speed lives in benchmarks): the
        // page must only have drawn a first frame.
        let load = page["load_secs"]
            .as_f64()
            .expect("the lab drew a first frame");
        eprintln!(
            "{id}: first frame after {load:.2} s, shown after {} s",
            page["shown_secs"]
        );
        let png = out.join(format!("web-{id}.png"));
        let variety = canvas_variety(&png);
        // B3's two bodies, far apart, cover about 1.5 % of it.
        assert!(
            variety > 0.002,
            "{id}: the 3D view is blank ({:.1} % of its middle differs from its commonest colour): {}",
            100.0 * variety,
            png.display()
        );
    }
    let a1 = &pages[0];
    assert_eq!(a1["state"], "shown a1 builtin:bumpy", "{a1}");
    // Ctrl+E's zip holds the same files as the desktop's export folder, the viewport
    // picture among them; the OBJ dropped on the page became the mesh.
    let zip = a1["export_zip"].as_str().expect("Ctrl+E gave a download");
    let archive = zip::ZipArchive::new(std::fs::File::open(zip).unwrap()).unwrap();
    let names: Vec<String> = archive
        .file_names()
        .map(|n| n.unwrap().into_owned())
        .collect();
    for file in [
        "run.json",
        "metrics.csv",
        "samples.csv",
        "mesh.obj",
        "report.html",
        "viewport.png",
    ] {
        assert!(
            names.iter().any(|n| n == file),
            "{file} is not in the export: {names:?}"
        );
    }
    assert_eq!(a1["dropped_state"], "shown a1 dropped_cube.obj", "{a1}");
    // The sweep ran all its grid points on the page's one thread, none failing.
    let sweep = pages.last().unwrap();
    let said = sweep["sweep"].as_str().unwrap_or("");
    assert!(
        said.starts_with("9 runs of 9 finished, 0 failed"),
        "{sweep}"
    );
}
