"""The firmware's MAVLink parameters as docs/hil.md lists them (the
specification the tests hold the firmware to, written apart from its table)."""

PARAMETERS = ({"ROT_SCHEME", "ROT_RATE_DPS", "ROT_TURNS", "ROT_DWELL_S", "TEL_ATT_HZ", "TEL_POS_HZ", "TEL_IMU_HZ",
               "TEL_TT_HZ", "TEL_SYS_HZ", "ALN_MODE", "ALN_COARSE_S", "ALN_FINE_S", "ALN_FINE_MIN_S",
               "ALN_HDG_THR_AMIN", "ALN_TILT_THR_AS", "TEL_ALN_HZ", "CAL_G_FORM", "CAL_A_FORM"}
              | {f"CAL_{t}_K{i}{j}" for t in "GA" for i in (1, 2, 3) for j in (1, 2, 3)}
              | {f"CAL_G_B{i}_DPH" for i in (1, 2, 3)} | {f"CAL_A_B{i}_MGAL" for i in (1, 2, 3)})
PARAMETER_COUNT = 42  # docs/hil.md: "all REAL32), 42"
assert len(PARAMETERS) == PARAMETER_COUNT
