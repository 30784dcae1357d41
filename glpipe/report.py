"""Pictures of comparisons: captioned composites and the HTML report of many scenes."""
from __future__ import annotations

import functools
import math
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .errors import GlpipeError
from .frame import write_png
from .outputs import Outputs, atomic_write

if TYPE_CHECKING:  # compare.py imports this module lazily (Comparison.composite); no cycle at run time
    from .compare import Comparison

GREEN_SAME = (0, 90, 0)      # within tolerance, identical
GREEN_CLOSE = (0, 230, 0)    # within tolerance, not identical
RED = (255, 0, 0)            # beyond tolerance
MAGENTA = (255, 0, 255)      # covered in one image only (depth panel)

MIN_PANEL_WIDTH = 224
# a small image is zoomed up to MIN_PANEL_WIDTH, but never to a panel side beyond this
# (a 1 x 16384 render would otherwise become 224 x 3.7 million pixels per panel)
MAX_ZOOMED_SIDE = 4096
# the most pixels a composite may have: 6 panels of a 4096 x 4096 render fit, a 16384^2 one does
# not (its composite would take 4.5 GiB)
MAX_COMPOSITE_PIXELS = 1 << 27
CAPTION_HEIGHT = 22
TITLE_HEIGHT = 28
GAP = 6
BACKGROUND = (24, 26, 30)
TEXT = (230, 232, 235)


@functools.lru_cache(maxsize=1)
def magma_lut() -> np.ndarray:
    """(256, 3) uint8: FLIP's own magma colour map, read back from flip_evaluator once.

    A one-row ramp against its inverse gives errors across [0, 1]; FLIP colours an error e by
    entry rint(255 e) (every pixel of a bucket gets the same colour), so each bucket seen gives
    its entry exactly, and the few unseen entries are interpolated.
    """
    import flip_evaluator

    ramp = np.linspace(0.0, 1.0, 1024, dtype=np.float32)
    a = np.ascontiguousarray(np.broadcast_to(ramp[None, :, None], (1, len(ramp), 3)))
    b = np.ascontiguousarray(1.0 - a)
    values, _, _ = flip_evaluator.evaluate(a, b, "LDR", applyMagma=False, computeMeanError=False)
    colors, _, _ = flip_evaluator.evaluate(a, b, "LDR", applyMagma=True, computeMeanError=False)
    index = np.clip(np.rint(values[..., 0].ravel() * 255), 0, 255).astype(int)
    counts = np.bincount(index, minlength=256)
    seen = np.flatnonzero(counts)
    lut = np.empty((256, 3))
    for c in range(3):
        sums = np.bincount(index, weights=colors.reshape(-1, 3)[:, c], minlength=256)
        lut[:, c] = np.interp(np.arange(256), seen, sums[seen] / counts[seen])
    return np.clip(np.rint(lut * 255), 0, 255).astype(np.uint8)


def filled(height: int, width: int, color) -> np.ndarray:
    """(H, W, 3) uint8 of one colour (one row broadcast down: 50x faster than a 3-tuple fill)."""
    row = np.empty((width, 3), dtype=np.uint8)
    row[:] = color
    picture = np.empty((height, width, 3), dtype=np.uint8)
    picture[:] = row
    return picture


def _scatter(shape, where: np.ndarray, values, fill) -> np.ndarray:
    """(H, W, 3) uint8 filled with ``fill``, with ``values`` at the flat pixel indices ``where``."""
    picture = filled(*shape, fill)
    picture.reshape(-1, 3)[where] = values
    return picture


