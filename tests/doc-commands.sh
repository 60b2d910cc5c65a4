#!/usr/bin/env bash
# Runs every command that README.md and docs/*.md show, so that the documentation stays
# true. tests/run-all.sh calls it after the cargo tests:
#
#   bash tests/doc-commands.sh          # about a minute once the release build exists
#
# A command is a line of a fenced code block marked `sh`, `bash` or `shell` (a `console`
# block: its lines starting with `$ `); a line ending in `\` continues on the next. Output
# goes in `text` blocks, which are not read. Each command is, in this order:
#
# - matched to the test or script that runs it (COVERED below: the ROS 2 command-line
#   tools through their rclpy equivalents, the set-up steps of tests/run-all.sh, ...);
#   the script checks that the test or line it names exists;
# - an `hcas` command (`hcas`, `target/release/hcas`, `cargo run --release -p hcas --`,
#   also after `bash tests/netns.sh`): `hcas <sub> --help` for every subcommand shown,
#   then the command itself, shortened: `--steps` 20 (launch, simulate, plot), `--tests 1
#   --steps 50` (experiment, compare), bags and plots written to a temporary folder,
#   `bags/killed.mcap` standing for a killed recording (the sample bag cut short) and
#   `bags/killed.recovered.mcap` for what `hcas bag recover` makes of it;
# - a node binary (`target/release/<node> --ros-args …`): started for 5 s; it must still
#   be running (waiting for the other nodes) when stopped;
# - the fuzz command (`cargo run --release -p hcas_fuzz -- …`): its binary
#   `target/release/hcas-fuzz` with the same arguments but `--cases 100`;
# - `cargo bench -p P`: run with few samples (DMPC_BENCH_EPISODES=4, HCAS_BENCH_STEPS=20,
#   HCAS_BENCH_RUNS=1); `cargo build …`: run; `cargo test -p P …`: the package must
#   exist (tests/run-all.sh runs every test of the workspace). The documented cargo build
#   and bench commands (and `cargo build --release -p hcas`, and `-p hcas_fuzz` when a
#   fuzz command is shown) are built first, as written.
#
# Anything else fails the script: a command added to the docs is checked or refused.
# NOT_RUN names the documents whose commands are only listed, with the reason.
# A trailing comment `# exit code N` says the command is meant to exit with N (default 0).
# Every command runs inside tests/netns.sh (a private loopback-only network namespace),
# so no DDS participant it opens can reach the network. HCAS_DOC_NO_BUILD=1 uses the
# binaries already built instead of running cargo build first.
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"

exec python3 - "$@" <<'PY'
import os
import pathlib
import re
import shlex
import shutil
import subprocess
import sys
import tempfile
import time
import json

ROOT = pathlib.Path.cwd()
DOCS = [ROOT / "README.md"] + sorted((ROOT / "docs").glob("*.md"))
NODES = {"sensing_sim", "path_planner", "conflict_detector", "dmpc_controller",
         "reactive_guard", "arbiter"}
HCAS = ROOT / "target" / "release" / "hcas"
FUZZ = ROOT / "target" / "release" / "hcas-fuzz"
FUZZ_BUILD = ["cargo", "build", "--release", "-p", "hcas_fuzz"]
TIMEOUT_S = 240
LIVE = "tests/interop/test_live_launch.py"

