"""docs/model.md states every parameter with the value the code uses."""

import re
import subprocess
import sys
from pathlib import Path

from prhts import GearTrainParams, TorqueConverterParams

ROOT = Path(__file__).resolve().parent.parent


def test_model_tables_are_generated_from_the_code():
    out = subprocess.run(
        [sys.executable, str(ROOT / "docs" / "tables.py"), "--check"],
        capture_output=True,
        text=True,
    )
    assert out.returncode == 0, out.stdout + out.stderr


def test_every_parameter_is_documented():
    text = (ROOT / "docs" / "model.md").read_text()
    for cls in (GearTrainParams, TorqueConverterParams):
        for name, _default, unit, _description, reason in cls.describe():
            row = next((ln for ln in text.splitlines() if ln.startswith(f"| `{name}` |")), "")
            assert row, f"{name} is not in docs/model.md"
            assert f"| {unit} |" in row, f"{name}: unit {unit} not in its row"
            assert len(reason) >= 15, f"{name}: the reason for its value is too short"
            # the repository stands alone: reasons cite nothing outside it
            for outside in ("PHYSICS-NOTES", "MISSION", "../"):
                assert outside not in reason, f"{name}: the reason cites {outside}"


def _tracked_files() -> list[str]:
    tracked = subprocess.run(
        ["git", "ls-files"], cwd=ROOT, capture_output=True, text=True
    ).stdout.split()
    if tracked:
        return tracked
    # not a git checkout: every file under the source folders
    return [
        str(p.relative_to(ROOT))
        for folder in ("prhts", "fmu", "orchestration", "docs", "bench", "tests")
        for p in (ROOT / folder).rglob("*")
        if p.is_file()
    ]


# what points outside: a relative path that climbs out of the repository (or to nothing in
# it), a capitalised Markdown file (NAME.md) the repository does not have, a capitalised
# document name (NAME-NAME, not the owner part of a repository's owner/name) that is no file
_UP_PATH = re.compile(r"(?<![\w.])(?:\.\./)+[\w.-]+")
_MARKDOWN = re.compile(r"\b[A-Z][A-Z0-9_-]*\.md\b")
_DOC_NAME = re.compile(r"\b[A-Z]{2,}(?:-[A-Z]{2,})+\b(?!/)")


def test_the_repository_cites_nothing_outside_itself():
    """Sources, docs and scripts name no material outside the repository (it stands alone)."""
    tracked = _tracked_files()
    names = {Path(t).name for t in tracked}
    stems = {Path(t).stem for t in tracked}
    hits = []
    for name in tracked:
        path = ROOT / name
        if name == "tests/test_docs.py":  # names what it looks for
            continue
        if path.suffix not in (".py", ".md", ".sh", ".toml", "") or not path.is_file():
            continue
        text = path.read_text(errors="replace")
        for ref in _UP_PATH.findall(text):  # outside, or to nothing the repository has
            target = (path.parent / ref).resolve()
            if not (target.is_relative_to(ROOT) and target.exists()):
                hits.append(f"{name}: {ref}")
        hits += [f"{name}: {ref}" for ref in _MARKDOWN.findall(text) if ref not in names]
        hits += [f"{name}: {ref}" for ref in _DOC_NAME.findall(text) if ref not in stems]
    assert not hits, hits
