#!/usr/bin/env python3
"""The recipes and the block rewriter behind tools/docs_figures.sh (run that: it builds the
arguments). Rewrites the generated blocks of README.md and docs/*.md from the commands that
produce them (README, "Docs that stay true").
  docs/figures.py MODE REPO BUILD ACCURACY SCRATCH   MODE: check or write
"""
import difflib, json, os, re, subprocess, sys, textwrap

mode, repo, build, accuracy, scratch = sys.argv[1:]
# README last: its recipes quote runs that the docs' console blocks make (out/robot/...).
docs = sorted("docs/" + f for f in os.listdir(f"{repo}/docs") if f.endswith(".md")) + ["README.md"]
BEGIN = re.compile(r"^<!-- generated: ([a-z0-9_-]+)(?: \((.*)\))? -->$")
END = "<!-- end generated -->"


class Failure(Exception):
    pass


def sh(cmd, stderr=False, timeout=120, check=True):
    """Runs a command of a recipe, returns its stdout (and stderr, after it, with stderr=True).
    Its failure fails the regeneration (an error is never quoted as a figure) unless check=False:
    then the lines a recipe looks for must still be there."""
    r = subprocess.run(cmd, cwd=repo, stdin=subprocess.DEVNULL, capture_output=True, text=True,
                       encoding="utf-8", errors="replace", timeout=timeout)
    if r.returncode != 0 and not check:
        print(f"docs_figures.sh: note: {' '.join(cmd)} exited {r.returncode}", file=sys.stderr)
    elif r.returncode != 0:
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
            if i + 1 == len(lines):
                raise Failure(f"{name}: the here-document of '{shown[0]}' has no line "
                              f"'{heredoc.group(1)}'")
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
                       stdin=subprocess.DEVNULL, capture_output=True, text=True, encoding="utf-8",
                       errors="replace", timeout=300)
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
        # Paths print relative to the tree, wherever it is checked out.
        text = text.replace(work + "/", "").replace(repo + "/", "")
        out += [l.rstrip() for l in text.rstrip("\n").split("\n") if text]
    return out + body[fence[1]:]


# --- recipes: tables computed from a command's output ----------------------------------------
def avr_sections(elf):
    sec = {}
    for line in sh(["avr-size", "-A", elf]).splitlines():
        f = line.split()
        if len(f) >= 2 and f[0].startswith(".") and f[1].isdigit():
            sec[f[0][1:]] = int(f[1])
    return sec


def firmware_runs():
    """The frame benchmark and the real ELF's checks in simavr (emulated cycles: deterministic)."""
    fw = f"{build}/firmware"
    # simavr prints the firmware's UART output on stderr.
    bench = sh(["timeout", "60", "simavr", "-m", "atmega2560", "-f", "16000000",
                f"{fw}/frame_cycles_bench.elf"], stderr=True)
    if not os.access(f"{build}/tests/fw_elf_check", os.X_OK):
        raise Failure(f"{build}/tests/fw_elf_check is not built (it needs libsimavr)")
    # Its real-time part is paced by the host and can fail on a loaded machine; the figures
    # quoted (lockstep, live, stack) are emulated cycles, and its own CTest judges it.
    check = sh(["timeout", "120", f"{build}/tests/fw_elf_check", f"{fw}/hypercube_fw.elf",
                "avr-nm"], stderr=True, check=False)
    return re.sub(r"\x1b\[[0-9;]*m", "", bench + check)


def find(pattern, text, what):
    m = re.search(pattern, text)
    if not m:
        raise Failure(f"no {what} in the output (pattern {pattern!r})")
    return m.group(1)


_fw_cache = {}


