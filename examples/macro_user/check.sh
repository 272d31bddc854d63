#!/usr/bin/env bash
# A user's crate against flexdyn::model!: it builds and prints the seed's poles; an edit of
# the model file makes the next build regenerate; an undefined name fails the build with
# file:line:col. `--timing` also measures what the 11-DOF chain adds to a release build.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
cd "$here"
export CARGO_TERM_COLOR=never
# One target directory for this crate and its scratch copy, so dependencies build once.
export CARGO_TARGET_DIR="$here/target"

cargo build --quiet
out="$(cargo run --quiet)"
grep -q -- "-250.0298" <<<"$out" || { echo "FAIL: the seed's 250 rad/s pole is missing"; echo "$out"; exit 1; }
grep -q -- "seed_ritz (5 DOF): lowest flexible pole" <<<"$out" || { echo "FAIL: no seed_ritz pole"; echo "$out"; exit 1; }
# The loop from generated code: the runtime simulates the model!-generated arm and prints
# what `flexdyn simulate --csv` writes for the file, to 1e-9 of each column's peak; the PD
# law as a Rust closure (integrated at rtol 1e-10) matches the same law in a .flex
# experiment (propagated exactly as a closed-loop linear system) to 1e-5 of each peak.
tmpcsv="$(mktemp -d)"
# The workspace's own target and test profile: `cargo test` (run before this script in
# .ci/run) built the binary there, so this builds nothing more.
flexdyn=(env CARGO_TARGET_DIR="$here/../../target" cargo run --quiet --profile test --manifest-path "$here/../../Cargo.toml" --bin flexdyn --)
cargo run --quiet -- simulate >"$tmpcsv/generated.csv"
"${flexdyn[@]}" simulate ../seed_arm.flex --csv "$tmpcsv/cli.csv" 2>/dev/null
cargo run --quiet -- pd >"$tmpcsv/pd_rust.csv"
"${flexdyn[@]}" simulate ../seed_arm_pd.flex --experiment hold --csv "$tmpcsv/pd_cli.csv" 2>/dev/null
python3 - "$tmpcsv" <<'PY'
import csv, sys
d = sys.argv[1]
def same(a, b, tol):
    A = list(csv.reader(open(f"{d}/{a}"))); B = list(csv.reader(open(f"{d}/{b}")))
    assert A[0] == B[0], f"{a} vs {b}: columns {A[0]} vs {B[0]}"
    assert len(A) == len(B), f"{a} vs {b}: {len(A)} vs {len(B)} rows"
    for j, name in enumerate(A[0]):
        x = [float(r[j]) for r in A[1:]]; y = [float(r[j]) for r in B[1:]]
        peak = max(max(abs(v) for v in y), 1e-300)
        worst = max(abs(p - q) for p, q in zip(x, y)) / peak
        assert worst <= tol, f"{a} vs {b}: column {name} differs by {worst:.2e} of its peak"
    print(f"ok: {a} equals {b} to {tol:g} of each column's peak ({len(A) - 1} samples)")
same("generated.csv", "cli.csv", 1e-9)
same("pd_rust.csv", "pd_cli.csv", 1e-5)
PY
# The chain with continuous links: the generated module's lowest flexible pole (gravity off)
# is the command line's, for the same file with g0 = 0, to the 6 decimals it prints (1e-6 relative).
sed 's/^param g0  = 9.81 \[m\/s^2\]/param g0  = 0 [m\/s^2]/' ../two_link_arm.flex >"$tmpcsv/arm0.flex"
grep -q '^param g0  = 0 ' "$tmpcsv/arm0.flex" || { echo "FAIL: could not turn gravity off in two_link_arm.flex"; exit 1; }
"${flexdyn[@]}" analyze "$tmpcsv/arm0.flex" --json >"$tmpcsv/arm0.json"
python3 - "$tmpcsv/arm0.json" "$out" <<'PY'
import json, re, sys
poles = json.load(open(sys.argv[1]))["poles"]
want = min((p for p in poles if p[1] > 1e-9), key=lambda p: p[1])
m = re.search(r"two_link_arm \(19 DOF\): lowest flexible pole (\S+) ([+-]\S+)i", sys.argv[2])
assert m, "no two_link_arm pole in the output:\n" + sys.argv[2]
got = (float(m.group(1)), float(m.group(2)))
err = abs(complex(*got) - complex(*want)) / abs(complex(*want))
assert err <= 1e-6, f"two_link_arm: generated {got} vs command line {want} ({err:.1e})"
print(f"ok: the generated two-link chain's lowest flexible pole {got[0]:.6f}{got[1]:+.6f}i is the command line's ({err:.1e})")
PY
rm -rf "$tmpcsv"
cargo clippy --quiet --all-features -- -D warnings
echo "ok: builds, runs, prints the seed's poles, seed_ritz's and two_link_arm's first flexible poles; clippy -D warnings clean (pedantic, missing_docs)"

