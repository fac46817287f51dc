"""The firmware's key = value configuration file for a scenario (the keys
fw_config.h reads; docs/firmware.md lists them)."""

from __future__ import annotations

from ... import core
from ...sil import nav_config
from ...sim import scenario as sc


def _fmt(x: float) -> str:
    return repr(float(x))


REORDER_CAPACITY = 256  # FW_REORDER_CAPACITY (firmware/src/app/fw_reorder.h; checked by tests/python/test_can_proxy.py)


def firmware_config_text(scenario: sc.Scenario, initial_encoder_rad: float, imu_timeout_s: float,
                         window: int = 128) -> str:
    """The firmware's key = value configuration for a scenario (fw_config.h):
    the same nav_config() the SIL run uses, every double exact (repr).  The
    reorder buffer holds the whole lock-step window (up to its capacity):
    then no reordering within the window can make a sample look missing."""
    cfg = nav_config(scenario, initial_encoder_rad)
    lines = [f"# rins-fw configuration for scenario '{scenario.name}' (written by rins hil)"]
    lines.append(f"step_s = {_fmt(cfg.step_s)}")
    for name in ("gyro", "accel"):
        t = getattr(cfg, name)
        lines.append(f"{name}.alpha_rad = " + ", ".join(_fmt(x) for x in t.alpha_rad))
        lines.append(f"{name}.beta_rad = " + ", ".join(_fmt(x) for x in t.beta_rad))
        lines.append(f"{name}.model = " + ("physical" if t.model == core.INSTALLATION_PHYSICAL else "paper"))
        lines.append(f"{name}.lsb = " + ", ".join(_fmt(x) for x in t.lsb))
        lines.append(f"{name}.scale_factor_error = " + ", ".join(_fmt(x) for x in t.scale_factor_error))
        lines.append(f"{name}.misalignment_rad = " + ", ".join(_fmt(t.misalignment_rad[i][j]) for i in range(3) for j in range(3)))
        lines.append(f"{name}.bias = " + ", ".join(_fmt(x) for x in t.bias))
    for key in ("latitude_rad", "longitude_rad", "height_m", "roll_rad", "pitch_rad", "yaw_rad", "encoder_angle_rad",
                "encoder_delay_s"):
        lines.append(f"{key} = {_fmt(getattr(cfg, key))}")
    lines.append("velocity_enu_mps = " + ", ".join(_fmt(x) for x in cfg.velocity_enu_mps))
    lines.append("vertical_mode = " + ("hold" if cfg.vertical_mode == core.VERTICAL_HOLD else "free"))
    t = scenario.turntable
    lines.append(f"rotation.scheme = {t.scheme}")
    lines.append(f"rotation.rate_rad_s = {_fmt(t.rate_rad_s if t.rate_rad_s else 0.1)}")
    lines.append(f"rotation.turns_per_reversal = {t.turns_per_reversal}")
    lines.append("rotation.positions_rad = " + ", ".join(_fmt(x) for x in t.positions_rad))
    lines.append(f"rotation.dwell_s = {_fmt(t.dwell_s)}")
    lines.append(f"link.imu_timeout_s = {_fmt(imu_timeout_s)}")
    lines.append(f"link.reorder_depth = {min(window, REORDER_CAPACITY)}")
    return "\n".join(lines) + "\n"