def fw():
    """Every firmware figure the docs quote, from avr-size, the frame benchmark and fw_elf_check
    (emulated cycles and bytes: deterministic; fw_elf_check's real-time run is not quoted)."""
    if _fw_cache:
        return _fw_cache
    out = firmware_runs()
    f = _fw_cache
    sec = avr_sections(f"{build}/firmware/hypercube_fw.elf")
    # The build id (git short hash, 8 characters; "-dirty" with local changes, "unknown" without
    # git) is a string in .data, padded to even bytes (measured: "unknown" 2 B less, an id with
    # "-dirty" 6 B more): quote the bytes of a clean checkout's build.
    build_id = find(r"hello: firmware \S+ build (\S+)", out, "build id")
    f["protocol"] = find(r"hello: firmware \S+ build \S+ protocol (\d+)", out, "protocol")
    padded = lambda n: (n + 2) // 2 * 2  # n characters and the terminating NUL
    data = sec.get("data", 0) - (padded(len(build_id)) - padded(8))
    f.update(text=sec.get("text", 0), data=data, bss=sec.get("bss", 0), noinit=sec.get("noinit", 0))
    f["flash"] = f["text"] + data
    f["ram"] = data + f["bss"] + f["noinit"]
    cases = [int(c) for c in re.findall(r"frame_cycles case=\d+ cycles=(\d+)", out)]
    if not cases:
        raise Failure("no frame_cycles cases in the benchmark's output")
    f["frame_min"] = min(cases)
    f["frame"] = int(find(r"frame_cycles max=(\d+)", out, "worst frame"))
    f["spare"] = round(100 * (16000 - f["frame"]) / 16000)
    for k, c in re.findall(r"kernel (\w+) cycles=(\d+)", out):
        f[k] = int(c)
    m = re.search(r"encode_frame cycles=(\d+) bytes=(\d+)", out)
    if not m:
        raise Failure("no encode_frame line in the benchmark's output")
    f["encode"], f["frame_bytes"] = int(m.group(1)), int(m.group(2))
    m = re.search(r"lockstep: (\d+) frames for 50 blocks, (\d+) bit-exact, max processing (\d+) "
                  r"cycles, ([0-9.]+) frames/s", out)
    if not m:
        raise Failure("no lockstep line in fw_elf_check's output")
    f["ls_frames"], f["ls_exact"], f["ls_max"] = int(m.group(1)), int(m.group(2)), int(m.group(3))
    f["ls_rate"] = round(float(m.group(4)))
    m = re.search(r"live: .*processing mean (\d+) max (\d+) cycles", out)
    if not m:
        raise Failure("no live processing line in fw_elf_check's output")
    f["live_mean"], f["live_max"] = int(m.group(1)), int(m.group(2))
    m = re.search(r"live: CPU load ([0-9.]+) % = interrupt handlers ([0-9.]+) % \+ send_frame "
                  r"outside them ([0-9.]+) % \(\d+ calls, (\d+) cycles each", out)
    if not m:
        raise Failure("no live CPU load line in fw_elf_check's output")
    f["cpu"], f["irq"], f["main"], f["send_frame"] = m.group(1), m.group(2), m.group(3), int(m.group(4))
    for name, calls, cyc, pct in re.findall(r"  __vector_(\w+): (\d+) calls/s, ([0-9.]+) cycles "
                                            r"each, ([0-9.]+) % CPU", out):
        f[f"v{name}"] = (int(calls), float(cyc), float(pct))
    f["stack"] = int(find(r"stack: deepest (\d+) bytes", out, "deepest stack"))
    return f


def n(v):
    """1,234 (the docs' thousands separator)."""
    return f"{v:,}"


def vec(name, cycles_digits=0):
    """'5 000/s × 142' for an interrupt vector (the docs' thin-space-free style)."""
    calls, cyc, _ = fw()[f"v{name}"]
    return f"{calls:,}/s × {cyc:.{cycles_digits}f}".replace(",", " ")


def pct(name, digits=1):
    return f"{fw()[f'v{name}'][2]:.{digits}f} %"


def firmware_budgets():
    f = fw()
    return ["| figure | measured | budget |", "|---|---|---|",
            f"| flash (text + data) | {n(f['flash'])} B | 32 KiB |",
            f"| static RAM (data + bss + noinit) | {n(f['ram'])} B | 4 KiB |",
            f"| one two-carrier frame, worst case | {n(f['frame'])} cycles | 16,000 |",
            f"| live-mode CPU load, interrupts included | {f['cpu']} % | 25 % |",
            "| HIL real time at 100 Hz, 500000 baud | no underrun; link 18.6 % / 14.8 % used | |"]


def firmware_memory():
    f = fw()
    return textwrap.wrap(f"Flash (avr-size -A of `hypercube_fw.elf`): .text {n(f['text'])} B + .data "
            f"{f['data']} B = {n(f['flash'])} B of 256 KiB (budget 32 KiB). Static RAM: .data "
            f"{f['data']} + .bss {n(f['bss'])} + .noinit {f['noinit']} = {n(f['ram'])} B of 8 KiB "
            f"(budget 4 KiB); the rest is stack and free. The deepest stack seen over the whole "
            f"`fw_elf_check` run (boot with the EEPROM load, every mode, SAVE_CONFIG) is "
            f"{f['stack']} B below RAMEND, so {(8192 - f['ram'] - f['stack']) / 1024:.1f} KiB "
            f"stay free.", 100)