# A scratch copy with its own model file, to edit.
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
mkdir -p "$tmp/src"
cp ../seed_arm.flex "$tmp/arm.flex"
cp ../seed_ritz.flex "$tmp/ritz.flex"
cp ../seed_arm_pd.flex "$tmp/pd.flex"
cp ../two_link_arm.flex "$tmp/two_link_arm.flex"
sed -e 's|"\.\./seed_arm\.flex"|"arm.flex"|' -e 's|"\.\./seed_ritz\.flex"|"ritz.flex"|' \
    -e 's|"\.\./seed_arm_pd\.flex"|"pd.flex"|' -e 's|"\.\./two_link_arm\.flex"|"two_link_arm.flex"|' \
    src/main.rs >"$tmp/src/main.rs"
sed -e "s|path = \"\.\./\.\.\"|path = \"$here/../..\"|" -e 's|^name = "macro_user"|name = "macro_user_scratch"|' \
    Cargo.toml >"$tmp/Cargo.toml"
cd "$tmp"
cargo build --quiet
log="$(cargo build 2>&1)"
if grep -q "Compiling" <<<"$log"; then echo "FAIL: an unchanged model rebuilt"; echo "$log"; exit 1; fi
before="$(cargo run --quiet)"

# Edit the model: half the payload. The next build must recompile the crate.
sed -i 's|^param mc  = 6.1 \[kg\]|param mc  = 3.05 [kg]|' arm.flex
log="$(cargo build 2>&1)"
grep -q "Compiling macro_user_scratch" <<<"$log" || { echo "FAIL: editing arm.flex did not rebuild"; echo "$log"; exit 1; }
after="$(cargo run --quiet)"
[ "$before" != "$after" ] || { echo "FAIL: the rebuilt program prints the same"; exit 1; }
echo "ok: an unchanged model does not rebuild; editing it rebuilds the crate and changes the results"

# An undefined name: the build fails at the macro with file:line:col and the name.
sed -i 's|mass = rho \* h \* e \* l|mass = rhoo * h * e * l|' arm.flex
if log="$(cargo build 2>&1)"; then echo "FAIL: a model with an undefined name built"; exit 1; fi
grep -q "arm.flex:15:12: unknown name \`rhoo\`" <<<"$log" || { echo "FAIL: no located error"; echo "$log"; exit 1; }
echo "ok: an undefined name fails the build:"
grep -A3 "arm.flex:15:12" <<<"$log" | sed 's/^/    /'

if [ "${1:-}" = "--timing" ]; then
    cd "$here"
    cargo build --release --quiet
    secs() {
        local t0 t1
        touch src/main.rs
        t0=$(date +%s.%N)
        cargo build --release --quiet "$@"
        t1=$(date +%s.%N)
        awk "BEGIN { printf \"%.2f\", $t1 - $t0 }"
    }
    # Warm both configurations, then time rebuilds of this crate alone.
    cargo build --release --quiet --features uniform10
    a=$(secs); b=$(secs --features uniform10); a2=$(secs); b2=$(secs --features uniform10)
    echo "release rebuild of the crate: seed_arm only ${a}s, ${a2}s; with uniform10 ${b}s, ${b2}s"
fi
