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
        for name, _default, unit, description, reason in cls.describe():
            assert f"| `{name}` |" in text, name
            assert unit and description and reason, name