def firmware_budget_line():
    f = fw()
    return textwrap.wrap(f"**Budgets** (CTest `Firmware.FitsFlashAndRamBudgets`): flash "
                         f"{n(f['flash'])} B ≤ 32,768, static RAM {n(f['ram'])} B ≤ 4,096.", 100)


def firmware_frame_table():
    f = fw()
    return ["| | cycles |", "|---|---|",
            f"| one frame, worst of eight (benchmark ELF) | **{n(f['frame'])}** (budget 16,000: "
            f"met, {f['spare']} % to spare; gate 11,500; 13,768 before the magnitude sine and the "
            f"unrolled division, 23,524 before the word-pair kernels, 31,143 before the first AVR "
            f"paths, 41,140 before the shared sine) |",
            f"| one frame, worst of {f['ls_frames']} lockstep frames in the real firmware "
            f"(`fw_elf_check`, full calibration) | {n(f['ls_max'])}, all {f['ls_exact']} bit-exact "
            f"against the host |",
            f"| per carrier: 2 × `ratio_q29` (30-step long division in assembly, unrolled) | 2 × "
            f"{n(f['ratio_q29'])} |",
            f"| per carrier: 2 × `square_q29` (unsigned square of the magnitude), shared by both "
            f"axes | 2 × {n(f['square_q29'])} |",
            f"| per carrier: 2 × `eq1_q29` (4 product-scanning multiply-accumulates into a word "
            f"pair; the kernel "
            f"measures {n(f['eq1_q29'])} with its squares) | 2 × "
            f"~{round((f['eq1_q29'] - 2 * f['square_q29']) / 10) * 10:,} |",
            f"| per carrier: 2 × `offset_um` (9-byte unsigned product, shift and saturation on "
            f"bytes) | 2 × {n(f['offset_um'])} |",
            f"| per frame: `sin_q30` + `cos_q30` (once, shared by both carriers; Horner on "
            f"magnitudes, products of 1 to 4 bytes) | 2 × "
            f"{n(f['sin_q30'])} |",
            f"| FRAME encoding (`proto::encode_frame`, {f['frame_bytes']} bytes: fields by pointer, "
            f"then one pass of CRC and COBS) | {n(f['encode'])} (was 7,812: 29 cycles a byte) |"]


def firmware_modes_table():
    f = fw()
    return [
        "| check | result |", "|---|---|",
        f"| handshake | HELLO_RESP with the nonce, protocol {f['protocol']}, firmware 1.0.0, build id, "
        "EEPROM status, reset flags |",
        f"| lockstep, full calibration, host headings 0.04 turn apart, 50 blocks each sent after "
        f"the previous frame | {f['ls_frames']} frames, {f['ls_exact']} bit-exact against "
        f"`fw::process_frame`, **{f['ls_rate']} frames/s** |",
        "| real-time, 4-block prefill then one block per FRAME, 300 frames (host-paced: not "
        "quoted from a run) | no underrun while blocks are streamed (the last 4 frames drain the "
        "FIFO), 0 NAKs, 0 receive CRC or framing errors, period 10.0000 ms from the board's "
        "timestamps |",
        "| live, 1000..3500 mV on ADC0..5, 1 s | 100 frames, period 10.0000 ms (min 9 999, max "
        "10 001 µs), codes as injected (simavr converts floor(mV × 1023 / 5000)) |",
        "| live, then 5000 mV on ADC4 | every frame flags carrier 1 (only) saturated |",
        f"| live: processing (`cycles` field, incl. interrupts inside it) | mean "
        f"{n(f['live_mean'])}, max {n(f['live_max'])} cycles |",
        f"| live: **total CPU load** | **{f['cpu']} %** (budget 25 %: met; the test fails above "
        f"19.5 %) = interrupt handlers {f['irq']} % + `BoardApp::send_frame` outside them "
        f"{f['main']} % ({n(f['send_frame'])} cycles a frame: processing, FRAME assembly and "
        f"encoding, the copy into the transmit ring) |",
        f"| live: interrupt handlers (cycles from each `__vector_N` entry to its `reti`, + 8 "
        f"entry cycles) | slot vector {vec('17', 1)} (the naked test-and-jump) = {pct('17')}, "
        f"lean slot handler {vec('hc_slot_inner')} = {pct('hc_slot_inner')}, round handler "
        f"{vec('hc_slot_round')} = {pct('hc_slot_round')}, full slot handler (frame close) "
        f"{vec('hc_slot_full')} = {pct('hc_slot_full')}, UART0 transmit {vec('26')} = "
        f"{pct('26')}, Timer3 overflow {vec('35')} = {pct('35')} |",
        "| EEPROM: SET_CONFIG, SAVE_CONFIG, reset, HELLO + GET_CONFIG | status `kEepromOk`, the "
        "saved Z back |",
        "| EEPROM: one bit of the image flipped, reset | status `kEepromBadCrc`, the default Z |"]


