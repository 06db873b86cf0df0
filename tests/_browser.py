"""Headless Chromium for the tests that look at a page as a person does (Debian's ``chromium`` package).

:func:`geometry` loads a page at a viewport size and returns the bounding boxes of the elements named by id,
measured by the browser itself: the page is copied with a small script that writes the boxes into an attribute
of ``<body>``, and ``chromium --headless --dump-dom`` prints the DOM after the load event. :func:`screenshot`
writes a PNG of the first viewport. Both return None where no browser is installed (the caller skips).
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess
from pathlib import Path

_SCRIPT = """<script>window.addEventListener('load', () => {
  const out = {};
  for (const id of IDS) {
    const el = document.getElementById(id);
    if (!el) continue;
    const b = el.getBoundingClientRect();
    const next = el.nextElementSibling, first = next && next.firstElementChild;
    const f = first ? first.getBoundingClientRect() : b;
    out[id] = {top: b.top, bottom: b.bottom, first_item_bottom: f.bottom};
  }
  out.viewport = {width: window.innerWidth, height: window.innerHeight};
  document.body.setAttribute('data-geometry', JSON.stringify(out));
});</script>"""


def browser() -> str | None:
    """The Chromium executable, or None."""
    return shutil.which("chromium") or shutil.which("chromium-browser")


def _run(args: list[str]) -> subprocess.CompletedProcess[str]:
    exe = browser()
    assert exe is not None
    return subprocess.run([exe, "--headless=new", "--no-sandbox", "--disable-gpu", "--hide-scrollbars", *args],
                          capture_output=True, text=True, timeout=120)  # fmt: skip


def geometry(page: Path, ids: list[str], width: int = 1280, height: int = 800) -> dict | None:
    """Bounding boxes [CSS px, from the top of the viewport] of the elements ``ids`` and of the first child of
    the element after each (a heading's list), and the viewport size, at a window of ``width`` x ``height``."""
    if browser() is None:
        return None
    probe = page.with_name(page.stem + "__probe.html")
    text = page.read_text(encoding="utf-8")
    probe.write_text(text.replace("</body>", _SCRIPT.replace("IDS", json.dumps(ids)) + "</body>"), encoding="utf-8")
    try:
        res = _run([f"--window-size={width},{height}", "--virtual-time-budget=3000", "--dump-dom", probe.as_uri()])
    finally:
        probe.unlink()
    m = re.search(r'data-geometry="([^"]*)"', res.stdout)
    assert m, res.stderr[-2000:]
    return json.loads(m.group(1).replace("&quot;", '"'))


def screenshot(page: Path, png: Path, width: int = 1280, height: int = 800) -> Path | None:
    """A PNG of the first viewport of ``page``."""
    if browser() is None:
        return None
    _run([f"--window-size={width},{height}", f"--screenshot={png}", page.as_uri()])
    return png
