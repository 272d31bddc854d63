//! Input and output failures of the command (issue 11, the part done so far): a model that is
//! not a regular file is refused at once (a FIFO without a writer does not block), output
//! that cannot be written is an error, and a full stderr is no panic.

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn flexdyn() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_flexdyn"));
    c.current_dir(env!("CARGO_MANIFEST_DIR"));
    c
}

/// Run with a deadline; a hang is a failure, not a stuck test.
fn run(mut c: Command, limit: Duration) -> std::process::Output {
    let mut child = c
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn");
    let start = Instant::now();
    loop {
        if child.try_wait().expect("wait").is_some() {
            return child.wait_with_output().expect("output");
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            panic!("flexdyn did not finish within {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn a_fifo_or_a_device_is_refused_at_once() {
    let dir = std::env::temp_dir().join(format!("flexdyn-fifo-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let fifo = dir.join("model.flex");
    let made = Command::new("mkfifo").arg(&fifo).status();
    if made.is_ok_and(|s| s.success()) {
        let mut c = flexdyn();
        c.arg("check").arg(&fifo);
        let out = run(c, Duration::from_secs(10));
        assert_eq!(out.status.code(), Some(2));
        assert!(String::from_utf8_lossy(&out.stderr).contains("not a regular file"));
    }
    let _ = std::fs::remove_dir_all(&dir);
    let mut c = flexdyn();
    c.args(["check", "/dev/zero"]);
    let out = run(c, Duration::from_secs(10));
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn output_to_a_full_device_is_an_error_and_a_full_stderr_no_panic() {
    let Ok(full) = std::fs::OpenOptions::new().write(true).open("/dev/full") else {
        return; // not on this system
    };
    let mut c = flexdyn();
    c.args(["analyze", "examples/seed_arm.flex", "--json"]);
    c.stdout(full.try_clone().expect("clone"));
    let out = c.stderr(Stdio::piped()).output().expect("run");
    assert_eq!(
        out.status.code(),
        Some(2),
        "lost output must not be success"
    );
    assert!(String::from_utf8_lossy(&out.stderr).contains("cannot write to standard output"));
    // Diagnostics to a full stderr: the exit code still says what happened (2), no panic (101).
    let mut c = flexdyn();
    c.args(["check", "tests/bad/ritz_degree_too_low.flex"]);
    let out = c.stderr(full).stdout(Stdio::null()).output().expect("run");
    assert_eq!(out.status.code(), Some(2));
}