def firmware_kernels_table():
    f = fw()
    return ["| | cycles now | before the magnitude sine | before the word kernels | earlier |",
            "|---|---|---|---|---|",
            f"| one two-carrier frame, worst of the benchmark's eight | **{n(f['frame'])}** "
            f"(budget 16,000, gate 11,500) | 13,768 | 23,524 | 31,143; 41,140 before the shared "
            f"sine |",
            f"| `ratio_q29` | {n(f['ratio_q29'])} | 662 | 1,124 | 1,587 (64-bit division) |",
            f"| `square_q29` | {n(f['square_q29'])} | 193 | 326 | 377 |",
            f"| `eq1_q29` with its two squares | {n(f['eq1_q29'])} | 1,158 | 1,827 | 2,160 |",
            f"| `offset_um` | {n(f['offset_um'])} | 391 | 845 | 1,294 |",
            f"| `sin_q30` | {n(f['sin_q30'])} | 1,484 | 2,872 | 4,257 |",
            f"| `rotate_um` with `heading_trig` | {n(f['rotate_um'])} | 3,951 | 7,335 | |"]


def firmware_performance():
    f = fw()
    return [
        "| figure | measured | budget | command, CTest |", "|---|---|---|---|",
        f"| one two-carrier frame, worst of the benchmark's eight (full calibrations, near-unity "
        f"ratios, negative values, four quadrants) | **{n(f['frame'])} cycles** "
        f"({f['frame'] / 16e3:.2f} ms) | ≤ 16,000: **met** | (1) line `frame_cycles max=`; "
        f"`Firmware.WorstFrameWithin11500Cycles` fails above 11,500 |",
        f"| the same in the real firmware: lockstep / live (live includes the interrupts inside "
        f"it) | {n(f['ls_max'])} / {n(f['live_max'])} cycles | | (2) lines `lockstep:`, `live:` |",
        f"| FRAME encoding ({f['frame_bytes']} bytes) | {n(f['encode'])} cycles | | (1) line "
        f"`encode_frame` |",
        f"| live-mode total CPU load | **{f['cpu']} %** | ≤ 25 %: **met** | (2) line `live: CPU "
        f"load`; `Firmware.ElfRunsAllModesInSimavr` fails above 19.5 % |",
        f"| its split: interrupt handlers | {f['irq']} %: slot interrupt "
        f"{sum(fw()[f'v{v}'][2] for v in ('17', 'hc_slot_inner', 'hc_slot_round', 'hc_slot_full')):.1f} % "
        f"(lean handler {vec('hc_slot_inner')}, round handler {vec('hc_slot_round')}, full handler "
        f"with the frame close {vec('hc_slot_full')}, the naked vector {vec('17', 1)}), UART0 "
        f"transmit {pct('26')} ({vec('26')}), Timer3 overflow {pct('35')} | | (2) the "
        f"`__vector_*` lines |",
        f"| its split: main loop per frame (`BoardApp::send_frame` outside interrupts: "
        f"processing, FRAME assembly and encoding, copy into the transmit ring) | {f['main']} % "
        f"({n(f['send_frame'])} cycles a frame) | | (2) |",
        f"| flash (text + data) | {n(f['flash'])} B | ≤ 32 KiB: met | (3); "
        f"`Firmware.FitsFlashAndRamBudgets` |",
        f"| static RAM (data + bss + noinit), deepest stack | {n(f['ram'])} B, {f['stack']} B | "
        f"≤ 4 KiB: met | (3); (2) line `stack:` |",
        "| HIL real time at 100 Hz, 500 000 baud, two carriers (host-paced: not quoted from a "
        "run) | 300 frames, **no underrun** while blocks are streamed, 0 NAKs, 0 receive errors, "
        "period 10.0000 ms | no underrun: met | (2) line `realtime:` |",
        f"| link utilisation in HIL real time: host to board / board to host | 18.6 % / "
        f"{100 * f['frame_bytes'] * 100 / 50000:.1f} % (93-byte SAMPLES, {f['frame_bytes']}-byte "
        f"FRAME, 100 each a second of 50,000 B/s; simavr's 11 bit times a byte: 20.5 % / "
        f"{100 * f['frame_bytes'] * 100 * 11 / 10 / 50000:.1f} %) | | from the frame sizes; (2) "
        f"runs it |",
        f"| lockstep throughput | {f['ls_rate']} frames/s | | (2) line `lockstep:` |"]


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


