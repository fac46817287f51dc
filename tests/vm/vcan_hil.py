"""Runs inside a VM (or on a machine with vcan): HIL over SocketCAN on vcan0,
compared bit for bit with the SIL run, verdicts as JSON.

    python tests/vm/vcan_hil.py OUTDIR [--minutes M] [--parts native,bridge] [--foreign N] [--sil FILE]

--sil FILE: the SIL reference (sil_support.sil_telemetry_rows of scheme 3
for M minutes, np.save'd) computed before; without it the SIL run is made
here (under software emulation that is minutes the host does in seconds:
the VM test computes it on the host and passes it through the shared
directory, the guest's /tmp being its own).

Parts:
  native  host and firmware both on vcan0 (python-can socketcan Bus, rins-fw
          --can socketcan:vcan0)
  bridge  the firmware on vcan0, the host on UDP, the CAN proxy
          (rins.link.can_proxy, cannelloni's batching with -t 2000 us) a
          bridge between them, as a cannelloni would be
During each part can-utils watch and disturb the bus: candump logs vcan0
(its count of IMU_SAMPLE and TT_ENCODER frames must be the run's), cangen
puts N frames of foreign traffic (random extended identifiers) on it, which
the firmware and the host must count and survive.

Sets vcan0 up (modprobe vcan; ip link add ...; mtu 72 for CAN FD) when it is
not there.  Exit code 0 when the verdict is written, whatever it says; the
test on the host reads vcan_result.json.
"""

from __future__ import annotations

import json
import re
import signal
import subprocess
import sys
import time
import traceback
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "tests" / "python"))
FW = REPO / "build" / "rins-fw"
CANDUMP_ID = re.compile(r"^\(\S+\) vcan0 ([0-9A-F]+)#")
CANDUMP_DROPS = re.compile(r"^DROPCOUNT: dropped (\d+) CAN frame")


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


class BusWatch:
    """candump -L on vcan0 for the whole part; cangen's foreign frames at the start."""

    def __init__(self, log: Path, foreign: int):
        self.log = log
        self.foreign = foreign
        # -r 8 MiB: an observer under software emulation, writing through 9p,
        # falls behind; vcan drops what does not fit a socket's queue, so
        # candump gets a queue the whole burst fits in, and -d says whether
        # it dropped any all the same
        self.candump = subprocess.Popen(["candump", "-L", "-d", "-r", str(8 << 20), "vcan0"], stdout=open(log, "w"),
                                        stderr=subprocess.PIPE)
        time.sleep(0.3)
        self.cangen = None

    def disturb(self) -> None:
        # -e extended (29-bit) identifiers, random; -g 2 ms apart; -n frames
        self.cangen = subprocess.Popen(["cangen", "vcan0", "-e", "-g", "2", "-n", str(self.foreign)],
                                       stderr=subprocess.PIPE)

    def finish(self) -> dict:
        if self.cangen is not None:
            self.cangen.wait(timeout=600)
        time.sleep(0.3)
        self.candump.send_signal(signal.SIGINT)
        self.candump.wait(timeout=10)
        counts: dict[str, int] = {}
        with open(self.log) as f:
            for line in f:
                m = CANDUMP_ID.match(line)
                drops = CANDUMP_DROPS.match(line)
                if drops:
                    counts["dropped"] = counts.get("dropped", 0) + int(drops.group(1))
                elif m:
                    ident = m.group(1)
                    key = "extended" if len(ident) == 8 else ident
                    counts[key] = counts.get(key, 0) + 1
        return {"cangen_frames": self.foreign, "cangen_exit": self.cangen.returncode if self.cangen else None,
                "candump": counts}


def compare(r, sil) -> tuple[int, int]:
    import numpy as np

    mismatches = compared = 0
    for m in r.stream.of_type("GLOBAL_POSITION_INT"):
        t = sil[m.time_boot_ms]
        compared += 1
        mismatches += (m.lat, m.lon, m.vx, m.vy) != (t["lat_e7"], t["lon_e7"], t["vx_cm_s"], t["vy_cm_s"])
    for m in r.stream.of_type("ATTITUDE"):
        t = sil[m.time_boot_ms]
        compared += 1
        mismatches += (np.float32(m.roll), np.float32(m.pitch), np.float32(m.yaw)) != (t["roll_rad"], t["pitch_rad"],
                                                                                       t["yaw_rad"])
    return compared, int(mismatches)


def part_native(s, sil, out: Path, foreign: int) -> dict:
    from rins.link.hil import HilOptions, run_hil

    watch = BusWatch(Path("/tmp/candump-native.log"), foreign)
    progress_calls = [0]

    def progress(n):
        progress_calls[0] += 1
        if progress_calls[0] == 2:
            watch.disturb()  # foreign traffic while the run goes

    r = run_hil(s, HilOptions(can="socketcan:vcan0", can_log=False, keep_telemetry=True, progress=progress))
    bus = watch.finish()
    compared, mismatches = compare(r, sil)
    return dict(samples=s.n_steps, wall_s=r.wall_s, realtime_factor=r.realtime_factor, lost=r.lost,
                firmware={k: v for k, v in r.firmware.items() if k != "stderr"}, host=r.host, bus=bus,
                compared=compared, mismatches=mismatches)


