"""The exit statuses of every `arborist` command: the one definition the CLI and runs share.

0    success: the run succeeded, the file is valid, the check passed
1    the mission failed or timed out; a check row failed
2    bad input: an invalid mission, file or command-line value (usage)
3    a device or runtime error
4    the run's report could not be written, or its path is another live run's
128+N  a signal ended the run (130 SIGINT, 143 SIGTERM, 129 SIGHUP): see arborist.signals
"""

from __future__ import annotations

EXIT_OK = 0
EXIT_FAILURE = 1
EXIT_USAGE = 2
"""Bad input of any kind: argparse's own status for a bad command line, and an invalid file."""
EXIT_ERROR = 3
EXIT_WRITE_ERROR = 4
EXIT_INTERRUPTED = 130
"""SIGINT: 128 + 2, as a shell reports a process Ctrl-C stopped."""
