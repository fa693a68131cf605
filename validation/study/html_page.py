"""The interactive page of a study: one self-contained HTML file (no server, no network).

``study.html`` (written by ``railhunt study ... --report DIR``) holds the rows as JSON and about
150 lines of plain JavaScript drawing an SVG scatter plot: pick the parameter on the x axis and
the quantity on the y axis (V_cr, the nonlinear V_nl when the study computed it, the hunting
frequency), filter by the critical mode's class and by the sample's status, hover a point for its
sample (id, status, class, V_cr, every parameter). Samples without a finite value (stable:
no crossing up to V_max; unstable at V_min) are drawn at the edge of the speed range as open
triangles when the quantity is V_cr; failed samples are counted, not drawn. Nothing is loaded
from elsewhere: the page works from a file:// URL on a machine without network.

Tested in headless Chromium (tests/test_study_page.py): the page loads without JavaScript
errors, the points are in the DOM, a selection changes them.
"""

from __future__ import annotations

import html
import json
import math
from pathlib import Path

#: y-axis quantities: (column, label, unit).
QUANTITIES = (("V_cr_m_s", "linear critical speed V_cr", "m/s"),
              ("V_nl_m_s", "nonlinear critical speed V_nl", "m/s"),
              ("frequency_hz", "frequency of the critical mode", "Hz"))


def _num(x):
    """A JSON number, or None for NaN / None."""
    try:
        x = float(x)
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None


def _text(x):
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return None
    return str(x)


def page_data(study, frame, base: dict) -> dict:
    """The JSON the page draws: the study, its parameters and one record per row."""
    quantities = [q for q in QUANTITIES if q[0] in frame.columns and frame[q[0]].notna().any()]
    if not quantities:
        quantities = [QUANTITIES[0]]
    rows = []
    for d in frame.sort_values("sample").to_dict("records"):  # (itertuples would rename the dotted paths)
        rows.append({"sample": int(d["sample"]), "status": str(d["status"]),
                     "cls": _text(d.get("mode_class")) or "none",
                     "p": [_num(d[p]) for p in study.paths],
                     "q": [_num(d.get(q[0])) for q in quantities],
                     "nl_status": _text(d.get("nl_status")), "error": _text(d.get("error"))})
    from validation.study.spec import base_case

    case = base_case(study)
    return {"study": study.name, "case": str(study.case), "design": study.design,
            "speed_range": [case.speed.V_min, case.speed.V_max],
            "base_V_cr": _num(base.get("V_cr_m_s")), "base_class": _text(base.get("mode_class")),
            "parameters": [{"path": p.path, "base": p.base} for p in study.parameters],
            "quantities": [{"column": c, "label": lab, "unit": u} for c, lab, u in quantities],
            "rows": rows}


_STYLE = """
body { font: 13px sans-serif; margin: 12px; color: #222; }
#controls { display: flex; gap: 24px; flex-wrap: wrap; margin-bottom: 8px; }
fieldset { border: 1px solid #ccc; padding: 4px 8px; }
#plot { border: 1px solid #ddd; background: #fff; }
circle.pt, path.pt { stroke: #333; stroke-width: 0.6; cursor: pointer; }
#tip { position: absolute; display: none; background: #ffffe8; border: 1px solid #999; padding: 6px;
       font: 12px monospace; white-space: pre; pointer-events: none; }
"""

