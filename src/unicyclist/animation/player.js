/* Plays a unicyclist animation: places the bodies' meshes with each frame's poses in two
   plotly 3-D scenes (ground view, view turning with the heading) and moves a time cursor
   over the 2-D plots. The poses are computed in Python (unicyclist.animation.geometry);
   this script only applies them: world = R * v + o, and for the heading view
   A^T (world - contact). */
(function () {
  "use strict";
  var D = JSON.parse(document.getElementById("animation-data").textContent);
  var N = D.frames, BODIES = ["wheel", "frame", "turntable"];
  var scene = document.getElementById("scene"), plots = document.getElementById("plots");
  var slider = document.getElementById("slider"), playBtn = document.getElementById("play");
  var speedSel = document.getElementById("speed"), tLabel = document.getElementById("tlabel");
  var current = 0, playing = false, busy = false, pending = null;
  var H = D.view.height, HALF = D.view.ground_half, BODY = D.view.body_half;

  function pose(body, k) {  // 12 numbers: R row-major (9), origin (3)
    var p = D.poses[body], o = 12 * k;
    return p.slice(o, o + 12);
  }
  function place(pts, P, out) {  // pts flat [x,y,z,...] (NaN separators kept)
    var n = pts.length / 3, X = out[0], Y = out[1], Z = out[2];
    for (var i = 0; i < n; i++) {
      var x = pts[3 * i], y = pts[3 * i + 1], z = pts[3 * i + 2];
      if (x === null || isNaN(x)) { X.push(null); Y.push(null); Z.push(null); continue; }
      X.push(P[0] * x + P[1] * y + P[2] * z + P[9]);
      Y.push(P[3] * x + P[4] * y + P[5] * z + P[10]);
      Z.push(P[6] * x + P[7] * y + P[8] * z + P[11]);
    }
  }
  function toHeading(xyz, k) {  // ground -> heading frame centred on the contact point
    var c = Math.cos(D.psi[k]), s = Math.sin(D.psi[k]);
    var cx = D.contact[2 * k], cy = D.contact[2 * k + 1];
    var X = xyz[0], Y = xyz[1], Xa = [], Ya = [];
    for (var i = 0; i < X.length; i++) {
      if (X[i] === null) { Xa.push(null); Ya.push(null); continue; }
      var dx = X[i] - cx, dy = Y[i] - cy;
      Xa.push(c * dx + s * dy); Ya.push(-s * dx + c * dy);
    }
    return [Xa, Ya, xyz[2]];
  }
  function clipSeg(a, b, L) {  // Liang-Barsky clip of segment a-b to the square |x|,|y| <= L
    var t0 = 0, t1 = 1, dx = b[0] - a[0], dy = b[1] - a[1];
    var p = [-dx, dx, -dy, dy], q = [a[0] + L, L - a[0], a[1] + L, L - a[1]];
    for (var i = 0; i < 4; i++) {
      if (p[i] === 0) { if (q[i] < 0) return null; continue; }
      var r = q[i] / p[i];
      if (p[i] < 0) { if (r > t1) return null; if (r > t0) t0 = r; }
      else { if (r < t0) return null; if (r < t1) t1 = r; }
    }
    return [[a[0] + t0 * dx, a[1] + t0 * dy], [a[0] + t1 * dx, a[1] + t1 * dy]];
  }
  function groundGrid(k) {  // grid lines fixed on the ground, seen from the heading frame
    var c = Math.cos(D.psi[k]), s = Math.sin(D.psi[k]);
    var cx = D.contact[2 * k], cy = D.contact[2 * k + 1], step = D.view.grid;
    var R = BODY * 1.5, X = [], Y = [], Z = [];
    function add(ax, ay, bx, by) {
      var a = [c * (ax - cx) + s * (ay - cy), -s * (ax - cx) + c * (ay - cy)];
      var b = [c * (bx - cx) + s * (by - cy), -s * (bx - cx) + c * (by - cy)];
      var seg = clipSeg(a, b, BODY);
      if (!seg) return;
      X.push(seg[0][0], seg[1][0], null); Y.push(seg[0][1], seg[1][1], null); Z.push(0, 0, null);
    }
    var g0x = Math.floor((cx - R) / step) * step, g0y = Math.floor((cy - R) / step) * step;
    for (var gx = g0x; gx <= cx + R; gx += step) add(gx, cy - R, gx, cy + R);
    for (var gy = g0y; gy <= cy + R; gy += step) add(cx - R, gy, cx + R, gy);
    return [X, Y, Z];
  }
  function track(k) {
    var X = [], Y = [], Z = [];
    for (var i = 0; i < D.track_end[k]; i++) { X.push(D.track[2 * i]); Y.push(D.track[2 * i + 1]); Z.push(0); }
    X.push(D.contact[2 * k]); Y.push(D.contact[2 * k + 1]); Z.push(0);
    return [X, Y, Z];
  }

  // one trace per drawn thing, for each of the two scenes
  var items = [];
  Object.keys(D.meshes).forEach(function (name) { items.push({kind: "mesh", name: name}); });
  Object.keys(D.lines).forEach(function (name) { items.push({kind: "lines", name: name}); });

  function geometry(k) {  // [ground xyz, heading xyz] per item, then track, grid
    var g = [], h = [];
    items.forEach(function (it) {
      var src = it.kind === "mesh" ? D.meshes[it.name] : D.lines[it.name];
      var out = [[], [], []];
      place(src.v, pose(src.body, k), out);
      g.push(out); h.push(toHeading(out, k));
    });
    var tr = track(k);
    g.push(tr); h.push(toHeading(tr, k));
    h.push(groundGrid(k));
    return {g: g, h: h};
  }

  function initialTraces() {
    var geo = geometry(0), traces = [];
    ["scene", "scene2"].forEach(function (sc, si) {
      var arr = si === 0 ? geo.g : geo.h;
      items.forEach(function (it, j) {
        var xyz = arr[j];
        if (it.kind === "mesh") {
          var m = D.meshes[it.name];
          traces.push({type: "mesh3d", scene: sc, x: xyz[0], y: xyz[1], z: xyz[2],
            i: m.i, j: m.j, k: m.k, facecolor: m.c, opacity: m.opacity, flatshading: true,
            lighting: {ambient: 0.55, diffuse: 0.7, specular: 0.1}, hoverinfo: "skip",
            name: it.name, showlegend: false});
        } else {
          var l = D.lines[it.name];
          traces.push({type: "scatter3d", mode: "lines", scene: sc, x: xyz[0], y: xyz[1],
            z: xyz[2], line: {color: l.colour, width: l.width}, hoverinfo: "skip",
            name: it.name, showlegend: false});
        }
      });
      var tr = arr[items.length];
      traces.push({type: "scatter3d", mode: "lines", scene: sc, x: tr[0], y: tr[1], z: tr[2],
        line: {color: "#2ca02c", width: 4}, name: "contact track", hoverinfo: "skip",
        showlegend: false});
      if (si === 1) {
        var gr = arr[items.length + 1];
        traces.push({type: "scatter3d", mode: "lines", scene: sc, x: gr[0], y: gr[1], z: gr[2],
          line: {color: "#9a9a9a", width: 2}, name: "ground grid", hoverinfo: "skip",
          showlegend: false});
      }
    });
    return traces;
  }

  function axis(range, title) {
    return {range: range, title: {text: title}, autorange: false, showspikes: false,
      backgroundcolor: "#f3f1ea", gridcolor: "#d8d4c8", zerolinecolor: "#d8d4c8"};
  }
  // The ground view's window moves only when the contact point nears its edge: moving
  // the axes' ranges redraws the whole scene, placing the bodies only redraws the traces.
  var centre = [D.contact[0], D.contact[1]];
  function recentre(k) {
    var cx = D.contact[2 * k], cy = D.contact[2 * k + 1];
    if (Math.abs(cx - centre[0]) < 0.45 * HALF && Math.abs(cy - centre[1]) < 0.45 * HALF) return null;
    centre = [cx, cy];
    return {"scene.xaxis.range": [cx - HALF, cx + HALF], "scene.yaxis.range": [cy - HALF, cy + HALF]};
  }
  var layout = {
    margin: {l: 0, r: 0, t: 28, b: 0}, uirevision: "keep", paper_bgcolor: "#ffffff",
    modebar: {orientation: "v"},
    annotations: [
      {text: "ground view (follows the contact point)", x: 0.24, y: 1.0, xref: "paper",
       yref: "paper", showarrow: false, yanchor: "bottom"},
      {text: "heading view (turns with the robot)", x: 0.76,
       y: 1.0, xref: "paper", yref: "paper", showarrow: false, yanchor: "bottom"}],
    scene: {domain: {x: [0, 0.49], y: [0, 1]}, aspectmode: "manual",
      aspectratio: {x: 1, y: 1, z: D.view.ground_z / (2 * HALF)},
      xaxis: axis([D.contact[0] - HALF, D.contact[0] + HALF], "x (m)"),
      yaxis: axis([D.contact[1] - HALF, D.contact[1] + HALF], "y (m)"),
      zaxis: axis([0, D.view.ground_z], "z (m)"),
      camera: {eye: {x: -0.95, y: -1.2, z: 0.7}}},
    scene2: {domain: {x: [0.51, 1], y: [0, 1]}, aspectmode: "manual",
      aspectratio: {x: 1, y: 1, z: D.view.body_z / (2 * BODY)},
      xaxis: axis([-BODY, BODY], "forward (m)"), yaxis: axis([-BODY, BODY], "left (m)"),
      zaxis: axis([0, D.view.body_z], "up (m)"),
      camera: {eye: {x: -1.6, y: -1.1, z: 0.55}}}
  };

  function drawFrame(k) {
    var geo = geometry(k), X = [], Y = [], Z = [], idx = [];
    var all = geo.g.concat(geo.h);
    for (var i = 0; i < all.length; i++) { X.push(all[i][0]); Y.push(all[i][1]); Z.push(all[i][2]); idx.push(i); }
    var lay = recentre(k), t = D.time[k];
    tLabel.textContent = "t = " + t.toFixed(3) + " s  (frame " + (k + 1) + " / " + N + ")";
    placeCursor(t);
    if (lay) return Plotly.update(scene, {x: X, y: Y, z: Z}, lay, idx);
    return Plotly.restyle(scene, {x: X, y: Y, z: Z}, idx);
  }

  function show(k) {  // draw frame k; coalesce requests while a draw is under way
    k = Math.max(0, Math.min(N - 1, Math.round(k)));
    current = k; slider.value = k;
    if (busy) { pending = k; return Promise.resolve(); }
    busy = true;
    return drawFrame(k).then(function () {
      busy = false;
      document.body.setAttribute("data-frame", String(k));
      if (pending !== null) { var p = pending; pending = null; return show(p); }
    });
  }

  var wallStart = 0, simStart = 0;
  function tick(now) {
    if (!playing) return;
    var speed = parseFloat(speedSel.value);
    var tsim = simStart + (now - wallStart) / 1000 * speed;
    var k = Math.floor((tsim - D.time[0]) * D.fps / D.speed + 1e-6);
    if (k >= N - 1) { show(N - 1); setPlaying(false); return; }
    if (k !== current && !busy) show(k);
    requestAnimationFrame(tick);
  }
  function setPlaying(on) {
    playing = on;
    playBtn.textContent = on ? "Pause" : "Play";
    if (on) {
      if (current >= N - 1) current = 0;
      wallStart = performance.now(); simStart = D.time[current];
      requestAnimationFrame(tick);
    }
  }
  playBtn.addEventListener("click", function () { setPlaying(!playing); });
  speedSel.addEventListener("change", function () {
    if (playing) { wallStart = performance.now(); simStart = D.time[current]; }
  });
  slider.addEventListener("input", function () {
    if (playing) setPlaying(false);
    show(parseInt(slider.value, 10));
  });

  // The time cursor: a thin element over the 2-D plots (moving a plotly shape would
  // redraw every subplot each frame).
  var cursor = document.createElement("div");
  cursor.id = "cursor";
  cursor.style.cssText = "position:absolute;width:2px;background:#d62728;pointer-events:none;display:none";
  plots.style.position = "relative";
  plots.appendChild(cursor);
  function placeCursor(t) {
    var fl = plots._fullLayout;
    if (!fl || !fl._size || !fl.xaxis) return;
    var r = fl.xaxis.range, sz = fl._size, f = (t - r[0]) / (r[1] - r[0]);
    if (!(f >= 0 && f <= 1)) { cursor.style.display = "none"; return; }
    cursor.style.display = "block";
    cursor.style.left = (sz.l + f * sz.w - 1) + "px";
    cursor.style.top = sz.t + "px";
    cursor.style.height = sz.h + "px";
  }

  function plotTraces() {
    var traces = [], colours = ["#1f77b4", "#ff7f0e", "#2ca02c"];
    D.panels.forEach(function (p, r) {
      var sx = r === 0 ? "" : String(r + 1);
      p.curves.forEach(function (c, j) {
        traces.push({type: "scatter", mode: "lines", x: p.t, y: c.v, name: c.label,
          line: {color: colours[j % 3], width: 1.5}, xaxis: "x" + sx, yaxis: "y" + sx,
          legend: "legend" + sx});
      });
    });
    return traces;
  }
  function plotLayout() {  // one row per panel, shared time axis, a legend in each
    var n = D.panels.length, gap = 0.05, h = (1 - gap * (n - 1)) / n, lay = {
      margin: {l: 64, r: 10, t: 8, b: 40}, uirevision: "keep", hovermode: "x unified"};
    D.panels.forEach(function (p, r) {
      var sx = r === 0 ? "" : String(r + 1), top = 1 - r * (h + gap);
      lay["xaxis" + sx] = {domain: [0, 1], anchor: "y" + sx, matches: r === 0 ? undefined : "x",
        showticklabels: r === n - 1, title: r === n - 1 ? {text: "time t (s)"} : undefined,
        range: [D.time[0], D.time[N - 1]]};
      lay["yaxis" + sx] = {domain: [top - h, top], anchor: "x" + sx,
        title: {text: p.title + "<br>(" + p.unit + ")", font: {size: 11}}};
      lay["legend" + sx] = {x: 1, xanchor: "right", y: top, yanchor: "top",
        bgcolor: "rgba(255,255,255,0.75)", font: {size: 11}, orientation: "h"};
    });
    return lay;
  }

  var api = window.unicyclistAnimation = {
    frames: N, fps: D.fps, speed: D.speed, duration: D.duration, time: D.time,
    seek: function (k) { if (playing) setPlaying(false); return show(k); },
    frame: function () { return current; },
    play: function () { setPlaying(true); }, pause: function () { setPlaying(false); }
  };
  document.body.setAttribute("data-frames", String(N));

  function startFrame() {
    var m = /(?:^|[#&])(t|frame)=([0-9.eE+-]+)/.exec(location.hash);
    if (!m) return 0;
    var v = parseFloat(m[2]);
    return m[1] === "frame" ? v : (v - D.time[0]) * D.fps / D.speed;
  }

  try {
    Promise.all([
      Plotly.newPlot(scene, initialTraces(), layout, {responsive: true, displaylogo: false}),
      Plotly.newPlot(plots, plotTraces(), plotLayout(), {responsive: true, displaylogo: false})
    ]).then(function () {
      plots.on("plotly_relayout", function () { placeCursor(D.time[current]); });
      window.addEventListener("resize", function () { placeCursor(D.time[current]); });
      plots.on("plotly_click", function (ev) {
        if (!ev.points.length) return;
        api.seek((ev.points[0].x - D.time[0]) * D.fps / D.speed);
      });
      return show(startFrame());
    }).then(function () {
      document.body.setAttribute("data-ready", "1");
    });
  } catch (err) {
    scene.textContent = "The 3-D scene could not be drawn (" + err + "): this page needs WebGL.";
    document.body.setAttribute("data-ready", "error");
  }
  speedSel.value = String(D.speed);
  if (speedSel.value !== String(D.speed)) {
    var opt = document.createElement("option");
    opt.value = String(D.speed); opt.textContent = D.speed + "x"; speedSel.appendChild(opt);
    speedSel.value = String(D.speed);
  }
  slider.max = String(N - 1);
})();
