"""The command line's contract (host/cli/common.py): bad input of every
command gets the documented exit code and exactly one line on stderr,
`rins <command>: ...`, no traceback, and nothing written; Ctrl-C is one line
and 130; a closed stdout is quiet.  Every case runs `python -m rins` as a
user would, in a fresh folder (so a default output folder would show)."""

from __future__ import annotations

import os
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

# Files the cases refer to as {name}; made in the case's folder as name.toml.
FILES = {
    "latin1": 'name = "Schema caf\xe9"\n'.encode("latin-1"),
    "unknown_key": f'base = "{PAPER / "common.toml"}"\n[gyro]\nbias_drift = "0.01 deg/h"\n'.encode(),
    "bad_unit": f'base = "{PAPER / "common.toml"}"\n[gyro]\nbias = "2 mGal"\n'.encode(),
    "not_toml": b'duration = "1 h\n',
    "a_file": b"not a folder\n",
    "bad_plan": b'name = "p"\n[table]\nmove_speed = "10 deg/s"\n',
    "sweep_unknown": f'base = "{S3}"\nbogus = 1\n'.encode(),
    "sweep_no_base": b'name = "no base"\n',
    "sweep_range_in_grid": f'base = "{S3}"\n[angles]\nalpha1 = {{ min = "10 deg", max = "20 deg" }}\n'.encode(),
    "sweep_lhs_no_points": f'base = "{S3}"\n[design]\nkind = "lhs"\n'.encode(),
    "sweep_rate": f'base = "{S3}"\n[rotation.fast]\nscheme = "continuous"\nrate = "100 deg/s"\n'.encode(),
    "sweep_error_key": f'base = "{S3}"\n[errors.tilted]\ngyro.alpha = "1 deg"\n'.encode(),
    "sweep_angle_unit": f'base = "{S3}"\n[angles]\nbeta2 = ["15 deg", "0.1 deg/h"]\n'.encode(),
}

# (id, argv, exit code, command as it opens the line, a fragment the line must hold)
CASES = [
    # analyze
    ("table1-bias-apples", ["analyze", "table1", "--bias", "5 apples"], USAGE, "analyze table1", "neither an acceleration"),
    ("table1-format", ["analyze", "table1", "--format", "xml"], USAGE, "analyze table1", "--format"),
    ("angles-two-alphas", ["analyze", "angles", "--alpha", "15", "30", "--beta", "60", "75", "60"], USAGE,
     "analyze angles", "expected 3 arguments"),
    ("angles-nan", ["analyze", "angles", "--alpha", "nan", "30", "45", "--beta", "60", "75", "60"], USAGE,
     "analyze angles", "finite"),
    ("angles-singular", ["analyze", "angles", "--alpha", "0", "0", "0", "--beta", "0", "0", "0"], USAGE,
     "analyze angles", "singular"),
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
    ("check-unknown-key", ["scenario", "check", "{unknown_key}"], USAGE, "scenario check", "gyro.bias_drift: unknown key"),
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
    ("sil-below-one-step", ["sil", S3, "--duration", "1 ms", "--out", "{out}"], USAGE, "sil", "shorter than one IMU step"),
    ("sil-out-is-file", ["sil", S3, "--duration", "1 min", "--out", "{a_file}"], USAGE, "sil", "is a file, not a folder"),
    ("sil-out-under-file", ["sil", S3, "--duration", "1 min", "--out", "{a_file}/sub"], USAGE, "sil", "is a file, not a folder"),
    ("sil-out-unwritable", ["sil", S3, "--duration", "1 min", "--out", UNWRITABLE], USAGE, "sil", "cannot create"),
    ("sil-json-is-folder", ["sil", S3, "--duration", "1 min", "--json", "{dir}"], USAGE, "sil", "is a folder, not a file"),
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
    ("sweep-missing", ["sweep", "{dir}/nowhere.toml"], USAGE, "sweep", "no such scenario file"),
    ("sweep-unknown-key", ["sweep", "{sweep_unknown}"], USAGE, "sweep", "bogus: unknown key; allowed at top level"),
    ("sweep-no-base", ["sweep", "{sweep_no_base}"], USAGE, "sweep", "base: required"),
    ("sweep-range-in-grid", ["sweep", "{sweep_range_in_grid}"], USAGE, "sweep", "angles.alpha1: a range is for kind"),
    ("sweep-lhs-no-points", ["sweep", "{sweep_lhs_no_points}"], USAGE, "sweep", "design.points: required"),
    ("sweep-rate", ["sweep", "{sweep_rate}"], USAGE, "sweep",
     "rotation.fast.rate: '100 deg/s' is out of range; allowed: [-60, 60] deg/s"),
    ("sweep-error-key", ["sweep", "{sweep_error_key}"], USAGE, "sweep", "errors.tilted.gyro.alpha: unknown key"),
    ("sweep-angle-unit", ["sweep", "{sweep_angle_unit}"], USAGE, "sweep", "angles.beta2[1]: '0.1 deg/h': deg/h is a unit of rate"),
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
    ("hil-inject-kind", ["hil", S3, "--inject", "explode@5", "--out", "{out}", *MAVLINK], USAGE, "hil", "unknown fault"),
    ("hil-inject-beyond", ["hil", S3, "--duration", "10 s", "--inject", "drop-imu:5@999", "--out", "{out}", *MAVLINK],
     USAGE, "hil", "beyond the run's 1000 samples"),
    ("hil-inject-late-nan", ["hil", S3, "--duration", "10 s", "--inject", "late-imu:nan@10", "--out", "{out}", *MAVLINK],
     USAGE, "hil", "[0, 60] s"),
    ("hil-can-bogus", ["hil", S3, "--can", "bogus", "--out", "{out}", *MAVLINK], USAGE, "hil", "'udp' or 'socketcan:IFNAME'"),
    ("hil-can-socketcan", ["hil", S3, "--duration", "1 s", "--can", CAN_CASE[0], "--out", "{out}", *MAVLINK],
     ENVIRONMENT, "hil", CAN_CASE[1]),
    ("hil-mavlink", ["hil", S3, "--mavlink", "tcp:somewhere", "--out", "{out}"], USAGE, "hil", "udpin:HOST:PORT"),
    ("hil-duration", ["hil", S3, "--duration", "-5 min", "--out", "{out}", *MAVLINK], USAGE, "hil", "allowed: (0, 30] d"),
    # calibrate
    ("calibrate-missing-plan", ["calibrate", "{dir}/nowhere.toml", "--out", "{out}/c.toml"], USAGE, "calibrate",
     "no such scenario file"),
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
    # no command
    ("no-command", [], USAGE, "", "required: command"),
    ("unknown-command", ["simulate"], USAGE, "", "invalid choice"),
]