# Commands run by another test or script: (pattern on the command as written, what runs
# it, file, a line that must be in that file).
COVERED = [
    (r"^bash tests/run-all\.sh$", "the CI entry point", ".ci/run", "bash tests/run-all.sh"),
    (r"^bash tests/interop/setup\.sh$", "tests/run-all.sh", "tests/run-all.sh",
     "bash tests/interop/setup.sh"),
    (r"^source build/interop-env\.sh$", "tests/run-all.sh", "tests/run-all.sh",
     "source build/interop-env.sh"),
    (r"^bash tests/netns\.sh cargo test --workspace -- --ignored --test-threads=1$",
     "tests/run-all.sh", "tests/run-all.sh",
     "bash tests/netns.sh cargo test --workspace -- --ignored --test-threads=1"),
    (r"^bash tests/netns\.sh \S*python -m pytest tests/interop", "tests/run-all.sh",
     "tests/run-all.sh", "-m pytest tests/interop"),
    (r"^bash tests/doc-commands\.sh$", "tests/run-all.sh", "tests/run-all.sh",
     "bash tests/doc-commands.sh"),
    (r"^ip link set lo multicast on; ip route add 224\.0\.0\.0/4 dev lo$",
     "tests/netns.sh (inside its namespace)", "tests/netns.sh", "ip route add 224.0.0.0/4 dev lo"),
    # The ROS 2 command line is not on PyPI: the interop tests do the same with rclpy.
    (r"^ros2 node list", "rclpy's graph", LIVE,
     "def test_rclpy_graph_and_parameter_client_see_every_node"),
    (r"^ros2 topic (echo|list)", "rclpy subscribers on every topic", LIVE,
     "def test_rclpy_receives_every_topic_with_the_recorded_values"),
    (r"^ros2 param (list|get|set)", "rclpy's parameter client", LIVE,
     "def test_rclpy_graph_and_parameter_client_see_every_node"),
    (r"^(mkdir -p ~/hcas_ws/src|cd ~/hcas_ws && colcon build)",
     "tests/interop/setup.sh (the same rosidl build from PyPI wheels) and its checks",
     "tests/interop/test_msgs_build.py", "def test_installed_msg_file_is_this_one"),
    # A launch whose inner layer is another process: the rclpy layer of the interop test.
    (r"-r arbiter:cmd/reactive:=cmd/reactive_alt", "an rclpy inner layer swapped in", LIVE,
     "def test_an_rclpy_inner_layer_swapped_in_by_remapping_is_applied"),
]


# Documents whose shell blocks are not run here, and why (their commands are listed).
NOT_RUN = {
    "docs/msg-codegen.md": "reproduces an evaluation in a crate outside the repository, "
                           "which fetches crates from crates.io",
    "docs/scaling.md": "its benchmark flies 1,000 UAVs for minutes; the scenario "
                       "generator and the runner it times have their own tests",
}


def extract(path):
    """(line number, command, expected exit code) of every command in a shell block."""
    out, lang, fence, pending, start = [], None, None, "", 0
    for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
        stripped = line.strip()
        if fence is None:
            m = re.match(r"^(`{3,}|~{3,})\s*([\w+-]*)", stripped)
            if m:
                fence, lang = m.group(1), m.group(2).lower()
            continue
        if stripped.startswith(fence) and stripped.strip(fence[0]) == "":
            fence = None
            continue
        if lang not in ("sh", "bash", "shell", "console"):
            continue
        if lang == "console":
            if not pending and not stripped.startswith("$ "):
                continue
            if not pending:
                stripped = stripped[2:]
        if not pending:
            start = n
        if stripped.endswith("\\"):
            pending += stripped[:-1] + " "
            continue
        text = (pending + stripped).strip()
        pending = ""
        if not text or text.startswith("#"):
            continue
        m = re.search(r"\s#.*\bexit code (\d+)", text)
        out.append((start, text, int(m.group(1)) if m else 0))
    return out


def without_comment(text):
    return " ".join(shlex.split(text, comments=True))


def netns(argv):
    return ["bash", "tests/netns.sh"] + argv


failures = []
runs = []      # (where, shown, argv, env, expected, timeout_kill)
covered = []   # (where, shown, by)
helps = set()
tmp = pathlib.Path(tempfile.mkdtemp(prefix="hcas-doc-commands-"))
killed = tmp / "killed.mcap"
sample = ROOT / "bags" / "paper-sample.mcap"
with open(sample, "rb") as src, open(killed, "wb") as dst:
    dst.write(src.read(900_000))   # no summary, no footer: what a SIGKILL leaves


def bag_path(arg, where):
    if arg == "bags/killed.mcap":
        return str(killed)
    if arg == "bags/killed.recovered.mcap":  # what `hcas bag recover bags/killed.mcap` writes
        return str(tmp / "killed.recovered.mcap")
    if not (ROOT / arg).exists():
        failures.append(f"{where}: {arg} does not exist")
    return arg