def part_bridge(s, sil, out: Path, foreign: int) -> dict:
    from rins.link.hil import AttachedDevice, HilOptions, run_hil
    from rins.link.hil.bus import free_udp_port
    from rins.link.hil.run import HilRun

    window = 32  # the firmware reads vcan0, whose socket queues are short
    conf = Path("/tmp/rins-fw-bridge.conf")
    conf.write_text(HilRun.config_text_for(s, window=window))
    host_port, listen_port, mavlink_port = free_udp_port(), free_udp_port(), free_udp_port()
    watch = BusWatch(Path("/tmp/candump-bridge.log"), foreign)
    fw_log = open("/tmp/rins-fw-bridge.stderr", "w+")  # a file: a pipe nobody reads during the run would fill
    fw = subprocess.Popen([str(FW), "--config", str(conf), "--can", "socketcan:vcan0",
                           "--mavlink", f"udp:127.0.0.1:{mavlink_port}"], stderr=fw_log, text=True)
    proxy = subprocess.Popen([sys.executable, "-m", "rins.link.can_proxy", "--mode", "cannelloni",
                              "--timeout-us", "2000", "--host", f"127.0.0.1:{host_port}",
                              "--listen", f"127.0.0.1:{listen_port}",
                              "--device", "socketcan:vcan0"], stderr=subprocess.PIPE, text=True)
    # under software emulation the proxy takes many seconds to start: its first
    # line says it listens (the firmware repeats its hello meanwhile)
    ready = proxy.stderr.readline()
    if "can_proxy:" not in ready:
        fw.terminate()
        raise RuntimeError(f"the CAN proxy did not start: {ready}{proxy.stderr.read()[-2000:]}")
    progress_calls = [0]

    def progress(n):
        progress_calls[0] += 1
        if progress_calls[0] == 2:
            watch.disturb()

    try:
        r = run_hil(s, HilOptions(device=AttachedDevice(f"udp:127.0.0.1:{listen_port}:{host_port}"), window=window,
                                  mavlink=f"udpin:127.0.0.1:{mavlink_port}", can_log=False, keep_telemetry=True,
                                  progress=progress, hello_timeout_s=60.0))
    except Exception as exc:
        failure = exc
    else:
        failure = None
    finally:
        bus = watch.finish()
        fw.send_signal(signal.SIGTERM)
        fw.wait(timeout=30)
        fw_log.seek(0)
        fw_err = fw_log.read()
        proxy.send_signal(signal.SIGTERM)
        proxy_err = proxy.communicate(timeout=30)[1]
    if failure is not None:  # with what the firmware and the proxy said
        raise RuntimeError(f"{failure}\nfirmware: {fw_err[-1500:]}\nproxy: {proxy_err[-1500:]}") from failure
    compared, mismatches = compare(r, sil)
    return dict(samples=s.n_steps, wall_s=r.wall_s, realtime_factor=r.realtime_factor, lost=r.lost,
                firmware={k: v for k, v in r.firmware.items() if k != "stderr"}, host=r.host, bus=bus,
                compared=compared, mismatches=mismatches, firmware_stderr=fw_err[-2000:], proxy=proxy_err[-2000:])


def main() -> int:
    out = Path(sys.argv[1])
    minutes = float(sys.argv[sys.argv.index("--minutes") + 1]) if "--minutes" in sys.argv else 10.0
    parts = sys.argv[sys.argv.index("--parts") + 1].split(",") if "--parts" in sys.argv else ["native", "bridge"]
    foreign = int(sys.argv[sys.argv.index("--foreign") + 1]) if "--foreign" in sys.argv else 500
    sil_file = Path(sys.argv[sys.argv.index("--sil") + 1]) if "--sil" in sys.argv else None
    # where the time goes (seconds since the script started; the machine's uptime then)
    start = time.monotonic()
    timeline: dict = {"uptime_at_start_s": float(Path("/proc/uptime").read_text().split()[0])}
    verdict: dict = {"ok": False, "parts": {}, "timeline": timeline}
    try:
        verdict["vcan"] = ensure_vcan0()
        import numpy as np
        from sil_support import by_time_boot_ms, paper, sil_telemetry_rows

        timeline["imported_s"] = time.monotonic() - start
        s = paper(60.0 * minutes)
        if sil_file is not None:
            rows = np.load(sil_file, allow_pickle=False)
            verdict["sil"] = f"computed before, read from {sil_file.name}"
        else:
            rows = sil_telemetry_rows(s)
            verdict["sil"] = "computed here"
        sil = by_time_boot_ms(rows)
        timeline["sil_ready_s"] = time.monotonic() - start
        for name in parts:
            t0 = time.monotonic()
            v = {"native": part_native, "bridge": part_bridge}[name](s, sil, out, foreign)
            v["seconds"] = time.monotonic() - t0
            v["ok"] = (v["lost"] == 0 and v["mismatches"] == 0 and v["compared"] > 0
                       and v["firmware"]["imu_received"] == s.n_steps)
            verdict["parts"][name] = v
            timeline[f"{name}_done_s"] = time.monotonic() - start
            (out / "vcan_result.json").write_text(json.dumps(verdict, indent=2, default=str) + "\n")
        # the first part's figures at the top, as before
        first = verdict["parts"][parts[0]]
        verdict.update({k: first[k] for k in ("samples", "wall_s", "realtime_factor", "lost", "firmware", "host",
                                              "compared", "mismatches")})
        verdict["ok"] = all(v["ok"] for v in verdict["parts"].values())
    except Exception as exc:  # the verdict carries the reason
        verdict["error"] = f"{type(exc).__name__}: {exc}"
        verdict["traceback"] = traceback.format_exc()
    (out / "vcan_result.json").write_text(json.dumps(verdict, indent=2, default=str) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
