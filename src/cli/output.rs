//! Output stage: every file a run writes goes through one transaction ([`Outputs`]), and
//! standard output tolerates a closed pipe (`flexdyn … --json | head`) but not a full disk.
//!
//! The writer's rules (also in the README, "Output files"):
//!
//! * **All or nothing.** A verb renders everything into memory and stages it
//!   ([`Outputs::stage`]); [`Outputs::commit`] first prepares every file (folders created, each
//!   destination checked, its bytes written to a temporary) and only when all are ready
//!   renames them into place. A failed preparation touches no destination (the
//!   temporaries and the folders it created are removed) and names the path (exit 2).
//! * **Temporaries** are created exclusively (`create_new`: `O_CREAT|O_EXCL`, which does not
//!   follow a link planted at the name) in the destination's folder, under a name with a
//!   64-bit random part, so they cannot be predicted, and a rename (an exchange of names
//!   over an existing file on Linux, see `replace`) puts it in place in one step: a reader
//!   sees the old file or the new one, never half of one.
//! * **Durability is asked for, not assumed.** With `FLEXDYN_FSYNC=1` every temporary is
//!   fsynced before its rename and the folder after it, so the new file survives a power
//!   cut too; by default it is not (as compilers and most tools do): the two fsyncs took
//!   15–20 ms of a 10-joint `simulate --csv` whose own work is 3 ms, and scripts run
//!   flexdyn thousands of times. The rename's atomicity does not depend on them.
//! * **A regular file** (or an absent one) is replaced by the rename; a replaced file keeps
//!   its permission bits.
//! * **A symbolic link** is resolved and the file it points to is replaced; the link is kept
//!   (a dangling link gets its target created). Editors and dotfile managers use links on
//!   purpose; turning one into a file would silently detach it.
//! * **A character device or a FIFO** (`/dev/null`, `/dev/stdout` on a terminal or pipe) is
//!   opened for writing without create or truncate and written directly: it is never
//!   replaced. These are written before any rename, so a failure there leaves every regular
//!   destination as it was. A path that is the file standard output is redirected to
//!   (`--csv /dev/stdout > f`) is written through standard output. Other kinds (a folder, a
//!   block device, a socket) are refused.
//! * **An input is never an output:** a destination that is the same file (device and inode)
//!   as a file this run reads ([`reading`]: the model, `fit --data`) is refused, as are two
//!   outputs of one run that name the same file.