def robot_sigma():
    """docs/robot.md: HyperCube's σ in the closed-loop Fig. 13 run (the robot-fig13 block before
    it writes the summary) beside the paper's and the open-loop scenario's."""
    h = json.load(open(f"{work}/out/robot/fig13/summary.json"))["hypercube"]
    t = accuracy_track("paper_robot")
    rows = ["| | paper (Fig. 15) | closed-loop simulation | open-loop scenario (docs/accuracy.md) |",
            "|---|---|---|---|"]
    for axis, paper in (("x", 18.6), ("y", 13.7)):
        rows.append(f"| σ{axis.upper()} | {paper:.1f} mm | {h[axis]['sigma_mm']:.1f} mm | "
                    f"{t[axis]['sigma_mm']:.1f} mm |")
    return rows


def robot_readme():
    """README: the closed-loop figures of docs/robot.md's runs (its console blocks write them)."""
    r = {k: json.load(open(f"{work}/out/robot/{k}/summary.json")) for k in ("fig12", "fig13", "fig16")}
    h = r["fig13"]["hypercube"]
    return textwrap.wrap(
        f"Motion capture tracks to {r['fig12']['tracking']['rms_mm']:.2f} mm rms. HyperCube on the "
        f"11 kHz LED reconstructs with σX/σY = {h['x']['sigma_mm']:.1f}/{h['y']['sigma_mm']:.1f} mm "
        f"(paper 18.6/13.7). With HyperCube in the loop the robot tracks to "
        f"{r['fig16']['tracking']['rms_mm']:.1f} mm rms, in simulation and on the virtual board "
        f"alike (bit-exact): `docs/robot.md`.", 100)


# The lab loop on the virtual board (README): the commands are this list's, shown as they run;
# the table quotes what they printed, rounded to what the board's clock leaves stable (the
# board's microsecond timestamps jitter with the host's timing, which moves the fit's last
# bits and the configuration's CRC from run to run, never these figures).
LAB_LOOP = [
    "F=build/default/firmware/hypercube_fw.elf; S=vectors/sets/xy_table; mkdir -p out/lab",
    "$H record --vboard $F --eeprom out/lab/ee.bin --drive $S --calibration board -o out/lab/run1.csv -q",
    "$H mocap-sim $S -o out/lab/take.csv --offset 3.2 --drift-ppm 150",
    "$H calibrate out/lab/run1.csv --mocap out/lab/take.csv --led 0,0,1.5 -o out/lab/cal.json",
    "$H board push out/lab/cal.json --vboard $F --eeprom out/lab/ee.bin",
    "$H record --vboard $F --eeprom out/lab/ee.bin --drive $S --calibration board -o out/lab/run2.csv -q",
    "$H analyze out/lab/run2.csv --mocap out/lab/take.csv --led 0,0,1.5",
]


