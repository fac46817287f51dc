"""HIL over SocketCAN on a real vcan0 (issues 5 and 8): natively where vcan0
exists, otherwise inside a VM — virtme-ng booting Debian's kernel (which has
the vcan module) over this machine's own filesystem.  Two parts: host and
firmware both on vcan0, and the firmware on vcan0 with the host on UDP
behind the CAN proxy as a cannelloni-like bridge.  can-utils watch and
disturb the bus: candump's count of the run's frames must be the run's,
cangen's foreign frames must be counted by the firmware and the host, and
survived.  If the VM cannot start, the test fails with the reason; it is
never skipped.

Two things the guest would spend most of its time on under software
emulation are done here on the host, into the shared directory (the
guest's /tmp is its own): the SIL reference (seconds here), and the
compilation of the simulator's numba kernels, for a generic x86-64 CPU
(NUMBA_CPU_NAME=generic: the cache is keyed on the CPU, and the guest's
emulated one is not the host's; IEEE operations without fast-math give
the same bits on either), which the guest loads from that cache."""

from __future__ import annotations

import glob
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
SCRIPT = REPO / "tests" / "vm" / "vcan_hil.py"
MINUTES = "10"
FOREIGN = 500  # cangen frames per part
# what compiles every kernel the guest's simulation runs (the same scenario, briefly)
WARM_UP = ("import sys; sys.path.insert(0, sys.argv[1]); from sil_support import paper; "
           "from rins.sim.simulation import Simulation; [c for c in Simulation(paper(1.0), chunk_steps=50)]")


def _native_vcan0() -> bool:
    return subprocess.run(["ip", "link", "show", "vcan0"], capture_output=True).returncode == 0


def _kernel() -> str:
    kernels = sorted(glob.glob("/boot/vmlinuz-*"))
    if not kernels:
        pytest.fail("no /boot/vmlinuz-* to boot: install Debian's linux-image-amd64 (make test does, as root)")
    return kernels[-1]


def _cache_files(folder: Path) -> set[Path]:
    return set(folder.rglob("*.nbc"))


@pytest.mark.vm
def test_ten_minutes_over_socketcan_vcan0_lose_nothing_and_equal_sil(tmp_path, ten_minute_sil):
    out = tmp_path / "vm"
    out.mkdir()
    assert ten_minute_sil.scenario.duration_s == 60.0 * float(MINUTES)
    sil_file = out / "sil_telemetry.npy"
    np.save(sil_file, ten_minute_sil.rows, allow_pickle=False)
    args = [str(out), "--minutes", MINUTES, "--foreign", str(FOREIGN), "--sil", str(sil_file)]
    numba = {"NUMBA_CACHE_DIR": str(out / "numba-cache"), "NUMBA_CPU_NAME": "generic"}
    subprocess.run([sys.executable, "-c", WARM_UP, str(REPO / "tests" / "python")], env=dict(os.environ, **numba),
                   check=True, timeout=900)
    compiled = _cache_files(out / "numba-cache")
    if _native_vcan0():
        subprocess.run([sys.executable, str(SCRIPT), *args], check=True, timeout=1500, env=dict(os.environ, **numba))
        where = "native vcan0"
    else:
        vng = shutil.which("vng") or str(Path(sys.executable).parent / "vng")
        if not Path(vng).exists():
            pytest.fail("virtme-ng (vng) is not installed in the venv")
        env = dict(os.environ)
        env["PATH"] = f"{Path(sys.executable).parent}:{env.get('PATH', '')}"
        inner = " ".join(["env", *(f"{k}={v}" for k, v in numba.items()), sys.executable, str(SCRIPT), *args])
        cmd = [vng, "--disable-kvm", "--memory", "2G", "--cpus", "2", "--rwdir", str(out), "--run", _kernel(), "--",
               inner]
        proc = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=1500, cwd=REPO)
        where = "VM (virtme-ng, software emulation)"
        if not (out / "vcan_result.json").exists():
            pytest.fail(f"the VM did not produce a verdict (exit {proc.returncode}):\n"
                        f"stdout: {proc.stdout[-3000:]}\nstderr: {proc.stderr[-3000:]}")
    verdict = json.loads((out / "vcan_result.json").read_text())
    assert "error" not in verdict, verdict.get("traceback", verdict.get("error"))
    assert set(verdict["parts"]) == {"native", "bridge"}
    print(f"SocketCAN HIL in {where}: SIL {verdict['sil']}; numba kernels compiled on the host {len(compiled)}, "
          f"in the guest {len(_cache_files(out / 'numba-cache') - compiled)}; timeline {verdict['timeline']}")
    for name, part in verdict["parts"].items():
        fw, host, bus = part["firmware"], part["host"], part["bus"]
        keys = ("samples", "lost", "compared", "mismatches", "realtime_factor", "wall_s")
        print(f"SocketCAN HIL in {where}, {name}: {json.dumps({k: part.get(k) for k in keys})}; "
              f"candump {bus['candump']}; firmware unknown {fw['unknown_frames']}, "
              f"host unknown {host['unknown_frames']}, asked for acks {host['ack_requests']}")
        assert part["lost"] == 0
        assert fw["imu_missing"] == 0 and fw["imu_duplicate"] == 0 and fw["steps"] == part["samples"]
        assert part["compared"] > 0 and part["mismatches"] == 0
        # can-utils: candump saw every sample's two frames, and cangen's
        assert bus["cangen_exit"] == 0
        assert bus["candump"].get("dropped", 0) == 0, "candump's own socket queue overflowed (candump -d)"
        assert bus["candump"].get("100") == part["samples"] and bus["candump"].get("110") == part["samples"]
        assert bus["candump"].get("extended") == FOREIGN
        # the foreign frames are counted where they arrive, and survived
        assert fw["unknown_frames"] == FOREIGN and host["unknown_frames"] == FOREIGN
        assert part["ok"]