use flexdyn::Error as Failure;
use std::fs::{self, File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// The identity of an existing file: device and inode (or the canonical path off Unix), the
/// same for every name of it (links, `./`, hard links).
#[derive(Clone, Debug, PartialEq, Eq)]
struct Identity(#[cfg(unix)] (u64, u64), #[cfg(not(unix))] PathBuf);

#[cfg(unix)]
fn identity_of(m: &fs::Metadata, _path: &Path) -> Option<Identity> {
    use std::os::unix::fs::MetadataExt;
    Some(Identity((m.dev(), m.ino())))
}

#[cfg(not(unix))]
fn identity_of(_m: &fs::Metadata, path: &Path) -> Option<Identity> {
    fs::canonicalize(path).ok().map(Identity)
}

/// The identity of `path` after following links, if it exists.
fn identity(path: &Path) -> Option<Identity> {
    let m = fs::metadata(path).ok()?;
    identity_of(&m, path)
}

/// The files this process reads, which no output may replace.
static READING: Mutex<Vec<(Identity, PathBuf)>> = Mutex::new(Vec::new());

/// Declare that this run reads `path` (the model file, a data file): an output that is the
/// same file is refused.
pub fn reading(path: &Path) {
    if let Some(id) = identity(path)
        && let Ok(mut r) = READING.lock()
    {
        r.push((id, path.to_path_buf()));
    }
}

fn read_by_this_run(id: &Identity) -> Option<PathBuf> {
    let r = READING.lock().ok()?;
    r.iter().find(|(i, _)| i == id).map(|(_, p)| p.clone())
}

/// The file standard output goes to, when it is a regular file (`> out.txt`).
#[cfg(unix)]
fn stdout_identity() -> Option<Identity> {
    use std::os::fd::AsFd;
    let fd = std::io::stdout().as_fd().try_clone_to_owned().ok()?;
    let m = File::from(fd).metadata().ok()?;
    if !m.is_file() {
        return None;
    }
    identity_of(&m, Path::new("/dev/stdout"))
}

#[cfg(not(unix))]
fn stdout_identity() -> Option<Identity> {
    None
}

/// Follow a chain of symbolic links to the name that is not a link (which may not exist).
fn resolve_links(path: &Path) -> std::io::Result<PathBuf> {
    let mut p = path.to_path_buf();
    for _ in 0..40 {
        match fs::symlink_metadata(&p) {
            Ok(m) if m.file_type().is_symlink() => {
                let target = fs::read_link(&p)?;
                p = if target.is_absolute() {
                    target
                } else {
                    folder_of(&p).join(target)
                };
            }
            _ => return Ok(p),
        }
    }
    Err(std::io::Error::other("too many levels of symbolic links"))
}

/// The folder a path's file lives in (`.` for a bare name).
fn folder_of(path: &Path) -> &Path {
    path.parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."))
}

/// A name nobody can guess: 64 bits from std's randomly keyed hasher (seeded from the
/// operating system's random source per process) over the time, the process and a counter.
fn random_suffix() -> String {
    use std::hash::{BuildHasher, Hasher};
    use std::sync::atomic::{AtomicU64, Ordering};
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let mut h = std::collections::hash_map::RandomState::new().build_hasher();
    let now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos());
    h.write_u128(now);
    h.write_u32(std::process::id());
    h.write_u64(COUNTER.fetch_add(1, Ordering::Relaxed));
    format!("{:016x}", h.finish())
}

/// Create a new file in `dir` exclusively under a name from `names` (retried while the name
/// exists). `O_EXCL` fails on any existing name, a planted symbolic link included, so a
/// file outside `dir` is never opened.
fn create_exclusive(
    dir: &Path,
    names: &mut dyn FnMut() -> String,
) -> std::io::Result<(PathBuf, File)> {
    let mut last = None;
    for _ in 0..16 {
        let path = dir.join(names());
        match OpenOptions::new().write(true).create_new(true).open(&path) {
            Ok(f) => return Ok((path, f)),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => last = Some(e),
            Err(e) => return Err(e),
        }
    }
    Err(last.unwrap_or_else(|| std::io::Error::other("no free temporary name")))
}

/// Where a prepared output goes.
enum Ready {
    /// A complete temporary, to be renamed over `target` (the destination or its link's
    /// target).
    Rename { temp: PathBuf, target: PathBuf },
    /// A device or FIFO, opened for writing (no create, no truncate).
    Direct(File),
    /// The file standard output is redirected to.
    Stdout,
}

struct Staged {
    path: PathBuf,
    bytes: Vec<u8>,
}

/// The files of one run, written all together or not at all (see the module's rules).
#[derive(Default)]
pub struct Outputs {
    staged: Vec<Staged>,
}

impl std::fmt::Debug for Outputs {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_list()
            .entries(self.staged.iter().map(|s| &s.path))
            .finish()
    }
}

impl Outputs {
    pub fn new() -> Self {
        Self::default()
    }

    /// Add `bytes` as the content of `path` (its folder is created at commit if missing).
    pub fn stage(&mut self, path: impl Into<PathBuf>, bytes: impl Into<Vec<u8>>) {
        self.staged.push(Staged {
            path: path.into(),
            bytes: bytes.into(),
        });
    }

    /// `stage` of `dir/name`: a file of a `--plot DIR` folder.
    pub fn stage_in(&mut self, dir: &Path, name: &str, bytes: impl Into<Vec<u8>>) {
        self.stage(dir.join(name), bytes);
    }

