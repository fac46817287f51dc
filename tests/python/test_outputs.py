"""The output vocabulary (host/io): units by suffix, tables in chunks, the
sidecar, Parquet beside CSV, fault names from the firmware header, MAVLink's
NED turned into ENU, the one summary, and the run folders of `rins sil`
read back by pandas and drawn by `rins plot`."""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from rins.io import faults, navigation, runs, table, vocabulary
from rins.io.mavlink import telemetry_states
from rins.io.navigation import NavStates
from rins.sim import units

REPO = Path(__file__).resolve().parents[2]
S3 = REPO / "scenarios" / "paper" / "scheme3.toml"
RINS = [sys.executable, "-m", "rins"]


# ------------------------------------------------------------- vocabulary


def test_every_suffix_is_a_unit_of_units_py_and_converts_both_ways():
    for suffix, u in vocabulary.UNITS.items():
        name = f"x_{suffix}"
        assert vocabulary.unit_of(name) is u
        if u.dimension is not None:
            assert u.unit in units.UNITS[u.dimension]
        x = np.array([0.0, 1.5, -2.25])
        assert np.allclose(vocabulary.from_si(name, vocabulary.to_si(name, x)), x, rtol=1e-15)
    assert vocabulary.to_si("rate_degph", 3600.0) == pytest.approx(math.radians(1.0) / 1.0, rel=1e-15)
    assert vocabulary.to_si("d_nmi", 1.0) == 1852.0
    with pytest.raises(KeyError, match="no unit suffix"):
        vocabulary.unit_of("velocity")


def test_every_table_column_declares_its_unit():
    for col in (*vocabulary.ERROR_COLUMNS, *vocabulary.NAVIGATION_COLUMNS):
        assert col.unit.suffix == col.name.rsplit("_", 1)[1]
        assert col.name in vocabulary.SIL_RESOLUTION and col.name in vocabulary.MAVLINK_RESOLUTION


def test_shown_never_prints_more_decimals_than_the_resolution():
    assert vocabulary.shown(0.123456, 0.01) == "0.12"  # cm/s: two decimals, not four
    assert vocabulary.shown(1234.5678, 1e-4) == "1235"  # about four digits
    assert vocabulary.shown(0.0001234, 1e-6) == "0.000123"
    assert vocabulary.decimals(0.01) == 2 and vocabulary.decimals(1e-7) == 7


# ------------------------------------------------------------------ tables

COLUMNS = [vocabulary.Column("time_s", "t"), vocabulary.Column("dPe_m", "east"), vocabulary.Column("dVe_mps", "v")]
RES = {"time_s": 0.001, "dPe_m": 0.01, "dVe_mps": 1e-4}


def _chunk(a: int, b: int) -> dict[str, np.ndarray]:
    k = np.arange(a, b, dtype=float)
    return {"time_s": k * 0.5, "dPe_m": np.sin(k) * 10 - 1e-9, "dVe_mps": np.cos(k) / 3}


def test_chunks_make_the_same_file_as_one_write_plain_header_sidecar_and_parquet(tmp_path):
    with table.TableWriter(tmp_path / "a" / "t", COLUMNS, ("csv", "parquet"), RES, {"kind": "test"}) as w:
        for a in range(0, 1000, 137):
            w.append(_chunk(a, min(a + 137, 1000)))
    table.write_table(tmp_path / "b" / "t", COLUMNS, _chunk(0, 1000), formats=("csv",), resolution=RES,
                      metadata={"kind": "test"})
    csv_a = (tmp_path / "a" / "t.csv").read_text()
    assert csv_a == (tmp_path / "b" / "t.csv").read_text()
    lines = csv_a.splitlines()
    assert lines[0] == "time_s,dPe_m,dVe_mps" and len(lines) == 1001  # one plain header line
    assert lines[1] == "0.000,0.00,0.3333"  # rounded to the resolution, and a tiny negative is no "-0.00"
    import pandas as pd

    frame = pd.read_csv(tmp_path / "a" / "t.csv")  # no options needed
    parquet = pd.read_parquet(tmp_path / "a" / "t.parquet")
    assert list(frame.columns) == list(parquet.columns) == ["time_s", "dPe_m", "dVe_mps"]
    assert np.allclose(frame.to_numpy(), parquet.to_numpy(), rtol=0, atol=1e-12)
    expected = _chunk(0, 1000)
    assert np.max(np.abs(frame["dPe_m"] - expected["dPe_m"])) <= 0.005 + 1e-12
    side = json.loads((tmp_path / "a" / "t.json").read_text())
    assert side["rows"] == 1000 and side["complete"] is True and side["run"] == {"kind": "test"}
    assert "ENU" in side["frame"]
    assert {c["name"]: c["unit"] for c in side["columns"]} == {"time_s": "s", "dPe_m": "m", "dVe_mps": "m/s"}
    back = table.read_table(tmp_path / "a" / "t.parquet")
    assert back.meta["rows"] == 1000 and back.rows == 1000


