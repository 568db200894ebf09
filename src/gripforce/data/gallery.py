"""A dataset's trials as one self-contained HTML page: each trial's two tactile images with its
grip configuration and label, filterable by part, surface and status in the page itself (or
from its address: ``gallery.html?part=gear&status=ok``)."""

from __future__ import annotations

import base64
import html
from pathlib import Path

import cv2
import numpy as np

from gripforce.data.images import encode_png
from gripforce.data.records import TrialRow
from gripforce.data.store import Dataset

__all__ = ["write_gallery"]

_SCRIPT = """
const cards = [...document.querySelectorAll('.trial')];
const pick = id => document.getElementById(id);
function apply() {
  const part = pick('part').value, surface = pick('surface').value, status = pick('status').value;
  let shown = 0;
  for (const c of cards) {
    const on = (!part || c.dataset.part === part) && (!surface || c.dataset.surface === surface)
               && (!status || c.dataset.status === status);
    c.hidden = !on; shown += on;
  }
  pick('count').textContent = shown + ' of ' + cards.length + ' trials shown';
}
const query = new URLSearchParams(location.search);  // gallery.html?part=gear&status=ok opens filtered
for (const id of ['part', 'surface', 'status']) {
  if (query.has(id)) pick(id).value = query.get(id);
  pick(id).addEventListener('change', apply);
}
apply();
"""

_STYLE = """
body{font-family:sans-serif;font-size:16px;margin:1.5em;color:#222}
.controls{position:sticky;top:0;background:#fff;padding:.6em 0;border-bottom:1px solid #ccc;font-size:16px}
select{font-size:16px;margin-right:1em}
.grid{display:flex;flex-wrap:wrap;gap:14px;margin-top:1em}
.trial{border:1px solid #ccc;border-radius:6px;padding:8px;width:340px}
.trial img{width:164px;height:auto;image-rendering:pixelated;border:1px solid #eee}
.label{font-size:20px;font-weight:bold}
.meta{font-size:15px;line-height:1.4}
.status-ok{color:#176b2c}.status-no-slip-before-cap{color:#8a5a00}.status-failed{color:#a11}
"""


THUMB_WIDTH = 160
"""Images are shown (and embedded) at most this wide, px: a page of 500 trials of 640 x 480
images stays a few tens of MB."""


def _img(image: np.ndarray, alt: str) -> str:
    h, w = image.shape[:2]
    if w > THUMB_WIDTH:
        image = cv2.resize(
            image, (THUMB_WIDTH, max(1, round(h * THUMB_WIDTH / w))), interpolation=cv2.INTER_AREA
        )
    data = base64.b64encode(encode_png(image)).decode()
    return f'<img alt="{html.escape(alt)}" src="data:image/png;base64,{data}">'


def _card(ds: Dataset, row: TrialRow) -> str:
    g, o = row.grip, row.outcome
    images = (
        "".join(
            _img(img, f"trial {row.id} {side} jaw") for side, img in zip(("left", "right"), ds.images(row.id))
        )
        if "left.png" in row.files and "right.png" in row.files
        else "<p>no images (the trial ended before them)</p>"
    )
    label = f"F_max {o.f_max_n:.2f} N" if o.f_max_n is not None else "no label"
    why = f" ({html.escape(o.fault or o.reason)})" if o.status.value != "ok" and (o.fault or o.reason) else ""
    return (
        f'<div class="trial" data-part="{html.escape(g.part)}" data-surface="{html.escape(g.face)}" '
        f'data-status="{o.status.value}"><div>{images}</div>'
        f'<div class="label">#{row.id}: {label}</div>'
        f'<div class="meta">{html.escape(g.part)}, {html.escape(g.face)}; y {g.y_mm:g} mm, z {g.z_mm:g} mm, '
        f"θ {g.theta_deg:g}°, F_G {g.grip_force_n:g} N<br>"
        f'<span class="status-{o.status.value}">{o.status.value}</span>{why}; '
        f"splits: {html.escape(', '.join(row.splits) or 'none')}</div></div>"
    )


def _select(name: str, values: list[str], chosen: str | None) -> str:
    options = [f'<option value="">every {name}</option>'] + [
        f'<option value="{html.escape(v)}"{" selected" if v == chosen else ""}>{html.escape(v)}</option>'
        for v in values
    ]
    return f'<label>{name} <select id="{name}">{"".join(options)}</select></label>'


def write_gallery(
    ds: Dataset, out: Path, part: str | None = None, status: str | None = None, limit: int | None = 200
) -> tuple[Path, int]:
    """Write the trials of ``ds`` (those of ``part`` and ``status`` only, where given; at most
    ``limit`` of them, in id order) to ``out``; returns the path and the number of trials on it.
    The page embeds its images and needs nothing else."""
    rows = ds.trials(part=part, status=status)
    total = len(rows)
    rows = rows[:limit] if limit is not None else rows
    parts = sorted({r.part for r in rows})
    surfaces = sorted({r.grip.face for r in rows})
    statuses = sorted({r.status.value for r in rows})
    cut = f" (the first {len(rows)} of {total}; --limit for more)" if len(rows) < total else ""
    title = f"{ds.meta.name}: {len(rows)} trials{cut}"
    page = f"""<!doctype html>
<html><head><meta charset="utf-8"><title>{html.escape(title)}</title><style>{_STYLE}</style></head>
<body><h1>{html.escape(title)}</h1>
<p>{html.escape(str(ds.root))}: {ds.meta.rig} rig, images {ds.meta.image_width}x{ds.meta.image_height} px,
labels by the rule of docs/dataset.md (ε = {ds.meta.labels.epsilon_n:g} N).</p>
<div class="controls">{_select("part", parts, part)}{_select("surface", surfaces, None)}
{_select("status", statuses, status)}
<span id="count"></span></div>
<div class="grid">{"".join(_card(ds, r) for r in rows)}</div>
<script>{_SCRIPT}</script>
</body></html>
"""
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(page, encoding="utf-8")
    return out, len(rows)