_SCRIPT = r"""
(function () {
  "use strict";
  var D = JSON.parse(document.getElementById("study-data").textContent);
  var W = 820, H = 480, M = {l: 70, r: 20, t: 20, b: 50};
  var PALETTE = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f"];
  var SVGNS = "http://www.w3.org/2000/svg";
  var classes = [], statuses = [];
  D.rows.forEach(function (r) {
    if (classes.indexOf(r.cls) < 0) classes.push(r.cls);
    if (statuses.indexOf(r.status) < 0) statuses.push(r.status);
  });
  function el(tag, attrs, parent) {
    var e = document.createElementNS(SVGNS, tag);
    for (var k in attrs) e.setAttribute(k, attrs[k]);
    if (parent) parent.appendChild(e);
    return e;
  }
  function fill(select, items) {
    items.forEach(function (it, i) {
      var o = document.createElement("option");
      o.value = String(i); o.textContent = it;
      select.appendChild(o);
    });
  }
  function boxes(container, items, prefix) {
    items.forEach(function (it, i) {
      var lab = document.createElement("label");
      var cb = document.createElement("input");
      cb.type = "checkbox"; cb.checked = true; cb.id = prefix + i; cb.value = it;
      cb.addEventListener("change", draw);
      lab.appendChild(cb); lab.appendChild(document.createTextNode(" " + it + " "));
      container.appendChild(lab);
    });
  }
  var pSel = document.getElementById("param"), qSel = document.getElementById("quantity");
  fill(pSel, D.parameters.map(function (p) { return p.path; }));
  fill(qSel, D.quantities.map(function (q) { return q.label + " (" + q.unit + ")"; }));
  boxes(document.getElementById("classes"), classes, "class-");
  boxes(document.getElementById("statuses"), statuses, "status-");
  pSel.addEventListener("change", draw);
  qSel.addEventListener("change", draw);
  var tip = document.getElementById("tip");
  function fmt(x) { return x === null ? "-" : (Math.abs(x) >= 1e4 || (Math.abs(x) < 1e-2 && x !== 0)) ?
                                              x.toExponential(4) : x.toPrecision(6); }
  function describe(r) {
    var lines = ["sample " + r.sample, "status " + r.status, "class  " + r.cls];
    D.quantities.forEach(function (q, i) { lines.push(q.column + " = " + fmt(r.q[i])); });
    if (r.nl_status) lines.push("nl_status " + r.nl_status);
    if (r.error) lines.push("error " + r.error);
    D.parameters.forEach(function (p, i) { lines.push(p.path + " = " + fmt(r.p[i])); });
    return lines.join("\n");
  }
  function tfmt(x) { return Math.abs(x) >= 1e5 ? x.toExponential(2) : String(parseFloat(x.toPrecision(4))); }
  function ticks(lo, hi, n) {
    var step = Math.pow(10, Math.floor(Math.log10((hi - lo) / n)));
    [1, 2, 5, 10].some(function (m) { if ((hi - lo) / (step * m) <= n) { step *= m; return true; } return false; });
    var out = [];
    for (var t = Math.ceil(lo / step) * step; t <= hi + 1e-9 * step; t += step) out.push(t);
    return out;
  }
  function draw() {
    var pi = +pSel.value, qi = +qSel.value, q = D.quantities[qi];
    var onC = classes.filter(function (c, i) { return document.getElementById("class-" + i).checked; });
    var onS = statuses.filter(function (s, i) { return document.getElementById("status-" + i).checked; });
    var censor = q.column === "V_cr_m_s";
    var pts = [];
    D.rows.forEach(function (r) {
      if (onC.indexOf(r.cls) < 0 || onS.indexOf(r.status) < 0 || r.p[pi] === null) return;
      var y = r.q[qi], mark = "circle";
      if (y === null && censor && r.status === "stable") { y = D.speed_range[1]; mark = "up"; }
      if (y === null && censor && r.status === "unstable_at_V_min") { y = D.speed_range[0]; mark = "down"; }
      if (y !== null) pts.push({r: r, x: r.p[pi], y: y, mark: mark});
    });
    var svg = document.getElementById("plot");
    while (svg.firstChild) svg.removeChild(svg.firstChild);
    var xs = pts.map(function (p) { return p.x; }), ys = pts.map(function (p) { return p.y; });
    var base = D.parameters[pi].base;
    xs.push(base);
    var x0 = Math.min.apply(null, xs), x1 = Math.max.apply(null, xs);
    var y0 = ys.length ? Math.min.apply(null, ys) : 0, y1 = ys.length ? Math.max.apply(null, ys) : 1;
    if (x1 === x0) { x0 -= Math.abs(x0) * 0.01 + 1e-12; x1 += Math.abs(x1) * 0.01 + 1e-12; }
    if (y1 === y0) { y0 -= Math.abs(y0) * 0.01 + 1e-12; y1 += Math.abs(y1) * 0.01 + 1e-12; }
    var px = (x1 - x0) * 0.05, py = (y1 - y0) * 0.08;
    x0 -= px; x1 += px; y0 -= py; y1 += py;
    function sx(x) { return M.l + (x - x0) / (x1 - x0) * (W - M.l - M.r); }
    function sy(y) { return H - M.b - (y - y0) / (y1 - y0) * (H - M.t - M.b); }
    el("rect", {x: M.l, y: M.t, width: W - M.l - M.r, height: H - M.t - M.b, fill: "none", stroke: "#999"}, svg);
    ticks(x0, x1, 6).forEach(function (t) {
      el("line", {x1: sx(t), x2: sx(t), y1: H - M.b, y2: H - M.b + 5, stroke: "#666"}, svg);
      el("text", {x: sx(t), y: H - M.b + 18, "text-anchor": "middle", "font-size": 11}, svg).textContent = tfmt(t);
    });
    ticks(y0, y1, 6).forEach(function (t) {
      el("line", {x1: M.l - 5, x2: M.l, y1: sy(t), y2: sy(t), stroke: "#666"}, svg);
      el("line", {x1: M.l, x2: W - M.r, y1: sy(t), y2: sy(t), stroke: "#eee"}, svg);
      el("text", {x: M.l - 8, y: sy(t) + 4, "text-anchor": "end", "font-size": 11}, svg).textContent = tfmt(t);
    });
    el("line", {x1: sx(base), x2: sx(base), y1: M.t, y2: H - M.b, stroke: "#000", "stroke-dasharray": "3,3"}, svg);
    if (censor && D.base_V_cr !== null && D.base_V_cr >= y0 && D.base_V_cr <= y1) {
      el("line", {x1: M.l, x2: W - M.r, y1: sy(D.base_V_cr), y2: sy(D.base_V_cr), stroke: "#000",
                  "stroke-dasharray": "3,3"}, svg);
    }
    var xl = el("text", {id: "xlabel", x: (M.l + W - M.r) / 2, y: H - 10, "text-anchor": "middle",
                         "font-size": 13}, svg);
    xl.textContent = D.parameters[pi].path + " (SI; dashed: base value)";
    var yl = el("text", {id: "ylabel", x: 16, y: (M.t + H - M.b) / 2, "text-anchor": "middle", "font-size": 13,
                         transform: "rotate(-90 16 " + (M.t + H - M.b) / 2 + ")"}, svg);
    yl.textContent = q.label + " (" + q.unit + ")";
    pts.forEach(function (p) {
      var colour = PALETTE[classes.indexOf(p.r.cls) % PALETTE.length], X = sx(p.x), Y = sy(p.y), e;
      if (p.mark === "circle") {
        e = el("circle", {cx: X, cy: Y, r: 4, fill: colour, "class": "pt"}, svg);
      } else {
        var s = p.mark === "up" ? 1 : -1;  // apex up: stable to V_max; down: unstable at V_min
        var d = "M" + (X - 5) + "," + (Y + 4 * s) + "L" + X + "," + (Y - 5 * s) +
                "L" + (X + 5) + "," + (Y + 4 * s) + "Z";
        e = el("path", {d: d, fill: "none", stroke: colour, "class": "pt"}, svg);
      }
      e.setAttribute("data-sample", String(p.r.sample));
      e.setAttribute("data-x", X.toFixed(2));  // screen position: circles and triangles alike
      e.setAttribute("data-y", Y.toFixed(2));
      e.addEventListener("mouseover", function (ev) {
        tip.textContent = describe(p.r);
        tip.style.display = "block";
        tip.style.left = (ev.pageX + 12) + "px";
        tip.style.top = (ev.pageY + 12) + "px";
      });
      e.addEventListener("mouseout", function () { tip.style.display = "none"; });
    });
    var failed = D.rows.filter(function (r) { return r.status === "failed"; }).length;
    document.getElementById("count").textContent = pts.length + " of " + D.rows.length + " samples plotted" +
      (failed ? " (" + failed + " failed, not plottable)" : "") +
      (censor ? "; open triangles: stable up to V_max (up) or unstable at V_min (down)" : "");
  }
  draw();
})();
"""


