//! Fuzz stage on stable Rust: the fuzz target's property (fuzz/check_one.rs) on the seed
//! corpus (fuzz/seeds/) and on a deterministic stream of mutations of it. The libFuzzer run
//! (fuzz/run.sh, cargo-fuzz on nightly flags) is for long local runs; this is what CI runs:
//! no extra tool to install, no sanitizer build.
//!
//! - `corpus_replays_clean`: every seed and every saved regression (fuzz/regressions/), always.
//! - `mutations_of_the_corpus` (ignored by default; `.ci/run` runs it with `--ignored`):
//!   `FLEXDYN_FUZZ_ITERS` mutated inputs (default 20000) from seed `FLEXDYN_FUZZ_SEED`. The
//!   input being checked is written to target/fuzz-current.flex first, so that a crash that
//!   kills the process (a stack overflow) still leaves it; a panic copies it to
//!   target/fuzz-crash-SEED-ITER.flex. Save a fixed crash under fuzz/regressions/.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

#[path = "../../fuzz/check_one.rs"]
mod check_one;

fn fuzz_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../fuzz")
}

fn target_dir() -> PathBuf {
    std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../target"))
}

/// The files of a folder, sorted by name (deterministic order); none if it is absent.
fn files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut out: Vec<(String, Vec<u8>)> = entries
        .filter_map(Result::ok)
        .filter(|e| e.path().is_file() && e.file_name() != "README.md")
        .map(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            (name, std::fs::read(e.path()).expect("read a corpus file"))
        })
        .collect();
    out.sort();
    out
}

fn seeds() -> Vec<(String, Vec<u8>)> {
    let s = files(&fuzz_dir().join("seeds"));
    assert!(s.len() >= 5, "the seed corpus fuzz/seeds/ is missing");
    s
}

/// libFuzzer dictionary lines: `"token"` with `\xNN`, `\\` and `\"` escapes.
fn dictionary() -> Vec<Vec<u8>> {
    let text = std::fs::read_to_string(fuzz_dir().join("flex.dict")).expect("fuzz/flex.dict");
    text.lines()
        .filter_map(|l| l.trim().strip_prefix('"')?.strip_suffix('"').map(unescape))
        .collect()
}

fn unescape(s: &str) -> Vec<u8> {
    let b = s.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'\\'
            && b.get(i + 1) == Some(&b'x')
            && let Some(v) = s
                .get(i + 2..i + 4)
                .and_then(|h| u8::from_str_radix(h, 16).ok())
        {
            out.push(v);
            i += 4;
            continue;
        }
        if b[i] == b'\\' && i + 1 < b.len() {
            out.push(b[i + 1]);
            i += 2;
            continue;
        }
        out.push(b[i]);
        i += 1;
    }
    out
}

/// xorshift64*: a fixed, dependency-free stream (the same seed gives the same inputs).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

const MAX_LEN: usize = 4096; // as fuzz/run.sh's -max_len

/// Values where numerics break: extremes, zero, signs, malformed literals.
const NUMBERS: &[&[u8]] = &[
    b"0",
    b"-1",
    b"1e300",
    b"1e-300",
    b"1e999",
    b"1e-400",
    b"-0",
    b".5",
    b"1e",
    b"99999999999999999999",
];

