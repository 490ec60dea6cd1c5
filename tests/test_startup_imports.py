"""Start-up stays cheap: the command line loads no heavy library it does not use."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CHECK = """
import sys
from arborist.cli import main
try:
    main(sys.argv[1:])
except SystemExit:  # --help and --version exit from argparse
    pass
heavy = sorted(m for m in {forbidden!r} if m in sys.modules)
print("HEAVY:", ",".join(heavy))
"""


@pytest.mark.parametrize(
    ("args", "forbidden"),
    [
        (["--help"], ("numpy", "py_trees", "cv2", "scipy", "yaml", "meshcat", "matplotlib")),
        (["validate", "missions/sort.yaml"], ("cv2", "scipy", "meshcat", "matplotlib")),
        (["plugins"], ("cv2", "scipy", "meshcat", "matplotlib")),
    ],
)
def test_commands_import_only_what_they_use(args, forbidden):
    done = subprocess.run(
        [sys.executable, "-c", CHECK.format(forbidden=forbidden), *args],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    heavy = [line for line in done.stdout.splitlines() if line.startswith("HEAVY:")]
    assert heavy == ["HEAVY: "], done.stdout + done.stderr
