"""The output vocabulary shared by every run (docs/outputs.md).

    vocabulary  unit suffixes, the error and navigation columns, resolutions
    table       TableWriter (CSV / Parquet in chunks, sidecar JSON), read_table
    navigation  NavStates, error_table, navigation_table, summarise (RunningSummary: in chunks), format_summary
    mavlink     telemetry_states: MAVLink's NED telemetry as ENU NavStates
    faults      the firmware's FW_FAULT bits by name (read from fw_app.h)
    runs        RunRecorder (a run's folder), load_run (any run folder back)
"""