    /// Prepare every staged file, then put them all in place; says `wrote PATH` for each.
    /// A preparation that fails leaves every destination as it was; a failure while
    /// committing (rare: a rename refused after its temporary was made) says which files
    /// were already written.
    pub fn commit(self) -> Result<Vec<PathBuf>, Failure> {
        let mut created = Vec::new();
        let mut ready: Vec<(usize, Ready)> = Vec::new();
        let prepared = self.prepare(&mut created, &mut ready);
        if let Err(e) = prepared {
            discard(&mut ready, &created);
            return Err(e);
        }
        // Devices first: a write there can fail (`/dev/full`) and is not undone, but it then
        // leaves every regular destination untouched. Renames last, each one step.
        ready.sort_by_key(|(_, r)| matches!(r, Ready::Rename { .. }));
        let mut written: Vec<PathBuf> = Vec::new();
        let mut pending = ready.into_iter();
        while let Some((i, r)) = pending.next() {
            let s = &self.staged[i];
            let done = match r {
                // A FIFO or `/dev/stdout` whose reader went away (`--csv /dev/stdout | head`)
                // ends quietly, as standard output does.
                Ready::Direct(mut f) => quiet_pipe(f.write_all(&s.bytes).and_then(|()| f.flush())),
                Ready::Stdout => {
                    let mut out = std::io::stdout().lock();
                    quiet_pipe(out.write_all(&s.bytes).and_then(|()| out.flush()))
                }
                Ready::Rename { temp, target } => {
                    let r = replace(&temp, &target);
                    if r.is_err() {
                        let _ = fs::remove_file(&temp);
                    } else if durable() {
                        sync_folder(folder_of(&target));
                    }
                    r
                }
            };
            if let Err(e) = done {
                let mut rest: Vec<(usize, Ready)> = pending.collect();
                discard(&mut rest, &[]);
                let mut msg = format!("cannot write {}: {e}", s.path.display());
                if written.is_empty() {
                    msg += " (no file was written)";
                } else {
                    let list: Vec<String> =
                        written.iter().map(|p| p.display().to_string()).collect();
                    msg += &format!("; already written: {}", list.join(", "));
                }
                if !rest.is_empty() {
                    let list: Vec<String> = rest
                        .iter()
                        .map(|(i, _)| self.staged[*i].path.display().to_string())
                        .collect();
                    msg += &format!("; not written: {}", list.join(", "));
                }
                return Err(Failure::Io(msg));
            }
            note(&format!("wrote {}", s.path.display()));
            written.push(s.path.clone());
        }
        Ok(written)
    }

    /// Check every destination and make every temporary; `ready` and `created` record what
    /// to undo on failure.
    fn prepare(
        &self,
        created: &mut Vec<PathBuf>,
        ready: &mut Vec<(usize, Ready)>,
    ) -> Result<(), Failure> {
        let stdout = stdout_identity();
        for (i, s) in self.staged.iter().enumerate() {
            let shown = s.path.display();
            let fail = |why: String| Failure::Io(format!("cannot write {shown}: {why}"));
            ensure_folder(folder_of(&s.path), created)?;
            let r = match fs::metadata(&s.path) {
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                    // Absent, or a dangling link: create the file the link names.
                    let target = resolve_links(&s.path).map_err(|e| fail(e.to_string()))?;
                    ensure_folder(folder_of(&target), created)?;
                    temporary(&target, &s.bytes, None).map_err(|e| fail(e.to_string()))?
                }
                Err(e) => return Err(fail(e.to_string())),
                Ok(m) => {
                    let id = identity_of(&m, &s.path);
                    if let Some(id) = &id
                        && let Some(input) = read_by_this_run(id)
                    {
                        return Err(fail(format!(
                            "it is {}, which this run reads; choose another name",
                            input.display()
                        )));
                    }
                    let kind = m.file_type();
                    if m.is_file() && id.is_some() && id == stdout {
                        Ready::Stdout
                    } else if m.is_file() {
                        let target = resolve_links(&s.path).map_err(|e| fail(e.to_string()))?;
                        if identity(&target) != id {
                            return Err(fail(format!(
                                "its link resolves to {}, which is not the same file",
                                target.display()
                            )));
                        }
                        temporary(&target, &s.bytes, Some(m.permissions()))
                            .map_err(|e| fail(e.to_string()))?
                    } else if m.is_dir() {
                        return Err(fail("it is a folder".into()));
                    } else if is_char_device_or_fifo(&kind) {
                        Ready::Direct(open_direct(&s.path).map_err(fail)?)
                    } else {
                        return Err(fail(
                            "not a regular file, a character device or a FIFO".into(),
                        ));
                    }
                }
            };
            if let Ready::Rename { target, .. } = &r {
                let twin = ready.iter().find(
                    |(_, o)| matches!(o, Ready::Rename { target: t, .. } if same_place(t, target)),
                );
                if let Some((j, _)) = twin {
                    let other = self.staged[*j].path.display().to_string();
                    ready.push((i, r));
                    return Err(fail(format!(
                        "the same file as {other}, another output of this run"
                    )));
                }
            }
            ready.push((i, r));
        }
        Ok(())
    }
}

/// A closed pipe is the reader's choice, not a failure.
fn quiet_pipe(r: std::io::Result<()>) -> std::io::Result<()> {
    match r {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        r => r,
    }
}

