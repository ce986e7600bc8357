"""The repository's own documents: README.md and the pages of docs/ (the site's sources).

Code comments cite "docs/design.md §N"; every cited section must exist, the
documents must stand alone (no links out of the repository), model.md must
carry every equation number of the paper that the code cites, README.md stays one page
and the code blocks marked runnable in README.md and the pages run as written.
"""

import csv
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
DESIGN = ROOT / "docs" / "design.md"
MODEL = ROOT / "docs" / "model.md"
README = ROOT / "README.md"
TOUR = ROOT / "docs" / "tour.md"
PAGES = sorted((ROOT / "docs").rglob("*.md"))
SOURCES = [p for folder in ("pdo_fmu", "tests", "fmu_src", "bench", "models")
           for p in (ROOT / folder).rglob("*")
           if p.suffix in (".py", ".c", ".h", ".mo", ".md") and "__pycache__" not in p.parts]
SOURCES += [README, *PAGES]


def sections(path: Path) -> set[int]:
    return {int(n) for n in re.findall(r"^## (\d+)\. ", path.read_text(), flags=re.M)}


def test_design_keeps_the_cited_section_numbers():
    assert {1, 2, 3, 4, 5} <= sections(DESIGN)
    cited: dict[int, list[str]] = {}
    for path in SOURCES:
        for text in re.findall(r"design\.md`?\s*(§[\d–\-, §]+)", path.read_text(errors="replace")):
            for n in re.findall(r"\d+", text):
                cited.setdefault(int(n), []).append(path.name)
    assert cited, "no citation of docs/design.md found"
    missing = {n: files for n, files in cited.items() if n not in sections(DESIGN)}
    assert not missing, f"cited sections without a heading in docs/design.md: {missing}"


def test_docs_stand_alone():
    for path in (README, *PAGES):
        text = path.read_text()
        assert "shared/" not in text and "DESIGN.md" not in text, path
        for link in re.findall(r"\]\(([^)#]+)", text):  # relative links stay in the repo
            if not link.startswith("http"):
                assert (path.parent / link).resolve().is_relative_to(ROOT), (path, link)
                assert (path.parent / link).exists(), (path, link)


def test_model_carries_the_papers_equations():
    text = MODEL.read_text()
    for n in range(1, 17):
        assert re.search(rf"\({n}\)", text), f"eq. ({n}) missing from docs/model.md"
    cited = {int(n) for path in SOURCES
             for n in re.findall(r"eqs?\. \((\d+)\)", path.read_text(errors="replace"))}
    assert cited <= set(range(1, 17)), f"code cites equations the paper lacks: {cited}"


def test_nothing_in_the_repository_points_outside_it():
    # a clone has no ../shared and no DESIGN.md: no tracked file may cite them
    import subprocess

    files = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True,
                           check=True).stdout.split()
    this = Path(__file__).resolve()
    outside = re.compile(r"\.\./shared|shared/(paper|tools|DESIGN)|DESIGN\.md|DESIGN §")
    # (fmusim's sources are vendored in third_party/fmusim: nothing outside is needed)
    allowed: set[tuple[str, str]] = set()
    bad = []
    for name in files:
        path = ROOT / name
        if path.resolve() == this or path.suffix in (".png", ".gif", ".fmu", ".npz"):
            continue
        text = path.read_text(errors="replace")
        bad += [f"{name}:{n + 1}" for n, line in enumerate(text.splitlines())
                if outside.search(line) and (name, line.strip()) not in allowed]
    assert not bad, f"references outside the repository: {bad}"


def test_the_test_files_the_repository_cites_exist():
    # tests/ moves as it grows (tests/README.md): a cited path must follow the file
    import subprocess

    files = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True,
                           check=True).stdout.split()
    cited = re.compile(r"\btests/[A-Za-z0-9_/]*[A-Za-z0-9_](?:\.(?:py|c|h|md|sh))?")
    found, missing = 0, []
    for name in files:
        path = ROOT / name
        if path.suffix in (".png", ".gif", ".fmu", ".npz") or not path.is_file() or \
                path.resolve() == Path(__file__).resolve():
            continue
        for m in cited.finditer(path.read_text(errors="replace")):
            found += 1
            if not (ROOT / m.group(0)).exists():
                missing.append(f"{name}: {m.group(0)}")
    assert found > 50 and not missing, missing