def short_hcas(args, where):
    """The documented hcas command, shortened to run in seconds."""
    if not args:
        return None
    sub, rest, ros = args[0], list(args[1:]), []
    if "--" in rest:
        i = rest.index("--")
        rest, ros = rest[:i], rest[i:]
    if sub not in ("launch", "simulate", "experiment", "compare", "plot", "report", "replay", "bag"):
        failures.append(f"{where}: unknown hcas subcommand {sub!r}")
        return None
    helps.add(sub)
    out, i = [], 0
    while i < len(rest):
        a = rest[i]
        if a in ("--steps", "--tests", "--bag-dir", "--plot", "--out", "--summary", "--work-dir"):
            if i + 1 >= len(rest):
                failures.append(f"{where}: {a} without a value")
                return None
            v = rest[i + 1]
            i += 2
            if a == "--steps" and sub == "plot":
                out += [a, "20"]
            elif a in ("--plot", "--out", "--summary"):
                out += [a, str(tmp / pathlib.Path(v).name)]
            elif a == "--work-dir":
                out += [a, str(tmp / "work")]
            # --steps and --tests are set below, --bag-dir too
            continue
        if a.endswith(".mcap"):
            a = bag_path(a, where)
        out.append(a)
        i += 1
    if sub in ("launch", "simulate"):
        out += ["--steps", "20"]
        if "--no-bag" not in out:
            out += ["--bag-dir", str(tmp / "bags")]
    if sub in ("experiment", "compare"):
        out += ["--tests", "1", "--steps", "50"]
    return [str(HCAS), sub] + out + ros


def classify(path, n, text, expected):
    where = f"{path.relative_to(ROOT)}:{n}"
    for pattern, by, file, needle in COVERED:
        if re.search(pattern, text.split(" #")[0].strip()):
            if needle not in (ROOT / file).read_text(encoding="utf-8"):
                failures.append(f"{where}: {text!r} is said to be covered by {file}, "
                                f"which lacks {needle!r}")
            covered.append((where, text, f"{by} ({file})"))
            return
    try:
        tokens = shlex.split(text, comments=True)
    except ValueError as e:
        failures.append(f"{where}: cannot parse {text!r}: {e}")
        return
    if any(t in ("&&", "||", ";", "|", "&", ">", "<") or t.endswith(";") for t in tokens):
        failures.append(f"{where}: {text!r}: a compound command; not checked "
                        "(write one command per line, or add it to tests/doc-commands.sh)")
        return
    if tokens[:2] == ["bash", "tests/netns.sh"]:
        tokens = tokens[2:]
    env = {}
    if tokens[:5] == ["cargo", "run", "--release", "-p", "hcas"] and tokens[5:6] == ["--"]:
        tokens = ["hcas"] + tokens[6:]
    if tokens and tokens[0] in ("hcas", "target/release/hcas", "./target/release/hcas"):
        argv = short_hcas(tokens[1:], where)
        if argv:
            runs.append((where, text, argv, env, expected, False))
        return
    if tokens[:6] == ["cargo", "run", "--release", "-p", "hcas_fuzz", "--"]:
        args = tokens[6:]
        if "--cases" in args and args.index("--cases") + 1 < len(args):
            args[args.index("--cases") + 1] = "100"
        else:
            args += ["--cases", "100"]
        runs.append((where, text, [str(FUZZ)] + args, env, expected, False))
        return
    if tokens and tokens[0].startswith("target/release/") and tokens[0].split("/")[-1] in NODES:
        runs.append((where, text, ["timeout", "5"] + tokens, env, 124, True))
        return
    if tokens[:2] == ["cargo", "bench"]:
        env = {"DMPC_BENCH_EPISODES": "4", "HCAS_BENCH_STEPS": "20", "HCAS_BENCH_RUNS": "1"}
        runs.append((where, text, tokens, env, expected, False))
        return
    if tokens[:2] == ["cargo", "build"]:
        runs.append((where, text, tokens, env, expected, False))
        return
    if tokens[:2] == ["cargo", "test"]:
        pkgs = [tokens[i + 1] for i, t in enumerate(tokens[:-1]) if t == "-p"]
        missing = [p for p in pkgs if p not in PACKAGES]
        if missing:
            failures.append(f"{where}: {text!r}: no package {', '.join(missing)} in the workspace")
        covered.append((where, text, "cargo test --workspace (tests/run-all.sh)"))
        return
    failures.append(f"{where}: {text!r} is not checked: make it one of the forms "
                    "tests/doc-commands.sh runs, or add it to its COVERED list")


