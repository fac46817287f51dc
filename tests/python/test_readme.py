"""The README's first steps work when pasted: its block, run line by line by
bash as a user would paste it, in a copy-free stand-in of the checkout (the
scenarios and the venv linked in, the outputs in a temporary folder)."""

from __future__ import annotations

import json
import os
import re
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def first_steps() -> list[str]:
    text = (REPO / "README.md").read_text()
    block = re.search(r"<!-- first-steps -->\n(.*?)<!-- /first-steps -->", text, re.S)
    assert block, "README.md has no first-steps block"
    return [line[4:] for line in block.group(1).splitlines() if line.startswith("    ")]


@pytest.mark.slow
def test_the_readme_first_steps_run_as_pasted(tmp_path):
    lines = first_steps()
    assert lines[0].startswith("source .venv/bin/activate")
    for name in (".venv", "scenarios", "build"):
        (tmp_path / name).symlink_to(REPO / name)
    env = {k: v for k, v in os.environ.items() if k not in ("VIRTUAL_ENV", "PYTHONPATH")}
    env["PATH"] = "/usr/local/bin:/usr/bin:/bin"  # a fresh shell: rins is not on PATH before the first line
    script = "set -e\n" + "\n".join(lines) + "\n"
    proc = subprocess.run(["bash", "-c", script], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "Traceback" not in proc.stderr
    out = proc.stdout
    assert re.search(r"^rins \d+\.\d+", out, re.M)  # --version
    first = tmp_path / "out" / "first"
    png = (first / "errors.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    # the replay puts the firmware's own input through the SIL core: the firmware's figures come back
    # (to MAVLink's resolution, 1 cm and 0.001 arcmin; docs/outputs.md)
    replayed = json.loads((first / "replay" / "run.json").read_text())["summary"]
    hil_line = next(line for line in out.splitlines() if line.strip().startswith("navigation vs truth (MAVLink"))
    hil_dpn = float(re.search(r"\|dPn\| ([0-9.]+) m", hil_line).group(1))
    hil_heading = float(re.search(r"heading error max ([0-9.]+) arcmin", hil_line).group(1))
    assert hil_dpn > 1.0 and hil_heading > 0.01  # the errors of a real run, not zeros
    assert replayed["dPn_max_m"] == pytest.approx(hil_dpn, abs=0.02)
    assert replayed["heading_error_max_arcmin"] == pytest.approx(hil_heading, abs=0.002)