def panels(result: Comparison) -> list[tuple[str, np.ndarray]]:
    """(caption, (H, W, 3) uint8) for every panel of a comparison, in display order."""
    im = result.images
    la, lb = result.labels
    shape = im["a"].shape[:2]
    where = im["differs"]
    scale = max(1, 255 // max(1, result.max_abs))
    diff = _scatter(shape, where, np.minimum(im["raw"][:, :3].astype(np.int32) * scale, 255), 0)
    marks = np.where(im["over"][:, None], np.array(RED, np.uint8), np.array(GREEN_CLOSE, np.uint8))
    mask = _scatter(shape, where[im["error"] > 0], marks[im["error"] > 0], GREEN_SAME)
    lut = magma_lut()
    flip = im["flip"]
    nonzero = np.flatnonzero(flip)
    flip_rgb = _scatter(shape, nonzero, lut[np.clip(np.rint(flip.ravel()[nonzero] * 255), 0, 255).astype(int)], lut[0])
    out = [
        (la, im["a"][..., :3]),
        (lb, im["b"][..., :3]),
        (f"|{la} - {lb}| x{scale}", diff),
        (f"mask: {result.pixels_over_tol} over {result.tolerance.channel}" + (f" (r={result.tolerance.radius})" if result.tolerance.radius else ""), mask),
        (f"FLIP, mean {result.flip_mean:.3g}", flip_rgb),
    ]
    depth = im.get("depth_diff")
    if depth is not None and (result.depth_max_abs or result.coverage_mismatch):
        top = result.depth_max_abs or 1.0
        grey = np.clip(depth / top * 255, 0, 255).astype(np.uint8)
        picture = np.repeat(grey[..., None], 3, axis=2)
        picture[im["only_one"]] = MAGENTA
        out.append((f"|dz|, white = {result.depth_max_abs:.2g}", picture))
    stage = im.get("spec_stage")
    if stage is not None:
        out.append(("spec: " + (", ".join(f"{n} {name}" for name, n in result.spec.failing.items() if n) or "passes"),
                    spec_picture(im["a"][..., :3], stage)))
    return out


# the spec panel's colour of each stage whose bound a pixel breaks (glpipe.spec.STAGES order)
STAGE_COLORS = ((255, 60, 200), (60, 140, 255), (255, 40, 40), (255, 160, 0), (0, 230, 230), (180, 255, 60))


def spec_picture(reference: np.ndarray, stage: np.ndarray) -> np.ndarray:
    """(H, W, 3) uint8: the reference dimmed, and each failing pixel in its stage's colour."""
    picture = (reference // 4).astype(np.uint8)
    for k, color in enumerate(STAGE_COLORS):
        picture[stage == k + 1] = color
    return picture


@functools.lru_cache(maxsize=4)
def _font(size: int):
    from PIL import ImageFont

    try:
        return ImageFont.load_default(size=size)
    except TypeError:  # Pillow < 10.1 has one fixed-size bitmap font
        return ImageFont.load_default()


def composite_zoom(width: int, height: int) -> int:
    """The whole factor a width x height panel is scaled up by in a composite."""
    if width >= MIN_PANEL_WIDTH:
        return 1
    return max(1, min(math.ceil(MIN_PANEL_WIDTH / width), MAX_ZOOMED_SIDE // max(width, height)))


def composite_size(width: int, height: int, count: int = 7) -> tuple[int, int]:
    """(width, height) in pixels of the composite of ``count`` panels of a width x height image."""
    zoom = composite_zoom(width, height)
    return count * (width * zoom + GAP) + GAP, TITLE_HEIGHT + CAPTION_HEIGHT + height * zoom + GAP


def check_composite_size(width: int, height: int, what, count: int = 7) -> None:
    """GlpipeError naming ``what`` when its composite would be over MAX_COMPOSITE_PIXELS."""
    cw, ch = composite_size(width, height, count)
    if cw * ch > MAX_COMPOSITE_PIXELS:
        raise GlpipeError(f"{what}: a composite of a {width}x{height} image would be {cw}x{ch} pixels "
                          f"({cw * ch * 3 / 2**30:.1f} GiB), over the limit of {MAX_COMPOSITE_PIXELS} pixels: "
                          "expected a smaller --size, or only --json")


def composite_image(result: Comparison, title: str | None = None, items: list | None = None) -> np.ndarray:
    """All panels side by side, scaled up by a whole factor when small, captioned, under a title.

    The canvas is a numpy array; only the two text strips (title, captions) are drawn by Pillow.
    ``items``: the comparison's ``panels``, when the caller has them already. Raises GlpipeError
    when the canvas would be over MAX_COMPOSITE_PIXELS.
    """
    from PIL import Image, ImageDraw

    width, height = result.size
    check_composite_size(width, height, title or "composite", 7)
    items = items or panels(result)
    zoom = composite_zoom(width, height)
    pw, ph = width * zoom, height * zoom
    canvas = filled(TITLE_HEIGHT + CAPTION_HEIGHT + ph + GAP, len(items) * (pw + GAP) + GAP, BACKGROUND)
    strip = Image.new("RGB", (canvas.shape[1], TITLE_HEIGHT + CAPTION_HEIGHT), BACKGROUND)
    draw = ImageDraw.Draw(strip)
    verdict = "PASSED" if result.passed else "FAILED"
    heading = f"{title + '   ' if title else ''}{verdict}   max |d| {result.max_abs}   over tolerance {result.pixels_over_tol}/{result.allowed_pixels}"
    if result.depth_max_abs is not None:
        heading += f"   max |dz| {result.depth_max_abs:.2g}   coverage mismatch {result.coverage_mismatch}"
    draw.text((GAP, 6), heading, fill=(120, 230, 120) if result.passed else (255, 110, 110), font=_font(15))
    caption_font = _font(13)
    top = TITLE_HEIGHT + CAPTION_HEIGHT
    for k, (caption, picture) in enumerate(items):
        x = GAP + k * (pw + GAP)
        if zoom > 1:
            picture = np.repeat(np.repeat(picture, zoom, axis=0), zoom, axis=1)
        canvas[top:top + ph, x:x + pw] = picture
        draw.text((x, TITLE_HEIGHT + 3), _fit(draw, caption, caption_font, pw), fill=TEXT, font=caption_font)
    canvas[:top] = np.asarray(strip)
    return canvas


def _fit(draw, text: str, font, width: int) -> str:
    while len(text) > 1 and draw.textlength(text, font=font) > width:
        text = text[:-2] + "…"  # drop the last character before the ellipsis
    return text


def _cell(value) -> str:
    if value is None:
        return "—"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:.3g}"
    return str(value)


def link(name: str) -> str:
    """An href/src attribute value for a file written beside the page: relative and
    percent-encoded, so no scene name can become a scheme (``javascript:``), a query or a path."""
    from urllib.parse import quote

    return "./" + quote(name, safe="")


# rows a report page shows at once (the viewer picks 25 to 500; the address keeps the choice)
PAGE_ROWS = 50
VERDICTS = ("failed", "error", "expected", "passed")


def verdict_of(metrics: dict) -> str:
    """passed | failed | expected (a listed expected failure) | error (no comparison was made)."""
    if metrics.get("error"):
        return "error"
    if metrics["passed"]:
        return "passed"
    return "expected" if metrics.get("expected_failure") else "failed"


def write_report(folder, rows: list[dict], outputs: Outputs | None = None, written=None) -> Path:
    """A self-contained index.html (images beside it) with a row per scene, worst first.

    rows: dicts with "name", "scene", "metrics" (Comparison.metrics()), "composite" (file name in
    ``folder``), "thumbs" (list of file names) and "seconds" (dict of timings).
    written: the file names in ``folder`` this command wrote; the page links to those only.
    outputs: the command's transaction, so the page is committed with its images (or not at all).

    Over thousands of scenes the page stays usable: a script shows PAGE_ROWS rows at a time with
    a filter by verdict (the choice kept in the address, ``#verdict=failed&page=2``), and images
    load only when their row is shown. Without the script every row is shown.
    """
    import html

    def a_link(name, text):
        if written is not None and name not in written:
            return text
        return f'<a href="{html.escape(link(name))}">{text}</a>'

    folder = Path(folder)
    ordered = sorted(rows, key=lambda r: (VERDICTS.index(verdict_of(r["metrics"])) if not r["metrics"]["passed"] else 9,
                                          -(r["metrics"]["pixels_over_tol"] or 0),
                                          -(r["metrics"]["flip_mean"] or 0.0), r["name"]))
    counts = {v: 0 for v in VERDICTS}
    for r in rows:
        counts[verdict_of(r["metrics"])] += 1
    failed = len(rows) - counts["passed"]
    keys = ("max_abs", "mean_abs", "rmse", "psnr", "pixels_over_tol", "coverage_mismatch", "depth_max_abs", "flip_mean")
    head = "".join(f"<th>{k}</th>" for k in keys)
    shown = {"passed": '<span class="ok">passed</span>', "failed": '<span class="bad">FAILED</span>',
             "expected": '<span class="expected">expected failure</span>', "error": '<span class="bad">ERROR</span>'}
    body = []
    for r in ordered:
        m = r["metrics"]
        verdict = verdict_of(m)
        why = "<br>".join(html.escape(f) for f in m["failures"])
        thumbs = "".join(a_link(t, f'<img loading="lazy" src="{html.escape(link(t))}" alt="{html.escape(t)}">')
                         for t in r["thumbs"] if written is None or t in written)
        cells = "".join(f"<td>{'∞' if k == 'psnr' and m[k] is None and verdict != 'error' else html.escape(_cell(m[k]))}</td>"
                        for k in keys)
        body.append(
            f'<tr data-verdict="{verdict}"><td class="name">{a_link(r["composite"], html.escape(r["name"]))}'
            f'<div class="path">{html.escape(str(r["scene"]))}</div><div class="why">{why}</div></td>'
            f"<td>{shown[verdict]}</td><td class=\"thumbs\">{thumbs}</td>{cells}</tr>")
    options = "".join(f'<option value="{v}">{v} ({counts[v]})</option>' for v in VERDICTS if counts[v])
    summary = f"{len(rows)} scenes, {counts['passed']} passed, {failed} failed"
    if counts["expected"] or counts["error"]:
        summary += f" ({counts['expected']} expected, {counts['error']} with errors)"
    page = f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>glpipe compare: {len(rows)} scenes, {failed} failed</title>
<style>
body {{ font: 14px/1.4 system-ui, sans-serif; margin: 24px; background: #f6f7f9; color: #1c1e21; }}
h1 {{ font-size: 20px; margin: 0 0 4px; }}
p.summary {{ margin: 0 0 16px; color: #444; }}
table {{ border-collapse: collapse; background: #fff; }}
th, td {{ border: 1px solid #d8dbe0; padding: 6px 8px; text-align: right; vertical-align: top; }}
th {{ background: #eceef2; font-weight: 600; }}
td.name, td.thumbs {{ text-align: left; }}
td.name a {{ font-weight: 600; }}
.path {{ color: #667; font-size: 12px; }}
.why {{ color: #b00020; font-size: 12px; max-width: 260px; }}
.ok {{ color: #137333; font-weight: 600; }}
.bad {{ color: #b00020; font-weight: 700; }}
.expected {{ color: #8a5a00; font-weight: 600; }}
td.thumbs {{ white-space: nowrap; }}
td.thumbs img {{ height: 96px; margin-right: 4px; image-rendering: pixelated; border: 1px solid #ccc; }}
#pager {{ margin: 0 0 12px; }}
#pager[hidden] {{ display: none; }}
#pager button {{ margin: 0 4px; }}
tr[hidden] {{ display: none; }}
</style></head><body>
<h1>glpipe compare — CPU reference vs GPU</h1>
<p class="summary">{summary}. Worst first; click a name for its composite.</p>
<div id="pager" hidden>
<label>verdict <select id="verdict"><option value="all">all ({len(rows)})</option>{options}</select></label>
<label>rows a page <select id="per"><option>25</option><option>50</option><option>100</option><option>500</option></select></label>
<button id="prev" type="button">&larr; previous</button><span id="where"></span><button id="next" type="button">next &rarr;</button>
</div>
<table><thead><tr><th>scene</th><th>verdict</th><th>CPU · GPU · mask</th>{head}</tr></thead>
<tbody id="rows">
{chr(10).join(body)}
</tbody></table>
<script>
(function () {{
  var rows = Array.prototype.slice.call(document.getElementById("rows").rows);
  var verdict = document.getElementById("verdict"), per = document.getElementById("per");
  function state() {{
    var s = {{verdict: "all", page: 1, per: {PAGE_ROWS}}};
    location.hash.replace(/^#/, "").split("&").forEach(function (part) {{
      var kv = part.split("=");
      if (kv[0] === "verdict") s.verdict = decodeURIComponent(kv[1] || "all");
      if (kv[0] === "page" || kv[0] === "per") s[kv[0]] = Math.max(1, parseInt(kv[1], 10) || 1);
    }});
    return s;
  }}
  function go(s) {{ location.hash = "verdict=" + encodeURIComponent(s.verdict) + "&page=" + s.page + "&per=" + s.per; }}
  function show() {{
    var s = state();
    var match = rows.filter(function (r) {{ return s.verdict === "all" || r.dataset.verdict === s.verdict; }});
    var pages = Math.max(1, Math.ceil(match.length / s.per));
    s.page = Math.min(s.page, pages);
    var first = (s.page - 1) * s.per, visible = new Set(match.slice(first, first + s.per));
    rows.forEach(function (r) {{ r.hidden = !visible.has(r); }});
    verdict.value = s.verdict;
    per.value = String(s.per);
    document.getElementById("where").textContent = "page " + s.page + " of " + pages + " (" + match.length + " scenes)";
    document.getElementById("prev").disabled = s.page <= 1;
    document.getElementById("next").disabled = s.page >= pages;
    document.getElementById("pager").hidden = false;
  }}
  verdict.onchange = function () {{ var s = state(); s.verdict = verdict.value; s.page = 1; go(s); }};
  per.onchange = function () {{ var s = state(); s.per = parseInt(per.value, 10); s.page = 1; go(s); }};
  document.getElementById("prev").onclick = function () {{ var s = state(); s.page -= 1; go(s); }};
  document.getElementById("next").onclick = function () {{ var s = state(); s.page += 1; go(s); }};
  window.addEventListener("hashchange", show);
  show();
}})();
</script></body></html>
"""
    path = folder / "index.html"
    data = page.encode("utf-8")
    if outputs is not None:
        outputs.write_bytes(path, data)
    else:
        atomic_write(path, lambda handle: handle.write(data))
    return path


def write_junit(path, results: dict, outputs: Outputs | None = None) -> None:
    """JUnit XML for CI: one testcase per scene (``results``: scene name -> metrics, in order).

    A failing scene is a <failure> whose message is its first reason (all of them in the body),
    a scene with no comparison (its workers died) an <error>, a listed expected failure is
    <skipped>, and a listed scene that passed is a <failure> (an unexpected pass).
    """
    import xml.etree.ElementTree as ET

    counts = {"tests": len(results), "failures": 0, "errors": 0, "skipped": 0}
    total = 0.0
    cases = []
    for name, m in results.items():
        seconds = sum(v for v in (m.get("seconds") or {}).values() if isinstance(v, (int, float)))
        total += seconds
        case = ET.Element("testcase", classname="glpipe.compare", name=str(name), time=f"{seconds:.3f}")
        verdict = verdict_of(m)
        reasons = list(m.get("failures") or [])
        if verdict == "error":
            counts["errors"] += 1
            ET.SubElement(case, "error", message=m["error"], type="worker").text = m["error"]
        elif verdict == "expected":
            counts["skipped"] += 1
            ET.SubElement(case, "skipped", message=f"expected failure: {m.get('expected_reason') or 'listed'}").text = \
                "\n".join(reasons)
        elif verdict == "failed":
            counts["failures"] += 1
            ET.SubElement(case, "failure", message=reasons[0] if reasons else "failed",
                          type=m.get("mode") or "compare").text = "\n".join(reasons)
        elif m.get("expected_failure"):
            counts["failures"] += 1
            ET.SubElement(case, "failure", message="unexpected pass: listed as an expected failure",
                          type="unexpected-pass").text = m.get("expected_reason") or ""
        cases.append(case)
    attributes = {k: str(v) for k, v in counts.items()}
    suites = ET.Element("testsuites", name="glpipe compare", time=f"{total:.3f}", **attributes)
    suite = ET.SubElement(suites, "testsuite", name="glpipe compare", time=f"{total:.3f}", **attributes)
    suite.extend(cases)
    ET.indent(suites)
    data = ET.tostring(suites, encoding="utf-8", xml_declaration=True) + b"\n"
    if outputs is not None:
        outputs.write_bytes(path, data)
    else:
        atomic_write(path, lambda handle: handle.write(data))


THUMBS = ("a", "b", "mask")


def thumb_names(stem: str) -> list[str]:
    """File names of a scene's report thumbnails: the two images and the mask."""
    return [f"{stem}.{kind}.png" for kind in THUMBS]


def write_thumbs(folder, stem: str, result: Comparison, items: list | None = None,
                 outputs: Outputs | None = None) -> list[str]:
    """Write the thumbnails of ``thumb_names`` (full-size panels; the page scales them)."""
    names = thumb_names(stem)
    for name, picture in zip(names, thumb_pictures(items or panels(result))):
        write_png(Path(folder) / name, picture, outputs)
    return names


def thumb_pictures(items: list) -> list[np.ndarray]:
    """The (H, W, 3) uint8 panels of ``THUMBS`` from a comparison's ``panels``."""
    return [items[0][1], items[1][1], items[3][1]]