def test_a_failed_run_leaves_no_half_table_unless_asked(tmp_path):
    with pytest.raises(RuntimeError):
        with table.TableWriter(tmp_path / "t", COLUMNS, ("csv", "parquet"), RES) as w:
            w.append(_chunk(0, 10))
            raise RuntimeError("the run broke")
    assert list(tmp_path.iterdir()) == []
    w = table.TableWriter(tmp_path / "t", COLUMNS, ("csv",), RES)
    w.append(_chunk(0, 10))
    w.abort(keep=True)
    assert json.loads((tmp_path / "t.json").read_text())["complete"] is False
    assert len((tmp_path / "t.csv").read_text().splitlines()) == 11


def test_a_chunk_must_have_every_column_of_one_length(tmp_path):
    w = table.TableWriter(tmp_path / "t", COLUMNS, ("csv",), RES)
    with pytest.raises(table.TableError, match="lacks columns"):
        w.append({"time_s": [1.0], "dPe_m": [1.0]})
    with pytest.raises(table.TableError, match="unequal length"):
        w.append({"time_s": [1.0, 2.0], "dPe_m": [1.0], "dVe_mps": [1.0]})
    w.abort()


# ------------------------------------------------------------------ faults


def test_fault_names_are_the_firmware_headers_as_the_c_preprocessor_reads_them():
    """A second reading of fw_app.h: gcc's preprocessor, macro by macro."""
    out = subprocess.run(["gcc", "-dM", "-E", "-x", "c", "-Ifirmware/include", "-Ifirmware/src/app",
                          "-Ibuild/gen/can", "-isystem", "build/gen/mavlink", "firmware/src/app/fw_app.h"],
                         cwd=REPO, capture_output=True, text=True, check=True).stdout
    macros = dict(re.findall(r"#define FW_FAULT_(\w+) (\S+)", out))
    count = int(macros.pop("COUNT"))
    expected = {name: int(v.rstrip("u"), 0) for name, v in macros.items()}
    assert faults.fault_bits() == expected and len(expected) == count


def test_a_bitmask_is_hex_with_its_names():
    bits = faults.fault_bits()
    mask = bits["IMU_GAP"] | bits["IMU_TIMEOUT"] | bits["ENCODER_JUMP"]
    assert faults.describe_faults(mask) == f"0x{mask:04X} (IMU_GAP|IMU_TIMEOUT|ENCODER_JUMP)"
    assert faults.describe_faults(0) == "0x0000 (none)"
    assert faults.fault_names(1 << 15) == ["BIT15"]  # an unnamed bit is not dropped


# ------------------------------------------------ frames, heading, summary


def test_mavlink_ned_becomes_enu():
    from pymavlink.dialects.v20 import common as mavlink2

    class Stream:
        messages = [mavlink2.MAVLink_global_position_int_message(1000, 300000000, 1100000000, 12345, 0,
                                                                 150, -270, 40, 0),
                    mavlink2.MAVLink_attitude_message(1000, 0.1, -0.2, 2.5, 0, 0, 0)]

        def of_type(self, name):
            return [m for m in self.messages if m.get_type() == name]

    t, s = telemetry_states(Stream())
    assert t.tolist() == [1.0]
    assert s.velocity_enu_mps.tolist() == [[-2.7, 1.5, -0.4]]  # east = vy, north = vx, up = -vz
    assert s.latitude_rad[0] == pytest.approx(math.radians(30.0)) and s.height_m[0] == pytest.approx(12.345)
    assert (s.roll_rad[0], s.pitch_rad[0], s.yaw_rad[0]) == pytest.approx((0.1, -0.2, 2.5))


def _states(yaw_deg, roll_deg=0.0, pitch_deg=0.0, lat_deg=30.0, v=(0.0, 0.0, 0.0)) -> NavStates:
    n = len(yaw_deg)
    return NavStates(np.full(n, math.radians(lat_deg)), np.full(n, math.radians(110.0)), np.zeros(n),
                     np.tile(v, (n, 1)).astype(float), np.full(n, math.radians(roll_deg)),
                     np.full(n, math.radians(pitch_deg)), np.radians(np.asarray(yaw_deg, dtype=float)))