def lab_loop():
    def find(pattern, text, what):  # every group of the match
        m = re.search(pattern, text)
        if not m:
            raise Failure(f"no {what} in the lab loop's output (pattern {pattern!r})")
        return m.groups()

    ran = transcript("lab-loop", ["```"] + ["$ " + c for c in LAB_LOOP] + ["```"])
    outs, cur = [], None
    for line in ran[1:-1]:
        if line.startswith("$ "):
            cur = []
            outs.append(cur)
        else:
            cur.append(line)
    rec1, _, cal, push, rec2, ana = ("\n".join(o) for o in outs[1:])

    def recorded(text, what):
        exact = find(r"(\d+ of \d+) recorded frames equal the host core", text, what)
        f = find(r"\n  recording +\d+ +([\d.]+) +([\d.]+) +([\d.]+) +([\d.]+)", text, what)
        return (f"mean error {float(f[2]):.1f} mm, p95 {float(f[3]):.1f} mm; {exact[0]} frames equal "
                f"the host core")

    off = find(r"mocap time = ([\d.]+) s \(\+- ([\d.]+) ms\)", cal, "calibrate")
    fit = find(r"fit held-out +\d+ +([\d.]+)", cal, "calibrate")
    use = find(r"in use held-out +\d+ +([\d.]+)", cal, "calibrate")
    verdict = "better" if "is better" in cal else "WORSE"
    fields = find(r"(all \d+ fields equal)", push, "board push")[0]
    a = find(r"\ncarrier0 +(\d+) +\d+ +([\d.]+) +([\d.]+) +([\d.]+)", ana, "analyze")
    return (["```sh"] + LAB_LOOP + ["```", "", "| step | what it printed |", "|---|---|",
            f"| record on the blank EEPROM (the firmware's defaults) | {recorded(rec1, 'record 1')} |",
            f"| calibrate against the take | clocks aligned at {float(off[0]):.3f} s "
            f"(± {float(off[1]):.0f} ms, known 3.2 s + the chain's lag); held-out mean error "
            f"{float(fit[0]):.1f} mm, {verdict} than the calibration in use "
            f"({float(use[0]):.1f} mm) |",
            f"| board push | stored, the board reset, {fields} on read-back |",
            f"| record on the pushed calibration | {recorded(rec2, 'record 2')} |",
            f"| analyze against the take | {a[0]} frames: mean error {float(a[1]):.1f} mm, "
            f"σX / σY {float(a[2]):.1f} / {float(a[3]):.1f} mm |"])


RECIPES = {
    "lab-loop": lab_loop,
    "robot-sigma": robot_sigma,
    "robot-readme": robot_readme,
    "firmware-budgets": firmware_budgets,
    "firmware-memory": firmware_memory,
    "firmware-budget-line": firmware_budget_line,
    "firmware-frame-table": firmware_frame_table,
    "firmware-modes-table": firmware_modes_table,
    "firmware-kernels-table": firmware_kernels_table,
    "firmware-performance": firmware_performance,
    "accuracy-comparison": accuracy_comparison,
    "accuracy-paper": accuracy_paper,
    "accuracy-figures": accuracy_figures,
    "accuracy-fits": accuracy_fits,
    "accuracy-budget": accuracy_budget,
}


def regenerate(path):
    lines = open(path, encoding="utf-8").read().split("\n")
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
        except (OSError, KeyError, ValueError) as e:  # a missing or malformed output file
            raise Failure(f"{path}:{start}: block '{name}': {type(e).__name__}: {e}")
        except subprocess.TimeoutExpired as e:
            raise Failure(f"{path}:{start}: block '{name}' timed out after {e.timeout} s")
    return "\n".join(out)


# The plots docs/accuracy.md shows, as tools/accuracy.sh draws them (gnuplot's output is
# byte-for-byte reproducible on one Debian release).
IMAGES = [(f"docs/accuracy/{e}_{p}.png", f"{e}.analysis/carrier0/{p}.png")
          for e, plots in (("paper_robot", ("xy_path", "x_t", "autocorrelation", "histograms")),
                           ("paper_xy_table", ("xy_path", "autocorrelation", "histograms")))
          for p in plots] if os.path.exists(f"{repo}/docs/accuracy.md") else []

status = 0
try:
    for doc, src in IMAGES:
        if not os.path.exists(f"{accuracy}/{src}"):
            raise Failure(f"{doc}: {accuracy}/{src} was not drawn (is gnuplot installed?)")
        new = open(f"{accuracy}/{src}", "rb").read()
        if os.path.exists(f"{repo}/{doc}") and open(f"{repo}/{doc}", "rb").read() == new:
            continue
        if mode == "write":
            open(f"{repo}/{doc}.tmp", "wb").write(new)
            os.replace(f"{repo}/{doc}.tmp", f"{repo}/{doc}")
            print(f"docs_figures.sh: rewrote {doc}")
        else:
            print(f"Binary files a/{doc} and b/{doc} (tools/accuracy.sh: {src}) differ")
            status = 1
    for doc in docs:
        old = open(f"{repo}/{doc}", encoding="utf-8").read()
        if "<!-- generated" not in old:
            continue
        new = regenerate(f"{repo}/{doc}")
        if new == old:
            continue
        if mode == "write":
            tmp = f"{repo}/{doc}.tmp"
            open(tmp, "w", encoding="utf-8").write(new)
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
