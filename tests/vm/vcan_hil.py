"""Runs inside a VM (or on a machine with vcan): the 10-minute HIL run over
SocketCAN on vcan0, compared bit for bit with the SIL run, verdict as JSON.

    python tests/vm/vcan_hil.py OUTDIR [--minutes M]

Sets vcan0 up (modprobe vcan; ip link add ...; mtu 72 for CAN FD) when it
is not there.  Exit code 0 when the verdict is written, whatever it says;
the test on the host reads the verdict."""

from __future__ import annotations

import json
import subprocess
import sys
import time
import traceback
from dataclasses import replace
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "tests" / "python"))


def ensure_vcan0() -> str:
    if subprocess.run(["ip", "link", "show", "vcan0"], capture_output=True).returncode == 0:
        return "vcan0 present"
    steps = [["modprobe", "vcan"], ["ip", "link", "add", "dev", "vcan0", "type", "vcan"],
             ["ip", "link", "set", "vcan0", "mtu", "72"], ["ip", "link", "set", "up", "vcan0"]]
    for cmd in steps:
        r = subprocess.run(cmd, capture_output=True, text=True)
        if r.returncode != 0:
            raise RuntimeError(f"{' '.join(cmd)}: {r.stderr.strip()}")
    return "vcan0 created"


def main() -> int:
    out = Path(sys.argv[1])
    minutes = float(sys.argv[sys.argv.index("--minutes") + 1]) if "--minutes" in sys.argv else 10.0
    verdict: dict = {"ok": False}
    try:
        verdict["vcan"] = ensure_vcan0()
        import numpy as np

        from rins.link.hil import HilOptions, run_hil
        from rins.sim import scenario as sc
        from test_hil import sil_telemetry

        s = replace(sc.load(REPO / "scenarios" / "paper" / "scheme3.toml"), duration_s=60.0 * minutes)
        t0 = time.monotonic()
        r = run_hil(s, HilOptions(can="socketcan:vcan0", can_log=False, keep_telemetry=True))
        verdict.update(samples=s.n_steps, wall_s=r.wall_s, realtime_factor=r.realtime_factor, lost=r.lost,
                       firmware={k: v for k, v in r.firmware.items() if k != "stderr"}, host=r.host)
        sil = sil_telemetry(s, every=10)
        mismatches = 0
        compared = 0
        for m in r.stream.of_type("GLOBAL_POSITION_INT"):
            t = sil[m.time_boot_ms]
            compared += 1
            mismatches += (m.lat, m.lon, m.vx, m.vy) != (t["lat_e7"], t["lon_e7"], t["vx_cm_s"], t["vy_cm_s"])
        for m in r.stream.of_type("ATTITUDE"):
            t = sil[m.time_boot_ms]
            compared += 1
            mismatches += (np.float32(m.roll), np.float32(m.pitch), np.float32(m.yaw)) != (t["roll_rad"], t["pitch_rad"], t["yaw_rad"])
        verdict.update(compared=compared, mismatches=int(mismatches), seconds=time.monotonic() - t0)
        verdict["ok"] = r.lost == 0 and mismatches == 0 and compared > 0 and r.firmware["imu_received"] == s.n_steps
    except Exception as exc:  # the verdict carries the reason
        verdict["error"] = f"{type(exc).__name__}: {exc}"
        verdict["traceback"] = traceback.format_exc()
    (out / "vcan_result.json").write_text(json.dumps(verdict, indent=2, default=str) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
