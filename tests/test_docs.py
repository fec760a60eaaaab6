"""docs/model.md states every parameter with the value the code uses."""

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


def test_the_repository_cites_nothing_outside_itself():
    """Sources, docs and scripts name no material outside the repository (it stands alone)."""
    outside = ("PHYSICS-NOTES", "MISSION.md", "../shared")
    tracked = subprocess.run(
        ["git", "ls-files"], cwd=ROOT, capture_output=True, text=True
    ).stdout.split()
    if not tracked:  # not a git checkout: every text file under the source folders
        tracked = [
            str(p.relative_to(ROOT))
            for folder in ("prhts", "fmu", "orchestration", "docs", "bench", "tests")
            for p in (ROOT / folder).rglob("*")
            if p.is_file()
        ]
    hits = []
    for name in tracked:
        path = ROOT / name
        if name == "tests/test_docs.py" or path.suffix not in (".py", ".md", ".sh", ".toml", ""):
            continue
        if not path.is_file():
            continue
        text = path.read_text(errors="replace")
        hits += [f"{name}: {word}" for word in outside if word in text]
    assert not hits, hits
