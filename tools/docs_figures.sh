#!/usr/bin/env bash
# Regenerates the figures and example outputs that README.md and docs/*.md quote, from the
# commands that produce them, so the docs cannot drift from the code (README, "Docs that stay
# true"). A generated block is marked in the Markdown:
#   <!-- generated: NAME (COMMAND) -->      a table made by the recipe NAME below; COMMAND says
#   ...                                     what measured it
#   <!-- end generated -->
#   <!-- generated: NAME -->                a console transcript: the fenced block's "$ " lines
#   ```                                     are run (bash, from a scratch copy of the tree where
#   $ command                               build/default is --build), and the lines after each
#   output                                  are replaced by its output (stdout and stderr)
#   ```
#   <!-- end generated -->
# Only deterministic figures are generated: bit-exact outputs, simulation figures, avr-size
# bytes, emulator cycle counts; never host timings.
#
#   tools/docs_figures.sh [--write] [--build DIR] [--accuracy DIR]
#     (default)       check: regenerate into a temporary copy, print a diff and exit 1 when a
#                     committed doc is out of date (CTest docs.generated_blocks_are_up_to_date)
#     --write         rewrite the blocks in place
#     --build DIR     the build folder (default build/default): tools/hypercube, firmware/*.elf
#     --accuracy DIR  the outputs of tools/accuracy.sh (default: run it into a temporary folder)
# Exit 0: up to date (or written); 1: a doc is out of date; 2: a command or a block failed.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
mode=check build=$here/build/default accuracy=
while [ $# -gt 0 ]; do
  case $1 in
    --write) mode=write ;;
    --build) build=$(cd "$2" && pwd); shift ;;
    --accuracy) accuracy=$2; shift ;;
    *) echo "usage: tools/docs_figures.sh [--write] [--build DIR] [--accuracy DIR]" >&2; exit 2 ;;
  esac
  shift
done
[ -x "$build/tools/hypercube" ] || {
  echo "docs_figures.sh: $build/tools/hypercube is not built (cmake --build --preset default)" >&2
  exit 2
}
scratch=$(mktemp -d)
trap 'rm -rf "$scratch"' EXIT
if [ -z "$accuracy" ]; then
  accuracy=$scratch/accuracy
  "$here/tools/accuracy.sh" "$build/tools/hypercube" "$accuracy" >/dev/null 2>&1 || {
    echo "docs_figures.sh: tools/accuracy.sh failed (run it alone to see why)" >&2
    exit 2
  }
fi
accuracy=$(cd "$accuracy" && pwd)
export LC_ALL=C TZ=UTC
exec python3 - "$mode" "$here" "$build" "$accuracy" "$scratch" <<'PY'
import difflib, json, os, re, shutil, subprocess, sys

mode, repo, build, accuracy, scratch = sys.argv[1:]
docs = ["README.md"] + sorted("docs/" + f for f in os.listdir(f"{repo}/docs") if f.endswith(".md"))
BEGIN = re.compile(r"^<!-- generated: ([a-z0-9_-]+)(?: \((.*)\))? -->$")
END = "<!-- end generated -->"


class Failure(Exception):
    pass


def sh(cmd, stderr=False, timeout=120):
    """Runs a command of a recipe, returns its stdout (and stderr, after it, with stderr=True).
    Its failure fails the regeneration: an error is never quoted as a figure."""
    r = subprocess.run(cmd, cwd=repo, capture_output=True, text=True, timeout=timeout)
    if r.returncode != 0:
        raise Failure(f"{' '.join(cmd)} exited {r.returncode}: {r.stderr.strip()}")
    return r.stdout + (r.stderr if stderr else "")


# --- console transcripts ---------------------------------------------------------------------
# The commands run from a scratch copy of the tree: the repository's folders linked, build/default
# pointing at --build, and out/ a fresh folder, so the documented relative paths work as written.
work = f"{scratch}/work"
os.makedirs(f"{work}/build")
os.makedirs(f"{work}/out")
for entry in os.listdir(repo):
    if entry not in ("build", "out", ".git"):
        os.symlink(f"{repo}/{entry}", f"{work}/{entry}")
os.symlink(build, f"{work}/build/default")