def _tree(folder: Path) -> dict[str, tuple[int, int]]:
    return {str(p.relative_to(folder)): (p.stat().st_size, p.stat().st_mtime_ns) for p in sorted(folder.rglob("*"))}


def _run(argv: list[str], cwd: Path, **kwargs) -> subprocess.CompletedProcess:
    return subprocess.run(RINS + argv, capture_output=True, text=True, cwd=cwd, timeout=60, **kwargs)


@pytest.mark.parametrize("argv, code, command, fragment", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_bad_input_is_one_line_with_the_documented_exit_code_and_nothing_written(tmp_path, argv, code, command, fragment):
    files = {name: tmp_path / (name if name == "a_file" else f"{name}.toml") for name in FILES}
    for name, path in files.items():
        path.write_bytes(FILES[name])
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


def test_ctrl_c_during_sil_is_one_line_and_130(tmp_path):
    # SIGINT back to its default in the child, whatever this process inherited
    # (a background job ignores it, and Python then would too).
    proc = subprocess.Popen(RINS + ["sil", S3, "--out", str(tmp_path / "out")], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, cwd=tmp_path,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    maps = Path(f"/proc/{proc.pid}/maps")
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline and "librins.so" not in maps.read_text():
        time.sleep(0.05)  # until the navigation core is loaded: the run has started
    assert "librins.so" in maps.read_text()
    time.sleep(0.3)
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=30)
    assert proc.returncode == INTERRUPTED
    assert stderr == "rins sil: interrupted\n"
    assert stdout == ""
    assert not list((tmp_path / "out").iterdir())  # created before the run, nothing written into it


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
    for command in ("analyze", "scenario", "sil", "experiment", "hil", "calibrate"):
        assert f"rins {command}" in proc.stdout


def test_a_port_in_use_is_one_line_naming_it_and_exit_3(tmp_path):
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as taken:
        taken.bind(("127.0.0.1", 0))
        address = f"udpin:127.0.0.1:{taken.getsockname()[1]}"
        proc = _run(["hil", S3, "--duration", "1 s", "--mavlink", address, "--out", str(tmp_path / "out")], cwd=tmp_path)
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
