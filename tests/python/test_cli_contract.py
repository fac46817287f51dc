"""The command line's contract (host/cli/errors.py and guard.py): bad input
of every command gets the documented exit code and exactly one line on stderr,
`rins <command>: ...`, no traceback, and nothing written; Ctrl-C is one line
and 130; a closed stdout is quiet.  Every case runs `python -m rins` as a
user would, in a fresh folder (so a default output folder would show)."""

from __future__ import annotations

import json
import os
import re
import signal
import socket
import subprocess
import sys
import time
from importlib.metadata import version
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
PAPER = REPO / "scenarios" / "paper"
S3 = str(PAPER / "scheme3.toml")
PLAN6 = str(REPO / "scenarios" / "calibration" / "6-position.toml")
PLAN19 = str(REPO / "scenarios" / "calibration" / "19-position.toml")
RINS = [sys.executable, "-m", "rins"]
USAGE, ENVIRONMENT, INTERRUPTED, BROKEN_PIPE = 2, 3, 130, 141
UNWRITABLE = "/proc/rins-contract-test/out"  # procfs: no new folders there, not even for root
MAVLINK = ["--mavlink", "udpin:127.0.0.1:0"]


def _kernel_has_socketcan() -> bool:
    try:
        socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW).close()
        return True
    except (AttributeError, OSError):
        return False


# On this machine's kernel (no SocketCAN) the vcan0 case says so; where the
# kernel has SocketCAN, an interface that does not exist is the same kind of
# environment problem.
CAN_CASE = (("socketcan:vcan0", "no SocketCAN") if not _kernel_has_socketcan()
            else ("socketcan:rinsnone0", "no network interface"))

def _motion(csv_name: str, kind: str = "motion") -> bytes:
    return (f'base = "{S3}"\nduration = "60 s"\n[trajectory]\nkind = "{kind}"\n'
            f'motion_file = "{csv_name}"\n').encode()


MOTION_HEADER = b"duration_s,yaw_rate_degps,pitch_rate_degps,roll_rate_degps,accel_mps2\n"
LOG_HEADER = b"time_s,gyro_1_degps,gyro_2_degps,gyro_3_degps,accel_1_g,accel_2_g,accel_3_g\n"

# Files the cases refer to as {name}: made in the case's folder as name.toml,
# or under the name given with the bytes.
FILES = {
    "latin1": 'name = "Schema caf\xe9"\n'.encode("latin-1"),
    "unknown_key": f'base = "{PAPER / "common.toml"}"\n[gyro]\nbias_drift = "0.01 deg/h"\n'.encode(),
    "bad_unit": f'base = "{PAPER / "common.toml"}"\n[gyro]\nbias = "2 mGal"\n'.encode(),
    "not_toml": b'duration = "1 h\n',
    "a_file": ("a_file", b"not a folder\n"),
    "bad_plan": b'name = "p"\n[table]\nmove_speed = "10 deg/s"\n',
    "sweep_unknown": f'base = "{S3}"\nbogus = 1\n'.encode(),
    "sweep_no_base": b'name = "no base"\n',
    "sweep_range_in_grid": f'base = "{S3}"\n[angles]\nalpha1 = {{ min = "10 deg", max = "20 deg" }}\n'.encode(),
    "sweep_lhs_no_points": f'base = "{S3}"\n[design]\nkind = "lhs"\n'.encode(),
    "sweep_rate": f'base = "{S3}"\n[rotation.fast]\nscheme = "continuous"\nrate = "100 deg/s"\n'.encode(),
    "sweep_error_key": f'base = "{S3}"\n[errors.tilted]\ngyro.alpha = "1 deg"\n'.encode(),
    "sweep_angle_unit": f'base = "{S3}"\n[angles]\nbeta2 = ["15 deg", "0.1 deg/h"]\n'.encode(),
    # motion-definition trajectories
    "motion_missing": _motion("nowhere.csv"),
    "motion_step": _motion("step.csv"),
    "step_csv": ("step.csv", MOTION_HEADER + b"60.005,0,0,0,0\n"),
    "motion_ok": _motion("ok.csv"),
    "ok_csv": ("ok.csv", MOTION_HEADER + b"60,1,0,0,0\n"),
    "motion_ship": _motion("ok.csv", kind="ship"),
    # tables for plot
    "errors_csv": ("errs.csv", b"time_s,dPe_m,dPn_m\n1,0.5,0.25\n2,1.0,0.5\n"),
    "nav_csv": ("navigation.csv", b"time_s,lat_deg,lon_deg\n1,30,110\n"),
    "garbage_csv": ("garbage.csv", b"time_s,dPe_m\n1\n2,3,4\n"),
    # logs for replay
    "log_ok": ("ok-log.csv", LOG_HEADER + b"0.01,0,0,0,0,0,1\n"),
    "log_no_gyro": ("no-gyro.csv", b"time_s,accel_1_g,accel_2_g,accel_3_g\n0.01,0,0,1\n"),
    "log_mixed": ("mixed.csv", b"time_s,gyro_1_degps,gyro_2_radps,gyro_3_degps,accel_1_g,accel_2_g,accel_3_g\n"
                  b"0.01,0,0,0,0,0,1\n"),
    "log_text": ("text.csv", LOG_HEADER + b"0.01,0,zero,0,0,0,1\n"),
    "log_gap": ("gap.csv", LOG_HEADER + b"0.01,0,0,0,0,0,1\n0.02,0,0,0,0,0,1\n0.05,0,0,0,0,0,1\n"),
    "log_truncated": ("truncated.csv", LOG_HEADER + b"0.01,0,0,0,0,0,1\n0.02,0,0"),
    "log_two_rows": ("two-rows.csv", LOG_HEADER + b"0.01,0,0,0,0,0,1\n0.02,0,0,0,0,0,1\n"),
    "empty_log": ("empty.log", b""),
}

