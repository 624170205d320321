// hypercube monitor page: draws each server-sent snapshot (GET /events, 20 a second).
"use strict";
const $ = (id) => document.getElementById(id);
let updates = 0;
function text(id, v) { $(id).textContent = v; }
function fmt(v, d) { return (v >= 0 ? "+" : "") + v.toFixed(d); }

function draw(s) {
  updates += 1;
  document.body.dataset.updates = updates;
  text("board", s.board); text("firmware", s.firmware); text("configuration", s.configuration);
  text("drive", s.drive ? "· driven by " + s.drive : "");
  text("frames", s.frames);
  text("frame-index", s.frame_index);
  text("rate", s.frame_rate_hz.toFixed(1) + " Hz");
  text("host-rate", s.host_rate_hz.toFixed(1) + " Hz");
  text("period", s.frame_period_ms.toFixed(3) + " ms");
  text("missing", s.frames_missing);
  text("cycles", s.cycles);
  text("mode", s.mode);
  s.carriers.forEach((c, k) => {
    text("x" + k, fmt(c.x_um / 1e6, 4)); text("y" + k, fmt(c.y_um / 1e6, 4));
    text("sphi" + k, fmt(c.s_phi, 5)); text("spsi" + k, fmt(c.s_psi, 5));
    const lock = $("lock" + k);
    lock.textContent = c.locked ? "locked" : "unlocked";
    lock.className = c.locked ? "ok" : "bad";
    const fl = $("flags" + k);
    fl.textContent = c.flag_names || "ok";
    fl.className = c.flags ? "bad" : "ok";
  });
  // Trail: the coverage half-width maps to 180 px (or the trail's own extent without a Z).
  let half = s.coverage.half_width_m * 1e6;
  if (!(half > 0)) {
    half = 1;
    s.trail_um.forEach((p) => p.forEach((v) => { half = Math.max(half, Math.abs(v)); }));
  }
  const px = 180 / half;
  text("coverage-text", "|X|, |Y| ≤ Z tan " + s.coverage.half_angle_deg + "° = " +
       s.coverage.half_width_m.toFixed(3) + " m at Z = " + s.coverage.z_m.toFixed(3) + " m");
  text("scale", "square: ±" + (half / 1e6).toFixed(3) + " m");
  for (let k = 0; k < 2; k++) {
    const pts = s.trail_um.map((p) => (p[2 * k] * px).toFixed(1) + "," + (-p[2 * k + 1] * px).toFixed(1));
    $("trail" + k).setAttribute("points", pts.join(" "));
    if (pts.length) {
      const [x, y] = pts[pts.length - 1].split(",");
      $("dot" + k).setAttribute("cx", x); $("dot" + k).setAttribute("cy", y);
    }
  }
  const link = $("link");
  while (link.rows.length > 1) link.deleteRow(1);
  Object.entries(s.link).forEach(([k, v]) => {
    const r = link.insertRow();
    r.insertCell().textContent = k.replace(/_/g, " ");
    const c = r.insertCell(); c.textContent = v; c.className = "num";
  });
  const rec = s.recording;
  text("rec", rec.active ? "recording " + rec.frames + " frames → " + rec.path
                         : rec.path ? "last recording: " + rec.frames + " frames in " + rec.path : "not recording");
  $("rec-start").disabled = rec.active; $("rec-stop").disabled = !rec.active;
  text("message", s.message || "");
}

function record(what) {
  fetch("/record/" + what, { method: "POST" }).then((r) => r.json()).then((s) => {
    if (s.error) text("message", s.error);
  });
}
$("rec-start").onclick = () => record("start");
$("rec-stop").onclick = () => record("stop");

const events = new EventSource("/events");
events.onopen = () => { text("conn", "live"); $("conn").className = "ok"; };
events.onerror = () => { text("conn", "disconnected"); $("conn").className = "bad"; };
events.onmessage = (e) => draw(JSON.parse(e.data));
