#!/usr/bin/env python3
"""Hostile-input harness for the flexdyn release binary (issue 11, "Done when").

Generates a fixed, seeded set of adversarial cases (mangled models, numeric extremes, bounds,
blow-up experiments, command-line misuse, file-system misuse), runs each against the binary in
its own scratch directory with a timeout and an address-space limit, and classifies what went
wrong. Python 3.11, standard library only. See tests/hostile/README.md for the rules.

    python3 tests/hostile/hostile.py            # every case
    python3 tests/hostile/hostile.py --quick    # the ~100-case subset for CI-like use
    python3 tests/hostile/hostile.py --list     # names only
    python3 tests/hostile/hostile.py --only 'fs/output-is-input'   # a regex over names

Exit status: 0 when every class count is 0, 1 otherwise (2 for a harness usage error).
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import os
import random
import re
import resource
import shlex
import shutil
import signal
import stat
import subprocess
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"
SEED = 11  # the number; change it and every generated case changes
HERE = Path(__file__).resolve().parent

# Classes, in the order they are reported. The first six are the "Done when"; the rest
# are its other items that a run can see from outside.
CLASSES = {
    "panic": "exit 101, 'panicked' on stderr, killed by a signal, or an exit code outside 0/1/2",
    "hang": "still running at the timeout (killed)",
    "oom": "address-space limit hit ('memory allocation of N bytes failed') or file-size limit",
    "unlocated": "exit 2 on a fault of a file, and some `error:` has no `--> FILE:LINE:COL` "
    "into that file or no caret line",
    "files": "an input changed, a failing run left or changed a file, a success replaced a "
    "link/device/FIFO or left stray files, an output is partial, or output lost with exit 0",
    "nonfinite": "exit 0 with inf/nan in stdout, CSV or SVG, or null/NaN/Infinity in JSON",
    "refused": "a valid input the run must accept failed",
    "control": "raw control bytes (other than tab/newline) on stderr or stdout text",
    "silent": "non-zero exit with nothing on stderr",
}


# ----------------------------------------------------------------------------------------
# Cases
# ----------------------------------------------------------------------------------------


@dataclasses.dataclass
class Case:
    """One run of the binary. Paths are relative to the scratch directory (the run's cwd)."""

    name: str
    argv: list[str]
    files: dict[str, bytes] = dataclasses.field(default_factory=dict)
    # ("dir", p) ("symlink", p, target) ("hardlink", p, existing) ("fifo", p)
    # ("chmod", p, mode) ("sparse", p, size) ("mknod", p, major, minor)  [root only]
    special: list[tuple] = dataclasses.field(default_factory=list)
    concerns: list[str] = dataclasses.field(default_factory=list)  # exit 2 must locate these
    inputs: list[str] = dataclasses.field(default_factory=list)  # must never change
    outputs: list[str] = dataclasses.field(default_factory=list)  # may change on success only
    stdout_to: str | None = None  # e.g. "/dev/full"; None: captured and scanned
    stderr_to: str | None = None
    must_succeed: bool = False
    prep: list[list[str]] = dataclasses.field(default_factory=list)  # runs before the case
    plant_tmp: list[tuple[str, str]] = dataclasses.field(default_factory=list)  # (output, victim)
    quick: bool = False

    @property
    def group(self) -> str:
        return self.name.split("/", 1)[0]

    def needs_root(self) -> bool:
        return any(s[0] == "mknod" for s in self.special)


def examples() -> dict[str, str]:
    return {p.stem: p.read_text() for p in sorted(EXAMPLES.glob("*.flex"))}


def model_case(name, text, verb, *, extra=(), must_succeed=False, quick=False, model="m.flex",
               data: dict[str, bytes] | None = None):
    """A case whose subject is the model file: its faults must be located."""
    if isinstance(text, str):
        text = text.encode("utf-8", "surrogateescape")
    files = {model: text}
    outputs: list[str] = []
    argv = [verb, model]
    if verb == "simulate-csv":
        argv = ["simulate", model, "--csv", "out.csv", "--json"]
        outputs = ["out.csv"]
    elif verb == "analyze":
        argv = ["analyze", model, "--json"]
    elif verb == "analyze-text":
        argv = ["analyze", model]
    elif verb == "analyze-plot":
        argv = ["analyze", model, "--plot", "plots"]
        outputs = ["plots"]
    argv += list(extra)
    for a in ("--csv", "--plot", "--write"):
        if a in extra:
            outputs.append(extra[extra.index(a) + 1])
    if data:
        files.update(data)
    return Case(name, argv, files, concerns=[model], inputs=list(files), outputs=outputs,
                must_succeed=must_succeed, quick=quick)


NUMBER = re.compile(rb"(?<![A-Za-z_0-9.])(\d+\.?\d*(?:e-?\d+)?)")
PARAM = re.compile(r"^(param\s+(\w+)\s*=\s*)([^\[#\n]+?)(\s*(?:\[[^\]\n]*\])?\s*(?:#.*)?)$", re.M)


def set_param(text: str, name: str, value: str) -> str:
    def sub(m):
        return m.group(1) + value + m.group(4) if m.group(2) == name else m.group(0)

    return PARAM.sub(sub, text)


def set_experiment_input(text: str, expr: str, extra_lines=()) -> str:
    """Replace the first experiment's first input expression (the line after `sample`)."""
    lines = text.split("\n")
    out, done = [], False
    for i, line in enumerate(lines):
        if not done and re.match(r"\s*sample\s*=", line):
            out.append(line)
            j = i + 1
            m = re.match(r"(\s*)(\w+)\s*=", lines[j])
            out.extend(f"{m.group(1)}{e}" for e in extra_lines)
            lines[j] = f"{m.group(1)}{m.group(2)} = {expr}" if expr else lines[j]
            done = True
            continue
        out.append(line)
    return "\n".join(out)


def gen_mangled(ex: dict[str, str]) -> list[Case]:
    cases = []
    verbs = ["check", "check", "check", "analyze", "simulate-csv", "codegen"]
    for stem, text in ex.items():
        rng = random.Random(f"{SEED}:mangle:{stem}")
        lines = text.split("\n")
        raw = text.encode()
        muts: list[tuple[str, bytes]] = []
        for _ in range(4):
            i = rng.randrange(len(lines))
            muts.append((f"delete-line-{i + 1}", "\n".join(lines[:i] + lines[i + 1:]).encode()))
        for _ in range(3):
            i = rng.randrange(len(lines))
            muts.append((f"duplicate-line-{i + 1}",
                         "\n".join(lines[:i + 1] + lines[i:]).encode()))
        for _ in range(3):
            i, j = sorted(rng.sample(range(len(lines)), 2))
            s = lines[:]
            s[i], s[j] = s[j], s[i]
            muts.append((f"swap-lines-{i + 1}-{j + 1}", "\n".join(s).encode()))
        for _ in range(3):
            k = rng.randrange(1, len(raw))
            muts.append((f"truncate-{k}", raw[:k]))
        for _ in range(3):
            k, n = rng.randrange(len(raw)), rng.randrange(1, 17)
            junk = bytes(rng.randrange(256) for _ in range(n))
            muts.append((f"random-bytes-{k}-{n}", raw[:k] + junk + raw[k:]))
        for _ in range(2):
            k = rng.randrange(len(raw))
            muts.append((f"flip-byte-{k}", raw[:k] + bytes([raw[k] ^ (1 << rng.randrange(8))])
                         + raw[k + 1:]))
        muts.append(("crlf", raw.replace(b"\n", b"\r\n")))
        # Control characters in a value, where a diagnostic echoes the line.
        pl = [i for i, l in enumerate(lines) if l.startswith("param ")]
        if pl:
            i = pl[rng.randrange(len(pl))]
            for tag, c in [("nul", "\x00"), ("formfeed", "\x0c"), ("combining", "\u0301"),
                           ("escape-seq", " \x1b]0;title\x07\x1b[2J ")]:
                s = lines[:]
                at = s[i].index("=") + 2
                s[i] = s[i][:at] + s[i][at:].replace(" ", c, 1) if " " in s[i][at:] \
                    else s[i] + c
                muts.append((f"control-{tag}-line-{i + 1}", "\n".join(s).encode()))
        nums = list(NUMBER.finditer(raw))
        for huge in [b"1e999", b"9" * 400, b"1e-400", b"1e"]:
            m = nums[rng.randrange(len(nums))]
            muts.append((f"number-{huge[:8].decode()}-at-{m.start()}",
                         raw[:m.start()] + huge + raw[m.end():]))
        for idx, (tag, body) in enumerate(muts):
            verb = verbs[rng.randrange(len(verbs))]
            cases.append(model_case(f"mangled/{stem}/{tag}/{verb}", body, verb,
                                    quick=(idx % 9 == 0 and stem in ("seed_arm", "two_link"))))
        # A byte-order mark before a valid file (issue 11, item 9): must still be valid.
        cases.append(model_case(f"mangled/{stem}/bom/check", b"\xef\xbb\xbf" + raw, "check",
                                must_succeed=True, quick=stem == "seed_arm"))
        # The examples as they are: the control group.
        cases.append(model_case(f"valid/{stem}/check", raw, "check", must_succeed=True,
                                quick=stem in ("seed_arm", "seed_modes", "two_link",
                                               "harmonic_drive")))
    return cases


def gen_mangled_big(ex: dict[str, str]) -> list[Case]:
    """Whole-file shapes: nesting, long chains, many lines, huge files (items 1, 10, 11)."""
    base = ex["seed_arm"]
    cases = []
    for n in (31, 33, 1000, 100_000):
        t = set_param(base, "l", "(" * n + "1.61" + ")" * n)
        cases.append(model_case(f"mangled/big/nesting-paren-{n}/check", t, "check",
                                quick=n in (33, 100_000)))
    for n in (1000, 100_000):
        t = set_param(base, "l", "-" * n + "1.61")
        cases.append(model_case(f"mangled/big/unary-minus-{n}/check", t, "check"))
        t = set_param(base, "l", "+".join(["0.0001"] * n))
        cases.append(model_case(f"mangled/big/flat-sum-{n}/check", t, "check"))
    t = set_param(base, "l", "if 1 < 2 then " * 1000 + "1.61" + " else 0" * 1000)
    cases.append(model_case("mangled/big/nested-if-1000/check", t, "check"))
    for n in (1000, 50_000, 60_000):
        chain = "".join(f"param c{i} = c{i + 1}\n" for i in range(1, n)) + f"param c{n} = 1\n"
        t = base.replace("param cr  = 2.56 [N*m*s/rad]",
                         "param cr  = c1 * 2.56 [N*m*s/rad]\n" + chain)
        cases.append(model_case(f"mangled/big/param-chain-{n}/check", t, "check",
                                quick=n == 60_000))
    for n in (5000, 20_000):
        rng = random.Random(f"{SEED}:garbage:{n}")
        junk = "".join(f"param {rng.choice('xyz')}{i} = = {rng.random()} [kg\n" for i in range(n))
        cases.append(model_case(f"mangled/big/garbage-lines-{n}/check", base + junk, "check",
                                quick=n == 5000))
    # 10 MB of garbage lines (item 10: ~30 min before the fix).
    line = b"link = = { ] 1e [x\n"
    cases.append(model_case("mangled/big/garbage-10MB/check", line * (10_000_000 // len(line)),
                            "check", quick=True))
    cases.append(model_case("mangled/big/one-line-1MB/check", b"model x\nparam a = " +
                            b"1" * 1_000_000 + b"\n", "check"))
    cases.append(model_case("mangled/big/nul-1MB/check", b"\x00" * 1_000_000, "check"))
    cases.append(model_case("mangled/big/empty/check", b"", "check"))
    cases.append(model_case("mangled/big/bom-only/check", b"\xef\xbb\xbf", "check"))
    cases.append(model_case("mangled/big/not-utf8/check", base.encode()[:50] + b"\xff\xfe\xc3(" +
                            base.encode()[50:], "check"))
    links = "".join(f"link b{i} {{ length = 0.1 [m]; mass = 0.1 [kg]; EI = 10 [N*m^2] }}\n"
                    f"actuator a{i} {{ inertia = 0.01 [kg*m^2]; viscous = 0.1 [N*m*s/rad] }}\n"
                    for i in range(300))
    chain = "chain = ground, " + ", ".join(f"a{i}, b{i}" for i in range(300)) + "\n"
    t = f"model long_chain\n{links}{chain}input u = a0.torque\noutput y = a0.angle\n"
    cases.append(model_case("mangled/big/chain-300-links/check", t, "check", quick=True))
    return cases


NUMERIC_MODELS = ["seed_arm", "seed_modes", "seed_ritz", "seed_elements", "harmonic_drive",
                  "two_link"]


def gen_numeric(ex: dict[str, str]) -> list[Case]:
    cases = []
    for stem in NUMERIC_MODELS:
        text = ex[stem]
        rng = random.Random(f"{SEED}:numeric:{stem}")
        for m in PARAM.finditer(text):
            p = m.group(2)
            for v in ("0", "-1", "1e-300", "1e300"):
                verb = rng.choice(["analyze", "simulate-csv"])
                cases.append(model_case(f"numeric/{stem}/{p}={v}/{verb}", set_param(text, p, v),
                                        verb, quick=(stem == "seed_modes" and v == "1e300")))
    sm, sr, sa = ex["seed_modes"], ex["seed_ritz"], ex["seed_arm"]
    # The reproductions (item 1 and 7).
    t = set_param(set_param(sm, "l", "1e6"), "EI", "1e-300")
    for verb in ("analyze", "simulate-csv"):
        cases.append(model_case(f"numeric/seed_modes/l=1e6,EI=1e-300/{verb}", t, verb,
                                quick=True))
    cases.append(model_case("numeric/seed_ritz/l=1e9/analyze", set_param(sr, "l", "1e9"),
                            "analyze", quick=True))
    t = sa.replace("joint_damping = 0.005 * cr", "joint_damping = 1e300 [N*m*s/rad]")
    cases.append(model_case("numeric/seed_arm/joint_damping=1e300/analyze", t, "analyze",
                            quick=True))
    cases.append(model_case("numeric/seed_arm/joint_damping=1e300/analyze-text", t,
                            "analyze-text"))
    t = set_param(set_param(sm, "l", "1e-9"), "EI", "1e300")
    cases.append(model_case("numeric/seed_modes/l=1e-9,EI=1e300/exact", t, "analyze",
                            extra=["--method", "exact"], quick=True))
    for field, vals in [("modal_damping = [0.01, 0.01, 0.01]",
                         ["modal_damping = [1e300, 0, -1]", "modal_damping = [1, 1, 1]",
                          "modal_damping = [0, 0, 0]"]),
                        ("duration = 2 [s]", ["duration = 1e300 [s]", "duration = 0 [s]",
                                              "duration = -2 [s]", "duration = 1e-300 [s]"]),
                        ("sample = 0.001 [s]", ["sample = 1e-300 [s]", "sample = 0 [s]",
                                                "sample = 10 [s]", "sample = -1 [s]"])]:
        for v in vals:
            cases.append(model_case(f"numeric/seed_modes/{v.replace(' ', '')}/simulate-csv",
                                    sm.replace(field, v), "simulate-csv"))
    hd = ex["harmonic_drive"]
    for field, v in [("gear = n", "gear = 0"), ("gear = n", "gear = -80"),
                     ("gear = n", "gear = 1e300"), ("stiffness = Ke", "stiffness = 0 [N*m/rad]"),
                     ("coulomb = as", "coulomb = 1e300 [N*m]")]:
        for verb, extra in [("analyze", ()), ("simulate-csv", ("--nonlinear",))]:
            cases.append(model_case(f"numeric/harmonic_drive/{v.replace(' ', '')}/{verb}",
                                    hd.replace(field, v), verb, extra=list(extra)))
    t = sa.replace("chain = ground", "gravity = 1e300 [m/s^2]\nchain = ground")
    cases.append(model_case("numeric/seed_arm/gravity=1e300/simulate-csv", t, "simulate-csv",
                            extra=["--nonlinear"]))
    return cases


def gen_bounds(ex: dict[str, str]) -> list[Case]:
    cases = []
    sa, tl, sm = ex["seed_arm"], ex["two_link"], ex["seed_modes"]
    disc = "discretize = lumped(joints = 3)"
    for n in ("0", "1", "64", "65", "99", "100", "101", "500", "100000", "1000000000",
              "18446744073709551616", "-1", "2.5"):
        t = sa.replace(disc, f"discretize = lumped(joints = {n}, layout = uniform)")
        cases.append(model_case(f"bounds/lumped-joints-{n}/check", t, "check"))
        if n in ("65", "100", "101", "500"):
            cases.append(model_case(f"bounds/lumped-joints-{n}/analyze", t, "analyze",
                                    quick=n in ("100", "500")))
        if n == "65":
            cases.append(model_case(f"bounds/lumped-joints-{n}/codegen", t, "codegen"))
    for n in ("0", "1", "50", "51", "500", "1000000000000"):
        t = sa.replace(disc, f"discretize = elements({n})").replace(
            "joint_damping = 0.005 * cr", "modal_damping = [0.01]")
        cases.append(model_case(f"bounds/elements-{n}/check", t, "check"))
        if n in ("50", "51", "500"):
            cases.append(model_case(f"bounds/elements-{n}/analyze", t, "analyze",
                                    quick=n in ("50", "500")))
    for n in ("0", "1", "99", "100", "101", "1000000"):
        t = sm.replace("modes(3)", f"modes({n})").replace(
            "modal_damping = [0.01, 0.01, 0.01]", "modal_damping = [0.01]")
        cases.append(model_case(f"bounds/modes-{n}/check", t, "check"))
        if n == "100":
            cases.append(model_case(f"bounds/modes-{n}/analyze", t, "analyze"))
    sr = ex["seed_ritz"]
    for d in ("0", "1", "2", "30", "31", "1000"):
        t = sr.replace("ritz(degree = 5)", f"ritz(degree = {d})")
        cases.append(model_case(f"bounds/ritz-degree-{d}/check", t, "check"))
        if d == "30":
            cases.append(model_case(f"bounds/ritz-degree-{d}/analyze", t, "analyze"))
    shapes = ", ".join(f"x^{k}" for k in range(2, 42))
    t = ex["seed_ritz_shapes"].replace("[x^2, x^3, x^4]", f"[{shapes}]")
    cases.append(model_case("bounds/ritz-40-shapes/check", t, "check"))
    # --method past the file's bounds (item 6): the argument is at fault, no location needed.
    for m in ("lumped:59", "lumped:60", "lumped:400", "lumped:1200", "lumped:100000", "elements:600",
              "modes:1000", "ritz:100", "lumped:18446744073709551616"):
        for verb, argv in [("analyze", ["analyze", "m.flex", "--method", m]),
                           ("simulate", ["simulate", "m.flex", "--method", m, "--csv", "o.csv"])]:
            if verb == "simulate" and m not in ("lumped:400", "elements:600"):
                continue
            cases.append(Case(f"bounds/method-{m}/{verb}", argv, {"m.flex": tl.encode()},
                              inputs=["m.flex"], outputs=["o.csv"],
                              quick=m in ("lumped:400", "elements:600")))
    for k in ("0", "100", "101", "100000"):
        cases.append(Case(f"bounds/exact-modes-{k}/analyze",
                          ["analyze", "m.flex", "--method", "exact", "--modes", k],
                          {"m.flex": sm.encode()}, inputs=["m.flex"]))
    for dur, smp in (("1e4", "0.001"), ("1e5", "0.001"), ("1", "1e-9"), ("1e300", "1e-300")):
        t = sa.replace("duration = 2 [s]", f"duration = {dur} [s]").replace(
            "sample = 0.001 [s]", f"sample = {smp} [s]")
        cases.append(model_case(f"bounds/samples-{dur}-over-{smp}/simulate-csv", t,
                                "simulate-csv", quick=dur == "1e5"))
    for pts in ("100000000", "0", "1"):
        cases.append(Case(f"bounds/sweep-points-{pts}",
                          ["sweep", "m.flex", "--param", "cr", "--from", "1x", "--to", "10x",
                           "--points", pts], {"m.flex": ex["seed_arm_friction"].encode()},
                          inputs=["m.flex"], quick=pts == "100000000"))
    cases.append(model_case("bounds/compare/seed_arm", sa, "compare"))
    cases.append(model_case("bounds/sparse-8GiB-model/check", b"", "check"))
    cases[-1].files = {}
    cases[-1].special = [("sparse", "m.flex", 8 << 30)]
    cases[-1].inputs = []
    return cases


def gen_blowup(ex: dict[str, str]) -> list[Case]:
    cases = []
    sa, hd = ex["seed_arm"], ex["harmonic_drive"]
    exprs = {
        "pole-1-over-t-minus-1": "1 [N*m*s]/(t - 1 [s])",
        "log-t": "log(t/1 [s])",
        "t-pow-minus-2": "(t/1 [s])^(-2)",
        "tan-poles": "tan(pi*t/0.5 [s])",
        "exp-400t": "exp(400 [1/s]*t)",
        "exp-1000t": "exp(1000 [1/s]*t)",
        "sqrt-negative-after-1s": "sqrt(1 - t/1 [s])",
        "one-over-zero": "1/0",
        "zero-over-zero": "0/0",
        "log-zero": "log(0)",
        "huge-constant": "1e300",
        "huge-ramp": "1e308 * t / 1 [s]",
        "exp-of-exp": "exp(exp(t/0.1 [s]))",
    }
    for tag, e in exprs.items():
        t = set_experiment_input(sa, e)
        for mode in ("", "--linear", "--nonlinear"):
            extra = [mode] if mode else []
            cases.append(model_case(f"blowup/seed_arm/{tag}/simulate{mode or '-default'}", t,
                                    "simulate-csv", extra=extra,
                                    quick=mode == "" and tag in ("pole-1-over-t-minus-1",
                                                                 "tan-poles", "exp-400t")))
    for tag, init in {
        "rate-1e6": "initial motor.angle.rate = 1e6 [rad/s]",
        "slope-1e10": "initial blade.tip.slope = 1e10",
        "angle-1e300": "initial motor.angle = 1e300",
        "rate-1e300": "initial motor.angle.rate = 1e300 [rad/s]",
    }.items():
        t = set_experiment_input(sa, "", [init])
        for mode in ("--linear", "--nonlinear"):
            cases.append(model_case(f"blowup/seed_arm/initial-{tag}/simulate{mode}", t,
                                    "simulate-csv", extra=[mode],
                                    quick=tag == "rate-1e6" and mode == "--nonlinear"))
        th = set_experiment_input(hd, "", [init.replace("blade.tip.slope", "blade.tip.slope")])
        cases.append(model_case(f"blowup/harmonic_drive/initial-{tag}/simulate", th,
                                "simulate-csv"))
    t = set_experiment_input(sa, "exp(400 [1/s]*t)")
    cases.append(model_case("blowup/seed_arm/exp-400t/simulate-nonlinear-plot", t,
                            "simulate-csv", extra=["--nonlinear", "--plot", "plots"]))
    pd = ex["seed_arm_pd"]
    for tag, law in {"positive-feedback": "1e6 [N*m/rad] * rotor + 1 [N*m]",
                     "huge-gain": "1e300 [N*m*s/rad] * speed + 1 [N*m]"}.items():
        cases.append(model_case(f"blowup/seed_arm_pd/{tag}/simulate",
                                pd.replace("kp * (0.3 [rad] - rotor) - kd * speed", law),
                                "simulate-csv"))
    # Smooth inputs that must be followed (item 8), and the controls that already pass.
    for tag, e in {"sin-500Hz": "sin(2*pi*500 [Hz]*t)", "sin-1kHz": "sin(2*pi*1000 [Hz]*t)",
                   "sin-10kHz": "sin(2*pi*10000 [Hz]*t)",
                   "abs-sin-1MHz": "abs(sin(2*pi*1e6 [Hz]*t))",
                   "sin-400Hz": "sin(2*pi*400 [Hz]*t)",
                   "sin-500Hz-plus-1": "sin(2*pi*500 [Hz]*t) + 1"}.items():
        t = set_experiment_input(sa, e)
        cases.append(model_case(f"blowup/seed_arm/smooth-{tag}/simulate", t, "simulate-csv",
                                must_succeed=True, quick=tag in ("sin-500Hz", "sin-400Hz")))
    for stem in ("seed_arm", "seed_modes", "two_link", "harmonic_drive", "seed_arm_pd"):
        cases.append(model_case(f"valid/{stem}/simulate", ex[stem], "simulate-csv",
                                must_succeed=True, quick=stem in ("seed_arm", "two_link")))
        cases.append(model_case(f"valid/{stem}/analyze", ex[stem], "analyze",
                                must_succeed=True, quick=stem == "seed_arm"))
    return cases


def time_record(rows: int = 400) -> bytes:
    """A made-up time record (t, torque, rotor) for `fit`: any numbers do for misuse cases."""
    out = ["t,torque,rotor"]
    for i in range(rows):
        t = i * 0.005
        u = 8.0 if t < 0.2 else (-8.0 if t < 0.4 else 0.0)
        out.append(f"{t:.6g},{u},{0.5 * t * t if t < 0.3 else 0.045 + 0.3 * (t - 0.3):.9g}")
    return ("\n".join(out) + "\n").encode()


def gen_cli(ex: dict[str, str]) -> list[Case]:
    """Command-line misuse: the arguments are at fault, no location is needed on exit 2."""
    sa = ex["seed_arm"].encode()
    files = {"m.flex": sa}
    cases = []

    quick_names = {"no-arguments", "unknown-flag", "flag-missing-value", "method-exact-simulate",
                   "modes-without-exact", "linear-and-nonlinear", "fit-missing-data",
                   "fit-data-is-dir", "fit-data-is-model", "missing-model", "model-dev-zero",
                   "experiment-on-model-without"}

    def c(name, argv, quick=False, **kw):
        quick = quick or name in quick_names
        fs = dict(files)
        fs.update(kw.pop("extra_files", {}))
        cases.append(Case(f"cli/{name}", argv, fs, inputs=list(fs), quick=quick, **kw))

    c("no-arguments", [])
    c("unknown-verb", ["frobnicate", "m.flex"])
    c("verb-without-file", ["check"])
    c("extra-positional", ["check", "m.flex", "m.flex"])
    c("unknown-flag", ["analyze", "m.flex", "--bogus"])
    c("flag-missing-value", ["simulate", "m.flex", "--csv"])
    c("method-missing-value", ["analyze", "m.flex", "--method"])
    c("double-dash-file", ["check", "--", "--m.flex"])
    c("help", ["--help"])
    c("version", ["--version"])
    for m in ("", "lumped", "lumped:", "lumped:0", "lumped:-1", "lumped:abc", "lumped:1.5",
              "foo:3", "modes:0", "ritz:0", "ritz:1", "elements:0", "lumped:99999999999999999999",
              "LUMPED:3", " lumped:3", "lumped:3:4", "exact:3"):
        c(f"bad-method-{m.strip() or 'empty'}{'-space' if m.startswith(' ') else ''}",
          ["analyze", "m.flex", "--method", m], quick=m in ("", "lumped:0", "foo:3"))
    c("method-exact-simulate", ["simulate", "m.flex", "--method", "exact", "--csv", "o.csv"],
      outputs=["o.csv"])
    for e in ("nope", "", "BANG_BANG", "bang_bang "):
        c(f"bad-experiment-{e.strip() or 'empty'}", ["simulate", "m.flex", "--experiment", e,
                                                    "--csv", "o.csv"], outputs=["o.csv"])
    c("experiment-on-model-without", ["simulate", "m.flex", "--experiment", "x"],
      extra_files={"m.flex": ex["seed_arm_friction"].encode()})
    c("modes-without-exact", ["analyze", "m.flex", "--modes", "5"])
    for k in ("0", "-1", "1e3", "abc"):
        c(f"exact-modes-{k}", ["analyze", "m.flex", "--method", "exact", "--modes", k],
          quick=False)
    c("linear-and-nonlinear", ["simulate", "m.flex", "--linear", "--nonlinear"])
    c("json-twice", ["analyze", "m.flex", "--json", "--json"])
    sw = ["sweep", "m.flex"]
    for tag, rest in {
        "sweep-unknown-param": ["--param", "nope", "--from", "1x", "--to", "2x"],
        "sweep-garbage-from": ["--param", "cr", "--from", "abc", "--to", "2x"],
        "sweep-empty-from": ["--param", "cr", "--from", "", "--to", "2x"],
        "sweep-to-1e400": ["--param", "cr", "--from", "1x", "--to", "1e400"],
        "sweep-nan": ["--param", "cr", "--from", "nan", "--to", "2x"],
        "sweep-inf": ["--param", "cr", "--from", "1x", "--to", "inf"],
        "sweep-log-negative": ["--param", "cr", "--from", "-1", "--to", "2x", "--log"],
        "sweep-log-zero": ["--param", "cr", "--from", "0", "--to", "2x", "--log"],
        "sweep-same-ends": ["--param", "cr", "--from", "1x", "--to", "1x"],
        "sweep-wrong-unit": ["--param", "cr", "--from", "1 [kg]", "--to", "2 [kg]"],
        "sweep-missing-to": ["--param", "cr", "--from", "1x"],
        "sweep-l-to-zero": ["--param", "l", "--from", "1x", "--to", "0x", "--json"],
        "sweep-EI-negative": ["--param", "EI", "--from", "1x", "--to", "-1x", "--json"],
    }.items():
        c(tag, sw + rest, quick=tag in ("sweep-nan", "sweep-l-to-zero"))
    data = {"d.csv": time_record()}
    c("fit-missing-data", ["fit", "m.flex", "--data", "nope.csv"])
    c("fit-data-is-dir", ["fit", "m.flex", "--data", "dd"], special=[("dir", "dd")])
    c("fit-bad-pair", ["fit", "m.flex", "--data", "d.csv", "--pair", "nope:nope"],
      extra_files=data)
    c("fit-pair-no-colon", ["fit", "m.flex", "--data", "d.csv", "--pair", "torque"],
      extra_files=data)
    c("fit-data-is-model", ["fit", "m.flex", "--data", "m.flex"], concerns=["m.flex"])
    # Bad data files: the data file is at fault and must be located.
    for tag, body in {
        "empty": b"", "header-only": b"t,torque,rotor\n", "garbage": b"\x00\xff\x1b[2J,,,\n1,2\n",
        "nan": b"t,torque,rotor\n0,0,0\n0.1,nan,0\n", "inf": b"t,torque,rotor\n0,0,0\n0.1,1,inf\n",
        "huge": b"t,torque,rotor\n0,0,0\n0.1,1e400,0\n", "one-row": b"t,torque,rotor\n0,1,0\n",
        "decreasing-t": b"t,torque,rotor\n0,0,0\n0.2,1,1\n0.1,1,1\n",
        "frf-zero-omega": b"omega,re,im\n0,1,0\n1,1,0\n2,1,0\n",
        "frf-1e300": b"omega,re,im\n1,1e300,0\n2,1e300,0\n3,-1e300,1e300\n",
        "ragged": b"t,torque,rotor\n0,0\n0.1,1,2,3\n",
    }.items():
        c(f"fit-data-{tag}", ["fit", "m.flex", "--data", "d.csv", "--json"],
          extra_files={"d.csv": body}, concerns=["d.csv"], quick=tag in ("nan", "garbage"))
    c("missing-model", ["check", "nope.flex"])
    c("model-dev-zero", ["check", "/dev/zero"])
    c("model-dev-null", ["check", "/dev/null"])
    return cases


def gen_fs(ex: dict[str, str]) -> list[Case]:
    """File-system misuse. Outputs stay inside the scratch directory: a device output is a
    node made there (mknod, root only), never the system's /dev/null or /dev/full."""
    sa = ex["seed_arm"].encode()
    old = b"old contents\n"
    cases = []

    slow_names = {"output-is-input-dotted", "output-long-name", "output-empty-name",
                  "output-missing-parent", "write-is-dir", "plot-under-readonly",
                  "output-symlink-to-dir", "stdout-full-check"}

    def c(name, argv, quick=True, **kw):
        quick = quick and name not in slow_names
        fs = {"m.flex": sa}
        fs.update(kw.pop("extra_files", {}))
        kw.setdefault("inputs", ["m.flex"])
        cases.append(Case(f"fs/{name}", argv, fs, quick=quick, **kw))

    sim = ["simulate", "m.flex"]
    c("output-is-input", sim + ["--csv", "m.flex"], outputs=[])
    c("output-is-input-dotted", sim + ["--csv", "./m.flex"], outputs=[])
    c("output-is-input-via-link", sim + ["--csv", "alias.csv"], outputs=[],
      special=[("symlink", "alias.csv", "m.flex")])
    c("output-is-input-via-hardlink", sim + ["--csv", "hard.csv"], outputs=[],
      special=[("hardlink", "hard.csv", "m.flex")], inputs=["m.flex", "hard.csv"])
    c("output-is-data", ["fit", "m.flex", "--data", "d.csv", "--write", "d.csv"],
      extra_files={"d.csv": time_record()}, inputs=["m.flex", "d.csv"])
    c("fit-write-is-model", ["fit", "m.flex", "--data", "d.csv", "--write", "m.flex"],
      extra_files={"d.csv": time_record()}, inputs=["m.flex", "d.csv"])
    c("output-symlink-to-file", sim + ["--csv", "link.csv"], outputs=["link.csv", "target.csv"],
      extra_files={"target.csv": old}, special=[("symlink", "link.csv", "target.csv")])
    c("output-dangling-symlink", sim + ["--csv", "link.csv"],
      outputs=["link.csv", "nothere.csv"], special=[("symlink", "link.csv", "nothere.csv")])
    c("output-symlink-to-stdout", sim + ["--csv", "link.csv"], outputs=["link.csv"],
      special=[("symlink", "link.csv", "/proc/self/fd/1")])
    c("output-symlink-to-dir", sim + ["--csv", "link.csv"], outputs=["link.csv"],
      special=[("dir", "adir"), ("symlink", "link.csv", "adir")])
    c("planted-temp-symlink", sim + ["--csv", "o.csv"], outputs=["o.csv"],
      extra_files={"victim.txt": old}, plant_tmp=[("o.csv", "victim.txt")])
    c("stdout-full-check", ["check", "m.flex"], stdout_to="/dev/full")
    c("stdout-full-analyze-json", ["analyze", "m.flex", "--json"], stdout_to="/dev/full")
    c("stdout-full-codegen", ["codegen", "m.flex"], stdout_to="/dev/full")
    c("stdout-full-simulate-json", sim + ["--json"], stdout_to="/dev/full")
    c("stderr-full-check-bad", ["check", "m.flex"], stderr_to="/dev/full",
      extra_files={"m.flex": sa.replace(b"[kg*m^2]", b"[kg*m^^2]")})
    c("stderr-full-simulate", sim + ["--csv", "o.csv"], stderr_to="/dev/full",
      outputs=["o.csv"])
    c("output-device-full", sim + ["--csv", "full.csv"], outputs=["full.csv"],
      special=[("mknod", "full.csv", 1, 7)])
    c("output-device-null", sim + ["--csv", "null.csv"], outputs=["null.csv"],
      special=[("mknod", "null.csv", 1, 3)])
    c("output-fifo", sim + ["--csv", "fifo.csv"], outputs=["fifo.csv"],
      special=[("fifo", "fifo.csv")])
    c("model-fifo", ["check", "fifo.flex"], special=[("fifo", "fifo.flex")])
    c("model-dir", ["check", "adir"], special=[("dir", "adir")])
    c("model-symlink", ["check", "ln.flex"], special=[("symlink", "ln.flex", "m.flex")],
      must_succeed=True)
    c("output-is-dir", sim + ["--csv", "adir"], outputs=["adir"], special=[("dir", "adir")])
    c("write-is-dir", ["fit", "m.flex", "--data", "d.csv", "--write", "adir"],
      extra_files={"d.csv": time_record()}, special=[("dir", "adir")], outputs=["adir"])
    c("output-readonly-dir", sim + ["--csv", "ro/o.csv"], outputs=["ro/o.csv"],
      special=[("dir", "ro"), ("chmod", "ro", 0o555)])
    c("output-under-a-file", sim + ["--csv", "afile/o.csv"], extra_files={"afile": old})
    c("output-missing-parent", sim + ["--csv", "nodir/o.csv"], outputs=["nodir/o.csv"])
    c("output-empty-name", sim + ["--csv", ""])
    c("output-long-name", sim + ["--csv", "x" * 300 + ".csv"])
    c("plot-is-file-analyze", ["analyze", "m.flex", "--plot", "afile"],
      extra_files={"afile": old})
    c("plot-is-file-simulate-csv-kept", sim + ["--csv", "o.csv", "--plot", "afile"],
      extra_files={"afile": old, "o.csv": old}, outputs=["o.csv"])
    c("plot-is-file-simulate-csv-new", sim + ["--csv", "o.csv", "--plot", "afile"],
      extra_files={"afile": old}, outputs=["o.csv"])
    c("plot-under-readonly", ["analyze", "m.flex", "--plot", "ro/p"], outputs=["ro/p"],
      special=[("dir", "ro"), ("chmod", "ro", 0o555)])
    # The second Bode plot's name blocked by a directory: the first must not be replaced.
    c("plot-second-blocked", ["analyze", "m.flex", "--plot", "p"], outputs=["p"],
      prep=[["analyze", "m.flex", "--plot", "p"]], special=[("block-second-svg", "p")])
    c("fit-write-and-plot-file", ["fit", "m.flex", "--data", "d.csv", "--write", "out.flex",
                                  "--plot", "afile"],
      extra_files={"d.csv": time_record(), "afile": old, "out.flex": old},
      inputs=["m.flex", "d.csv"], outputs=["out.flex"])
    return cases


def all_cases() -> list[Case]:
    ex = examples()
    cases = (gen_mangled(ex) + gen_mangled_big(ex) + gen_numeric(ex) + gen_bounds(ex)
             + gen_blowup(ex) + gen_cli(ex) + gen_fs(ex))
    seen = set()
    for c in cases:
        n, k = c.name, 2
        while c.name in seen:
            c.name = f"{n}~{k}"
            k += 1
        seen.add(c.name)
    return cases


# ----------------------------------------------------------------------------------------
# Running
# ----------------------------------------------------------------------------------------


def safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9._=,+-]", "_", name.replace("/", "__"))[:180]


def materialise_files(case: Case, scratch: Path) -> None:
    for rel, data in case.files.items():
        p = scratch / rel
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_bytes(data)


def materialise_special(case: Case, scratch: Path) -> None:
    for s in case.special:
        kind, p = s[0], scratch / s[1]
        if kind == "dir":
            p.mkdir(parents=True, exist_ok=True)
        elif kind == "symlink":
            os.symlink(s[2], p)
        elif kind == "hardlink":
            os.link(scratch / s[2], p)
        elif kind == "fifo":
            os.mkfifo(p)
        elif kind == "chmod":
            os.chmod(p, s[2])
        elif kind == "sparse":
            with open(p, "wb") as f:
                f.truncate(s[2])
        elif kind == "mknod":
            os.mknod(p, 0o666 | stat.S_IFCHR, os.makedev(s[2], s[3]))
        elif kind == "block-second-svg":
            svgs = sorted(q for q in p.glob("*.svg"))
            if len(svgs) >= 2:
                svgs[1].unlink()
                svgs[1].mkdir()


def snapshot(root: Path) -> dict[str, tuple]:
    """Every entry under root, not following links: kind and content digest."""
    out: dict[str, tuple] = {}
    for dirpath, dirnames, filenames in os.walk(root, followlinks=False):
        for n in dirnames + filenames:
            p = Path(dirpath) / n
            rel = str(p.relative_to(root))
            st = os.lstat(p)
            if stat.S_ISLNK(st.st_mode):
                out[rel] = ("link", os.readlink(p))
            elif stat.S_ISREG(st.st_mode):
                if st.st_size > 64 << 20:  # a sparse giant: size and inode stand for content
                    out[rel] = ("file", st.st_size, st.st_ino, st.st_mtime_ns)
                else:
                    out[rel] = ("file", hashlib.sha256(p.read_bytes()).hexdigest(), st.st_size)
            elif stat.S_ISDIR(st.st_mode):
                out[rel] = ("dir",)
            elif stat.S_ISFIFO(st.st_mode):
                out[rel] = ("fifo", st.st_ino)
            elif stat.S_ISCHR(st.st_mode) or stat.S_ISBLK(st.st_mode):
                out[rel] = ("dev", st.st_rdev, st.st_ino)
            else:
                out[rel] = ("other", st.st_mode)
    return out


def under(rel: str, roots: list[str]) -> bool:
    return any(rel == r or rel.startswith(r.rstrip("/") + "/") for r in roots)


def norm(rel: str) -> str:
    return os.path.normpath(rel) if rel else rel


def file_problems(case: Case, before, after, ok: bool, scratch: Path) -> list[str]:
    inputs = [norm(p) for p in case.inputs]
    outputs = [norm(p) for p in case.outputs]
    # A link that is an output lets its target change too (the link resolved).
    for rel, v in before.items():
        if v[0] == "link" and under(rel, outputs) and not os.path.isabs(v[1]):
            outputs.append(norm(os.path.join(os.path.dirname(rel), v[1])))
    probs = []
    for rel, v in before.items():
        w = after.get(rel)
        if w == v:
            continue
        what = "removed" if w is None else f"{v[0]} became {w[0]}" if w[0] != v[0] else "changed"
        if under(rel, inputs):
            probs.append(f"input {rel} {what}")
        elif not ok:
            probs.append(f"failing run: {rel} {what}")
        elif not under(rel, outputs):
            probs.append(f"not an output: {rel} {what}")
        elif v[0] in ("link", "dev", "fifo", "dir") and w != v:
            probs.append(f"output {rel}: {what} (a {v[0]} must be resolved or refused)")
    for rel, w in after.items():
        if rel in before:
            continue
        if w[0] == "dir" and not any(k.startswith(rel + "/") for k in after):
            continue  # an empty folder left is not a file
        if w[0] == "dir":
            continue
        if not ok:
            probs.append(f"failing run left {rel}")
        elif not under(rel, outputs):
            probs.append(f"stray {rel}")
    return probs


NONFINITE = re.compile(rb"(?i)(?<![A-Za-z_0-9])[-+]?(inf|infinity|nan)(?![A-Za-z_0-9])")


def json_nonfinite(v, path="$") -> list[str]:
    if v is None:
        return [f"{path} is null"]
    if isinstance(v, float) and (v != v or v in (float("inf"), float("-inf"))):
        return [f"{path} is {v}"]
    if isinstance(v, dict):
        return [p for k, x in v.items() for p in json_nonfinite(x, f"{path}.{k}")]
    if isinstance(v, list):
        return [p for i, x in enumerate(v) for p in json_nonfinite(x, f"{path}[{i}]")]
    return []


def output_problems(case: Case, stdout: bytes | None, scratch: Path) -> tuple[list, list]:
    """Non-finite numbers and partial outputs of a successful run."""
    nonfinite, partial = [], []
    if stdout is not None:
        if "--json" in case.argv:
            try:
                doc = json.loads(stdout)
                nonfinite += [f"stdout JSON {p}" for p in json_nonfinite(doc)[:3]]
            except ValueError as e:
                partial.append(f"stdout is not JSON: {e}")
        else:
            text = stdout
            if case.argv[:1] == ["codegen"]:
                # Generated Rust: its comments may say "NaN"; its numbers may not.
                # (`f64::NAN` is the generated code's own marker for a missing entry.)
                text = re.sub(rb"//[^\n]*|f64::(NAN|INFINITY|NEG_INFINITY)", b"", stdout)
            m = NONFINITE.search(text)
            if m:
                line = stdout[:m.start()].count(b"\n") + 1
                nonfinite.append(f"stdout line {line}: {m.group(0).decode()}")
    for out in case.outputs:
        p = scratch / out
        if p.is_symlink() and os.readlink(p).startswith("/proc/self/"):
            # Read from here, the link would name this harness's own descriptor, not the
            # run's: what the run wrote through it is in its standard output, checked above.
            continue
        files = [p] if p.is_file() else sorted(p.rglob("*")) if p.is_dir() else []
        for f in files:
            if not f.is_file():
                continue
            data = f.read_bytes()
            rel = f.relative_to(scratch)
            if f.suffix == ".csv" or out.endswith(".csv"):
                rows = data.decode("utf-8", "replace").split("\n")
                if not data.endswith(b"\n"):
                    partial.append(f"{rel}: does not end with a newline")
                width = len(rows[0].split(","))
                for i, r in enumerate(rows[1:], 2):
                    if not r:
                        continue
                    cells = r.split(",")
                    if len(cells) != width:
                        partial.append(f"{rel}:{i}: {len(cells)} cells, header has {width}")
                        break
                    bad = [x for x in cells if not is_finite_number(x)]
                    if bad:
                        nonfinite.append(f"{rel}:{i}: {bad[0]!r}")
                        break
            elif f.suffix == ".svg":
                if not data.rstrip().endswith(b"</svg>"):
                    partial.append(f"{rel}: no closing </svg>")
                m = NONFINITE.search(re.sub(rb"<text[^>]*>[^<]*</text>", b"", data))
                if m:
                    nonfinite.append(f"{rel}: {m.group(0).decode()}")
            elif f.suffix == ".json":
                try:
                    nonfinite += [f"{rel} {p}" for p in json_nonfinite(json.loads(data))[:3]]
                except ValueError as e:
                    partial.append(f"{rel}: not JSON: {e}")
    return nonfinite, partial


def is_finite_number(s: str) -> bool:
    try:
        x = float(s)
    except ValueError:
        return False
    return x == x and abs(x) != float("inf")


ERROR_HEAD = re.compile(r"^error(\[[^\]]*\])?:", re.M)
# `--> FILE:LINE:COL` under the message, or `FILE:LINE:COL:` inside it (data files).
LOCATION = re.compile(r"(?:^\s*-->\s*|^error:\s*|^)(\S+?):(\d+):(\d+)\b", re.M)
UNREADABLE = re.compile(r"(?i)cannot (read|open)|not a regular file|too (large|big)|"
                        r"limit of \d+ bytes")
GUTTER = re.compile(r"^\s*\d+\s*\|", re.M)  # an echoed source line
CARET = re.compile(r"^\s*\|\s*\^|^\s*\|.*\^", re.M)


def unlocated(stderr: str, concerns: list[str]) -> list[str]:
    """Every `error:` block must locate itself in a concerned file (`--> FILE:LINE:COL`, or
    `FILE:LINE:COL` in its first line; a data file may be named alone for a fault of the
    whole file, and a model that cannot be read at all), and a block that echoes a source line must put a caret under
    it."""
    heads = list(ERROR_HEAD.finditer(stderr))
    if not heads:
        first = stderr.strip().split("\n")[0] if stderr.strip() else "(nothing on stderr)"
        return [f"no `error:` diagnostic: {first[:160]}"]
    names = {norm(c) for c in concerns} | {os.path.basename(c) for c in concerns}
    bad = []
    for i, h in enumerate(heads):
        end = heads[i + 1].start() if i + 1 < len(heads) else len(stderr)
        block = stderr[h.start():end]
        title = block.split("\n")[0][:160]
        locs = [m for m in LOCATION.finditer(block)
                if norm(m.group(1)) in names or os.path.basename(m.group(1)) in names]
        # A data file's fault may concern the whole file (`d.csv: the file is empty`), and a
        # model that cannot be read at all (too large, not a regular file) has no line.
        whole = [c for c in concerns
                 if (not c.endswith(".flex") and re.match(rf"error:\s*{re.escape(c)}:", block))
                 or (c in title and UNREADABLE.search(title))]
        if not locs and not whole:
            bad.append(f"no location: {title}")
        elif GUTTER.search(block) and not CARET.search(block):
            bad.append(f"source line echoed without a caret: {title}")
    return bad


CONTROL = re.compile(rb"[\x00-\x08\x0b-\x1f\x7f]")


@dataclasses.dataclass
class Result:
    case: Case
    classes: dict[str, list[str]]
    code: int | None
    signal: int | None
    seconds: float
    maxrss_mib: float
    skipped: str | None = None


def limits(mem: int, plant: list[tuple[str, str]], scratch: str):
    def f():
        resource.setrlimit(resource.RLIMIT_AS, (mem, mem))
        resource.setrlimit(resource.RLIMIT_CORE, (0, 0))
        resource.setrlimit(resource.RLIMIT_FSIZE, (1 << 30, 1 << 30))
        # The writer's temporary name if it is predictable (.NAME.PID.tmp): a planted link.
        for out, victim in plant:
            try:
                os.symlink(victim, os.path.join(scratch, f".{out}.{os.getpid()}.tmp"))
            except OSError:
                pass
    return f


def run_case(case: Case, binary: Path, runs: Path, timeout: float, mem: int) -> Result:
    if case.needs_root() and os.geteuid() != 0:
        return Result(case, {}, None, None, 0, 0, skipped="needs root (mknod)")
    d = runs / safe(case.name)
    if d.exists():
        subprocess.run(["chmod", "-R", "u+rwx", str(d)], check=False)
        shutil.rmtree(d)
    scratch = d / "scratch"
    scratch.mkdir(parents=True)
    env = {"PATH": os.environ.get("PATH", "/usr/bin:/bin"), "HOME": str(d), "LANG": "C.UTF-8",
           "RUST_BACKTRACE": "0", "NO_COLOR": "1"}
    materialise_files(case, scratch)
    for argv in case.prep:
        subprocess.run([str(binary)] + argv, cwd=scratch, stdin=subprocess.DEVNULL,
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env,
                       timeout=timeout, check=False)
    materialise_special(case, scratch)
    before = snapshot(scratch)
    out_path, err_path = d / "stdout", d / "stderr"
    fo = open(case.stdout_to or out_path, "wb")
    fe = open(case.stderr_to or err_path, "wb")
    timed_out = threading.Event()
    t0 = time.monotonic()
    try:
        proc = subprocess.Popen([str(binary)] + case.argv, cwd=scratch, stdin=subprocess.DEVNULL,
                                stdout=fo, stderr=fe, env=env, start_new_session=True,
                                preexec_fn=limits(mem, case.plant_tmp, str(scratch)))
    finally:
        fo.close()
        fe.close()

    def kill():
        timed_out.set()
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass

    timer = threading.Timer(timeout, kill)
    timer.start()
    _, status, ru = os.wait4(proc.pid, 0)
    timer.cancel()
    proc.returncode = os.waitstatus_to_exitcode(status)
    seconds = time.monotonic() - t0
    try:  # children of the binary, if any
        os.killpg(proc.pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass
    code = os.WEXITSTATUS(status) if os.WIFEXITED(status) else None
    sig = os.WTERMSIG(status) if os.WIFSIGNALED(status) else None
    stdout = None if case.stdout_to else out_path.read_bytes()
    stderr_b = b"" if case.stderr_to else err_path.read_bytes()
    stderr = stderr_b.decode("utf-8", "replace")
    # The planted links are the harness's, not the run's.
    for out, _ in case.plant_tmp:
        name = f".{out}.{proc.pid}.tmp"
        if os.path.lexists(scratch / name):
            before[name] = ("link", os.readlink(scratch / name))
    after = snapshot(scratch)
    cls: dict[str, list[str]] = {}

    def add(k, why):
        cls.setdefault(k, []).append(why)

    first_err = next((l for l in stderr.split("\n") if l.strip()), "")[:200]
    if timed_out.is_set():
        add("hang", f"killed after {timeout:.0f} s")
    elif "memory allocation of" in stderr or sig == signal.SIGXFSZ:
        add("oom", first_err or f"signal {sig}")
    elif sig is not None:
        add("panic", f"signal {signal.Signals(sig).name}: {first_err}")
    elif code == 101 or "panicked" in stderr:
        add("panic", f"exit {code}: " + next((l for l in stderr.split("\n") if "panicked" in l
                                               or "overflow" in l), first_err)[:200])
    elif code not in (0, 1, 2):
        add("panic", f"exit {code}: {first_err}")
    ok = code == 0
    if code == 2 and case.concerns and case.stderr_to is None:
        for why in unlocated(stderr, case.concerns)[:3]:
            add("unlocated", why)
    probs = file_problems(case, before, after, ok, scratch)
    if ok and case.stdout_to == "/dev/full":
        probs.append("exit 0 with standard output on a full device: output lost")
    if ok:
        nonfinite, partial = output_problems(case, stdout, scratch)
        for n in nonfinite[:3]:
            add("nonfinite", n)
        probs += partial
    for p in probs[:5]:
        add("files", p)
    if case.must_succeed and not ok:
        add("refused", f"exit {code if code is not None else 'signal'}: {first_err}")
    m = CONTROL.search(stderr_b)
    if m:
        add("control", f"stderr byte {m.group(0)!r} at {m.start()}")
    if stdout is not None and "--json" not in case.argv and "codegen" not in case.argv[:1]:
        m = CONTROL.search(stdout)
        if m:
            add("control", f"stdout byte {m.group(0)!r} at {m.start()}")
    if code not in (0, None) and case.stderr_to is None and not stderr.strip():
        add("silent", f"exit {code} with an empty stderr")
    return Result(case, cls, code, sig, seconds, ru.ru_maxrss / 1024)


# ----------------------------------------------------------------------------------------
# Reproductions and report
# ----------------------------------------------------------------------------------------


def write_repro(r: Result, failures: Path, timeout: float, mem: int) -> Path:
    c = r.case
    d = failures / safe(c.name)
    if d.exists():
        shutil.rmtree(d)
    (d / "files").mkdir(parents=True)
    for rel, data in c.files.items():
        p = d / "files" / rel
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_bytes(data)
    sh = ["#!/bin/sh", f"# hostile case {c.name}", "# " + "; ".join(
        f"{k}: {', '.join(v)}" for k, v in r.classes.items()).replace("\n", " "),
          'here=$(cd "$(dirname "$0")" && pwd)',
          'bin=${FLEXDYN:-' + shlex.quote(str(ROOT / "target/release/flexdyn")) + '}',
          'rm -rf "$here/scratch" && cp -a "$here/files" "$here/scratch" && cd "$here/scratch"']
    for p in c.prep:
        sh.append('"$bin" ' + " ".join(map(shlex.quote, p)) + " >/dev/null 2>&1")
    for s in c.special:
        k, p = s[0], shlex.quote(s[1])
        if k == "dir":
            sh.append(f"mkdir -p {p}")
        elif k == "fifo":
            sh.append(f"mkfifo {p}")
        elif k == "symlink":
            sh.append(f"ln -s {shlex.quote(str(s[2]))} {p}")
        elif k == "hardlink":
            sh.append(f"ln {shlex.quote(str(s[2]))} {p}")
        elif k == "chmod":
            sh.append(f"chmod {oct(s[2])[2:]} {p}")
        elif k == "sparse":
            sh.append(f"truncate -s {s[2]} {p}")
        elif k == "mknod":
            sh.append(f"mknod {p} c {s[2]} {s[3]}")
        elif k == "block-second-svg":
            sh.append(f's=$(ls {p}/*.svg | sed -n 2p); rm "$s"; mkdir "$s"')
    for out, victim in c.plant_tmp:
        sh.append(f"# the run plants .{out}.PID.tmp -> {victim} before exec (see hostile.py)")
    redirect = f" >{c.stdout_to or '../stdout'} 2>{c.stderr_to or '../stderr'}"
    sh.append(f"ulimit -v {mem // 1024}")
    sh.append(f"timeout -s KILL {timeout:.0f} \"$bin\" " + " ".join(map(shlex.quote, c.argv))
              + " </dev/null" + redirect)
    sh.append('echo "exit $?"')
    (d / "repro.sh").write_text("\n".join(sh) + "\n")
    (d / "repro.sh").chmod(0o755)
    (d / "case.json").write_text(json.dumps({
        "name": c.name, "argv": c.argv, "special": c.special, "concerns": c.concerns,
        "inputs": c.inputs, "outputs": c.outputs, "stdout_to": c.stdout_to,
        "stderr_to": c.stderr_to, "must_succeed": c.must_succeed, "prep": c.prep,
        "plant_tmp": c.plant_tmp, "exit": r.code, "signal": r.signal,
        "seconds": round(r.seconds, 2), "classes": r.classes}, indent=1) + "\n")
    return d


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--bin", type=Path, default=ROOT / "target/release/flexdyn")
    ap.add_argument("--quick", action="store_true", help="the ~100-case subset")
    ap.add_argument("--only", help="regex over case names")
    ap.add_argument("--list", action="store_true", help="print the case names and exit")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 2)
    ap.add_argument("--timeout", type=float, default=20.0, help="seconds per run")
    ap.add_argument("--mem", type=float, default=2.0, help="address-space limit, GiB")
    ap.add_argument("--out", type=Path, default=ROOT / "target/hostile",
                    help="scratch runs and failing cases (runs/, failures/, results.json)")
    ap.add_argument("--expected", type=Path, default=HERE / "expected_failures.txt",
                    help="case-name regexes (one a line) whose failures are reported, not fatal")
    ap.add_argument("--keep", action="store_true", help="keep the scratch dirs of passing runs")
    a = ap.parse_args()
    cases = all_cases()
    if a.quick:
        cases = [c for c in cases if c.quick]
    if a.only:
        cases = [c for c in cases if re.search(a.only, c.name)]
    if a.list:
        for c in cases:
            print(c.name)
        print(f"{len(cases)} cases", file=sys.stderr)
        return 0
    if not a.bin.is_file():
        print(f"no binary at {a.bin}: cargo build --release first", file=sys.stderr)
        return 2
    expected = []
    if a.expected.is_file():
        expected = [re.compile(l.strip()) for l in a.expected.read_text().split("\n")
                    if l.strip() and not l.startswith("#")]
    runs, failures = a.out / "runs", a.out / "failures"
    for p in (runs, failures):
        if p.exists():
            subprocess.run(["chmod", "-R", "u+rwx", str(p)], check=False)
            shutil.rmtree(p)
        p.mkdir(parents=True)
    mem = int(a.mem * (1 << 30))
    t0 = time.monotonic()
    done = 0
    tty = sys.stderr.isatty()

    def one(c):
        nonlocal done
        r = run_case(c, a.bin.resolve(), runs, a.timeout, mem)
        done += 1
        if tty:
            print(f"\r{done}/{len(cases)} {c.name[:60]:60}", end="", file=sys.stderr)
        if not r.classes and not a.keep:
            d = runs / safe(c.name)
            subprocess.run(["chmod", "-R", "u+rwx", str(d)], check=False)
            shutil.rmtree(d, ignore_errors=True)
        return r

    with ThreadPoolExecutor(max_workers=a.jobs) as pool:
        results = list(pool.map(one, cases))
    if tty:
        print(file=sys.stderr)
    wall = time.monotonic() - t0
    counts = {k: 0 for k in CLASSES}
    xcounts = {k: 0 for k in CLASSES}
    failing = []
    for r in results:
        if not r.classes:
            continue
        xfail = any(e.search(r.case.name) for e in expected)
        for k in r.classes:
            (xcounts if xfail else counts)[k] += 1
        failing.append((r, xfail))
        write_repro(r, failures, a.timeout, mem)
    skipped = [r for r in results if r.skipped]
    groups: dict[str, int] = {}
    for c in cases:
        groups[c.group] = groups.get(c.group, 0) + 1
    print(f"flexdyn hostile harness: {len(cases)} cases ({', '.join(f'{g} {n}' for g, n in groups.items())}), "
          f"{a.jobs} jobs, {wall:.0f} s, binary {a.bin}")
    for r, xfail in sorted(failing, key=lambda x: x[0].case.name):
        tag = " (expected)" if xfail else ""
        print(f"FAIL {r.case.name}{tag}  [exit {r.code if r.code is not None else '-'}"
              f"{', signal ' + str(r.signal) if r.signal else ''}, {r.seconds:.1f} s, "
              f"{r.maxrss_mib:.0f} MiB]")
        for k, whys in r.classes.items():
            for w in whys[:2]:
                print(f"    {k}: {w}")
    slow = sorted((r for r in results if r.seconds > a.timeout / 4 and "hang" not in r.classes),
                  key=lambda r: -r.seconds)
    for r in slow[:10]:
        print(f"slow {r.case.name}: {r.seconds:.1f} s")
    for r in skipped:
        print(f"skipped {r.case.name}: {r.skipped}")
    print("\ncounts per class (cases; a case can be in several):")
    for k, v in counts.items():
        x = f"  (+{xcounts[k]} expected)" if xcounts[k] else ""
        print(f"  {k:10} {v:4}{x}   {CLASSES[k]}")
    print(f"failing cases written to {failures}/NAME/ (repro.sh, files/, case.json)")
    (a.out / "results.json").write_text(json.dumps({
        "cases": len(cases), "seconds": round(wall, 1), "counts": counts,
        "expected_counts": xcounts,
        "failing": {r.case.name: r.classes for r, _ in failing},
        "times": {r.case.name: round(r.seconds, 2) for r in results}}, indent=1) + "\n")
    return 1 if any(counts.values()) else 0


if __name__ == "__main__":
    sys.exit(main())
