//! Input and output failures of the command (issue 11): a model that is not a regular file is
//! refused at once (a FIFO without a writer does not block), output that cannot be written is
//! an error, and a full stderr is no panic; the writer's rules (src/cli/output.rs): a link
//! destination keeps the link, a device or FIFO is written and never replaced, the model is
//! never an output, a run's files are all written or none, temporaries are not predictable.
//! Also two small items of issue 16: `--csv` creates its folder, and the time column is clean.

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

/// A fresh folder for one test.
fn scratch(tag: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("flexdyn-io-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("scratch folder");
    d
}

/// The names in a folder, sorted.
fn names(dir: &std::path::Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .expect("list")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

fn simulate_csv(model: &str, csv: &std::path::Path) -> std::process::Output {
    let mut c = flexdyn();
    c.args(["simulate", model, "--csv"]).arg(csv);
    run(c, Duration::from_secs(60))
}

const CSV_HEADER: &str = "t,rotor,load_angle,torque\n";

#[cfg(unix)]
#[test]
fn a_link_destination_keeps_the_link_and_replaces_its_target() {
    let d = scratch("link");
    std::fs::write(d.join("target.csv"), "old").expect("target");
    std::os::unix::fs::symlink("target.csv", d.join("link.csv")).expect("link");
    // A dangling link gets its target created, the link kept too.
    std::os::unix::fs::symlink("created.csv", d.join("dangling.csv")).expect("link");
    for name in ["link.csv", "dangling.csv"] {
        let out = simulate_csv("examples/seed_arm.flex", &d.join(name));
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let meta = std::fs::symlink_metadata(d.join(name)).expect("meta");
        assert!(meta.file_type().is_symlink(), "{name} is still a link");
    }
    for target in ["target.csv", "created.csv"] {
        let text = std::fs::read_to_string(d.join(target)).expect("target");
        assert!(text.starts_with(CSV_HEADER), "{target} holds the CSV");
        assert_eq!(text.lines().count(), 2002);
    }
    assert_eq!(
        names(&d),
        ["created.csv", "dangling.csv", "link.csv", "target.csv"],
        "no temporary left"
    );
    let _ = std::fs::remove_dir_all(&d);
}

/// The old writer's temporary was `.NAME.PID.tmp`, opened with a plain create: a link planted
/// there as soon as the process starts made it overwrite the link's target. Now the name has
/// a random part and is created exclusively (the exclusive create itself is tested on a
/// planted name in src/cli/output.rs).
#[cfg(unix)]
#[test]
fn a_link_planted_at_a_guessable_temporary_name_is_not_followed() {
    let d = scratch("planted");
    let victim = d.join("victim.txt");
    std::fs::write(&victim, "precious").expect("victim");
    let mut c = flexdyn();
    c.args(["simulate", "examples/seed_arm.flex", "--csv"])
        .arg(d.join("o.csv"))
        .stdout(Stdio::null())
        .stderr(Stdio::null());
    let mut child = c.spawn().expect("spawn");
    let planted = d.join(format!(".o.csv.{}.tmp", child.id()));
    std::os::unix::fs::symlink(&victim, &planted).expect("plant");
    assert!(child.wait().expect("wait").success());
    assert_eq!(
        std::fs::read_to_string(&victim).expect("victim"),
        "precious"
    );
    let text = std::fs::read_to_string(d.join("o.csv")).expect("csv");
    assert!(text.starts_with(CSV_HEADER));
    assert_eq!(
        names(&d),
        [
            planted.file_name().unwrap().to_string_lossy().as_ref(),
            "o.csv",
            "victim.txt"
        ],
        "only the planted link and the output"
    );
    let _ = std::fs::remove_dir_all(&d);
}

#[cfg(unix)]
#[test]
fn a_device_or_a_fifo_is_written_and_never_replaced() {
    use std::os::unix::fs::FileTypeExt;
    let out = simulate_csv("examples/seed_arm.flex", std::path::Path::new("/dev/null"));
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let meta = std::fs::symlink_metadata("/dev/null").expect("meta");
    assert!(
        meta.file_type().is_char_device(),
        "/dev/null is still a device"
    );

    let d = scratch("fifo");
    let fifo = d.join("f.csv");
    if !Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .is_ok_and(|s| s.success())
    {
        return;
    }
    // Nobody reads: refused at once, not waited on.
    let out = simulate_csv("examples/seed_arm.flex", &fifo);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("nobody reads"));
    // A reader: the CSV goes through the FIFO, which stays a FIFO.
    let reader = {
        let fifo = fifo.clone();
        std::thread::spawn(move || std::fs::read_to_string(fifo).expect("read the FIFO"))
    };
    // The reader must be waiting before the writer probes; retry briefly until it is.
    let mut ok = false;
    for _ in 0..100 {
        let out = simulate_csv("examples/seed_arm.flex", &fifo);
        if out.status.success() {
            ok = true;
            break;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    assert!(ok, "the FIFO was never written");
    let text = reader.join().expect("reader");
    assert!(text.starts_with(CSV_HEADER));
    assert_eq!(text.lines().count(), 2002);
    assert!(
        std::fs::symlink_metadata(&fifo)
            .expect("meta")
            .file_type()
            .is_fifo()
    );
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn an_output_that_is_the_model_is_refused_and_the_model_kept() {
    let d = scratch("self");
    let model = d.join("m.flex");
    std::fs::copy("examples/seed_arm.flex", &model).expect("copy");
    let before = std::fs::read(&model).expect("read");
    // The same file under another spelling is the same file.
    let out = simulate_csv(model.to_str().expect("utf-8"), &d.join(".").join("m.flex"));
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("which this run reads"), "{err}");
    assert_eq!(
        std::fs::read(&model).expect("read"),
        before,
        "the model is untouched"
    );
    assert_eq!(names(&d), ["m.flex"]);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_failing_output_leaves_every_other_as_it_was() {
    let d = scratch("all-or-nothing");
    std::fs::write(d.join("afile"), "a file, not a folder").expect("afile");
    std::fs::write(d.join("old.csv"), "old").expect("old");
    for csv in ["old.csv", "new.csv"] {
        let mut c = flexdyn();
        c.args(["simulate", "examples/seed_arm.flex", "--csv"])
            .arg(d.join(csv))
            .arg("--plot")
            .arg(d.join("afile"));
        let out = run(c, Duration::from_secs(60));
        assert_eq!(out.status.code(), Some(2));
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("afile"), "the path is named: {err}");
        assert!(!err.contains("wrote"), "{err}");
    }
    assert_eq!(
        std::fs::read_to_string(d.join("old.csv")).expect("old"),
        "old"
    );
    assert_eq!(
        names(&d),
        ["afile", "old.csv"],
        "new.csv not made, no temporary left"
    );

    // The second Bode plot's name is taken by a folder: the first is not written either.
    let p = d.join("P");
    std::fs::create_dir_all(p.join("bode_torque_load_angle.svg")).expect("blocker");
    let mut c = flexdyn();
    c.args(["analyze", "examples/seed_arm.flex", "--plot"])
        .arg(&p);
    let out = run(c, Duration::from_secs(60));
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("bode_torque_load_angle.svg"));
    assert_eq!(names(&p), ["bode_torque_load_angle.svg"]);
    // Unblocked, both are written: the test above failed for the blocker's sake alone.
    std::fs::remove_dir(p.join("bode_torque_load_angle.svg")).expect("unblock");
    let mut c = flexdyn();
    c.args(["analyze", "examples/seed_arm.flex", "--plot"])
        .arg(&p);
    assert!(run(c, Duration::from_secs(60)).status.success());
    assert_eq!(
        names(&p),
        ["bode_torque_load_angle.svg", "bode_torque_rotor.svg"]
    );
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn codegen_to_a_full_device_is_an_error() {
    let Ok(full) = std::fs::OpenOptions::new().write(true).open("/dev/full") else {
        return;
    };
    let mut c = flexdyn();
    c.args(["codegen", "examples/seed_arm.flex"]);
    let out = c.stdout(full).stderr(Stdio::piped()).output().expect("run");
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("cannot write to standard output"));
}

/// A reader that stops early (`| head`) is no failure: exit 0, nothing on stderr. The JSON
/// and the CSV of a run (~100 kB) are larger than a pipe's buffer (64 kB), so their write
/// meets the closed pipe; codegen's (~17 kB) may or may not.
#[test]
fn a_closed_pipe_ends_quietly_with_success() {
    use std::io::Read;
    for args in [
        &["simulate", "examples/seed_arm.flex", "--json"][..],
        &["simulate", "examples/seed_arm.flex", "--csv", "/dev/stdout"][..],
        &["codegen", "examples/seed_arm.flex"][..],
    ] {
        let mut child = flexdyn()
            .args(args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("spawn");
        let mut first = [0u8; 16];
        child
            .stdout
            .take()
            .expect("stdout")
            .read_exact(&mut first)
            .expect("the start of the output");
        // The read end is dropped here: the rest of the output meets a closed pipe.
        let out = child.wait_with_output().expect("wait");
        assert_eq!(out.status.code(), Some(0), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!err.contains("error"), "{args:?}: {err}");
    }
}

#[test]
fn csv_into_a_missing_folder_creates_it() {
    let d = scratch("folder");
    let csv = d.join("out").join("deeper").join("x.csv");
    let out = simulate_csv("examples/seed_arm.flex", &csv);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        std::fs::read_to_string(&csv)
            .expect("csv")
            .starts_with(CSV_HEADER)
    );
    let _ = std::fs::remove_dir_all(&d);
}

/// Times are k·dt (dt = 1 ms here); the column must read as the decimal k/1000, built here
/// from integers, not from the floating-point product, which prints 282 of the 2,001 times
/// with a tail (9 × 0.001 = 0.009000000000000001).
#[test]
fn the_csv_time_column_holds_clean_decimals() {
    let d = scratch("times");
    let csv = d.join("t.csv");
    let out = simulate_csv("examples/seed_arm.flex", &csv);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&csv).expect("csv");
    let decimal = |k: usize| {
        let s = format!("{}.{:03}", k / 1000, k % 1000);
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    };
    let mut ugly_products = 0;
    for (k, line) in text.lines().skip(1).enumerate() {
        let t = line.split(',').next().expect("t");
        assert_eq!(t, decimal(k), "sample {k}");
        if format!("{}", k as f64 * 0.001) != decimal(k) {
            ugly_products += 1;
        }
    }
    assert_eq!(text.lines().count(), 2002);
    assert!(
        ugly_products > 100,
        "the test sees the case it is about: {ugly_products}"
    );
    let _ = std::fs::remove_dir_all(&d);
}
