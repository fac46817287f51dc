"""HIL over SocketCAN on a real vcan0 (issue 5): natively where vcan0 exists,
otherwise inside a VM — virtme-ng booting Debian's kernel (which has the vcan
module) over this machine's own filesystem.  If the VM cannot start, the test
fails with the reason; it is never skipped."""

from __future__ import annotations

import glob
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
SCRIPT = REPO / "tests" / "vm" / "vcan_hil.py"
MINUTES = "10"


def _native_vcan0() -> bool:
    return subprocess.run(["ip", "link", "show", "vcan0"], capture_output=True).returncode == 0


def _kernel() -> str:
    kernels = sorted(glob.glob("/boot/vmlinuz-*"))
    if not kernels:
        pytest.fail("no /boot/vmlinuz-* to boot: install Debian's linux-image-amd64 (make test does, as root)")
    return kernels[-1]


@pytest.mark.vm
def test_ten_minutes_over_socketcan_vcan0_lose_nothing_and_equal_sil(tmp_path):
    out = tmp_path / "vm"
    out.mkdir()
    if _native_vcan0():
        subprocess.run([sys.executable, str(SCRIPT), str(out), "--minutes", MINUTES], check=True, timeout=900)
        where = "native vcan0"
    else:
        vng = shutil.which("vng") or str(Path(sys.executable).parent / "vng")
        if not Path(vng).exists():
            pytest.fail("virtme-ng (vng) is not installed in the venv")
        env = dict(os.environ)
        env["PATH"] = f"{Path(sys.executable).parent}:{env.get('PATH', '')}"
        inner = f"{sys.executable} {SCRIPT} {out} --minutes {MINUTES}"
        cmd = [vng, "--disable-kvm", "--memory", "2G", "--cpus", "2", "--rwdir", str(out), "--run", _kernel(), "--", inner]
        proc = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=1500, cwd=REPO)
        where = "VM (virtme-ng, software emulation)"
        if not (out / "vcan_result.json").exists():
            pytest.fail(f"the VM did not produce a verdict (exit {proc.returncode}):\n"
                        f"stdout: {proc.stdout[-3000:]}\nstderr: {proc.stderr[-3000:]}")
    verdict = json.loads((out / "vcan_result.json").read_text())
    print(f"SocketCAN HIL in {where}: {json.dumps({k: verdict.get(k) for k in ('samples', 'lost', 'compared', 'mismatches', 'realtime_factor', 'wall_s')})}")
    assert "error" not in verdict, verdict.get("traceback", verdict.get("error"))
    assert verdict["lost"] == 0
    assert verdict["firmware"]["imu_missing"] == 0 and verdict["firmware"]["imu_duplicate"] == 0
    assert verdict["compared"] > 0 and verdict["mismatches"] == 0
    assert verdict["ok"]
