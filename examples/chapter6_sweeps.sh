#!/usr/bin/env bash
# The seed's chapter VI parameter studies, each one `flexdyn sweep`: the root loci and mode
# curves of README "Parameter studies" (written into docs/figures/, or the folder given).
#   bash examples/chapter6_sweeps.sh [OUT_DIR]
# Runs the flexdyn on PATH, or set FLEXDYN=target/release/flexdyn.
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:-docs/figures}"
flexdyn="${FLEXDYN:-flexdyn}"

# 6.2 Rotor inertia from the nominal to 10⁴ times it: the free poles go to the colocated zeros.
"$flexdyn" sweep examples/seed_arm.flex --param Ir --from 1x --to 1e4x --points 200 --log \
    --plot "$out"
# 6.3 Viscous friction of the rotor from the nominal to 10³ times it (joint damping fixed).
"$flexdyn" sweep examples/seed_arm_friction.flex --param cr --from 1x --to 1e3x --points 200 \
    --log --plot "$out"
# 6.5 Reducer stiffness from 360000 (rigid) to 200 N·m/rad (nominal 3400), harmonic drive.
"$flexdyn" sweep examples/harmonic_drive.flex --param Ke --from "360000 [N*m/rad]" \
    --to "200 [N*m/rad]" --points 200 --log --plot "$out"