def transcript(name, body):
    """body: the block's lines. Re-runs its '$ ' commands, returns the block with their output."""
    fence = [i for i, l in enumerate(body) if l.startswith("```")]
    if len(fence) != 2:
        raise Failure(f"{name}: a console block holds exactly one fenced code block")
    lines = body[fence[0] + 1:fence[1]]
    commands = []  # (displayed lines, command text)
    i = 0
    while i < len(lines):
        if not lines[i].startswith("$ "):
            i += 1  # output of the previous command: regenerated
            continue
        shown = [lines[i]]
        while shown[-1].endswith("\\") and i + 1 < len(lines):
            i += 1
            shown.append(lines[i])
        heredoc = re.search(r"<<-?'?([A-Z]+)'?", shown[-1])
        if heredoc:
            while i + 1 < len(lines) and lines[i + 1] != heredoc.group(1):
                i += 1
                shown.append(lines[i])
            i += 1
            shown.append(lines[i])
        commands.append((shown, "\n".join(shown)[2:]))
        i += 1
    if not commands:
        raise Failure(f"{name}: a console block without '$ ' commands")
    # One shell for the block (variables carry over); each command sees the previous one's
    # exit status (`echo $?`), and its stdout and stderr are quoted as one stream.
    # $H is the docs' name for the command-line program (README).
    script = ["H=build/default/tools/hypercube", "__rc=0"]
    for k, (_, cmd) in enumerate(commands):
        script += [f"printf '\\n\\x1e{k}\\n'", "(exit $__rc)", "{ " + cmd + "\n} 2>&1", "__rc=$?",
                   "printf '%d\\n' $__rc >&3"]
    rcs = f"{scratch}/rc"
    r = subprocess.run(["bash", "-c", "exec 3>" + rcs + "\n" + "\n".join(script)], cwd=work,
                       capture_output=True, text=True, timeout=300)
    parts = re.split(r"\n\x1e\d+\n", "\n" + r.stdout)[1:]
    codes = open(rcs).read().split()
    if len(parts) != len(commands) or len(codes) != len(commands):
        raise Failure(f"{name}: the transcript's shell stopped early: {r.stderr.strip()}")
    for (shown, _), code in zip(commands, codes):
        if code in ("126", "127"):  # not found or not executable: a broken command, not an example
            raise Failure(f"{name}: '{shown[0]}' exited {code} (command not found?)")
    out = body[:fence[0] + 1]
    for (shown, _), text in zip(commands, parts):
        out += shown
        out += [l.rstrip() for l in text.replace(work + "/", "").rstrip("\n").split("\n") if text]
    return out + body[fence[1]:]


# --- recipes: tables computed from a command's output ----------------------------------------
def avr_size(elf):
    sec = {}
    for line in sh(["avr-size", "-A", elf]).splitlines():
        f = line.split()
        if len(f) >= 2 and f[0].startswith(".") and f[1].isdigit():
            sec[f[0][1:]] = int(f[1])
    g = lambda s: sec.get(s, 0)
    return g("text") + g("data"), g("data") + g("bss") + g("noinit")


def firmware_runs():
    """The frame benchmark and the real ELF's checks in simavr (emulated cycles: deterministic)."""
    fw = f"{build}/firmware"
    # simavr prints the firmware's UART output on stderr.
    bench = sh(["timeout", "60", "simavr", "-m", "atmega2560", "-f", "16000000",
                f"{fw}/frame_cycles_bench.elf"], stderr=True)
    if not os.access(f"{build}/tests/fw_elf_check", os.X_OK):
        raise Failure(f"{build}/tests/fw_elf_check is not built (it needs libsimavr)")
    check = sh(["timeout", "120", f"{build}/tests/fw_elf_check", f"{fw}/hypercube_fw.elf",
                "avr-nm"], stderr=True)
    return re.sub(r"\x1b\[[0-9;]*m", "", bench + check)


def find(pattern, text, what):
    m = re.search(pattern, text)
    if not m:
        raise Failure(f"no {what} in the output (pattern {pattern!r})")
    return m.group(1)