def test_readme_is_one_page_and_maps_the_site():
    lines = README.read_text().splitlines()
    assert len(lines) <= 250, f"README.md has {len(lines)} lines: move the detail into docs/"
    text = "\n".join(lines)
    for command in ("make demo", "make test"):
        assert f"{command} " in text
    # every page of the site's navigation is on the README's map of the documentation
    nav = re.findall(r"^\s+- [^:]+: (\S+\.md)$", (ROOT / "mkdocs.yml").read_text(), flags=re.M)
    assert len(nav) == len(PAGES), (nav, PAGES)  # every page is in the navigation
    missing = [page for page in nav if f"(docs/{page}" not in text]
    assert not missing, f"pages of mkdocs.yml's nav not linked from README.md: {missing}"


#: an issue number: "issue #12", "issue 12", "issues #10 and #11", "before_issue12", "(#11)"
_ISSUE = re.compile(r"(?<![a-z])issues?[\s_-]*(?:#|no\.?\s*)?\d+|(?<![\w/&#])#\d+\b(?![-\w])",
                    re.I)
#: vendored files, kept as shipped (their change logs cite the FMI standard's tickets)
_VENDORED = ("third_party/", "pdo_fmu/fmi/native/include/")
#: "#N" that names another project's pull request or is data, not a citation of ours
_NOT_OURS = {("docs/platforms.md", "FMPy #884"), ("docs/platforms.md", "request #179"),
             ("tests/fmi/test_robustness.py", "100% #1")}


def issue_numbers(name: str, text: str) -> list[str]:
    """The issue numbers one file cites, as "name:line: match"."""
    bad = []
    for m in _ISSUE.finditer(text):
        around = text[max(0, m.start() - 20):m.end() + 20]
        if not any(n == name and ctx in around for n, ctx in _NOT_OURS):
            bad.append(f"{name}:{text.count(chr(10), 0, m.start()) + 1}: {m[0]}")
    return bad


def test_the_issue_number_pattern():
    for cited in ("the loop of before issue #12", "issue 12", "Issues #10 and #11",
                  "ratio_to_before_issue12", "the FMI 3 contract (#11)", "as in #3."):
        assert issue_numbers("x.py", cited), cited
    for fine in ("design §5", "[§8](#8-the-projects-reading)", "&#956;", "x[1]",
                 "modelica/fmi-standard#2069", "#include <stdio.h>", "Issued by"):
        assert not issue_numbers("x.py", fine), fine
    assert issue_numbers("other.md", "(FMPy #884)")
    assert not issue_numbers("docs/platforms.md", "(FMPy #884)")


def test_no_issue_numbers_in_the_repository():
    # design §N / model §N are the references that outlive an issue tracker: no tracked
    # text file (code, tests, bench, models, scripts, Makefile, docs) cites an issue number
    files = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True,
                           check=True).stdout.split()
    this = Path(__file__).resolve()
    bad, read = [], 0
    for name in files:
        path = ROOT / name
        if name.startswith(_VENDORED) or not path.is_file() or path.resolve() == this:
            continue
        data = path.read_bytes()
        if b"\0" in data:  # binary: figures, FMUs
            continue
        read += 1
        bad += issue_numbers(name, data.decode("utf-8", errors="replace"))
    assert read > 200 and not bad, f"issue numbers (cite design §N / model §N): {bad}"