def test_heading_error_is_the_yaw_difference_wrapped_and_phi_u_agrees():
    truth = _states([10.0, -179.5, 90.0])
    estimate = _states([10.0 + 1 / 60, 179.5, 90.0 - 2 / 60])
    e = navigation.error_table([1.0, 2.0, 3.0], estimate, truth)
    assert e["heading_error_arcmin"] == pytest.approx([1.0, -60.0, -2.0], abs=1e-9)
    # docs/frames.md: a positive phi_U is a positive heading error (level: equal to first order)
    assert e["phi_u_arcmin"] == pytest.approx(e["heading_error_arcmin"], rel=1e-4)
    assert np.abs(e["phi_e_arcmin"]).max() < 1e-9 and np.abs(e["dPe_m"]).max() == 0.0


def test_the_summary_has_the_same_figures_for_every_run_rounded_to_the_resolution():
    t = np.arange(1.0, 11.0)
    errors = {c.name: np.zeros(10) for c in vocabulary.ERROR_COLUMNS}
    errors["time_s"] = t
    errors["dPe_m"] = 3.0 * t / 10
    errors["dPn_m"] = -4.0 * t / 10
    errors["dVe_mps"] = np.full(10, 0.004)
    errors["heading_error_arcmin"] = -t / 100
    s = navigation.summarise(errors, vocabulary.MAVLINK_RESOLUTION)
    assert set(s) == set(navigation.SUMMARY_KEYS)
    assert s["dPh_max_m"] == 5.0 and s["dPh_max_nmi"] == round(5.0 / 1852, 6)  # 3-4-5
    assert s["dVe_max_mps"] == 0.0  # 4 mm/s is below MAVLink's 1 cm/s
    assert s["heading_error_max_arcmin"] == 0.1 and s["heading_error_end_arcmin"] == -0.1
    assert "0.00 m/s" in navigation.format_summary(s, vocabulary.MAVLINK_RESOLUTION)


def _random_errors(n: int, seed: int = 3) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    e = {c.name: rng.normal(0.0, 5.0, n) for c in vocabulary.ERROR_COLUMNS}
    e["time_s"] = np.arange(1, n + 1, dtype=float)
    return e


def test_the_summary_of_a_table_in_chunks_is_the_summary_of_the_whole_table():
    """The running figures (a 24 h run's summary without its table): the
    maximum over a partition is the maximum of the whole, the last value
    the last chunk's; for any cut into chunks, empty ones included."""
    e = _random_errors(1000)
    whole = navigation.summarise(e, vocabulary.SIL_RESOLUTION)
    rng = np.random.default_rng(5)
    for _ in range(5):
        cuts = np.sort(rng.integers(0, 1000, 12))
        running = navigation.RunningSummary()
        for lo, hi in zip([0, *cuts], [*cuts, 1000]):
            running.add({k: v[lo:hi] for k, v in e.items()})
        assert running.result(vocabulary.SIL_RESOLUTION) == whole
    dp_h = np.hypot(e["dPe_m"], e["dPn_m"])  # and the figures are what they say, computed here
    assert whole["dPh_max_m"] == round(float(np.abs(dp_h).max()), 4) and whole["dPh_end_m"] == round(float(dp_h[-1]), 4)
    assert whole["outputs"] == 1000 and whole["duration_s"] == 1000.0


def test_a_recorder_keeps_no_table_in_memory_and_an_interrupted_one_summarises_the_rows_it_kept(tmp_path):
    """With a folder the error table streams to disk (errors() refuses);
    cut after an interruption inside a chunk, run.json's summary is that of
    the rows on disk (read back here), the tables marked incomplete."""
    rng = np.random.default_rng(9)
    n = 50

    def states(t: np.ndarray) -> NavStates:
        k = len(t)
        return NavStates(np.radians(30 + rng.normal(0, 1e-5, k)), np.radians(110 + rng.normal(0, 1e-5, k)),
                         rng.normal(0, 1, k), rng.normal(0, 0.1, (k, 3)), rng.normal(0, 1e-3, k),
                         rng.normal(0, 1e-3, k), rng.uniform(-3, 3, k))

    rec = runs.RunRecorder(tmp_path / "run", "hil", "cut", vocabulary.MAVLINK_RESOLUTION)
    for chunk in range(5):
        t = np.arange(chunk * n + 1, (chunk + 1) * n + 1) / 10.0
        rec.add(t, states(t), states(t))
    with pytest.raises(RuntimeError, match="on disk"):
        rec.errors()
    # Ctrl-C while the sixth chunk's errors are written: 17 of its rows are out, the other tables have all 50
    writer, append = rec.writers["errors"], rec.writers["errors"].append

    def interrupted(chunk):
        append({k: v[:17] for k, v in chunk.items()})
        raise KeyboardInterrupt

    writer.append = interrupted
    t = np.arange(5 * n + 1, 6 * n + 1) / 10.0
    with pytest.raises(KeyboardInterrupt):
        rec.add(t, states(t), states(t))
    info = rec.finish(complete=False)
    kept = pd_read(tmp_path / "run" / "errors.csv")
    assert len(kept) == 5 * n + 17 and info["complete"] is False
    on_disk = navigation.summarise({k: kept[k].to_numpy() for k in kept.columns}, vocabulary.MAVLINK_RESOLUTION)
    step = navigation.summary_resolution(vocabulary.MAVLINK_RESOLUTION)  # the file's values are rounded to it
    assert info["summary"]["outputs"] == on_disk["outputs"] == 5 * n + 17
    for key, value in on_disk.items():
        if key != "outputs":
            assert info["summary"][key] == pytest.approx(value, abs=1.01 * step[key]), key
    for name in ("navigation", "truth", "errors"):
        assert json.loads((tmp_path / "run" / f"{name}.json").read_text())["rows"] == 5 * n + 17
        assert json.loads((tmp_path / "run" / f"{name}.json").read_text())["complete"] is False


