"""Every command of the README's command blocks: its arguments parse and validate (running
them all would take an hour); the README's sweep runs, at reduced size; and no README sweep
collides with the main job's results (build.sh) unless it is the main job's sweep."""

import argparse
import importlib
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

from orchestration import sweep
from orchestration.cosim import write_prhts_ssp

ROOT = Path(__file__).resolve().parent.parent
README = (ROOT / "README.md").read_text()
BUILD_SH = (ROOT / "build.sh").read_text()


def commands(text: str) -> list[list[str]]:
    """The commands of ``text``'s plain ``` blocks (not ```python), continuation lines
    joined, comments dropped: the lines that start with something runnable."""
    out, fence, lines = [], None, []
    for line in text.replace("\\\n", " ").splitlines():
        if line.startswith("```"):
            if fence is None:
                fence, lines = line[3:].strip(), []
                continue
            if fence == "":
                out += [shlex.split(ln, comments=True) for ln in lines if _RUNNABLE.match(ln)]
            fence = None
        elif fence is not None:
            lines.append(line)
    return out


_RUNNABLE = re.compile(r"(prhts|\./build\.sh|\.venv/\S+)(\s|$)")


README_COMMANDS = commands(README)


def _main_job_sweeps() -> list[list[str]]:
    """The main job's sweeps (build.sh), as ``sweep`` arguments."""
    joined = BUILD_SH.replace("\\\n", " ")
    return [shlex.split(m) for m in re.findall(r"\.venv/bin/prhts sweep (.*)", joined)]


def _module_and_args(words: list[str]):
    """(module, its arguments) of a README command, or None: not a Python command line."""
    if words[0] == "prhts":
        return "orchestration.cli", words[1:]
    if words[0] == ".venv/bin/python" and words[1] == "-m":
        return words[2], words[3:]
    return None


class _Parsed(BaseException):  # (BaseException: no command's error handler takes it)
    def __init__(self, namespace):
        self.namespace = namespace


def parsed(module: str, args: list[str], monkeypatch) -> argparse.Namespace:
    """What the command's own parser makes of ``args`` (SystemExit 2 if it refuses them);
    the command stops there, before any work."""
    original = argparse.ArgumentParser.parse_args

    def parse_and_stop(self, args=None, namespace=None):
        raise _Parsed(original(self, args, namespace))

    with monkeypatch.context() as patch:  # (undoes only this patch, not the caller's chdir)
        patch.setattr(argparse.ArgumentParser, "parse_args", parse_and_stop)
        try:
            importlib.import_module(module).main(list(args))
        except _Parsed as done:
            return done.namespace
    raise AssertionError(f"{module} {args}: did not parse its arguments")


def _sweep_args(words: list[str]) -> list[str] | None:
    module, args = _module_and_args(words) or (None, None)
    if module == "orchestration.cli" and args[:1] == ["sweep"]:
        return args[1:]
    if module == "orchestration.sweep":
        return args
    return None


def test_the_readme_has_its_commands():
    firsts = {" ".join(w[:2]) for w in README_COMMANDS}
    assert {"./build.sh", "prhts sweep", "prhts run", "prhts ssp"} <= firsts, firsts
    assert any(_sweep_args(w) and "--continuation" in w for w in README_COMMANDS)


@pytest.mark.parametrize("words", README_COMMANDS, ids=lambda w: " ".join(w)[:60])
def test_every_readme_command_parses(words, monkeypatch):
    if words[0] == "./build.sh":
        assert (ROOT / "build.sh").is_file() and os.access(ROOT / "build.sh", os.X_OK)
        assert words[1:] in ([], ["test"])
        return
    target = _module_and_args(words)
    if target is None:  # .venv/bin/python SCRIPT, .venv/bin/fmpy ...
        script = next((w for w in words[1:] if w.endswith(".py")), None)
        assert script is None or (ROOT / script).is_file(), script
        return
    parsed(*target, monkeypatch)  # (a refusal: SystemExit 2, the test fails)


@pytest.fixture(scope="module")
def ssp(fmu_paths, tmp_path_factory):
    return write_prhts_ssp(
        tmp_path_factory.mktemp("ssp") / "PRHTS.ssp", fmu_paths["TorqueConverter"].parent
    )


def _config(args: list[str], ssp, monkeypatch, where: Path):
    """The sweep of ``args`` as ``prhts sweep`` checks it (its --ssp: the test's SSP),
    with its --out."""
    monkeypatch.chdir(where)
    ns = parsed("orchestration.sweep", args, monkeypatch)
    if ns.engine == "cosim" and ns.ssp is None:
        ns.ssp = str(ssp)
    sweep._check_options(ns)
    out = ns.out or Path("results") / f"{ns.param}_sweep_{ns.engine}.nc"
    return sweep._prepare(ns, out), out


def test_no_readme_sweep_claims_the_main_jobs_results(ssp, monkeypatch, tmp_path):
    """A README sweep at a main-job results file is the main job's sweep (it resumes it),
    else it would be refused as "a different sweep" right after ./build.sh."""
    main_job = {}
    for args in _main_job_sweeps():
        config, out = _config(args, ssp, monkeypatch, tmp_path)
        main_job[out] = config.manifest()
    assert len(main_job) == 2, main_job.keys()
    checked = 0
    for words in README_COMMANDS:
        args = _sweep_args(words)
        if args is None:
            continue
        config, out = _config(args, ssp, monkeypatch, tmp_path)  # validates, as main does
        if out in main_job:
            assert config.manifest() == main_job[out], f"{' '.join(words)}: not the main job's"
            checked += 1
    assert checked, "no README sweep resumes the main job's (the default prhts sweep does)"


def test_the_readme_sweep_runs_at_reduced_size(tmp_path):
    """The README's own sweep (121 points, continuation both) as written but smaller."""
    words = next(w for w in README_COMMANDS if _sweep_args(w) and "--continuation" in w)
    args = _sweep_args(words)
    smaller = {"--points": "3", "--transient": "100", "--record": "100", "--lle": "10"}
    for flag, value in smaller.items():
        if flag in args:
            args[args.index(flag) + 1] = value
        else:
            args += [flag, value]
    out = tmp_path / "readme.nc"
    if "--out" in args:
        args[args.index("--out") + 1] = str(out)
    else:
        args += ["--out", str(out)]
    figure = args[args.index("--figure") + 1]
    proc = subprocess.run(
        [sys.executable, "-m", "orchestration.sweep", *args, "--workers", "1"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert out.is_file() and (tmp_path / figure).is_file()


def test_a_setting_equal_to_the_default_is_no_difference(monkeypatch, tmp_path):
    """--set zeta=0.035 (zeta's default) is the same sweep as no --set; another value not."""
    base = ["--engine", "monolithic", "--points", "3", "--out", "s.nc"]
    manifests = [
        _config(base + extra, None, monkeypatch, tmp_path)[0].manifest()
        for extra in ([], ["--set", "zeta=0.035"], ["--set", "zeta=0.036"])
    ]
    assert manifests[0] == manifests[1]
    assert manifests[0]["base"] == {} and manifests[2]["base"] == {"zeta": 0.036}
