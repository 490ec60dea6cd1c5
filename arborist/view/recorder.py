"""The run's recording, as the view package names it: the file names and the one recorder.

Runs record into one MCAP file (arborist.recording); `TreeRecorder` is that recorder under
the name the view gave it before (a tick observer with close()). `FORMAT_VERSION` is the version
of the older tree log (`<run>.tree.jsonl`, one JSON object per line: a "tree" line of rows,
then "tick" lines of status letters R S F I in row order), which replay still reads.
"""

from __future__ import annotations

from arborist.recording.files import RunFiles, run_files
from arborist.recording.recorder import RunRecorder

FORMAT_VERSION = 1
TreeRecorder = RunRecorder

__all__ = ["FORMAT_VERSION", "RunFiles", "TreeRecorder", "run_files"]
