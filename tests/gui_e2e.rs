//! The real binary with a real window: `geolab gui --screenshot` under a display
//! (Xvfb, started here when none is set; `.ci/run` installs it), and the no-display
//! message.

#![expect(
    clippy::unwrap_used,
    reason = "test helpers panic on failure by design"
)]

use std::collections::HashMap;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

const GEOLAB: &str = env!("CARGO_BIN_EXE_geolab");

/// An Xvfb server that is stopped when dropped.
struct Xvfb(Child);

impl Drop for Xvfb {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// A display to run on: `$DISPLAY`, or a private Xvfb. `None` (skip) only outside CI.
fn display() -> Option<(String, Option<Xvfb>)> {
    if let Ok(d) = std::env::var("DISPLAY")
        && !d.is_empty()
    {
        return Some((d, None));
    }
    // `-displayfd 1`: Xvfb picks a free display itself and writes its number to
    // stdout once it accepts connections (no guessing, no race with stale sockets or
    // lock files that killed servers leave behind).
    let spawned = Command::new("Xvfb")
        .args([
            "-displayfd",
            "1",
            "-screen",
            "0",
            "1280x800x24",
            "-nolisten",
            "tcp",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn();
    let mut child = match spawned {
        Ok(c) => c,
        Err(e) => {
            // `.ci/run` sets GEOLAB_REQUIRE_GUI=1: there a missing X server is a failure,
            // not a skip.
            let required = std::env::var("GEOLAB_REQUIRE_GUI").is_ok_and(|v| v == "1")
                || std::env::var_os("CI").is_some();
            assert!(
                !required,
                "GEOLAB_REQUIRE_GUI=1 (or CI) needs Xvfb: apt-get install xvfb ({e})"
            );
            eprintln!("SKIPPED: no DISPLAY and no Xvfb ({e}); install xvfb to run this test");
            return None;
        }
    };
    let stdout = child.stdout.take().unwrap();
    let server = Xvfb(child);
    let (sender, receiver) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let mut line = String::new();
        let _ = std::io::BufRead::read_line(&mut std::io::BufReader::new(stdout), &mut line);
        let _ = sender.send(line);
    });
    let line = receiver
        .recv_timeout(Duration::from_secs(20))
        .expect("Xvfb did not report a display within 20 s");
    let number: u32 = line
        .trim()
        .parse()
        .unwrap_or_else(|_| panic!("Xvfb did not start (it wrote {line:?})"));
    Some((format!(":{number}"), Some(server)))
}

/// Runs geolab with a deadline; returns (status code, stderr).
fn run_with_deadline(mut command: Command, deadline: Duration) -> (Option<i32>, String) {
    let mut child = command
        .stderr(Stdio::piped())
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    let start = Instant::now();
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            let mut err = String::new();
            use std::io::Read;
            child
                .stderr
                .take()
                .unwrap()
                .read_to_string(&mut err)
                .unwrap();
            return (status.code(), err);
        }
        if start.elapsed() > deadline {
            let _ = child.kill();
            panic!("geolab did not finish within {deadline:?}");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

#[test]
fn screenshot_of_lesson_a3_is_a_real_picture() {
    let Some((display, _server)) = display() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("a3.png");
    let mut command = Command::new(GEOLAB);
    command
        .args([
            "gui",
            "--lesson",
            "a3",
            "--mesh",
            "builtin:bumpy",
            "--screenshot",
        ])
        .arg(&png)
        .env("DISPLAY", display)
        .env_remove("WAYLAND_DISPLAY")
        .env("XDG_RUNTIME_DIR", dir.path());
    // The user's data folder: an automated run leaves it as it was.
    let home = tempfile::tempdir().unwrap();
    command
        .env("HOME", home.path())
        .env("XDG_DATA_HOME", home.path().join("data"))
        .env("XDG_CONFIG_HOME", home.path().join("config"));
    let (code, err) = run_with_deadline(command, Duration::from_secs(180));
    assert_eq!(code, Some(0), "{err}");
    let saved: Vec<_> = walk(home.path());
    assert!(saved.is_empty(), "the screenshot run wrote {saved:?}");
    let image = image::open(&png).unwrap().to_rgba8();
    assert!(
        image.width() >= 800 && image.height() >= 600,
        "{}×{}",
        image.width(),
        image.height()
    );
    // Not blank: many colours, and the most common one (the background) is far from
    // covering everything.
    let mut counts: HashMap<[u8; 4], usize> = HashMap::new();
    for p in image.pixels() {
        *counts.entry(p.0).or_default() += 1;
    }
    let total = (image.width() * image.height()) as usize;
    let most = counts.values().copied().max().unwrap();
    assert!(counts.len() > 500, "only {} colours", counts.len());
    assert!(
        most < total * 7 / 10,
        "one colour covers {most} of {total} pixels"
    );
}

#[test]
fn without_a_display_the_gui_says_how_to_use_the_cli() {
    let mut command = Command::new(GEOLAB);
    command.env_remove("DISPLAY").env_remove("WAYLAND_DISPLAY");
    let (code, err) = run_with_deadline(command, Duration::from_secs(30));
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("no display") && err.contains("geolab run"),
        "{err}"
    );
}

/// Every file under `dir`, depth first.
fn walk(dir: &std::path::Path) -> Vec<std::path::PathBuf> {
    let mut files = Vec::new();
    for entry in std::fs::read_dir(dir).into_iter().flatten().flatten() {
        let path = entry.path();
        if path.is_dir() {
            files.extend(walk(&path));
        } else {
            files.push(path);
        }
    }
    files
}
