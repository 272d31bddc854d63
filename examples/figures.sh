#!/usr/bin/env bash
# The reviewed figures of docs/figures/ (one of each plot kind), regenerated from the bundled
# examples: Bode plot and pole–zero map (analyze), time run with its inputs (simulate),
# convergence and colocated Bode overlay (compare), measured against fitted (fit, on a record
# from simulate), and the HTML report with its screenshot. Root loci and mode curves come
# from examples/chapter6_sweeps.sh. Usage: examples/figures.sh [FLEXDYN] [OUT]
set -euo pipefail
cd "$(dirname "$0")/.."
flexdyn="${1:-target/debug/flexdyn}"
out="${2:-docs/figures}"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
"$flexdyn" analyze examples/seed_arm.flex --plot "$tmp/a" >/dev/null
cp "$tmp/a/bode_torque_load_angle.svg" "$tmp/a/pz_torque_load_angle.svg" "$out/"
"$flexdyn" simulate examples/harmonic_drive.flex --linear --plot "$tmp/lin" >/dev/null
cp "$tmp/lin/harmonic_drive_pulses_Ts.svg" "$out/harmonic_drive_Ts_linear.svg"
"$flexdyn" simulate examples/harmonic_drive.flex --nonlinear --plot "$tmp/dry" >/dev/null
cp "$tmp/dry/harmonic_drive_pulses_Ts.svg" "$out/harmonic_drive_Ts_dry_friction.svg"
"$flexdyn" simulate examples/seed_arm.flex --plot "$tmp/s" --csv "$tmp/record.csv" >/dev/null
cp "$tmp/s/seed_arm_bang_bang_load_angle.svg" "$out/"
"$flexdyn" simulate examples/two_link_arm.flex --at "shoulder=0" --plot "$tmp/arm" >/dev/null
cp "$tmp/arm/two_link_arm_swing_q2.svg" "$tmp/arm/two_link_arm_swing_Ts.svg" "$out/"
"$flexdyn" compare examples/seed_arm.flex --plot "$tmp/c" >/dev/null
cp "$tmp/c/convergence.svg" "$tmp/c/bode_overlay_colocated.svg" "$out/"
"$flexdyn" fit examples/seed_arm.flex --data "$tmp/record.csv" --pair torque:load_angle \
    --plot "$tmp/f" >/dev/null
cp "$tmp/f/fit_torque_load_angle.svg" "$out/"
"$flexdyn" report examples/seed_arm.flex -o "$tmp/seed_arm.html"
if command -v chromium >/dev/null; then
    chromium --headless --disable-gpu --no-sandbox --hide-scrollbars \
        --screenshot="$(pwd)/docs/report.png" --window-size=1200,2000 "file://$tmp/seed_arm.html" \
        2>/dev/null
fi
