"""The documentation site (mkdocs.yml, docs/): built strictly, served on 127.0.0.1 and opened
in headless Chromium (Debian's package, installed by scripts/crosstools.sh).

The home page must show every figure of docs/gallery, each served as a PNG that decodes; the
API page must show the rendered docstrings of every module it names. The checks read the DOM
Chromium holds after loading a page (``--dump-dom``), so they see what a reader's browser
builds, and they are shown to fail on a site with a figure missing. Under CI=true a missing
Chromium fails; elsewhere these tests are skipped.
"""

from __future__ import annotations

import ast
import contextlib
import functools
import html.parser
import io
import os
import re
import shutil
import subprocess
import sys
import threading
import urllib.error
import urllib.parse
import urllib.request
from collections.abc import Iterator
from http.server import SimpleHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path

import pytest
from PIL import Image

ROOT = Path(__file__).resolve().parents[2]
GALLERY = ROOT / "docs" / "gallery"
API_PAGE = ROOT / "docs" / "api.md"
# a browser per page and a strict build of the site: about a minute in all
pytestmark = pytest.mark.slow

FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync"]


def _chromium() -> str:
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if exe is None:
        reason = "Debian's chromium is not installed (scripts/crosstools.sh installs it)"
        if os.environ.get("CI") == "true":
            pytest.fail(f"{reason}; CI=true: `make test` runs that script")
        pytest.skip(reason)
    return exe


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    """The site, built afresh and strictly (what `make docs` does) into a temporary folder."""
    out = tmp_path_factory.mktemp("site")
    r = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir",
                        str(out)], cwd=ROOT, capture_output=True, text=True, timeout=600,
                       env={**os.environ, "NO_MKDOCS_2_WARNING": "1"})
    assert r.returncode == 0, f"mkdocs build --strict failed:\n{r.stdout}\n{r.stderr}"
    return out


class _Quiet(SimpleHTTPRequestHandler):
    def log_message(self, *args):
        pass


@contextlib.contextmanager
def _serve(folder: Path) -> Iterator[str]:
    """``folder`` served over HTTP on 127.0.0.1 (a free port) while the block runs."""
    server = ThreadingHTTPServer(("127.0.0.1", 0),
                                 functools.partial(_Quiet, directory=str(folder)))
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{server.server_address[1]}/"
    finally:
        server.shutdown()
        server.server_close()
        thread.join(timeout=10)


@pytest.fixture(scope="module")
def served(site) -> Iterator[str]:
    with _serve(site) as base:
        yield base


class _Page(html.parser.HTMLParser):
    """The <img> sources, the ids and the text of a DOM dump."""

    def __init__(self) -> None:
        super().__init__()
        self.images: list[str] = []
        self.ids: set[str] = set()
        self.classes: list[str] = []
        self._text: list[str] = []
        self._skip = 0

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "img" and a.get("src"):
            self.images.append(a["src"])
        if a.get("id"):
            self.ids.add(a["id"])
        if a.get("class"):
            self.classes.append(a["class"])
        if tag in ("script", "style"):
            self._skip += 1

    def handle_endtag(self, tag):
        if tag in ("script", "style") and self._skip:
            self._skip -= 1

    def handle_data(self, data):
        if not self._skip:
            self._text.append(data)

    @property
    def text(self) -> str:
        return " ".join(" ".join(self._text).split())


def open_page(url: str, profile: Path) -> _Page:
    """Load ``url`` in headless Chromium and parse the DOM it holds after the load."""
    r = subprocess.run([_chromium(), *FLAGS, f"--user-data-dir={profile}", "--dump-dom", url],
                       capture_output=True, text=True, timeout=180)
    assert r.returncode == 0 and "<html" in r.stdout, (
        f"chromium could not load {url}: status {r.returncode}\n{r.stderr[-2000:]}")
    page = _Page()
    page.feed(r.stdout)
    return page


