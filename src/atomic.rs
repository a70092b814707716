//! Output files that are written safely. A regular file is written atomically: to a
//! temporary file beside it, which replaces it only once everything was written and
//! flushed, so an interrupted export never leaves a half-written file where a good one
//! was. A symbolic link is followed (its target is replaced, the link stays); anything
//! that is not a regular file (a pipe, `/dev/stdout`, a character device) is written
//! straight through and never replaced; `-` is standard output.

use std::fs::{File, OpenOptions};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// How an output path will be written.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum OutputKind {
    /// Standard output (`-`).
    Stdout,
    /// A regular file, new or replaced atomically: the resolved path (links followed).
    File(PathBuf),
    /// Something else that exists (a pipe, a device): written straight through.
    Stream(PathBuf),
}

impl OutputKind {
    /// Whether rewriting it would append rather than replace (a stream or stdout).
    pub fn is_stream(&self) -> bool {
        !matches!(self, Self::File(_))
    }
}

/// The path a chain of symbolic links ends at (the path itself when it is not a link;
/// a dangling link's target, which will be created).
fn resolve_links(path: &Path) -> std::io::Result<PathBuf> {
    let mut p = path.to_path_buf();
    for _ in 0..40 {
        match std::fs::symlink_metadata(&p) {
            Ok(m) if m.file_type().is_symlink() => {
                let target = std::fs::read_link(&p)?;
                p = if target.is_absolute() {
                    target
                } else {
                    p.parent().unwrap_or(Path::new(".")).join(target)
                };
            }
            _ => return Ok(p),
        }
    }
    Err(std::io::Error::other(
        "too many levels of symbolic links (a loop?)",
    ))
}

/// How `path` will be written (see the module docs); an error for a folder, or a link
/// loop. Commands call it before their work, so that a bad output fails at once.
pub fn output_kind(path: &Path) -> std::io::Result<OutputKind> {
    if path.as_os_str() == "-" || path == Path::new("/dev/stdout") {
        return Ok(OutputKind::Stdout);
    }
    // The kernel's own links (`/dev/fd/N`, `/proc/self/fd/N`, `/dev/stderr`) name open
    // files: a pipe, or a file the shell opened for `>` or `>>`. Replacing their target
    // would destroy what the shell set up: they are written straight through.
    if path.starts_with("/dev") || path.starts_with("/proc") {
        return match std::fs::metadata(path) {
            Ok(m) if m.is_dir() => Err(std::io::Error::new(
                std::io::ErrorKind::IsADirectory,
                "it is a folder, not a file: name a file in it",
            )),
            _ => Ok(OutputKind::Stream(path.to_owned())),
        };
    }
    let target = resolve_links(path)?;
    match std::fs::metadata(&target) {
        Ok(m) if m.is_dir() => Err(std::io::Error::new(
            std::io::ErrorKind::IsADirectory,
            "it is a folder, not a file: name a file in it",
        )),
        Ok(m) if !m.is_file() => Ok(OutputKind::Stream(target)),
        _ => Ok(OutputKind::File(target)),
    }
}

/// The longest file name most file systems take (ext4, XFS, APFS, NTFS: 255 bytes).
pub const MAX_NAME_BYTES: usize = 255;

/// What a temporary name adds to the target's: `.` + `.tmp-` + pid, nanoseconds and a
/// counter (at most 10 + 9 + 20 digits and two dashes).
const TEMPORARY_SUFFIX_BYTES: usize = 1 + 5 + 10 + 1 + 9 + 1 + 20;

/// A new temporary file beside the target, created with `create_new` (never an
/// existing file or link), under a name no other write uses.
fn create_temporary(dir: &Path, name: &str) -> std::io::Result<(File, PathBuf)> {
    use std::sync::atomic::{AtomicU64, Ordering};
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let nanos = crate::platform::SystemTime::now()
        .duration_since(crate::platform::UNIX_EPOCH)
        .map_or(0, |d| d.subsec_nanos());
    // The name's start, cut (at a character boundary) so that the temporary name
    // keeps within the file systems' 255-byte limit whatever the target's length.
    let mut stem = name;
    while stem.len() > MAX_NAME_BYTES - TEMPORARY_SUFFIX_BYTES {
        let mut end = stem.len() - 1;
        while !stem.is_char_boundary(end) {
            end -= 1;
        }
        stem = &stem[..end];
    }
    loop {
        let k = COUNTER.fetch_add(1, Ordering::Relaxed);
        let tmp = dir.join(format!(".{stem}.tmp-{}-{nanos}-{k}", std::process::id()));
        match OpenOptions::new().write(true).create_new(true).open(&tmp) {
            Ok(file) => return Ok((file, tmp)),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
            Err(e) => return Err(e),
        }
    }
}