# ------------------------------------------------------------------ runnable code blocks
# A fenced block right after the line "<!-- runnable -->" is run as written: ```sh blocks by
# bash (set -euo pipefail) with .venv/bin first on PATH, ```python blocks by this interpreter,
# each in a child process, from a temporary folder laid out like the repository root (the
# examples and build/tools/fmusim linked in), in the order of the page. A page includes
# README sections with pymdownx.snippets lines (--8<-- "README.md:name"): expanded here as
# the site shows them.
_MARK = "<!-- runnable -->"
_SNIPPET = re.compile(r'^--8<-- "([^":]+)(?::([a-z][-_0-9a-z]*))?"$')


def expand_snippets(text: str) -> str:
    out = []
    for line in text.splitlines():
        m = _SNIPPET.match(line.strip())
        if not m:
            out.append(line)
            continue
        included = (ROOT / m[1]).read_text()
        if m[2]:
            start, end = f"--8<-- [start:{m[2]}]", f"--8<-- [end:{m[2]}]"
            assert start in included and end in included, (m[1], m[2])
            included = included.split(start, 1)[1].split("\n", 1)[1].split(end, 1)[0]
            included = included.rsplit("\n", 1)[0]
        out.append(included)
    return "\n".join(out)


def runnable_blocks(text: str) -> list[tuple[str, str]]:
    """(language, code) of every fenced block marked runnable, in order."""
    lines, blocks = text.splitlines(), []
    for i, line in enumerate(lines):
        if line.strip() != _MARK:
            continue
        fence = lines[i + 1]
        assert fence.startswith("```"), f"{_MARK} not followed by a code block: {fence!r}"
        lang = fence[3:].strip()
        assert lang in ("sh", "python"), f"a runnable block must be sh or python, not {lang!r}"
        end = next(j for j in range(i + 2, len(lines)) if lines[j].strip() == "```")
        blocks.append((lang, "\n".join(lines[i + 2:end]) + "\n"))
    return blocks


def workspace(tmp_path: Path) -> Path:
    """A folder laid out like the repository root for the blocks: examples/ and the
    fmusim of build/tools (scripts/crosstools.sh) linked in, build/ and out/ empty."""
    (tmp_path / "examples").symlink_to(ROOT / "examples")
    (tmp_path / "build").mkdir()
    tools = ROOT / "build" / "tools"
    if (tools / "fmusim").exists():
        (tmp_path / "build" / "tools").symlink_to(tools)
    return tmp_path


def run_block(lang: str, code: str, cwd: Path) -> subprocess.CompletedProcess:
    if "build/tools/fmusim" in code and not (cwd / "build" / "tools" / "fmusim").exists():
        reason = "fmusim is not built (scripts/crosstools.sh builds build/tools/fmusim)"
        if os.environ.get("CI") == "true":
            pytest.fail(f"{reason}; CI=true: `make test` runs that script")
        pytest.skip(reason)
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}",
           "MPLBACKEND": "Agg"}
    cmd = (["bash", "-euo", "pipefail", "-c", code] if lang == "sh"
           else [sys.executable, "-c", code])
    r = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, (f"{lang} block failed with status {r.returncode}:\n{code}\n"
                               f"stdout:\n{r.stdout[-3000:]}\nstderr:\n{r.stderr[-3000:]}")
    # a showcase prints no validity warning (`warning: ...`) and no traceback
    assert "warning:" not in r.stderr.lower() and "Traceback" not in r.stderr, r.stderr
    return r


def test_the_runner_reports_a_failing_block(tmp_path):
    with pytest.raises(AssertionError, match="status 3"):
        run_block("sh", "true\nexit 3\n", tmp_path)
    with pytest.raises(AssertionError, match="status 1"):
        run_block("python", "raise SystemExit(1)\n", tmp_path)
    text = "x\n<!-- runnable -->\n```sh\necho 1\n```\n```python\nnot marked\n```\n"
    assert runnable_blocks(text) == [("sh", "echo 1\n")]


