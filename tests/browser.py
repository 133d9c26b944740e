"""A report page opened in headless Chromium (Debian's chromium-headless-shell, which set-up installs): which of its
images the browser could not load."""

import re
import shutil
import subprocess
from pathlib import Path

BROWSERS = ("chromium-headless-shell", "chromium")

# Appended to a copy of the page: once the page has loaded, the body carries the images and the broken ones.
PROBE = """<script>window.addEventListener('load', () => {
  const imgs = [...document.images];
  document.body.setAttribute('data-images', imgs.length);
  document.body.setAttribute('data-broken',
    imgs.filter(i => !(i.complete && i.naturalWidth > 0)).map(i => i.getAttribute('src')).join(' '));
});</script>"""


def browser() -> str:
    for name in BROWSERS:
        path = shutil.which(name)
        if path:
            return path
    raise RuntimeError(f"no headless browser: install one of {BROWSERS} (./apes setup does)")


def broken_images(page: Path, timeout_s: float = 60.0) -> tuple[int, list[str]]:
    """(images on the page, the src of each one the browser could not load)."""
    page = Path(page)
    probe = page.with_name(f".probe_{page.name}")  # beside the page: the same relative image paths
    probe.write_text(page.read_text().replace("</body>", PROBE + "</body>"))
    try:
        out = subprocess.run(
            [
                browser(),
                "--no-sandbox",
                "--disable-gpu",
                "--dump-dom",
                "--virtual-time-budget=10000",
                probe.resolve().as_uri(),
            ],
            capture_output=True,
            text=True,
            timeout=timeout_s,
            check=True,
        ).stdout
    finally:
        probe.unlink()
    body = re.search(r'<body[^>]*data-images="(\d+)"[^>]*data-broken="([^"]*)"', out)
    if body is None:
        raise AssertionError(f"the page did not finish loading in the browser: {out[:300]!r}")
    return int(body.group(1)), body.group(2).split()
