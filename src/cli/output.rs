//! Output stage: files written atomically (temporary file and rename) and standard output
//! that tolerates a closed pipe (`flexdyn … --json | head`).

use flexdyn::Error as Failure;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Write a file through a temporary in the same directory and a rename: never half-written,
/// and nothing left behind on failure.
pub fn write_streamed(
    path: &Path,
    fill: &dyn Fn(&mut dyn Write) -> std::io::Result<()>,
) -> std::io::Result<()> {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("out");
    let tmp = dir.join(format!(".{name}.{}.tmp", std::process::id()));
    let result = (|| {
        let file = std::fs::File::create(&tmp)?;
        let mut w = std::io::BufWriter::new(file);
        fill(&mut w)?;
        let file = w.into_inner().map_err(|e| e.into_error())?;
        file.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// `write_streamed` of a string.
pub fn write_atomic(path: &Path, text: &str) -> std::io::Result<()> {
    write_streamed(path, &|w| w.write_all(text.as_bytes()))
}

/// Create `dir` if needed and write `name` in it atomically. An unwritable place is the
/// user's argument, not a numerical failure: `Failure::Io` (exit 2).
pub fn write_file(dir: &Path, name: &str, text: &str) -> Result<PathBuf, Failure> {
    std::fs::create_dir_all(dir)
        .map_err(|e| Failure::Io(format!("cannot create {}: {e}", dir.display())))?;
    let path = dir.join(name);
    write_atomic(&path, text)
        .map_err(|e| Failure::Io(format!("cannot write {}: {e}", path.display())))?;
    Ok(path)
}

/// Print to standard output. A reader that went away (a closed pipe, `flexdyn … | head`)
/// ends the output quietly; any other failure (a full disk) is an error, so that lost output
/// is never reported as success.
pub fn stdout(text: &str) -> Result<(), Failure> {
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        Err(e) => Err(Failure::Io(format!("cannot write to standard output: {e}"))),
    }
}

/// Print to standard error without panicking when it cannot be written (`2>/dev/full`):
/// diagnostics are best effort there, the exit code still says what happened.
pub fn stderr(text: &str) {
    let mut err = std::io::stderr().lock();
    let _ = err.write_all(text.as_bytes()).and_then(|()| err.flush());
}

/// One line on standard error: a note, a warning or `wrote FILE`.
pub fn note(line: &str) {
    stderr(&format!("{line}\n"));
}