/// Two destination names of one folder and file name (folders compared canonically).
fn same_place(a: &Path, b: &Path) -> bool {
    let canon = |p: &Path| {
        fs::canonicalize(folder_of(p))
            .ok()
            .map(|d| d.join(p.file_name().unwrap_or_default()))
    };
    match (canon(a), canon(b)) {
        (Some(x), Some(y)) => x == y,
        _ => a == b,
    }
}

/// Open a device or FIFO for writing. No create, no truncate: opening cannot destroy
/// anything. A FIFO nobody reads is refused rather than waited on: the first open does not
/// block (`O_NONBLOCK` fails with ENXIO without a reader), the second, with a reader
/// present, gives an ordinary blocking handle.
#[cfg(unix)]
fn open_direct(path: &Path) -> Result<File, String> {
    use std::os::unix::fs::OpenOptionsExt;
    let probe = OpenOptions::new()
        .write(true)
        .custom_flags(libc::O_NONBLOCK)
        .open(path)
        .map_err(|e| {
            if e.raw_os_error() == Some(libc::ENXIO) {
                "a FIFO that nobody reads".to_string()
            } else {
                e.to_string()
            }
        })?;
    let f = OpenOptions::new()
        .write(true)
        .open(path)
        .map_err(|e| e.to_string())?;
    drop(probe);
    Ok(f)
}

#[cfg(not(unix))]
fn open_direct(path: &Path) -> Result<File, String> {
    OpenOptions::new()
        .write(true)
        .open(path)
        .map_err(|e| e.to_string())
}

#[cfg(unix)]
fn is_char_device_or_fifo(kind: &fs::FileType) -> bool {
    use std::os::unix::fs::FileTypeExt;
    kind.is_char_device() || kind.is_fifo()
}

#[cfg(not(unix))]
fn is_char_device_or_fifo(_kind: &fs::FileType) -> bool {
    false
}

/// Create `dir` and its missing ancestors, recording each one made (to remove on failure).
fn ensure_folder(dir: &Path, created: &mut Vec<PathBuf>) -> Result<(), Failure> {
    let mut missing = Vec::new();
    let mut d = Some(dir);
    while let Some(p) = d.filter(|p| !p.as_os_str().is_empty()) {
        match fs::symlink_metadata(p) {
            Ok(_) => break,
            Err(_) => missing.push(p.to_path_buf()),
        }
        d = p.parent();
    }
    if let Ok(m) = fs::metadata(dir)
        && !m.is_dir()
    {
        return Err(Failure::Io(format!(
            "cannot write into {}: it is not a folder",
            dir.display()
        )));
    }
    for p in missing.iter().rev() {
        match fs::create_dir(p) {
            Ok(()) => created.push(p.clone()),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists && p.is_dir() => {}
            Err(e) => {
                return Err(Failure::Io(format!("cannot create {}: {e}", p.display())));
            }
        }
    }
    Ok(())
}

/// Put `temp` in place of `target` in one step. Over an existing file on Linux the names are
/// exchanged (`renameat2(RENAME_EXCHANGE)`, as atomic as a rename) and the old file, now at
/// the temporary name, is unlinked: a plain rename over an existing file makes ext4 start
/// writing the new file's blocks at once (its `auto_da_alloc` guard against zero-length files
/// after a crash), 0.6 ms of a 4 ms run. Durability is `FLEXDYN_FSYNC`'s job, not a side
/// effect. Where exchange is not supported (or there is no old file) it is a rename.
fn replace(temp: &Path, target: &Path) -> std::io::Result<()> {
    #[cfg(target_os = "linux")]
    {
        use rustix::fs::{CWD, RenameFlags, renameat_with};
        use rustix::io::Errno;
        match renameat_with(CWD, temp, CWD, target, RenameFlags::EXCHANGE) {
            Ok(()) => return fs::remove_file(temp),
            // No old file, or a file system without exchange: a plain rename.
            Err(Errno::NOENT | Errno::INVAL | Errno::NOSYS | Errno::OPNOTSUPP | Errno::XDEV) => {}
            Err(e) => return Err(e.into()),
        }
    }
    fs::rename(temp, target)
}

/// Whether outputs are made durable (`FLEXDYN_FSYNC` set to anything but empty or `0`).
fn durable() -> bool {
    std::env::var_os("FLEXDYN_FSYNC").is_some_and(|v| !v.is_empty() && v != "0")
}