/// One to four stacked mutations of `input`, in the manner of libFuzzer's mutators.
fn mutate(rng: &mut Rng, input: &[u8], corpus: &[(String, Vec<u8>)], dict: &[Vec<u8>]) -> Vec<u8> {
    let mut v = input.to_vec();
    for _ in 0..1 + rng.below(4) {
        let n = v.len();
        let at = rng.below(n + 1);
        match rng.below(11) {
            0 if n > 0 => {
                let i = rng.below(n);
                v[i] ^= 1 << rng.below(8);
            }
            1 if n > 0 => {
                let i = rng.below(n);
                v[i] = rng.next() as u8;
            }
            2 => v.insert(at, rng.next() as u8),
            3 if n > 0 => {
                let from = rng.below(n);
                let len = 1 + rng.below(16.min(n - from));
                v.drain(from..from + len);
            }
            4 if n > 0 => {
                let from = rng.below(n);
                let len = 1 + rng.below(64.min(n - from));
                let piece = v[from..from + len].to_vec();
                let to = rng.below(v.len() + 1);
                v.splice(to..to, piece);
            }
            5 => {
                let t = &dict[rng.below(dict.len())];
                v.splice(at..at, t.iter().copied());
            }
            6 => {
                // Splice: the head of this input, the tail of another.
                let other = &corpus[rng.below(corpus.len())].1;
                let from = rng.below(other.len() + 1);
                v.truncate(at);
                v.extend_from_slice(&other[from..]);
            }
            7 => v.truncate(at),
            8 => {
                // Swap two lines.
                let mut lines: Vec<Vec<u8>> =
                    v.split(|&c| c == b'\n').map(<[u8]>::to_vec).collect();
                if lines.len() > 1 {
                    let (i, j) = (rng.below(lines.len()), rng.below(lines.len()));
                    lines.swap(i, j);
                    v = lines.join(&b'\n');
                }
            }
            9 => {
                // Replace a number by an extreme one.
                let digits: Vec<usize> = (0..n).filter(|&i| v[i].is_ascii_digit()).collect();
                if !digits.is_empty() {
                    let s = digits[rng.below(digits.len())];
                    let mut e = s;
                    while e < v.len() && (v[e].is_ascii_alphanumeric() || v[e] == b'.') {
                        e += 1;
                    }
                    let num = NUMBERS[rng.below(NUMBERS.len())];
                    v.splice(s..e, num.iter().copied());
                }
            }
            _ => {
                // Nesting: a run of parentheses or unary minus.
                let k = 1 + rng.below(64);
                let c = if rng.below(2) == 0 { b'(' } else { b'-' };
                v.splice(at..at, std::iter::repeat_n(c, k));
            }
        }
        v.truncate(MAX_LEN);
    }
    v
}

#[test]
fn corpus_replays_clean() {
    let mut all = seeds();
    all.extend(files(&fuzz_dir().join("regressions")));
    for (name, data) in &all {
        let r = std::panic::catch_unwind(|| check_one::check_one(data));
        assert!(r.is_ok(), "fuzz corpus file {name} fails the fuzz property");
    }
}

#[test]
#[ignore = "the mutation loop: run by .ci/run with --ignored (about a minute)"]
fn mutations_of_the_corpus() {
    let iters: u64 = std::env::var("FLEXDYN_FUZZ_ITERS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(20_000);
    let seed: u64 = std::env::var("FLEXDYN_FUZZ_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(11);
    let corpus = seeds();
    let dict = dictionary();
    let mut rng = Rng(seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1);
    let target = target_dir();
    std::fs::create_dir_all(&target).expect("target dir");
    let current = target.join("fuzz-current.flex");
    let start = Instant::now();
    let mut slowest = (Duration::ZERO, 0);
    for i in 0..iters {
        let base = &corpus[rng.below(corpus.len())].1;
        let input = mutate(&mut rng, base, &corpus, &dict);
        std::fs::write(&current, &input).expect("write the current input");
        let t = Instant::now();
        let r = std::panic::catch_unwind(|| check_one::check_one(&input));
        let took = t.elapsed();
        if took > slowest.0 {
            slowest = (took, i);
        }
        if r.is_err() {
            let keep = target.join(format!("fuzz-crash-{seed}-{i}.flex"));
            std::fs::write(&keep, &input).expect("keep the crash");
            panic!(
                "iteration {i} (seed {seed}) fails the fuzz property: {}",
                keep.display()
            );
        }
        // libFuzzer's -timeout=1, with room for a loaded machine and opt-level 1.
        if took > Duration::from_secs(10) {
            let keep = target.join(format!("fuzz-slow-{seed}-{i}.flex"));
            std::fs::write(&keep, &input).expect("keep the slow input");
            panic!("iteration {i} took {took:?}: {}", keep.display());
        }
    }
    let _ = std::fs::remove_file(&current);
    eprintln!(
        "{iters} mutated inputs in {:.1} s; slowest {:?} (iteration {})",
        start.elapsed().as_secs_f64(),
        slowest.0,
        slowest.1
    );
}
