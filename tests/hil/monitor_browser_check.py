#!/usr/bin/env python3
"""hypercube monitor in a real browser (docs/monitor.md): the monitor on the virtual board driven
by a vector set, headless Chromium through chromedriver (the W3C WebDriver protocol over HTTP,
spoken here with urllib alone). From the page's DOM: frames arrive, the page updates at least 10
times a second, the position moves, the frame rate reads 100.0 Hz, and a recording started and
stopped from the page is a clean recording. Keeps a screenshot in OUT/monitor.png. Starts and
stops everything itself, every wait bounded.
  monitor_browser_check.py HYPERCUBE FW.elf SET OUT
"""
import base64, json, os, re, shutil, signal, socket, subprocess, sys, time, urllib.request

hypercube, elf, vset, out = sys.argv[1:]
shutil.rmtree(out, ignore_errors=True)
os.makedirs(out)
procs = []


def fail(msg):
    print("FAIL monitor:", msg)
    sys.exit(1)


def free_port():
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    p = s.getsockname()[1]
    s.close()
    return p


def http(method, url, body=None, timeout=15):
    data = None if body is None else json.dumps(body).encode()
    req = urllib.request.Request(url, data=data, method=method,
                                 headers={"Content-Type": "application/json"})
    with urllib.request.urlopen(req, timeout=timeout) as r:
        return json.loads(r.read().decode() or "null")


def stop_all():
    for p in procs:
        if p.poll() is None:
            p.send_signal(signal.SIGTERM)
    for p in procs:
        try:
            p.wait(timeout=10)
        except subprocess.TimeoutExpired:
            p.kill()


try:
    # 1. The monitor, on any free port; its URL is on stderr.
    mon = subprocess.Popen([hypercube, "monitor", "--vboard", elf, "--drive", vset,
                            "--http-port", "0", "--seconds", "60", "--record-dir", out],
                           stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True)
    procs.append(mon)
    url, t_end = None, time.time() + 30
    while time.time() < t_end and url is None:
        line = mon.stderr.readline()
        if not line:
            fail(f"the monitor ended before serving (exit {mon.wait()})")
        m = re.search(r"live at (http://127\.0\.0\.1:\d+/)", line)
        url = m.group(1) if m else None
    if url is None:
        fail("the monitor printed no URL within 30 s")

    # 2. chromedriver and a headless Chromium session (root needs --no-sandbox).
    dport = free_port()
    drv = subprocess.Popen(["chromedriver", f"--port={dport}"], stdout=subprocess.DEVNULL,
                           stderr=subprocess.DEVNULL)
    procs.append(drv)
    wd = f"http://127.0.0.1:{dport}"
    for _ in range(100):
        try:
            if http("GET", wd + "/status", timeout=2)["value"]["ready"]:
                break
        except OSError:
            pass
        time.sleep(0.1)
    else:
        fail("chromedriver did not come up within 10 s")
    caps = {"capabilities": {"alwaysMatch": {"browserName": "chrome", "goog:chromeOptions": {
        "binary": "/usr/bin/chromium",
        "args": ["--headless", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                 "--window-size=1400,1000", f"--user-data-dir={out}/chromium-profile"]}}}}
    sid = http("POST", wd + "/session", caps, timeout=60)["value"]["sessionId"]
    s = f"{wd}/session/{sid}"

    def js(script):
        return http("POST", s + "/execute/sync", {"script": script, "args": []})["value"]

    read = """const t = (id) => document.getElementById(id).textContent;
      return {updates: +(document.body.dataset.updates || 0), frames: +t('frames'),
              rate: t('rate'), x0: t('x0'), y0: t('y0'), conn: t('conn'), rec: t('rec'),
              trail: document.getElementById('trail0').getAttribute('points')};"""
    http("POST", s + "/url", {"url": url}, timeout=30)

    # 3. Frames arrive.
    t_end = time.time() + 20
    while time.time() < t_end:
        d = js(read)
        if d["frames"] > 20 and d["updates"] >= 3:
            break
        time.sleep(0.1)
    else:
        fail(f"no frames on the page within 20 s: {d}")
    # 4. Updates per second and the position over 1.5 s.
    first, positions = js(read), set()
    t0 = time.time()
    while time.time() - t0 < 1.5:
        d = js(read)
        positions.add((d["x0"], d["y0"]))
        time.sleep(0.05)
    last, dt = js(read), time.time() - t0
    ups = (last["updates"] - first["updates"]) / dt
    trail = set(last["trail"].split())
    print(f"page: {last['frames']} frames, {ups:.1f} updates/s, frame rate {last['rate']}, "
          f"{len(positions)} positions in 1.5 s, {len(trail)} trail points, link {last['conn']}")
    if ups < 10:
        fail(f"the page updated {ups:.1f} times a second (< 10)")
    if last["frames"] <= first["frames"]:
        fail("the frame count did not grow")
    if len(positions) < 3 or len(trail) < 10:
        fail(f"the position did not move: {sorted(positions)[:5]}")
    if last["rate"] != "100.0 Hz":
        fail(f"the frame rate reads {last['rate']!r}, not '100.0 Hz'")

    # 5. A recording started and stopped from the page.
    def click(elem_id):
        e = http("POST", s + "/element", {"using": "css selector", "value": "#" + elem_id})
        eid = list(e["value"].values())[0]
        http("POST", f"{s}/element/{eid}/click", {})

    click("rec-start")
    time.sleep(1.0)
    d = js(read)
    if not d["rec"].startswith("recording"):
        fail(f"the page does not show the recording: {d['rec']!r}")
    js("window.scrollTo(0, 0); return 0;")
    png = base64.b64decode(http("GET", s + "/screenshot")["value"])
    with open(f"{out}/monitor.png", "wb") as f:
        f.write(png)
    click("rec-stop")
    time.sleep(0.5)
    d = js(read)
    m = re.search(r"(\d+) frames in (\S+\.csv)", d["rec"])
    if not m or not os.path.exists(m.group(2)):
        fail(f"no recording after stop: {d['rec']!r}")
    lines = open(m.group(2)).read().splitlines()
    data = [l for l in lines[1:] if not l.startswith("#")]
    if not lines[-1].startswith("# end: clean") or len(data) < 20:
        fail(f"the recording {m.group(2)}: {len(data)} frames, last line {lines[-1]!r}")
    print(f"recording from the page: {len(data)} frames, {lines[-1]}")
    http("DELETE", s)
    drv.send_signal(signal.SIGTERM)
    drv.wait(timeout=10)
    mon.send_signal(signal.SIGINT)
    rc = mon.wait(timeout=15)
    if rc not in (0, 130):
        fail(f"the monitor exited {rc}")
    print(f"screenshot: {out}/monitor.png ({len(png)} bytes)")
    print("PASS monitor")
finally:
    stop_all()