def write_page(study, frame, base: dict, path: Path) -> Path:
    """Write the self-contained interactive page of ``frame`` (the study's rows) to ``path``."""
    data = json.dumps(page_data(study, frame, base), allow_nan=False, separators=(",", ":"))
    data = data.replace("</", "<\\/")  # the JSON cannot end its <script> element
    title = html.escape(f"Study {study.name}: {study.design} design on {Path(str(study.case)).name}")
    text = f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{title}</title>
<style>{_STYLE}</style></head>
<body>
<h2>{title}</h2>
<div id="controls">
 <label>x: parameter <select id="param"></select></label>
 <label>y: <select id="quantity"></select></label>
 <fieldset><legend>mode class of the critical crossing</legend><span id="classes"></span></fieldset>
 <fieldset><legend>status</legend><span id="statuses"></span></fieldset>
</div>
<svg id="plot" width="820" height="480" xmlns="http://www.w3.org/2000/svg"></svg>
<div id="count"></div>
<div id="tip"></div>
<p>Hover a point for its sample. Written by railhunt study --report; the data are in this file.</p>
<script id="study-data" type="application/json">{data}</script>
<script>{_SCRIPT}</script>
</body></html>
"""
    path.write_text(text, encoding="utf-8")
    return path


__all__ = ["QUANTITIES", "page_data", "write_page"]