def pd_read(path: Path):
    import pandas as pd

    return pd.read_csv(path)


# ------------------------------------------------------- run folders, CLI


@pytest.fixture(scope="module")
def sil_run(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("sil") / "run"
    proc = subprocess.run(RINS + ["sil", str(S3), "--duration", "5 min", "--out", str(out), "--format", "both",
                                  "--json", str(out.parent / "s.json"), "--no-progress"],
                          capture_output=True, text=True, cwd=REPO, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "heading error max" in proc.stdout
    return out


def test_sil_writes_a_run_folder_whose_tables_agree_with_the_summary(sil_run):
    import pandas as pd

    files = sorted(p.name for p in sil_run.iterdir())
    assert files == ["errors.csv", "errors.json", "errors.parquet", "navigation.csv", "navigation.json",
                     "navigation.parquet", "run.json", "truth.csv", "truth.json", "truth.parquet"]
    errors = pd.read_csv(sil_run / "errors.csv")
    assert len(errors) == 300 and errors["time_s"].iloc[-1] == 300.0
    info = json.loads((sil_run / "run.json").read_text())
    assert info["kind"] == "sil" and info["summary"]["outputs"] == 300
    assert info["summary"]["dPn_max_m"] == pytest.approx(errors["dPn_m"].abs().max(), abs=1e-4)
    # the error table is navigation - truth (independently: from the two other tables)
    nav, truth = pd.read_csv(sil_run / "navigation.csv"), pd.read_csv(sil_run / "truth.csv")
    assert errors["dVn_mps"].to_numpy() == pytest.approx((nav["vn_mps"] - truth["vn_mps"]).to_numpy(), abs=2e-6)
    dlat_m = np.radians(nav["lat_deg"] - truth["lat_deg"]) * 6.3e6  # ~R_M at 30 deg: 1 % is plenty here
    assert errors["dPn_m"].to_numpy() == pytest.approx(dlat_m.to_numpy(), rel=0.02, abs=0.01)
    assert json.loads((sil_run.parent / "s.json").read_text())["heading_error_end_arcmin"] == \
        info["summary"]["heading_error_end_arcmin"]


def test_plot_draws_a_sil_run_beside_a_hil_folder_of_the_older_layout(sil_run, tmp_path):
    hil = tmp_path / "hil"
    hil.mkdir()
    truth = json.loads((sil_run / "truth.json").read_text())
    assert truth["table"] == "truth"
    import pandas as pd

    t = pd.read_csv(sil_run / "truth.csv")
    t.rename(columns={}).to_csv(hil / "truth.csv", index=False)
    tel = pd.DataFrame({"time_s": t["time_s"], "lat_deg": t["lat_deg"], "lon_deg": t["lon_deg"] + 1e-5,
                        "alt_m": t["height_m"], "vn_mps": t["vn_mps"] + 0.02, "ve_mps": t["ve_mps"],
                        "vd_mps": -t["vu_mps"], "roll_deg": t["roll_deg"], "pitch_deg": t["pitch_deg"],
                        "yaw_deg": t["yaw_deg"]})
    tel.to_csv(hil / "telemetry.csv", index=False)
    legacy = runs.load_run(hil)
    assert legacy.kind == "hil"
    assert legacy.errors["dVn_mps"] == pytest.approx(np.full(len(t), 0.02), abs=1e-9)  # NED read as NED
    assert legacy.errors["dPe_m"].mean() == pytest.approx(math.radians(1e-5) * 6.39e6 * math.cos(math.radians(30)),
                                                           rel=0.01)
    out = tmp_path / "both.png"
    proc = subprocess.run(RINS + ["plot", str(sil_run), str(hil), "--out", str(out)], capture_output=True, text=True,
                          cwd=tmp_path, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 20_000