# (id, argv, exit code, command as it opens the line, a fragment the line must hold)
CASES = [
    # analyze
    ("table1-bias-apples", ["analyze", "table1", "--bias", "5 apples"], USAGE, "analyze table1",
     "neither an acceleration"),
    ("table1-format", ["analyze", "table1", "--format", "xml"], USAGE, "analyze table1", "--format"),
    ("angles-two-alphas", ["analyze", "angles", "--alpha", "15", "30", "--beta", "60", "75", "60"], USAGE,
     "analyze angles", "expected 3 arguments"),
    ("angles-nan", ["analyze", "angles", "--alpha", "nan", "30", "45", "--beta", "60", "75", "60"], USAGE,
     "analyze angles", "'nan': allowed: an elevation in [-90, 90] deg"),
    ("angles-singular", ["analyze", "angles", "--alpha", "0", "0", "0", "--beta", "0", "0", "0"], USAGE,
     "analyze angles", "singular"),
    ("angles-elevation-range", ["analyze", "angles", "--alpha", "100", "30", "45", "--beta", "60", "75", "60"], USAGE,
     "analyze angles", "--alpha: '100': allowed: an elevation in [-90, 90] deg"),
    ("oa-model", ["analyze", "oa", "--model", "exact"], USAGE, "analyze oa", "invalid choice"),
    ("optimise-cond-max", ["analyze", "optimise", "--cond-max", "-1"], USAGE, "analyze optimise", "[1, 1e6]"),
    ("optimise-top-zero", ["analyze", "optimise", "--top", "0"], USAGE, "analyze optimise", "--top"),
    ("alignment-missing", ["analyze", "alignment", "{dir}/nowhere.toml"], USAGE, "analyze alignment",
     "no such scenario file"),
    ("alignment-bad-unit", ["analyze", "alignment", "{bad_unit}"], USAGE, "analyze alignment", "mGal"),
    ("analyze-what", ["analyze", "tables"], USAGE, "analyze", "invalid choice"),
    # scenario check
    ("check-missing", ["scenario", "check", "{dir}/nowhere.toml"], USAGE, "scenario check", "no such scenario file"),
    ("check-folder", ["scenario", "check", "{dir}"], USAGE, "scenario check", "is a folder"),
    ("check-latin1", ["scenario", "check", "{latin1}"], USAGE, "scenario check", "not UTF-8"),
    ("check-unknown-key", ["scenario", "check", "{unknown_key}"], USAGE, "scenario check",
     "gyro.bias_drift: unknown key"),
    ("check-bad-unit", ["scenario", "check", "{bad_unit}"], USAGE, "scenario check", "mGal is a unit of acceleration"),
    ("check-syntax", ["scenario", "check", "{not_toml}"], USAGE, "scenario check", "not valid TOML"),
    # sil
    ("sil-missing", ["sil", "{dir}/nowhere.toml", "--out", "{out}"], USAGE, "sil", "no such scenario file"),
    ("sil-folder", ["sil", str(PAPER), "--out", "{out}"], USAGE, "sil", "is a folder"),
    ("sil-negative", ["sil", S3, "--duration", "-1 h", "--out", "{out}"], USAGE, "sil", "allowed: (0, 30] d"),
    ("sil-zero", ["sil", S3, "--duration", "0 s", "--out", "{out}"], USAGE, "sil", "allowed: (0, 30] d"),
    ("sil-huge", ["sil", S3, "--duration", "31 d", "--out", "{out}"], USAGE, "sil", "allowed: (0, 30] d"),
    ("sil-unparsable", ["sil", S3, "--duration", "two hours", "--out", "{out}"], USAGE, "sil", "'<number> <unit>'"),
    ("sil-bad-unit", ["sil", S3, "--duration", "2 mGal"], USAGE, "sil", "not time"),
    ("sil-below-one-step", ["sil", S3, "--duration", "1 ms", "--out", "{out}"], USAGE, "sil",
     "shorter than one IMU step"),
    ("sil-out-is-file", ["sil", S3, "--duration", "1 min", "--out", "{a_file}"], USAGE, "sil",
     "is a file, not a folder"),
    ("sil-out-under-file", ["sil", S3, "--duration", "1 min", "--out", "{a_file}/sub"], USAGE, "sil",
     "is a file, not a folder"),
    ("sil-out-unwritable", ["sil", S3, "--duration", "1 min", "--out", UNWRITABLE], USAGE, "sil", "cannot create"),
    ("sil-json-is-folder", ["sil", S3, "--duration", "1 min", "--json", "{dir}"], USAGE, "sil",
     "is a folder, not a file"),
    ("sil-unknown-option", ["sil", S3, "--durations", "1 min"], USAGE, "sil", "unrecognized arguments"),
    # experiment
    ("experiment-negative", ["experiment", "--duration", "-1 h", "--out", "{out}"], USAGE, "experiment",
     "--duration: '-1 h' is out of range; allowed: (0, 30] d"),
    ("experiment-below-one-step", ["experiment", "--duration", "5 ms", "--out", "{out}"], USAGE, "experiment",
     "shorter than one IMU step"),
    ("experiment-runs-zero", ["experiment", "--runs", "0", "--out", "{out}"], USAGE, "experiment", "--runs"),
    ("experiment-workers", ["experiment", "--workers", "-2", "--out", "{out}"], USAGE, "experiment", "--workers"),
    ("experiment-out-is-file", ["experiment", "--duration", "1 min", "--out", "{a_file}"], USAGE, "experiment",
     "is a file, not a folder"),
    # sweep
    ("sweep-missing", ["sweep", "{dir}/nowhere.toml"], USAGE, "sweep", "no such design file"),
    ("sweep-unknown-key", ["sweep", "{sweep_unknown}"], USAGE, "sweep", "bogus: unknown key; allowed at top level"),
    ("sweep-no-base", ["sweep", "{sweep_no_base}"], USAGE, "sweep", "base: required"),
    ("sweep-range-in-grid", ["sweep", "{sweep_range_in_grid}"], USAGE, "sweep", "angles.alpha1: a range is for kind"),
    ("sweep-lhs-no-points", ["sweep", "{sweep_lhs_no_points}"], USAGE, "sweep", "design.points: required"),
    ("sweep-rate", ["sweep", "{sweep_rate}"], USAGE, "sweep",
     "rotation.fast.rate: '100 deg/s' is out of range; allowed: [-60, 60] deg/s"),
    ("sweep-error-key", ["sweep", "{sweep_error_key}"], USAGE, "sweep", "errors.tilted.gyro.alpha: unknown key"),
    ("sweep-angle-unit", ["sweep", "{sweep_angle_unit}"], USAGE, "sweep",
     "angles.beta2[1]: '0.1 deg/h': deg/h is a unit of rate"),
    ("sweep-duration-negative", ["sweep", str(REPO / "scenarios" / "sweeps" / "paper-grid.toml"), "--duration", "-1 h"],
     USAGE, "sweep", "--duration: '-1 h' is out of range"),
    ("sweep-scheduler", ["sweep", str(REPO / "scenarios" / "sweeps" / "paper-grid.toml"), "--scheduler", "http:/x"],
     USAGE, "sweep", "--scheduler: 'http:/x' is not a scheduler address"),
    ("sweep-scheduler-and-workers", ["sweep", str(REPO / "scenarios" / "sweeps" / "paper-grid.toml"), "--scheduler",
                                     "tcp://127.0.0.1:9", "--workers", "2"], USAGE, "sweep", "leave out one of them"),
    ("sweep-workers", ["sweep", str(REPO / "scenarios" / "sweeps" / "paper-grid.toml"), "--workers", "0"], USAGE,
     "sweep", "--workers"),
    # hil
    ("hil-speed-nan", ["hil", S3, "--speed", "nan", "--out", "{out}", *MAVLINK], USAGE, "hil", "--speed"),
    ("hil-speed-negative", ["hil", S3, "--speed", "-1", "--out", "{out}", *MAVLINK], USAGE, "hil", "--speed"),
    ("hil-window-zero", ["hil", S3, "--window", "0", "--out", "{out}", *MAVLINK], USAGE, "hil", "--window"),
    ("hil-inject-kind", ["hil", S3, "--inject", "explode@5", "--out", "{out}", *MAVLINK], USAGE, "hil",
     "unknown fault"),
    ("hil-inject-beyond", ["hil", S3, "--duration", "10 s", "--inject", "drop-imu:5@999", "--out", "{out}", *MAVLINK],
     USAGE, "hil", "beyond the run's 1000 samples"),
    ("hil-inject-late-nan",
     ["hil", S3, "--duration", "10 s", "--inject", "late-imu:nan@10", "--out", "{out}", *MAVLINK],
     USAGE, "hil", "[0, 60] s"),
    ("hil-can-bogus", ["hil", S3, "--can", "bogus", "--out", "{out}", *MAVLINK], USAGE, "hil",
     "'udp' or 'socketcan:IFNAME'"),
    ("hil-can-socketcan", ["hil", S3, "--duration", "1 s", "--can", CAN_CASE[0], "--out", "{out}", *MAVLINK],
     ENVIRONMENT, "hil", CAN_CASE[1]),
    ("hil-mavlink", ["hil", S3, "--mavlink", "tcp:somewhere", "--out", "{out}"], USAGE, "hil", "udpin:HOST:PORT"),
    ("hil-duration", ["hil", S3, "--duration", "-5 min", "--out", "{out}", *MAVLINK], USAGE, "hil",
     "allowed: (0, 30] d"),
    # calibrate
    ("calibrate-missing-plan", ["calibrate", "{dir}/nowhere.toml", "--out", "{out}/c.toml"], USAGE, "calibrate",
     "no such calibration plan file"),
    ("calibrate-bad-plan-key", ["calibrate", "{bad_plan}", "--out", "{out}/c.toml"], USAGE, "calibrate",
     "table.move_speed: unknown key"),
    ("calibrate-no-out", ["calibrate", PLAN6], USAGE, "calibrate", "--out calib.toml"),
    ("calibrate-out-is-folder", ["calibrate", PLAN6, "--out", "{dir}"], USAGE, "calibrate", "NAME.toml"),
    ("calibrate-out-folder-toml", ["calibrate", PLAN6, "--out", "{out}/c.toml", "--scenario-out", "{a_file}/f.toml"],
     USAGE, "calibrate", "is a file, not a folder"),
    ("calibrate-out-not-toml", ["calibrate", PLAN6, "--out", "{out}/cal.txt"], USAGE, "calibrate", "cal.toml"),
    ("calibrate-two-plans", ["calibrate", PLAN6, PLAN19, "--out", "{out}/c.toml"], USAGE, "calibrate", "takes one"),
    ("calibrate-scheme", ["calibrate", "--compare", PLAN6, "--schemes", "scheme9"], USAGE, "calibrate",
     "'scheme9' is not an installation"),
    ("calibrate-both-modes", ["calibrate", "--compare", "--end-to-end", PLAN6], USAGE, "calibrate", "not allowed with"),
    ("calibrate-duration", ["calibrate", "--end-to-end", PLAN6, "--duration", "-1 h"], USAGE, "calibrate",
     "allowed: (0, 30] d"),
    ("calibrate-seed", ["calibrate", PLAN6, "--out", "{out}/c.toml", "--seed", "x"], USAGE, "calibrate", "--seed"),
    # analyze, more
    ("oa-bias-apples", ["analyze", "oa", "--bias", "3 apples"], USAGE, "analyze oa", "neither an acceleration"),
    ("optimise-objective", ["analyze", "optimise", "--objective", "speed"], USAGE, "analyze optimise",
     "invalid choice"),
    # motion-definition scenarios
    ("check-motion-missing", ["scenario", "check", "{motion_missing}"], USAGE, "scenario check", "no such motion file"),
    ("check-motion-step", ["scenario", "check", "{motion_step}"], USAGE, "scenario check",
     "step.csv: line 2: duration_s 60.005: must be a positive whole number of IMU steps"),
    ("check-motion-kind", ["scenario", "check", "{motion_ship}"], USAGE, "scenario check",
     "trajectory.motion_file: applies to kind = 'motion' only"),
    ("sil-motion-past-end", ["sil", "{motion_ok}", "--duration", "2 h", "--out", "{out}"], USAGE, "sil",
     "runs past the motion file's 60 s"),
    ("sil-format", ["sil", S3, "--format", "xml", "--out", "{out}"], USAGE, "sil", "invalid choice"),
    ("sil-duration-under-coarse-alignment", ["sil", str(REPO / "scenarios" / "alignment" / "paper-rotating.toml"),
                                            "--duration", "1 min", "--out", "{out}"], USAGE, "sil",
     "60 s is shorter than the coarse alignment (2 min)"),
    # plot
    ("plot-missing", ["plot", "{dir}/nowhere"], USAGE, "plot", "no such run folder"),
    ("plot-not-a-run", ["plot", "{dir}"], USAGE, "plot", "not a run folder"),
    ("plot-not-errors", ["plot", "{nav_csv}"], USAGE, "plot", "not an error table: no column dPe_m, dPn_m"),
    ("plot-garbage", ["plot", "{garbage_csv}"], USAGE, "plot", "not a readable CSV table"),
    ("plot-format", ["plot", "{errors_csv}", "--out", "{dir}/e.txt"], USAGE, "plot", "unknown figure format '.txt'"),
    ("plot-out-under-file", ["plot", "{errors_csv}", "--out", "{a_file}/e.png"], USAGE, "plot",
     "is a file, not a folder"),
    ("plot-out-is-folder", ["plot", "{errors_csv}", "--out", "{dir}"], USAGE, "plot", "unknown figure format"),
    ("plot-nothing", ["plot"], USAGE, "plot", "required: RUN_DIR"),
    # replay
    ("replay-no-scenario", ["replay", "{log_ok}"], USAGE, "replay", "required: --scenario"),
    ("replay-missing", ["replay", "{dir}/nowhere.csv", "--scenario", S3], USAGE, "replay", "no such log"),
    ("replay-folder", ["replay", "{dir}", "--scenario", S3], USAGE, "replay", "is a folder, not a log"),
    ("replay-type", ["replay", "{a_file}", "--scenario", S3], USAGE, "replay", "unknown log type"),
    ("replay-no-gyro", ["replay", "{log_no_gyro}", "--scenario", S3], USAGE, "replay", "no column gyro_1_<unit>"),
    ("replay-mixed-units", ["replay", "{log_mixed}", "--scenario", S3], USAGE, "replay",
     "gyro columns in different units"),
    ("replay-not-a-number", ["replay", "{log_text}", "--scenario", S3], USAGE, "replay",
     "column 'gyro_2_degps': 'zero' on data row 1 is not a number"),
    ("replay-gap", ["replay", "{log_gap}", "--scenario", S3], USAGE, "replay", "data row 3: time_s jumps by 0.03 s"),
    ("replay-truth-log", ["replay", "{log_ok}", "--scenario", S3, "--truth", "log"], USAGE, "replay",
     "has no truth columns"),
    # replay --firmware: the log through rins-fw (a log that fails when opened stops it before the firmware
    # starts; the time gap and the log past the truth stop a running firmware: nothing written either way)
    ("replay-can-without-firmware", ["replay", "{log_ok}", "--scenario", S3, "--can", "udp"], USAGE, "replay",
     "--can udp: only with --firmware"),
    ("replay-speed-without-firmware", ["replay", "{log_ok}", "--scenario", S3, "--speed", "1"], USAGE, "replay",
     "only with --firmware"),
    ("replay-firmware-speed", ["replay", "{log_ok}", "--scenario", S3, "--firmware", "--speed", "nan"], USAGE,
     "replay", "--speed"),
    ("replay-firmware-can-bogus", ["replay", "{log_ok}", "--scenario", S3, "--firmware", "--can", "bogus"], USAGE,
     "replay", "'udp' or 'socketcan:IFNAME'"),
    ("replay-firmware-socketcan", ["replay", "{log_ok}", "--scenario", S3, "--firmware", "--can", CAN_CASE[0]],
     ENVIRONMENT, "replay", CAN_CASE[1]),
    ("replay-firmware-truth-log", ["replay", "{log_ok}", "--scenario", S3, "--firmware", "--truth", "log"], USAGE,
     "replay", "has no truth columns"),
    ("replay-firmware-truncated", ["replay", "{log_truncated}", "--scenario", S3, "--firmware"], USAGE, "replay",
     "Expected 7 columns, got 3"),
    ("replay-firmware-gap", ["replay", "{log_gap}", "--scenario", S3, "--firmware"], USAGE, "replay",
     "data row 3: time_s jumps by 0.03 s"),
    ("replay-firmware-text", ["replay", "{log_text}", "--scenario", S3, "--firmware"], USAGE, "replay",
     "'zero' on data row 1 is not a number"),
    ("replay-firmware-past-the-truth", ["replay", "{log_two_rows}", "--scenario", S3, "--firmware", "--truth",
                                        "scenario", "--duration", "10 ms"], USAGE, "replay",
     "runs past the scenario's 0.01 s"),
    ("replay-out-is-file", ["replay", "{log_ok}", "--scenario", S3, "--out", "{a_file}"], USAGE, "replay",
     "is a file, not a folder"),
    ("replay-bad-scenario", ["replay", "{log_ok}", "--scenario", "{bad_unit}"], USAGE, "replay",
     "mGal is a unit of acceleration"),
    ("replay-empty-can-log", ["replay", "{empty_log}", "--scenario", S3], USAGE, "replay", "no IMU_SAMPLE frames"),
    ("replay-duration", ["replay", "{log_ok}", "--scenario", S3, "--duration", "0 s"], USAGE, "replay",
     "allowed: (0, 30] d"),
    # no command
    ("no-command", [], USAGE, "", "required: command"),
    ("unknown-command", ["simulate"], USAGE, "", "invalid choice"),
]