def test_readme_has_the_recipes_of_the_tour():
    blocks = runnable_blocks(README.read_text())
    code = "\n".join(c for _, c in blocks)
    for command in ("pdo-fmu map", "pdo-fmu build", "pdo-fmu verify", "pdo-fmu demo"):
        assert command in code, command
    assert "build/tools/fmusim" in code and "'gamma[1]'" in code
    assert "simulate_fmu(" in code and "simulate_ssp(" in code and "parameter_set=" in code
    # the tour page shows README's tour (one copy), with its own blocks after it
    tour = expand_snippets(TOUR.read_text())
    assert all(c in tour for _, c in blocks)


def _free_decay_x1(t: np.ndarray, gamma: float, x0: float) -> np.ndarray:
    """Mode 1 from (x0, 0) without pulses: the damped oscillator of eq. (6), written out
    here from the published root Omega_1 = 1.875104068711961 of cos x cosh x = -1 (not from
    the code)."""
    w0 = 1.875104068711961**2
    a = gamma / 2
    wd = np.sqrt(w0**2 - a**2)
    return x0 * np.exp(-a * t) * (np.cos(wd * t) + a / wd * np.sin(wd * t))


def _map_bits(n: int) -> str:
    """The bits b_0 … b_n of the default loop (the Fig. 4 case, PDO.ssp's bindings)."""
    from pdo_fmu import PDOParams, iterate_map

    return "".join("+" if b > 0 else "-" for b in iterate_map(PDOParams(), n).bits)


@pytest.mark.slow
def test_readme_and_tour_blocks_run(tmp_path):
    """README's tour, then the tour page's own blocks, in one folder (the page's later
    blocks use the FMUs README's blocks build); each block of the page runs once."""
    cwd = workspace(tmp_path)
    out: dict[str, str] = {}
    done: set[str] = set()
    for page in (README, TOUR):
        for lang, code in runnable_blocks(expand_snippets(page.read_text())):
            if code in done:
                continue
            done.add(code)
            out[code] = run_block(lang, code, cwd).stdout
    stdout = "\n".join(out.values())
    assert stdout.count("AGREE") >= 3 and "DISAGREE" not in stdout  # verify x2, demo
    for name in ("fig4.png", "fig5.png", "summary.json", "sweep.png", "spectrum.png",
                 "tip.png", "beam.gif"):
        assert (cwd / "out" / name).stat().st_size > 0, name
    # fmusim: the beam alone decays freely, gamma[1] = 0.01 applied (x(0) = 1e-3 exactly)
    with open(cwd / "out" / "beam_fmusim.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 101
    t, x1 = (np.array([float(r[k]) for r in rows]) for k in ("time", "x[1]"))
    assert np.max(np.abs(x1 - _free_decay_x1(t, 0.01, 1e-3))) < 1e-12
    assert abs(x1[-1] - _free_decay_x1(t[-1:], 0.005, 1e-3)[0]) > 1e-5  # not the default gamma
    # fmpy's simulate_fmu: the same free decay at the last point of the DefaultExperiment
    m = re.search(r"t = ([\d.]+): x\[1\] = (\S+),", stdout)
    assert m, stdout
    t_end, x_end = float(m[1]), float(m[2].rstrip(","))
    assert abs(t_end - 100 * 0.33953365357471865) < 1e-4
    assert x_end == pytest.approx(_free_decay_x1(np.array([t_end]), 0.01, 1e-3)[0], rel=1e-5)
    # the loop from PDO.ssp (fmpy and libcosim) gives the map's bits, the Fig. 4 case
    bits = _map_bits(2000)[-64:]
    assert f"parameters bound, 2001 samples; last bits: {bits}" in stdout
    assert f"libcosim, last bits: {bits}" in stdout


@pytest.mark.parametrize("page", [p for p in PAGES if p != TOUR and _MARK in p.read_text()],
                         ids=lambda p: str(p.relative_to(ROOT)))
def test_runnable_blocks_of_the_other_pages_run(page, tmp_path):
    cwd = workspace(tmp_path)
    for lang, code in runnable_blocks(expand_snippets(page.read_text())):
        run_block(lang, code, cwd)