/// `bytes` in an exclusive temporary beside `target` (fsynced when [`durable`]).
fn temporary(
    target: &Path,
    bytes: &[u8],
    permissions: Option<fs::Permissions>,
) -> std::io::Result<Ready> {
    let name = target
        .file_name()
        .map_or_else(|| "out".into(), |n| n.to_string_lossy().into_owned());
    let (temp, mut file) = create_exclusive(folder_of(target), &mut || {
        format!(".{name}.{}.tmp", random_suffix())
    })?;
    let written = (|| {
        if let Some(p) = permissions {
            file.set_permissions(p)?;
        }
        file.write_all(bytes)?;
        if durable() { file.sync_all() } else { Ok(()) }
    })();
    match written {
        Ok(()) => Ok(Ready::Rename {
            temp,
            target: target.to_path_buf(),
        }),
        Err(e) => {
            let _ = fs::remove_file(&temp);
            Err(e)
        }
    }
}

/// Undo a preparation: remove the temporaries, then the folders made for them (deepest
/// first; only if still empty).
fn discard(ready: &mut Vec<(usize, Ready)>, created: &[PathBuf]) {
    for (_, r) in ready.drain(..) {
        if let Ready::Rename { temp, .. } = r {
            let _ = fs::remove_file(temp);
        }
    }
    for d in created.iter().rev() {
        let _ = fs::remove_dir(d);
    }
}

/// Make a rename durable (best effort: not every system can open a folder).
fn sync_folder(dir: &Path) {
    #[cfg(unix)]
    if let Ok(d) = File::open(dir) {
        let _ = d.sync_all();
    }
    #[cfg(not(unix))]
    let _ = dir;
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

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!(
            "flexdyn-output-{tag}-{}-{}",
            std::process::id(),
            random_suffix()
        ));
        fs::create_dir_all(&d).expect("scratch folder");
        d
    }

    #[test]
    fn temporary_names_differ_every_time() {
        let names: std::collections::HashSet<String> = (0..1000).map(|_| random_suffix()).collect();
        assert_eq!(names.len(), 1000);
    }

    /// A link planted at the temporary's name is not followed: the exclusive create fails on
    /// it, the next name is taken, and the link's target is untouched.
    #[cfg(unix)]
    #[test]
    fn a_planted_link_at_the_temporary_name_is_not_followed() {
        let d = scratch("planted");
        let victim = d.join("victim");
        fs::write(&victim, "precious").expect("victim");
        std::os::unix::fs::symlink(&victim, d.join(".o.csv.guess.tmp")).expect("link");
        let mut names = ["guess", "fresh"].into_iter();
        let (path, mut f) = create_exclusive(&d, &mut || {
            format!(".o.csv.{}.tmp", names.next().unwrap_or("other"))
        })
        .expect("a free name after the planted one");
        f.write_all(b"new").expect("write");
        assert_eq!(path, d.join(".o.csv.fresh.tmp"));
        assert_eq!(fs::read_to_string(&victim).expect("read"), "precious");
        let _ = fs::remove_dir_all(&d);
    }

    #[test]
    fn a_failed_preparation_touches_nothing_and_removes_what_it_made() {
        let d = scratch("all-or-nothing");
        fs::write(d.join("old.csv"), "old").expect("old");
        fs::write(d.join("afile"), "not a folder").expect("afile");
        let mut o = Outputs::new();
        o.stage(d.join("old.csv"), "new");
        o.stage(d.join("new/deeper/x.svg"), "<svg/>");
        o.stage_in(&d.join("afile"), "y.svg", "<svg/>");
        let e = o.commit().expect_err("afile is no folder");
        assert!(e.to_string().contains("afile"), "{e}");
        assert_eq!(fs::read_to_string(d.join("old.csv")).expect("read"), "old");
        let mut left: Vec<String> = fs::read_dir(&d)
            .expect("list")
            .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
            .collect();
        left.sort();
        assert_eq!(
            left,
            ["afile", "old.csv"],
            "no temporary or new folder is left"
        );
        let _ = fs::remove_dir_all(&d);
    }

    #[test]
    fn two_outputs_on_one_file_are_refused() {
        let d = scratch("twice");
        let mut o = Outputs::new();
        o.stage(d.join("a.svg"), "1");
        o.stage(d.join("./a.svg"), "2");
        assert!(o.commit().is_err());
        assert!(!d.join("a.svg").exists());
        let _ = fs::remove_dir_all(&d);
    }
}