def _tree(folder: Path) -> dict[str, tuple[int, int]]:
    return {str(p.relative_to(folder)): (p.stat().st_size, p.stat().st_mtime_ns) for p in sorted(folder.rglob("*"))}


def _run(argv: list[str], cwd: Path, **kwargs) -> subprocess.CompletedProcess:
    return subprocess.run(RINS + argv, capture_output=True, text=True, cwd=cwd, timeout=60, **kwargs)


@pytest.mark.parametrize("argv, code, command, fragment", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_bad_input_is_one_line_with_the_documented_exit_code_and_nothing_written(tmp_path, argv, code, command,
                                                                                 fragment):
    files = {name: tmp_path / (v[0] if isinstance(v, tuple) else f"{name}.toml") for name, v in FILES.items()}
    for name, path in files.items():
        path.write_bytes(FILES[name][1] if isinstance(FILES[name], tuple) else FILES[name])
    names = {"dir": str(tmp_path), "out": str(tmp_path / "out"), **{n: str(p) for n, p in files.items()}}
    before = _tree(tmp_path)
    proc = _run([a.format(**names) for a in argv], cwd=tmp_path)
    lines = proc.stderr.splitlines()
    prefix = f"rins {command}: " if command else "rins: "
    assert "Traceback" not in proc.stderr + proc.stdout
    assert proc.returncode == code, proc.stderr
    assert len(lines) == 1 and lines[0].startswith(prefix), proc.stderr
    assert fragment in lines[0]
    assert proc.stdout == ""
    assert _tree(tmp_path) == before  # no folder made, no file touched


def test_a_scenario_with_a_utf8_byte_order_mark_is_accepted(tmp_path):
    """Decision: a BOM is a UTF-8 file's optional signature (Windows editors
    write it), so the file is read as the same TOML without it."""
    text = f'base = "{PAPER / "scheme3.toml"}"\nname = "with BOM"\n'
    (tmp_path / "bom.toml").write_bytes(b"\xef\xbb\xbf" + text.encode())
    (tmp_path / "plain.toml").write_text(text)
    bom = _run(["scenario", "check", "bom.toml"], cwd=tmp_path)
    plain = _run(["scenario", "check", "plain.toml"], cwd=tmp_path)
    assert bom.returncode == 0 and bom.stderr == ""
    assert bom.stdout.replace("bom.toml", "plain.toml") == plain.stdout
    assert "'with BOM'" in bom.stdout


def _interrupted_sil(tmp_path: Path, wait_for) -> subprocess.CompletedProcess:
    """rins sil on the 24 h scheme 3, SIGINT once wait_for() holds."""
    # SIGINT back to its default in the child, whatever this process inherited
    # (a background job ignores it, and Python then would too).
    proc = subprocess.Popen(RINS + ["sil", S3, "--out", str(tmp_path / "out")], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, cwd=tmp_path,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and proc.poll() is None and not wait_for(proc):
        time.sleep(0.02)
    assert proc.poll() is None, "the run ended before it could be interrupted"
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=30)
    return subprocess.CompletedProcess(proc.args, proc.returncode, stdout, stderr)


def test_ctrl_c_before_the_first_output_is_one_line_and_130_and_leaves_nothing(tmp_path):
    def core_loaded(proc) -> bool:  # the navigation core is loaded and the run under way
        if "librins.so" not in Path(f"/proc/{proc.pid}/maps").read_text():
            return False
        time.sleep(0.3)
        return True

    r = _interrupted_sil(tmp_path, core_loaded)
    assert r.returncode == INTERRUPTED
    if r.stderr != "rins sil: interrupted\n":  # the first chunk beat the signal: then it must have been kept
        assert r.stderr.startswith("rins sil: interrupted (the first ") and r.stderr.count("\n") == 1
        return
    assert r.stdout == ""
    out = tmp_path / "out"
    assert not (out.exists() and list(out.iterdir()))  # nothing written (the folder made, or not yet)


def test_ctrl_c_keeps_the_run_so_far_marked_incomplete(tmp_path):
    out = tmp_path / "out"
    def rows_written(proc) -> bool:  # the header and at least one chunk of rows
        partial = out / "errors.csv.partial"
        return partial.exists() and partial.read_text().count("\n") > 1

    r = _interrupted_sil(tmp_path, rows_written)
    assert r.returncode == INTERRUPTED and r.stdout == ""
    line = re.fullmatch(r"rins sil: interrupted \(the first ([0-9.]+) s kept in (\S+), marked incomplete\)\n", r.stderr)
    assert line, r.stderr
    assert not list(out.glob("*.partial"))
    run = json.loads((out / "run.json").read_text())
    assert run["complete"] is False
    kept_s = float(line.group(1))
    assert 0 < kept_s < 24 * 3600 and run["summary"]["duration_s"] == pytest.approx(kept_s)
    for table in ("errors", "navigation", "truth"):
        sidecar = json.loads((out / f"{table}.json").read_text())
        assert sidecar["complete"] is False
        rows = (out / f"{table}.csv").read_text().splitlines()
        assert len(rows) - 1 == sidecar["rows"] > 0  # header + every row the sidecar counts, none cut in half
        assert float(rows[-1].split(",")[0]) == pytest.approx(kept_s)  # the last row is the summary's last instant


def test_a_closed_stdout_is_quiet():
    read_end, write_end = os.pipe()
    os.close(read_end)  # the reader is gone before the first byte
    try:
        proc = subprocess.run(RINS + ["analyze", "oa"], stdout=write_end, stderr=subprocess.PIPE, text=True,
                              cwd=REPO, timeout=60)
    finally:
        os.close(write_end)
    assert proc.returncode == BROKEN_PIPE
    assert proc.stderr == ""


def test_piped_into_head_prints_no_traceback():
    command = " ".join(f"'{a}'" for a in RINS + ["analyze", "oa"]) + " | head -1"
    proc = subprocess.run(["sh", "-c", command], capture_output=True, text=True, cwd=REPO, timeout=60)
    assert proc.returncode == 0
    assert proc.stdout.startswith("L25(5^6) orthogonal experiment") and proc.stdout.count("\n") == 1
    assert proc.stderr == ""


def test_version_and_help():
    proc = _run(["--version"], cwd=REPO)
    assert proc.returncode == 0 and proc.stdout.strip() == f"rins {version('rins')}"
    proc = _run(["--help"], cwd=REPO)
    assert proc.returncode == 0
    assert proc.stdout.count("The `rins` command.") == 1
    for command in ("analyze", "scenario", "sil", "replay", "experiment", "sweep", "hil", "calibrate", "plot"):
        assert f"rins {command}" in proc.stdout


def test_a_port_in_use_is_one_line_naming_it_and_exit_3(tmp_path):
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as taken:
        taken.bind(("127.0.0.1", 0))
        address = f"udpin:127.0.0.1:{taken.getsockname()[1]}"
        proc = _run(["hil", S3, "--duration", "1 s", "--mavlink", address, "--out", str(tmp_path / "out")],
                    cwd=tmp_path)
    assert proc.returncode == ENVIRONMENT
    port = address.rsplit(":", 1)[1]
    assert proc.stderr == (f"rins hil: --mavlink {address}: port {port} is in use (choose a free one with --mavlink "
                           f"udpin:127.0.0.1:PORT, or leave --mavlink out for an ephemeral port)\n")
    assert "Traceback" not in proc.stdout and not list((tmp_path / "out").iterdir())


def test_an_output_folder_in_use_by_another_run_is_refused(tmp_path):
    """Two runs on one --out would interleave their files: the second is
    refused at once, naming the folder and the holder (here the test holds
    the lock itself, with flock as any other process would)."""
    import fcntl

    out = tmp_path / "out"
    out.mkdir()
    with open(out / ".rins.lock", "w") as held:
        fcntl.flock(held, fcntl.LOCK_EX | fcntl.LOCK_NB)
        held.write("4242\n")
        held.flush()
        proc = _run(["sil", str(PAPER / "scheme3.toml"), "--duration", "10 s", "--out", str(out)], cwd=tmp_path)
        assert proc.returncode == 2, proc.stderr
        assert proc.stderr.splitlines() == [
            f"rins sil: --out {out.resolve()}: in use by another rins run (pid 4242) "
            "(wait for it to finish, or choose another folder)"]
        assert sorted(p.name for p in out.iterdir()) == [".rins.lock"]  # nothing written
    proc = _run(["sil", str(PAPER / "scheme3.toml"), "--duration", "10 s", "--out", str(out)], cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr  # the lock released: the folder is free again