def firmware_budgets():
    out = firmware_runs()
    flash, ram = avr_size(f"{build}/firmware/hypercube_fw.elf")
    # The build id (git short hash, 8 characters; "-dirty" with local changes, "unknown" without
    # git) is a string in .data, padded to even bytes (measured: "unknown" 2 B less, an id with
    # "-dirty" 6 B more): quote the bytes of a clean checkout's build.
    build_id = find(r"hello: firmware \S+ build (\S+)", out, "build id")
    padded = lambda n: (n + 2) // 2 * 2  # n characters and the terminating NUL
    flash -= padded(len(build_id)) - padded(8)
    ram -= padded(len(build_id)) - padded(8)
    frame = int(find(r"frame_cycles max=(\d+)", out, "worst frame"))
    load = find(r"live: CPU load ([0-9.]+) %", out, "live-mode CPU load")
    return ["| figure | measured | budget |", "|---|---|---|",
            f"| flash (text + data) | {flash:,} B | 32 KiB |",
            f"| static RAM (data + bss + noinit) | {ram:,} B | 4 KiB |",
            f"| one two-carrier frame, worst case | {frame:,} cycles | 16,000 |",
            f"| live-mode CPU load, interrupts included | {load} % | 25 % |",
            "| HIL real time at 100 Hz, 500000 baud | no underrun; link 18.6 % / 14.8 % used | |"]


EXPERIMENTS = (("paper_xy_table", "XY table", 17, "1.5", (10.0, 16.5)),  # the paper's Figs. 6, 15
               ("paper_robot", "robot", 11, "2", (18.6, 13.7)))


def accuracy_track(name):
    return json.load(open(f"{accuracy}/{name}.analysis/summary.json"))["tracks"][0]


def signed(v, digits=1):
    """+1.8, −0.9 (a minus sign, as the docs' prose writes it)."""
    t = f"{v:+.{digits}f}"
    return t.replace("-", "\u2212")


def accuracy_comparison():
    """README: the paper's four standard deviations beside the simulation's (tools/accuracy.sh)."""
    rows = ["| experiment | | paper | simulation |", "|---|---|---|---|"]
    for name, label, _, z, (px, py) in EXPERIMENTS:
        t = accuracy_track(name)
        rows.append(f"| {label}, Z = {z} m | σX / σY | {px:.1f} / {py:.1f} mm | "
                    f"{t['x']['sigma_mm']:.1f} / {t['y']['sigma_mm']:.1f} mm |")
    return rows


def accuracy_paper():
    """docs/accuracy.md: the same with the differences."""
    rows = ["| experiment | | paper | ours | difference |", "|---|---|---|---|---|"]
    for name, label, khz, z, paper in EXPERIMENTS:
        t = accuracy_track(name)
        for k, (axis, p) in enumerate(zip("XY", paper)):
            o = t[axis.lower()]["sigma_mm"]
            head = f"{label}, {khz} kHz, Z = {z} m" if k == 0 else ""
            rows.append(f"|{' ' + head if head else ''} | σ{axis} | {p:.1f} mm | {o:.1f} mm | "
                        f"{signed(round(100 * (o - p) / p), 0)} % |")
    return rows


def accuracy_figures():
    rows = ["| experiment | frames used | mean error | RMS | p95 | max | bias X / Y | τX / τY (s) |",
            "|---|---|---|---|---|---|---|---|"]
    for name, label, *_ in EXPERIMENTS:
        t = accuracy_track(name)
        e, ac = t["error"], t["autocorrelation"]
        tau = " / ".join(f"{ac[a]['correlation_time_s']:.2f}" for a in "xy")
        rows.append(f"| {label} | {t['used']} of {t['samples']} | {e['mean_mm']:.1f} | "
                    f"{e['rms_mm']:.1f} | {e['p95_mm']:.1f} | {e['max_mm']:.1f} | "
                    f"{signed(t['x']['bias_mm'])} / {signed(t['y']['bias_mm'])} | {tau} |")
    return rows


def accuracy_fits():
    rows = ["| calibration run | train: mean, σX, σY | held-out: mean, σX, σY |", "|---|---|---|"]
    for name, label, *_ in EXPERIMENTS:
        fit = json.load(open(f"{accuracy}/{name}.cal.json"))["carriers"][0]["fit"]
        cell = lambda f: (f"{1e3 * f['mean_m']:.1f}, {1e3 * f['sigma_x_m']:.1f}, "
                          f"{1e3 * f['sigma_y_m']:.1f} mm ({f['points']} points)")
        rows.append(f"| {label} | {cell(fit['train'])} | {cell(fit['held_out'])} |")
    return rows


