"""Off a terminal a sweep says how far it is at a steady pace (orchestration/cliutil.py
ProgressLog): a line at most every LOG_EVERY seconds with the points done, the failures and
the time left; the last line once, when every point is done."""

import pytest

from orchestration.cliutil import ProgressLog, duration_text


class Clock:
    def __init__(self):
        self.now = 100.0

    def __call__(self):
        return self.now


def test_a_line_every_interval_with_count_failures_and_time_left(capsys):
    clock = Clock()
    log = ProgressLog("Omega sweep (cosim)", total=10, found=2, every=30.0, clock=clock)
    log.tick()
    clock.now += 29.0
    log.tick()
    assert capsys.readouterr().err == ""  # not yet 30 s: silent
    clock.now += 1.0
    log.tick()  # 30 s, no point of this run finished: no estimate yet
    assert capsys.readouterr().err == "[30 s] Omega sweep (cosim): 2 of 10 points (20 %)\n"
    log.done()
    log.done(failed=True)  # within the same 30 s: no line
    assert capsys.readouterr().err == ""
    clock.now += 30.0  # 60 s for 2 points of this run: 6 left take 3 min
    log.tick()
    assert capsys.readouterr().err == (
        "[1 min 00 s] Omega sweep (cosim): 4 of 10 points (40 %), 1 failed; about 3 min 00 s left\n"
    )
    for _ in range(6):
        log.done()  # the last one says so at once, and only once
    log.tick()
    assert capsys.readouterr().err == (
        "[1 min 00 s] Omega sweep (cosim): 10 of 10 points (100 %), 1 failed\n"
    )


@pytest.mark.parametrize(
    ("seconds", "text"), [(0.4, "0 s"), (59.6, "1 min 00 s"), (3725, "1 h 02 min")]
)
def test_durations_read_as_a_person_says_them(seconds, text):
    assert duration_text(seconds) == text


def test_a_sweep_off_a_terminal_logs_its_progress(tmp_path, capsys, monkeypatch):
    """A sweep whose stderr is not a terminal (pytest's capture) logs progress lines; with
    the interval at 0, one per point, the last saying every point is done."""
    from orchestration.sweeps import runner
    from orchestration.sweeps.config import SweepConfig

    monkeypatch.setattr(runner, "LOG_EVERY", 0.0)
    config = SweepConfig(
        "Omega", 1.05, 1.13, 2, engine="monolithic", transient=20, record=40, lle_periods=10
    )
    runner.run_sweep(config, tmp_path / "s.nc", workers=1, progress=True)
    lines = [ln for ln in capsys.readouterr().err.splitlines() if "Omega sweep (monolithic)" in ln]
    assert lines[-1].endswith("Omega sweep (monolithic): 2 of 2 points (100 %)"), lines
    assert any(": 1 of 2 points (50 %); about " in ln for ln in lines), lines


def test_the_main_job_ends_with_a_summary_of_what_it_made(tmp_path):
    """./build.sh's last lines: each file of the main job with its size (or "missing"), and
    the label agreement (run here on a folder of stand-ins: the function, not the job)."""
    import re
    import subprocess
    from pathlib import Path

    script = (Path(__file__).resolve().parent.parent / "build.sh").read_text()
    function = re.search(r"^main_job_summary\(\) \{\n.*?^\}\n", script, re.M | re.S).group(0)
    (tmp_path / "build" / "fmu").mkdir(parents=True)
    (tmp_path / "build" / "fmu" / "PlanetaryGearTrain.fmu").write_bytes(b"x" * 5000)
    (tmp_path / "results").mkdir()
    (tmp_path / "results" / "label_agreement.txt").write_text("table\nlabels agree at 3 of 3\n")
    out = subprocess.run(
        ["bash", "-c", function + "main_job_summary"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        check=True,
    ).stdout.splitlines()
    assert out[1] == "made (./build.sh):"
    assert re.fullmatch(r"  build/fmu/PlanetaryGearTrain\.fmu +8\.0K", out[2]), out
    assert any(re.fullmatch(r"  results/Omega_sweep_cosim\.nc +missing", ln) for ln in out), out
    assert any(re.fullmatch(r"  build/fmu-native/\*\.fmu +missing", ln) for ln in out), out
    assert out[-1] == "  labels agree at 3 of 3"
