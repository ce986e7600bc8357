"""The repository's own documents: docs/design.md and docs/model.md.

Code comments cite "docs/design.md §N"; every cited section must exist, the
documents must stand alone (no links out of the repository) and model.md must
carry every equation number of the paper that the code cites.
"""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
DESIGN = ROOT / "docs" / "design.md"
MODEL = ROOT / "docs" / "model.md"
SOURCES = [p for folder in ("pdo_fmu", "tests", "fmu_src", "bench", "models")
           for p in (ROOT / folder).rglob("*")
           if p.suffix in (".py", ".c", ".h", ".mo", ".md") and "__pycache__" not in p.parts]
SOURCES.append(ROOT / "README.md")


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
    for path in (DESIGN, MODEL):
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


#: cited paths left stale on purpose: these files are copied into the FMUs (a comment
#: changes every FMU's bytes and the pythonfmu GUIDs); fix them with a change that
#: rebuilds the FMUs anyway
STALE_IN_FMU_SOURCES = {("pdo_fmu/core/__init__.py", "tests/test_architecture.py"),
                        ("pdo_fmu/fmi/native/modal_beam.c", "tests/test_native.py")}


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
            if not (ROOT / m.group(0)).exists() and (name, m.group(0)) not in \
                    STALE_IN_FMU_SOURCES:
                missing.append(f"{name}: {m.group(0)}")
    assert found > 50 and not missing, missing
