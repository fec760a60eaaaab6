"""The packages form layers, orchestration > fmu > prhts, with no import cycles inside a
package: the contracts of pyproject.toml's [tool.importlinter], as ./build.sh test checks
them (#25)."""

import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

# lint-imports' own entry point, run in a child: it puts its working folder (the source
# tree) first on sys.path, which this process must not get (it may test an installed wheel)
LINT = "import sys; from importlinter.cli import lint_imports_command; sys.exit(lint_imports_command())"


@pytest.mark.skipif(
    importlib.util.find_spec("importlinter") is None,
    reason="import-linter is not installed (the test extra has it)",
)
def test_import_contracts_are_kept():
    proc = subprocess.run(
        [sys.executable, "-c", LINT, "--no-cache", "--no-logo"],
        cwd=ROOT,
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "0 broken" in proc.stdout, proc.stdout