BUDGET_ROWS = (  # source in budget.json, the table's name for it, how it is isolated
    ("calibration model", "calibration model", "Eq. 1 on the exact photocurrent ratios − truth"),
    ("demodulator dynamics", "demodulator dynamics",
     "Eq. 1 on the lock-in voltages − on the exact photocurrents"),
    ("ADC quantization", "ADC quantization",
     "firmware core on the codes − Eq. 1 on the same lock-in voltages"),
    ("shot noise", "shot noise", "ambient + shot noise only − ambient without noise"),
    ("TIA noise", "TIA noise (Rf, amplifier floor)", "√(all photodiode noise² − shot²)"),
    ("ADC noise", "ADC noise (0.5 LSB)", "ideal + ADC noise − ideal"),
    ("ambient light", "ambient light (half light)", "ideal + ambient, no noise − ideal"),
    ("carrier crosstalk", "carrier crosstalk", "ideal with the other LED lit − ideal"),
    ("PLL phase jitter", "PLL phase jitter", "inside the noise terms (see below)"),
    ("sensor tilt", "sensor tilt", "ideal + roll/pitch − ideal"),
    ("height error", "height error (Z off by 10 mm)", "full run's codes with Z + 10 mm − with Z"),
    ("root-sum-square", "**root-sum-square**", ""),
    ("full simulation", "**full simulation**", "the scenario as written"),
    ("exact inversion", "exact inversion (for comparison)",
     "cosine-geometry inversion instead of Eq. 1 − truth"))


def accuracy_budget():
    terms = {}
    for name, *_ in EXPERIMENTS:
        for t in json.load(open(f"{accuracy}/{name}.budget.json"))["terms"]:
            terms[(name, t["source"])] = t
    rows = ["| source | how it is isolated | XY table σX | σY | robot σX | σY |",
            "|---|---|---|---|---|---|"]
    for source, label, how in BUDGET_ROWS:
        cells = []
        for name, *_ in EXPERIMENTS:
            if (name, source) not in terms:
                raise Failure(f"{name}.budget.json has no term '{source}'")
            t = terms[(name, source)]
            x, y = f"{t['sigma_x_mm']:.2f}", f"{t['sigma_y_mm']:.2f}"
            if source == "PLL phase jitter":
                x = y = "–"
            elif source == "carrier crosstalk" and t["frames"] == 0:
                x, y = "0 (one LED)", "0"
            elif label.startswith("**"):
                x, y = f"**{x}**", f"**{y}**"
            cells += [x, y]
        rows.append(f"| {label} | {how} | " + " | ".join(cells) + " |")
    return [r.replace("|  |", "| |") for r in rows]


RECIPES = {
    "firmware-budgets": firmware_budgets,
    "accuracy-comparison": accuracy_comparison,
    "accuracy-paper": accuracy_paper,
    "accuracy-figures": accuracy_figures,
    "accuracy-fits": accuracy_fits,
    "accuracy-budget": accuracy_budget,
}


def regenerate(path):
    lines = open(path).read().split("\n")
    out, i = [], 0
    while i < len(lines):
        m = BEGIN.match(lines[i])
        out.append(lines[i])
        i += 1
        if not m:
            if lines[i - 1].startswith("<!-- generated"):
                raise Failure(f"{path}:{i}: malformed marker (<!-- generated: NAME (COMMAND) -->)")
            continue
        start = i
        while i < len(lines) and lines[i] != END:
            if BEGIN.match(lines[i]):
                break
            i += 1
        if i == len(lines) or lines[i] != END:
            raise Failure(f"{path}:{start}: block '{m.group(1)}' has no '{END}'")
        name, body = m.group(1), lines[start:i]
        try:
            if name in RECIPES:
                out += RECIPES[name]()
            else:
                out += transcript(name, body)
        except Failure as e:
            raise Failure(f"{path}:{start}: {e}")
        except subprocess.TimeoutExpired as e:
            raise Failure(f"{path}:{start}: block '{name}' timed out after {e.timeout} s")
    return "\n".join(out)


status = 0
try:
    for doc in docs:
        old = open(f"{repo}/{doc}").read()
        if "<!-- generated" not in old:
            continue
        new = regenerate(f"{repo}/{doc}")
        if new == old:
            continue
        if mode == "write":
            tmp = f"{repo}/{doc}.tmp"
            open(tmp, "w").write(new)
            os.replace(tmp, f"{repo}/{doc}")
            print(f"docs_figures.sh: rewrote {doc}")
        else:
            sys.stdout.writelines(difflib.unified_diff(old.splitlines(True), new.splitlines(True),
                                                       f"a/{doc}", f"b/{doc} (regenerated)"))
            status = 1
except Failure as e:
    print(f"docs_figures.sh: {e}", file=sys.stderr)
    sys.exit(2)
if status:
    print("docs_figures.sh: the docs above are out of date: run tools/docs_figures.sh --write",
          file=sys.stderr)
sys.exit(status)
PY