meta = subprocess.run(["cargo", "metadata", "--no-deps", "--format-version", "1", "--offline"],
                      capture_output=True, text=True, check=True)
PACKAGES = {p["name"] for p in json.loads(meta.stdout)["packages"]}

found = 0
not_run = []
for doc in DOCS:
    for n, text, expected in extract(doc):
        found += 1
        reason = NOT_RUN.get(str(doc.relative_to(ROOT)))
        if reason:
            not_run.append((f"{doc.relative_to(ROOT)}:{n}", text, reason))
        else:
            classify(doc, n, text, expected)
if found < 10:
    failures.append(f"only {found} commands found in {len(DOCS)} files: has the marking changed?")

# Build first, outside the namespace, exactly as the documented cargo commands will
# (another package selection resolves other features and builds everything again), so
# that they find their artifacts when they run.
t_start = time.monotonic()
if os.environ.get("HCAS_DOC_NO_BUILD") != "1" and not failures:
    builds = [["cargo", "build", "--release", "-p", "hcas"]]
    for _, _, argv, _, _, _ in runs:
        if argv[:1] == [str(FUZZ)]:
            builds.append(FUZZ_BUILD)
        elif argv[:2] == ["cargo", "build"]:
            builds.append(argv)
        elif argv[:2] == ["cargo", "bench"]:
            builds.append(argv[:2] + ["--no-run"] + argv[2:])
    for cmd in [c for i, c in enumerate(builds) if c not in builds[:i]]:
        print("== doc-commands:", " ".join(cmd), flush=True)
        subprocess.run(cmd, check=True, stdin=subprocess.DEVNULL)
t_built = time.monotonic()


def run(where, shown, argv, env, expected):
    t = time.monotonic()
    try:
        p = subprocess.run(netns(argv), cwd=ROOT, stdin=subprocess.DEVNULL,
                           capture_output=True, text=True, timeout=TIMEOUT_S,
                           env={**os.environ, "RUST_BACKTRACE": "0", **env})
        rc, output = p.returncode, p.stdout + p.stderr
    except subprocess.TimeoutExpired as e:
        rc, output = "timeout", f"killed after {TIMEOUT_S} s"
    dt = time.monotonic() - t
    ok = rc == expected
    print(f"{'ok  ' if ok else 'FAIL'} {dt:6.1f} s  {where}: {shown}", flush=True)
    if not ok:
        tail = "\n".join(output.strip().splitlines()[-25:])
        failures.append(f"{where}: {shown!r} ran as {' '.join(argv)!r}: exit {rc}, "
                        f"expected {expected}\n{tail}")


if not failures:
    print(f"== doc-commands: {len(runs)} commands to run, {len(covered)} run by other tests, "
          f"{len(not_run)} not run ({found} in {', '.join(str(d.relative_to(ROOT)) for d in DOCS)})",
          flush=True)
    run("hcas", "hcas --help", [str(HCAS), "--help"], {}, 0)
    for sub in sorted(helps):
        run("hcas", f"hcas {sub} --help", [str(HCAS), sub, "--help"], {}, 0)
    for where, shown, argv, env, expected, _ in runs:
        run(where, shown, argv, env, expected)
    for where, shown, by in covered:
        print(f"elsewhere  {where}: {shown}  [{by}]")
    for where, shown, reason in not_run:
        print(f"not run    {where}: {shown}  [{reason}]")

shutil.rmtree(tmp, ignore_errors=True)
t_end = time.monotonic()
if failures:
    print(f"\n== doc-commands: {len(failures)} failed", file=sys.stderr)
    for f in failures:
        print(f"- {f}", file=sys.stderr)
    sys.exit(1)
print(f"== doc-commands: every documented command checked (build {t_built - t_start:.0f} s, "
      f"commands {t_end - t_built:.0f} s)")
PY