/// What was written where there is no file system (the web page), in the order
/// written; a path written again replaces its bytes.
static MEMORY_FILES: Mutex<Vec<(PathBuf, Vec<u8>)>> = Mutex::new(Vec::new());

/// Writes `path` through `write` into [`MEMORY_FILES`] (all at once: a failed write
/// leaves what was there).
fn write_to_memory(
    path: &Path,
    write: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> std::io::Result<()> {
    let mut bytes = Vec::new();
    write(&mut bytes)?;
    let mut files = MEMORY_FILES
        .lock()
        .map_err(|_| std::io::Error::other("the in-memory files were poisoned"))?;
    match files.iter_mut().find(|(p, _)| p == path) {
        Some((_, old)) => *old = bytes,
        None => files.push((path.to_path_buf(), bytes)),
    }
    Ok(())
}

/// Takes every file written under `dir` where there is no file system (the web page):
/// each path relative to `dir`, with its bytes, in the order first written. Empty on
/// the desktop, where the files are on disk.
pub fn take_written(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let Ok(mut files) = MEMORY_FILES.lock() else {
        return Vec::new();
    };
    files
        .extract_if(.., |(p, _)| p.starts_with(dir))
        .filter_map(|(p, b)| Some((p.strip_prefix(dir).ok()?.to_path_buf(), b)))
        .collect()
}

/// Opens `path` to read: every reader of a user's file opens it here. Where there is
/// no file system (the web page) that is an error saying what to do instead.
pub fn open_file(path: &Path) -> std::io::Result<File> {
    if !crate::platform::FILE_SYSTEM {
        return Err(no_files());
    }
    File::open(path)
}

/// What `path` is (without opening it: a pipe's writer is not taken), with the same
/// error as [`open_file`] where there is no file system.
pub fn file_metadata(path: &Path) -> std::io::Result<std::fs::Metadata> {
    if !crate::platform::FILE_SYSTEM {
        return Err(no_files());
    }
    std::fs::metadata(path)
}

/// The web page's answer to a file named by its path.
fn no_files() -> std::io::Error {
    std::io::Error::new(
        std::io::ErrorKind::Unsupported,
        "the web page has no files to open by name: meshes come from the built-ins, or an OBJ dropped on the page or chosen with Open file…; a file by its path needs the desktop lab",
    )
}

/// The bytes of `path`: from the disk, or where there is no file system (the web
/// page) from what geolab wrote there and has not handed over yet.
pub fn read_written(path: &Path) -> std::io::Result<Vec<u8>> {
    if crate::platform::FILE_SYSTEM {
        return std::fs::read(path);
    }
    MEMORY_FILES
        .lock()
        .ok()
        .and_then(|files| {
            files
                .iter()
                .find(|(p, _)| p == path)
                .map(|(_, b)| b.clone())
        })
        .ok_or_else(|| std::io::Error::from(std::io::ErrorKind::NotFound))
}

/// Makes `dir` and its parents (nothing to make where there is no file system: the
/// in-memory files need no folders).
pub fn create_dir_all(dir: &Path) -> std::io::Result<()> {
    if crate::platform::FILE_SYSTEM {
        std::fs::create_dir_all(dir)
    } else {
        Ok(())
    }
}

/// Writes `path` through `write` (see the module docs for links, pipes, devices and
/// `-`); a regular file atomically. Where there is no file system (the web page) the
/// file is kept in memory for [`take_written`].
pub fn write_atomic(
    path: &Path,
    write: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> std::io::Result<()> {
    if !crate::platform::FILE_SYSTEM {
        return write_to_memory(path, write);
    }
    let target = match output_kind(path)? {
        OutputKind::Stdout => {
            let mut w = BufWriter::new(std::io::stdout().lock());
            write(&mut w)?;
            return w.flush();
        }
        OutputKind::Stream(target) => {
            // Appending keeps what a `>>` redirection already holds.
            let mut w = BufWriter::new(OpenOptions::new().append(true).open(target)?);
            write(&mut w)?;
            return w.flush();
        }
        OutputKind::File(target) => target,
    };
    let dir = match target.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let name = target
        .file_name()
        .ok_or_else(|| std::io::Error::other("the path names no file"))?;
    // A fresh name each time, created exclusively: a link planted at the temporary
    // name is never followed.
    let (file, tmp) = create_temporary(dir, &name.to_string_lossy())?;
    let result = (|| {
        let mut w = BufWriter::new(file);
        write(&mut w)?;
        w.flush()?;
        w.into_inner().map_err(|e| e.into_error())?.sync_all()?;
        std::fs::rename(&tmp, &target)
    })();
    if result.is_err() {
        // Best effort: the temporary file is ours and useless now.
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Reads the whole of `path`, at most `limit` bytes: a longer input (a file, or a
/// device or pipe whose size its metadata does not tell, `/dev/zero`) fails with
/// [`std::io::ErrorKind::FileTooLarge`] after reading `limit + 1` bytes, so no read is
/// unbounded.
pub fn read_capped(path: &Path, limit: u64) -> std::io::Result<Vec<u8>> {
    use std::io::Read;
    let mut bytes = Vec::new();
    open_file(path)?.take(limit + 1).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > limit {
        return Err(std::io::Error::new(
            std::io::ErrorKind::FileTooLarge,
            format!("it holds more than {limit} bytes"),
        ));
    }
    Ok(bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn without_a_file_system_writes_wait_in_memory_for_their_folder() {
        let dir = Path::new("memory-test/2026_a1");
        write_to_memory(&dir.join("run.json"), |w| w.write_all(b"{}")).unwrap();
        write_to_memory(Path::new("memory-test/other.csv"), |w| w.write_all(b"x")).unwrap();
        write_to_memory(&dir.join("series/a.csv"), |w| w.write_all(b"1")).unwrap();
        // Written again: replaced, in its first place. A failed write changes nothing.
        write_to_memory(&dir.join("run.json"), |w| w.write_all(b"{\"a\":1}")).unwrap();
        assert!(
            write_to_memory(&dir.join("series/a.csv"), |_| Err(std::io::Error::other(
                "x"
            )))
            .is_err()
        );
        let taken = take_written(dir);
        assert_eq!(
            taken,
            vec![
                (PathBuf::from("run.json"), b"{\"a\":1}".to_vec()),
                (PathBuf::from("series/a.csv"), b"1".to_vec()),
            ]
        );
        // Taken once; the other folder's file stays, and "" takes what is left.
        assert!(take_written(dir).is_empty());
        write_to_memory(Path::new("model.safetensors"), |w| w.write_all(b"m")).unwrap();
        assert_eq!(take_written(Path::new("memory-test")).len(), 1);
        assert_eq!(
            take_written(Path::new("")),
            vec![(PathBuf::from("model.safetensors"), b"m".to_vec())]
        );
    }

    #[test]
    fn failed_write_keeps_the_old_file() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.txt");
        write_atomic(&p, |w| w.write_all(b"good")).unwrap();
        let err = write_atomic(&p, |w| {
            w.write_all(b"half")?;
            Err(std::io::Error::other("boom"))
        });
        assert!(err.is_err());
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "good");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[cfg(unix)]
    #[test]
    fn links_are_followed_and_streams_written_through() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("real.csv");
        std::fs::write(&target, "old").unwrap();
        let link = dir.path().join("link.csv");
        std::os::unix::fs::symlink("real.csv", &link).unwrap();
        write_atomic(&link, |w| w.write_all(b"new")).unwrap();
        assert!(
            std::fs::symlink_metadata(&link)
                .unwrap()
                .file_type()
                .is_symlink()
        );
        assert_eq!(std::fs::read_to_string(&target).unwrap(), "new");
        // A dangling link: its target is created, the link kept.
        let dangling = dir.path().join("dangling.csv");
        std::os::unix::fs::symlink("made.csv", &dangling).unwrap();
        write_atomic(&dangling, |w| w.write_all(b"made")).unwrap();
        assert_eq!(
            std::fs::read_to_string(dir.path().join("made.csv")).unwrap(),
            "made"
        );
        assert!(
            std::fs::symlink_metadata(&dangling)
                .unwrap()
                .file_type()
                .is_symlink()
        );
        // A device is written through, not replaced.
        let null = Path::new("/dev/null");
        assert_eq!(
            output_kind(null).unwrap(),
            OutputKind::Stream(null.to_owned())
        );
        write_atomic(null, |w| w.write_all(b"gone")).unwrap();
        assert!(!std::fs::metadata(null).unwrap().is_file());
        // A folder is refused; `-` is standard output.
        assert!(write_atomic(dir.path(), |w| w.write_all(b"x")).is_err());
        assert_eq!(output_kind(Path::new("-")).unwrap(), OutputKind::Stdout);
        // Nothing but the files named above was left in the folder.
        let mut names: Vec<String> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        assert_eq!(names, ["dangling.csv", "link.csv", "made.csv", "real.csv"]);
    }
}