def image_problems(page: _Page, url: str, expected: set[str]) -> list[str]:
    """What keeps ``page`` (loaded from ``url``) from showing the figures ``expected`` (file
    names): a missing <img>, or an image that is not served (200) as a PNG that decodes."""
    problems = []
    shown = {Path(urllib.parse.urlparse(src).path).name: src for src in page.images}
    problems += [f"no <img> of {name}" for name in sorted(expected - set(shown))]
    for name, src in sorted(shown.items()):
        image_url = urllib.parse.urljoin(url, src)
        try:
            with urllib.request.urlopen(image_url, timeout=30) as response:
                status, body = response.status, response.read()
        except urllib.error.HTTPError as err:
            problems.append(f"{name}: HTTP {err.code} for {image_url}")
            continue
        if status != 200:
            problems.append(f"{name}: HTTP {status}")
            continue
        try:
            with Image.open(io.BytesIO(body)) as im:
                im.load()
                if im.format != "PNG" or min(im.size) < 100:
                    problems.append(f"{name}: {im.format} of {im.size} px, not a figure")
        except Exception as err:  # a reader's browser would show a broken image
            problems.append(f"{name}: does not decode ({err})")
    return problems


def gallery() -> set[str]:
    return {p.name for p in GALLERY.glob("*.png")}


def test_home_page_shows_every_figure_of_the_gallery(served, tmp_path):
    url = urllib.parse.urljoin(served, "index.html")
    page = open_page(url, tmp_path / "profile")
    assert len(gallery()) >= 6
    assert image_problems(page, url, gallery()) == []
    assert "Pulsed Digital Oscillator" in page.text


@pytest.mark.parametrize("damage", ["figure file deleted", "figure left out of the page",
                                    "figure not a PNG"])
def test_the_figure_check_fails_on_a_damaged_site(site, tmp_path, damage):
    broken = tmp_path / "site"
    shutil.copytree(site, broken)
    if damage == "figure file deleted":
        (broken / "gallery" / "fig5.png").unlink()
        expect = "fig5.png: HTTP 404"
    elif damage == "figure left out of the page":
        index = broken / "index.html"
        text, n = re.subn(r'<img [^>]*src="gallery/fig5\.png"[^>]*>', "", index.read_text())
        assert n == 1
        index.write_text(text)
        expect = "no <img> of fig5.png"
    else:
        (broken / "gallery" / "fig5.png").write_bytes(b"not an image")
        expect = "fig5.png: does not decode"
    with _serve(broken) as base:
        url = urllib.parse.urljoin(base, "index.html")
        problems = image_problems(open_page(url, tmp_path / "profile"), url, gallery())
    assert any(p.startswith(expect) for p in problems), problems


def _api_modules() -> list[str]:
    return re.findall(r"^::: (pdo_fmu[\w.]*)$", API_PAGE.read_text(), flags=re.M)


def _summary(module: str) -> str:
    """The first line of a module's docstring, read from its source (not imported), as the
    page shows it: without the reStructuredText markup."""
    path = ROOT / Path(*module.split("."))
    source = (path / "__init__.py") if path.is_dir() else path.with_suffix(".py")
    doc = ast.get_docstring(ast.parse(source.read_text())) or ""
    first = " ".join(doc.split("\n\n")[0].split())
    # :mod:`a.b` -> a.b and :func:`~a.b` -> b, as docs/hooks.py renders them
    first = re.sub(r":\w+:`(~?)([^`]*)`",
                   lambda m: m[2].rsplit(".", 1)[-1] if m[1] else m[2], first)
    return first.replace("``", "").replace("`", "")


def test_api_page_shows_the_docstrings_of_every_module(served, tmp_path):
    modules = _api_modules()
    # one ::: line per public module of the four layers (and the package)
    for layer in ("core", "physics", "fmi", "studies"):
        assert any(m.startswith(f"pdo_fmu.{layer}.") for m in modules), layer
    url = urllib.parse.urljoin(served, "api.html")
    page = open_page(url, tmp_path / "profile")
    assert any("doc-module" in c for c in page.classes)
    missing = [m for m in modules if m not in page.ids]
    assert not missing, f"modules without a rendered section on the API page: {missing}"
    # compared without blanks: inline code is a node of its own in the DOM
    compact = re.sub(r"\s+", "", page.text)
    words = [m for m in modules if re.sub(r"\s+", "", _summary(m)) not in compact]
    assert not words, f"modules whose docstring is not on the API page: {words}"
    # classes and functions too, with their parameters: PDOParams and iterate_map
    assert "pdo_fmu.physics.params.PDOParams" in page.ids
    assert "pdo_fmu.physics.pdo_map.iterate_map" in page.ids
    assert image_problems(page, url, set()) == []
