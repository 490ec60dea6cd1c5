"""arborist.recording: a run's recording in one MCAP file, read back, exported and plotted.

    recorder = RunRecorder(run_files("runs/sort-sim-0.json").recording)  # see recorder.py
    log = load_run("runs/sort-sim-0")  # RunLog: arrays per channel (reader.py)
    export_csv(log, "out/")  # telemetry.csv, tree_events.csv (export.py)
    plot_run(log, "sort-sim-0.png")  # joints, torques, gripper, tree timeline (plot.py)

Channels and their schemas (JSON; CDR for joint states): arborist.recording.channels. The
live Foxglove server that carries the same channels: arborist.recording.live.
"""

from arborist.recording.files import RunFiles, run_files

__all__ = ["RunFiles", "run_files"]
